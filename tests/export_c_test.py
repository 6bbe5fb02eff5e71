"""``pendgen export-c``: standalone C99 that compiles alone and evaluates like Python."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

import pendgen
from pendgen.cli import main
from pendgen.core.outputs import MARKER

CC = shutil.which("gcc") or shutil.which("cc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler")


def _export(name, out):
    assert main(["export-c", name, "--out", str(out)]) == 0
    return out


def _build(out, name):
    proc = subprocess.run(
        [CC, "-std=c99", "-Wall", "-O2", "-o", str(out / name), "main.c", f"{name}.c", "-lm"],
        cwd=out,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert "warning" not in proc.stderr, proc.stderr
    return out / name


def _parse(stdout: str) -> dict[str, np.ndarray]:
    out = {}
    for line in stdout.strip().splitlines():
        name, *vals = line.split()
        out[name] = np.array([float(v) for v in vals])
    return out


@needs_cc
@pytest.mark.parametrize("name", ["rotary_ode", "spherical_plant_ode", "rotary_plant_linearize"])
def test_exported_c_compiles_alone_and_matches_python(name, tmp_path, fresh_cache):
    out = _export(name, tmp_path / "out")
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"{name}.c", f"{name}.h", "main.c", "Makefile", "README.md", MARKER]
    )
    prog = _build(out, name)  # no include paths, no CasADi library: self-contained
    f = pendgen.load(name, compiled=False)
    sig = pendgen.signature(name)
    rng = np.random.default_rng(7)
    for trial in range(3):
        args = [rng.uniform(0.5, 1.2, len(v)) for v in sig["inputs"].values()]
        text = [f"{v:.17g}" for a in args for v in a]
        if trial == 0:  # numbers on the command line
            run = subprocess.run([str(prog), *text], capture_output=True, text=True)
        else:  # numbers on stdin
            run = subprocess.run([str(prog)], input=" ".join(text), capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
        got = _parse(run.stdout)
        ref = f(*args)
        ref = ref if isinstance(ref, tuple | list) else [ref]
        assert list(got) == list(sig["outputs"])
        for key, r in zip(sig["outputs"], ref, strict=True):
            r = np.array(r).ravel(order="F")  # column-major, as the C stores it
            np.testing.assert_allclose(got[key], r, rtol=1e-13, atol=1e-13 * np.abs(r).max())


@needs_cc
def test_program_rejects_bad_input(tmp_path):
    out = _export("rotary_ode", tmp_path / "out")
    prog = _build(out, "rotary_ode")
    few = subprocess.run([str(prog), "1", "2"], capture_output=True, text=True)
    assert few.returncode == 2 and "expected 13 numbers, got 2" in few.stderr
    bad = subprocess.run([str(prog), *(["1"] * 12), "x"], capture_output=True, text=True)
    assert bad.returncode == 2 and "not a number: x" in bad.stderr
    helps = subprocess.run([str(prog), "--help"], capture_output=True, text=True)
    assert helps.returncode == 0 and "x: beta phi beta_dot phi_dot" in helps.stdout


@needs_cc
@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
def test_makefile_builds(tmp_path):
    out = _export("cartpole_regular", tmp_path / "out")
    subprocess.run(["make", "-s", "-C", str(out)], check=True, capture_output=True)
    run = subprocess.run(
        [str(out / "cartpole_regular"), *(["0.3"] * 9)], capture_output=True, text=True
    )
    assert run.returncode == 0 and list(_parse(run.stdout)) == ["z", "z_dot", "H"]


def test_exported_c_includes_only_the_standard_library(tmp_path):
    from pendgen.runtime.export_c import _INCLUDE, ALLOWED_INCLUDES

    out = _export("spherical_plant_linearize", tmp_path / "out")
    for path in out.glob("*.[ch]"):
        incs = set(_INCLUDE.findall(path.read_text()))
        assert incs <= ALLOWED_INCLUDES | {"spherical_plant_linearize.h"}, (path, incs)


def test_unknown_name_and_unwritable_dir_exit_2(tmp_path, capsys):
    assert main(["export-c", "rotary_oed", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown generated function 'rotary_oed'" in err
    assert "rotary_ode" in err
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["export-c", "rotary_ode", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write" in err
    with pytest.raises(SystemExit) as exc:
        main(["export-c", "rotary_ode"])  # --out is required
    assert exc.value.code == 2
