"""``pendgen export-c --target dsp``: the exported C99 step, software in the loop.

The SIL code path is ``scripts/sil.py`` (``make sil``): each export is built once per session,
driven through ctypes with the generated plant and compared with the generated ``encoders``
loop (column k of the chunk's ``Y``: the voltages from the state at t_k, the state at t_k+1).
"""

from __future__ import annotations

import importlib.util
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pendgen.cli import main

ROOT = Path(__file__).resolve().parents[1]
CC = shutil.which("gcc") or shutil.which("cc")
pytestmark = pytest.mark.skipif(
    CC is None or shutil.which("make") is None, reason="needs a C compiler and make"
)
SYSTEMS = ("rotary", "spherical", "spherical-offset")
# Single precision: the paper's two systems (the criterion). The off-centre mount in
# float stays up but wobbles just past the 2 deg band (2.1 deg in the last second, `make sil`).
SINGLE_SYSTEMS = ("rotary", "spherical")
CONTROLLERS = ("stsmc", "smc", "lqr")
SCENARIOS = ("nominal", "disturbance", "large-angle")
DURATION = 10.0


@pytest.fixture(scope="session")
def sil():
    spec = importlib.util.spec_from_file_location("pendgen_sil", ROOT / "scripts" / "sil.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["pendgen_sil"] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="session")
def builds(sil, tmp_path_factory):
    """Every export the tests drive, compiled once: (system, controller, precision) -> Dsp."""
    work = tmp_path_factory.mktemp("dsp")
    out = {}
    for s in SYSTEMS:
        for c in CONTROLLERS:
            out[s, c, "double"] = sil.build(s, c, "double", work)
    for s in SINGLE_SYSTEMS:
        out[s, "stsmc", "single"] = sil.build(s, "stsmc", "single", work)
    return out


@pytest.fixture(scope="session")
def double_runs(sil, builds):
    """The double-precision SIL rows and runs, computed once per (system, controller, scenario)."""
    cache = {}

    def get(system, controller, scenario):
        key = (system, controller, scenario)
        if key not in cache:
            cache[key] = sil.compare_double(
                builds[system, controller, "double"], scenario, DURATION
            )
        return cache[key]

    return get


@pytest.mark.slow
@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("system", SYSTEMS)
def test_double_sil_equals_the_encoder_loop(system, controller, scenario, double_runs):
    row, run = double_runs(system, controller, scenario)
    print(
        f"{system}/{controller}/{scenario}: max |dV| {row.max_dV:.3g} V, max |dx| {row.max_dx:.3g}"
        f", split at {row.split_at}"
    )
    expected = row.samples if row.ref_fell else round(DURATION / 1e-3)
    assert row.samples == expected and run["X"].shape[0] >= row.samples
    assert row.sil_fell == row.ref_fell
    # The whole run, closed around the plant: the exported step and the loop share one SX
    # controller side and the plant is the loop's RK4, so voltages and states agree (bit for
    # bit in practice) even through the encoder quantization, which would turn a 1e-16
    # difference into another trajectory within seconds.
    assert row.max_dV <= 12 * 1e-12, row  # 1e-12 relative to V_max = 12 V
    assert row.max_dx <= 1e-12, row
    assert row.ok, row


@pytest.mark.slow
@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("system", SINGLE_SYSTEMS)
def test_single_precision_stsmc(system, scenario, sil, builds, double_runs):
    _, run = double_runs(system, "stsmc", scenario)
    row = sil.compare_single(builds[system, "stsmc", "single"], scenario, DURATION, run)
    print(
        f"{system}/stsmc/{scenario} float vs double: max |dV| {row.max_dV:.3g} V, max |dx| "
        f"{row.max_dx:.3g}, |dV| > 1 mV from sample {row.split_at}, last-second max pendulum "
        f"{math.degrees(row.max_pend_last_s):.2f} deg, balanced {row.balanced}"
    )
    assert np.isfinite(row.max_dx)
    if scenario in ("nominal", "disturbance"):
        assert row.balanced and not row.sil_fell, row
        # The float step computes something different from the double one, but not nothing.
        assert row.max_dV > 0


def test_simulate_is_the_reference_loop(sil):
    """The chunk loop the SIL compares with is what pendgen.simulate runs (states at t > 0)."""
    import pendgen

    ref = sil.reference("rotary", "lqr", "disturbance", 1.0)
    r = pendgen.simulate("rotary", "lqr", scenario="disturbance", duration=1.0, sensors="encoders")
    lay = ref["layout"]
    for s in lay.plant_states:
        np.testing.assert_array_equal(r.signals[s][1:], ref["Y"][lay.Y.index(s)])


def test_make_builds_without_warnings(tmp_path):
    out = tmp_path / "dsp"
    args = ["export-c", "--target", "dsp", "--system", "rotary", "--controller", "stsmc"]
    assert main([*args, "--out", str(out)]) == 0
    proc = subprocess.run(["make", "-C", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "-std=c99 -Wall -Wextra" in proc.stdout
    assert "warning" not in proc.stderr.lower(), proc.stderr
    assert (out / "libpendgen_rotary_stsmc.a").is_file()
    stack = subprocess.run(["make", "-s", "-C", str(out), "stack"], capture_output=True, text=True)
    assert stack.returncode == 0 and "pendgen_rotary_stsmc_step_disturbed" in stack.stdout, stack
    readme = (out / "README.md").read_text()
    assert "arithmetic operations" in readme and "sizeof(pendgen_rotary_stsmc_state)" in readme
    # Only the C99 standard library and the export's own header.
    text = (out / "pendgen_rotary_stsmc.c").read_text()
    incs = set(__import__("re").findall(r'#\s*include\s*[<"]([^>"]+)[>"]', text))
    assert incs <= {"math.h", "string.h", "pendgen_rotary_stsmc.h"}, incs


def _fused_ops(obj: Path) -> int:
    dis = subprocess.run(["objdump", "-d", str(obj)], capture_output=True, text=True, check=True)
    return len(re.findall(r"\bv?f(n?)m(add|sub)\w*", dis.stdout))


@pytest.mark.skipif(shutil.which("objdump") is None, reason="needs objdump")
def test_the_makefile_keeps_the_arithmetic_as_written(builds, tmp_path):
    """No fused multiply-add, even for a target that has it (-march=native): the SIL's bit
    identity with the loop assumes IEEE operations one by one, as CasADi wrote them."""
    d = builds["rotary", "stsmc", "double"]
    src = d.folder / f"{d.prefix}.c"
    loose = tmp_path / "loose.o"  # the control: contraction allowed, does this target fuse?
    args = ["-O2", "-march=native", "-c"]
    subprocess.run([CC, "-std=gnu99", "-ffp-contract=fast", *args, "-o", str(loose), str(src)])
    if not loose.is_file() or _fused_ops(loose) == 0:
        pytest.skip("this compiler and CPU do not fuse multiply-adds")
    out = tmp_path / "export"
    shutil.copytree(d.folder, out)
    subprocess.run(["make", "-s", "-C", str(out), "clean"], check=True)
    proc = subprocess.run(
        ["make", "-C", str(out), "CFLAGS=-O2 -march=native"], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    assert "-ffp-contract=off" in proc.stdout
    assert _fused_ops(out / f"{d.prefix}.o") == 0


@pytest.mark.parametrize("key", [("spherical", "stsmc", "single"), ("rotary", "lqr", "double")])
def test_no_writable_globals(key, builds):
    """Two instances need no globals: the object has no .data or .bss symbols."""
    d = builds[key]
    obj = d.folder / "check.o"
    subprocess.run(
        [CC, "-std=c99", "-O2", "-c", "-o", str(obj), str(d.folder / f"{d.prefix}.c")],
        check=True,
    )
    nm = subprocess.run(["nm", "-P", str(obj)], capture_output=True, text=True, check=True)
    writable = [ln for ln in nm.stdout.splitlines() if ln.split()[1] in "BbDdCc"]
    assert writable == []


def test_two_instances_are_independent(builds):
    d = builds["rotary", "stsmc", "double"]
    import ctypes

    other = ctypes.create_string_buffer(len(d.state))
    d._init(other, None)
    rng = np.random.default_rng(3)
    pattern = rng.integers(-3, 4, size=(200, 4))
    zero = [0.0, 0.0, 0.0]
    d.reset()
    alone = [d.step(c, zero) for c in pattern]
    d.reset()
    interleaved = []
    for c in pattern:
        interleaved.append(d.step(c, zero))
        mine = d.state
        d.state = other  # the other instance reads different counts in between
        d.step(-2 * c, zero)
        d.state = mine
    np.testing.assert_array_equal(np.array(alone), np.array(interleaved))
    assert np.ptp(np.array(alone)) > 0  # the pattern does move the voltages


def test_bad_input_exits_2_with_one_line(tmp_path, capsys):
    base = ["export-c", "--target", "dsp", "--out"]
    assert main([*base, str(tmp_path / "a"), "--system", "rotery", "--controller", "lqr"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown system 'rotery'" in err
    assert main([*base, str(tmp_path / "a"), "--system", "rotary", "--controller", "pid"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown controller 'pid'" in err
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "keep.txt").write_text("mine")
    args = [*base, str(busy), "--system", "rotary", "--controller", "lqr"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not empty" in err and "--force" in err
    assert sorted(p.name for p in busy.iterdir()) == ["keep.txt"]
    assert main([*args, "--force"]) == 0
    assert "keep.txt" not in {p.name for p in busy.iterdir()}
    assert "pendgen_rotary_lqr.h" in {p.name for p in busy.iterdir()}
    # No staging or old folder is left next to the target.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["busy"]


def test_runtime_export_does_not_import_sympy():
    code = "import sys, pendgen.runtime.export_dsp; print('sympy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_sil_script_from_the_command_line(tmp_path):
    """The `make sil` code path, short: prints the table, writes sil.json, exits 0."""
    make = subprocess.run(["make", "-n", "sil"], cwd=ROOT, capture_output=True, text=True)
    assert "scripts/sil.py" in make.stdout
    cmd = [
        sys.executable,
        str(ROOT / "scripts" / "sil.py"),
        "--system",
        "rotary",
        "--controller",
        "smc",
        "--scenario",
        "disturbance",
        "--single",
        "--duration",
        "0.5",
        "--out",
        str(tmp_path),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "| rotary | smc | disturbance | double | loop | 500 |" in proc.stdout
    import json

    data = json.loads((tmp_path / "sil.json").read_text())
    assert data["rows"][0]["max_dV"] <= 1e-12 and data["builds"]["rotary/smc/double"]["ops"] > 0
