"""The loader: compile cache, concurrency, VM fallback, stale/corrupt artifacts."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import pendgen
from pendgen.build import regenerate
from pendgen.core.errors import ArtifactError, InputError
from pendgen.runtime import loader

REPO = Path(__file__).resolve().parents[1]
X = [0.1, -0.2, 0.3, 0.4]
U = [0.05]
P = [9.81, 0.2, 0.2, 0.08, 2.6683e-3, 2.6733e-3, 8.333e-6, 0.021]


def _so_files(cache: Path) -> list[Path]:
    return sorted(cache.glob("*.so")) if cache.exists() else []


def test_public_api_is_lazy_and_named():
    assert callable(pendgen.load) and callable(pendgen.list_functions)
    assert "rotary_ode" in pendgen.list_functions()
    assert pendgen.signature("rotary_ode")["outputs"]["xdot"][2] == "beta_ddot"
    code = "import sys, pendgen; print('casadi' in sys.modules, 'sympy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]  # import pendgen stays light


def test_unknown_name_lists_close_names():
    with pytest.raises(InputError, match="rotary_ode"):
        pendgen.load("rotary_oed")
    with pytest.raises(InputError, match="unknown generated function"):
        pendgen.signature("nothing_like_it")


def test_compiles_once_then_reuses_the_cache(fresh_cache):
    before = loader.stats["compiled"]
    f = pendgen.load("rotary_ode")
    assert f.class_name() == "External"
    assert loader.stats["compiled"] == before + 1
    [so] = _so_files(fresh_cache)
    mtime = so.stat().st_mtime_ns
    loader._clear()  # a new process would start like this
    g = pendgen.load("rotary_ode")
    assert loader.stats["compiled"] == before + 1
    assert _so_files(fresh_cache) == [so] and so.stat().st_mtime_ns == mtime
    np.testing.assert_array_equal(np.array(f(X, U, P)), np.array(g(X, U, P)))
    assert pendgen.load("rotary_ode") is g  # in-process reuse


def test_concurrent_first_use(fresh_cache):
    code = textwrap.dedent(
        """
        import numpy as np, pendgen
        f = pendgen.load("rotary_plant_ode")
        x = np.linspace(-0.5, 0.5, 8); u = [1.0, -0.5, 0.25]; p = np.linspace(0.5, 1.5, 14)
        print(f.class_name(), repr(np.array(f(x, u, p)).ravel().tolist()))
        from pendgen.runtime.loader import stats
        print(stats["compiled"])
        """
    )
    env = {**os.environ, "PENDGEN_CACHE": str(fresh_cache)}
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        for _ in range(4)
    ]
    outs = [p.communicate(timeout=120) for p in procs]
    for p, (_out, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err.decode()
    lines = {out.decode().splitlines()[0] for out, _ in outs}
    assert len(lines) == 1 and lines.pop().startswith("External ")
    # one process compiled; the others waited on its lock and loaded its library
    assert sum(int(out.decode().splitlines()[1]) for out, _ in outs) == 1
    assert len(_so_files(fresh_cache)) == 1
    assert [p.name for p in fresh_cache.iterdir() if p.name.startswith(".")] == []


def test_no_compiler_falls_back_to_the_vm(fresh_cache, monkeypatch):
    compiled = pendgen.load("rotary_ode")
    loader._clear()
    monkeypatch.setenv("PENDGEN_CC", "/nonexistent/cc")
    with pytest.warns(RuntimeWarning, match="virtual machine") as record:
        vm = pendgen.load("rotary_ode")
    assert len(record) == 1
    assert vm.class_name() != "External"
    np.testing.assert_allclose(np.array(vm(X, U, P)), np.array(compiled(X, U, P)), rtol=1e-14)
    loader._clear()
    monkeypatch.delenv("PENDGEN_CC")
    monkeypatch.setenv("PENDGEN_NO_COMPILE", "1")
    with pytest.warns(RuntimeWarning):
        assert pendgen.load("rotary_energy").class_name() != "External"
    with pytest.raises(ArtifactError, match="no C compiler"):
        pendgen.load("rotary_energy", compiled=True)


def test_failing_compiler_falls_back_with_a_warning(fresh_cache, monkeypatch):
    monkeypatch.setenv("PENDGEN_CC", shutil.which("false") or "/bin/false")
    with pytest.warns(RuntimeWarning, match="failed"):
        f = pendgen.load("cartpole_ode")
    assert f.class_name() != "External"
    assert _so_files(fresh_cache) == []
    # no temporary files left behind (the folder of the compile locks stays)
    assert [p.name for p in fresh_cache.iterdir() if p.name != "locks"] == []


@pytest.fixture
def generated_copy(tmp_path, monkeypatch, fresh_cache):
    """A copy of ``generated/`` that ``PENDGEN_GENERATED`` points the loader to."""
    copy = tmp_path / "generated"
    shutil.copytree(regenerate.default_target(), copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setenv("PENDGEN_GENERATED", str(copy))
    loader._clear()
    yield copy
    loader._clear()


def _edit_manifest(copy: Path, edit) -> None:
    path = copy / "manifest.json"
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data, indent=1))


def test_alternative_generated_dir_loads(generated_copy):
    f = pendgen.load("rotary_ode")
    assert np.isfinite(np.array(f(X, U, P))).all()


def test_hash_mismatch_in_manifest_is_an_artifact_error(generated_copy):
    def edit(d):
        d["functions"]["rotary_ode"]["files"]["c"]["sha256"] = "0" * 64

    _edit_manifest(generated_copy, edit)
    with pytest.raises(ArtifactError, match=r"rotary_ode\.c.*make regenerate"):
        pendgen.load("rotary_ode")


def test_truncated_c_file_is_an_artifact_error(generated_copy):
    c = generated_copy / "rotary_ode.c"
    c.write_bytes(c.read_bytes()[:500])
    with pytest.raises(ArtifactError, match=r"rotary_ode\.c.*corrupt.*make regenerate"):
        pendgen.load("rotary_ode")


def test_missing_serialized_file_without_compiler(generated_copy, monkeypatch):
    (generated_copy / "rotary_ode.casadi.gz").unlink()
    monkeypatch.setenv("PENDGEN_NO_COMPILE", "1")
    with pytest.raises(ArtifactError, match=r"rotary_ode\.casadi.*make regenerate"):
        pendgen.load("rotary_ode")


def test_missing_or_broken_manifest(generated_copy):
    path = generated_copy / "manifest.json"
    path.write_text("{not json")
    with pytest.raises(ArtifactError, match=r"manifest\.json.*unreadable.*make regenerate"):
        pendgen.list_functions()
    path.unlink()
    with pytest.raises(ArtifactError, match=r"manifest\.json is missing.*make regenerate"):
        pendgen.load("rotary_ode")


def test_stale_derivation_hash_is_an_artifact_error(generated_copy):
    def edit(d):
        d["functions"]["rotary_ode"]["derivation"]["hash"] = "f" * 64
        d["sources"]["pendgen.derivations.rotary"] = "e" * 64

    _edit_manifest(generated_copy, edit)
    with pytest.raises(ArtifactError, match=r"stale.*derivations.rotary.*make regenerate"):
        pendgen.load("rotary_ode")
    loader._clear()
    pendgen.load("cartpole_ode")  # the others are still fine


def test_artifact_errors_are_one_line_exit_2_in_the_cli(generated_copy, capsys):
    from pendgen.cli import main

    (generated_copy / "rotary_ode.h").write_text("// edited\n")
    rc = main(["export-c", "rotary_ode", "--out", str(generated_copy.parent / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "make regenerate" in err


def test_as_nlsys_wraps_the_ode():
    import control

    sys_ = pendgen.as_nlsys("rotary")
    assert sys_.state_labels == ["beta", "phi", "beta_dot", "phi_dot"]
    assert sys_.input_labels == ["tau"]
    f = pendgen.load("rotary_ode")
    p = [sys_.params[k] for k in pendgen.signature("rotary_ode")["inputs"]["p"]]
    np.testing.assert_allclose(
        sys_.dynamics(0.0, np.array(X), np.array(U)), np.array(f(X, U, p)).ravel(), rtol=1e-15
    )
    r = control.input_output_response(sys_, np.linspace(0, 0.2, 21), 0.0, [0.01, 0, 0, 0])
    assert r.states[0, -1] > 0.01  # the upright rod falls further without control
    plant = pendgen.as_nlsys("spherical-plant", params={"m": 0.3})
    assert plant.input_labels == ["u1", "u2", "u3"] and plant.params["m"] == 0.3
    vec = pendgen.as_nlsys("cartpole_ode", params=[9.81, 1.0, 0.2, 0.2, 0.003])
    assert vec.params["M"] == 1.0
    with pytest.raises(InputError, match="needs 5 values"):
        pendgen.as_nlsys("cartpole", params=[1.0, 2.0])
    with pytest.raises(InputError, match="unknown model"):
        pendgen.as_nlsys("furuta")
    with pytest.raises(InputError, match="non-physical"):
        pendgen.as_nlsys("rotary", params={"m": -1.0})
