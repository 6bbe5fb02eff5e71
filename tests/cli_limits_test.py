"""What a user hits first: overlay parameter and gain files, bounded sizes, progress output.

* Overlays: a ``--params`` / ``--gains`` file gives only the keys it changes; every other value
  is the packaged default and the origin of each value is recorded; unknown keys and
  non-physical values are still rejected, naming the key and the file.
* Bounds: durations, grids and run counts beyond the limits of :mod:`pendgen.cli.options`
  stop before any run, with one line on stderr and exit 2.
* Progress: a bar on a terminal, a line per stage in a log, nothing with ``--quiet``.
"""

from __future__ import annotations

import fcntl
import math
import os
import pty
import struct
import subprocess
import sys
import termios
import types

import pytest

from pendgen.cli import main, options
from pendgen.core.errors import InputError
from pendgen.core.gains import default_gains_path, gain_origins, load_gains
from pendgen.core.params import default_path, load_params
from pendgen.core.registry import get_system

DEFAULT = str(default_path())


# -- overlays ------------------------------------------------------------------------------------
def test_params_overlay_changes_only_its_keys(tmp_path):
    f = tmp_path / "mass.toml"
    f.write_text("[rotary]\nm = 0.3   # kg | weighed\n[robot]\nM = 1.2\n")
    base, p = load_params("rotary"), load_params("rotary", f)
    assert (p["m"], p["M"]) == (0.3, 1.2)
    assert math.isclose(p["Mt"], 1.5)  # derived values follow the merged ones
    for k in get_system("rotary").param_keys:
        if k not in ("m", "M"):
            assert p[k] == base[k], k
            assert p.origin[k] == DEFAULT, k
    assert p.origin["m"] == p.origin["M"] == str(f)
    assert p.provenance["m"] == ("kg", "weighed")  # the overlay's own comment
    assert p.provenance["M"] == ("kg", f"set in {f}")  # not the default value's reason
    assert p.provenance["l"] == base.provenance["l"]
    assert p.origin["Mt"] == "derived"


def test_one_overlay_serves_both_systems(tmp_path):
    f = tmp_path / "both.toml"
    f.write_text("[rotary]\nl = 0.25\n[spherical]\nl = 0.3\n")
    assert load_params("rotary", f)["l"] == 0.25
    assert load_params("spherical", f)["l"] == 0.3
    assert load_params("spherical", f)["M"] == load_params("spherical")["M"]


def test_params_provenance_is_per_table():
    # rotary and spherical both have an `l` line; each system gets its own table's comment
    r, s = load_params("rotary"), load_params("spherical")
    assert r.provenance["l"] != s.provenance["l"]
    assert "pivot at one end" in r.provenance["l"][1]


@pytest.mark.parametrize(
    "text,needle",
    [
        ("[rotary]\nmass = 0.3\n", "unknown key [rotary] mass"),
        ("[rotray]\nm = 0.3\n", "unknown table [rotray]"),
        ("[robot]\nRc = 0.1\n", "unknown key [robot] Rc"),
        ("[rotary]\nm = -0.3\n", "m = -0.3"),
        ("[rotary]\nl = 0\n", "l = 0"),
        ("[robot]\nn = 0.5\n", "gear ratio"),
        ("[rotary]\nIpzz = 1.0\n", "triangle inequality"),
        ("[rotary]\nm = 'heavy'\n", "not a number"),
    ],
)
def test_params_overlay_still_rejects(tmp_path, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(InputError) as exc:
        load_params("rotary", f)
    assert needle in str(exc.value) and str(f) in str(exc.value)


def test_gains_overlay_changes_only_its_keys(tmp_path):
    f = tmp_path / "w.toml"
    f.write_text("[rotary.stsmc]\nW = 50.0\n[rotary.lqr]\nR = [0.5]\n")
    base, g = load_gains("rotary"), load_gains("rotary", f)
    orig = gain_origins("rotary", f)
    assert g["stsmc"]["W"] == 50.0 and g["lqr"]["R"] == [0.5]
    for table, tab in base.items():
        for k, v in tab.items():
            if (table, k) in (("stsmc", "W"), ("lqr", "R")):
                assert orig[table, k] == str(f)
            else:
                assert g[table][k] == v and orig[table, k] == str(default_gains_path())
    assert load_gains("spherical", f) == load_gains("spherical")


@pytest.mark.parametrize(
    "text,needle",
    [
        ("[rotary.stsmc]\nWW = 1.0\n", "unknown key [rotary.stsmc] WW"),
        ("[rotary.pid]\nk = 1.0\n", "unknown table [rotary.pid]"),
        ("[spherical.pd]\nKx1 = 1.0\n", "unknown key [spherical.pd] Kx1"),
        ("[rotary.stsmc]\nW = -1.0\n", "[rotary.stsmc] W"),
        ("[rotary.lqr]\nQ = [1.0]\n", "list of 4"),
    ],
)
def test_gains_overlay_still_rejects(tmp_path, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(InputError) as exc:
        load_gains("rotary", f)
    assert needle in str(exc.value) and str(f) in str(exc.value)


def test_simulate_cli_takes_a_one_key_overlay(tmp_path, capsys):
    """The issue's case: a file that changes only ``m`` (was ``missing table [robot]``)."""
    f = tmp_path / "m.toml"
    f.write_text("[rotary]\nm = 0.3\n")
    args = ["simulate", "--system", "rotary", "--controller", "lqr", "--duration", "1", "--quiet"]
    assert main(args) == 0
    default_out = capsys.readouterr().out
    assert main([*args, "--params", str(f)]) == 0
    out = capsys.readouterr()
    assert out.err == ""
    assert out.out != default_out  # the heavier pendulum moves differently


# -- bounds --------------------------------------------------------------------------------------
def test_limits_are_inclusive_and_one_past_is_rejected():
    assert options.check_duration("--d", options.MAX_DURATION) == options.MAX_DURATION
    assert options.check_runs("--n", options.MAX_RUNS) == options.MAX_RUNS
    assert options.check_tol("--t", options.MIN_TOL_DEG) == options.MIN_TOL_DEG
    n = int(math.isqrt(options.MAX_RUNS))
    assert options.check_grid("--b", (n, n), 1) == (n, n)
    for call in (
        lambda: options.check_duration("--d", math.nextafter(options.MAX_DURATION, math.inf)),
        lambda: options.check_duration("--d", 0.0),
        lambda: options.check_duration("--d", math.nan),
        lambda: options.check_runs("--n", options.MAX_RUNS + 1),
        lambda: options.check_runs("--n", -1),
        lambda: options.check_tol("--t", options.MAX_TOL_DEG * 1.01),
        lambda: options.check_grid("--b", (n + 1, n), 1),
        lambda: options.check_grid("--b", (n, n), 2),
        lambda: options.check_grid("--b", (1, 5), 1),
    ):
        with pytest.raises(InputError):
            call()


def _never(*args, **kwargs):
    raise AssertionError("the run started although an option was out of bounds")


@pytest.mark.parametrize(
    "argv,option,patch",
    [
        (["simulate", "--system", "rotary", "--controller", "lqr", "--duration", "1e9"],
         "--duration", "pendgen.cli.simulate.simulate"),
        (["simulate", "--system", "rotary", "--controller", "lqr", "--duration", "-1"],
         "--duration", "pendgen.cli.simulate.simulate"),
        (["roa", "--system", "rotary", "--basin", "2000", "2000"],
         "--basin", "pendgen.cli.roa.region_of_attraction"),
        (["roa", "--system", "rotary", "--horizon", "1e7"],
         "--horizon", "pendgen.cli.roa.region_of_attraction"),
        (["roa", "--system", "rotary", "--tol", "1e-9"],
         "--tol", "pendgen.cli.roa.region_of_attraction"),
        (["reproduce", "--duration", "1e6"], "--duration", "pendgen.cli.reproduce.reproduce"),
        (["reproduce", "--mc-runs", "100000000"], "--mc-runs", "pendgen.cli.reproduce.reproduce"),
        (["reproduce", "--mc-duration", "1e6"], "--mc-duration",
         "pendgen.cli.reproduce.reproduce"),
        (["reproduce", "--basin", "1000", "1000"], "--basin", "pendgen.cli.reproduce.reproduce"),
    ],
)  # fmt: skip
def test_out_of_bounds_is_one_line_exit_2_before_any_run(
    argv, option, patch, monkeypatch, capsys, tmp_path
):
    monkeypatch.setattr(patch, _never)
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"pendgen: error: {option}")
    assert "at most" in err or "between" in err


def test_reproduce_passes_quiet_and_its_stage_log(monkeypatch, tmp_path):
    seen = {}

    def fake(out, st, **kw):
        seen.update(kw)
        kw["log"]("a stage in 0.0 s")
        return types.SimpleNamespace(claims=[], wall_time=0.0)

    monkeypatch.setattr("pendgen.cli.reproduce.reproduce", fake)
    for quiet in (True, False):
        seen.clear()
        argv = ["reproduce", "--quick", "--out", str(tmp_path / "r")] + (["--quiet"] * quiet)
        assert main(argv) == 0
        assert seen["quiet"] is quiet


# -- progress ------------------------------------------------------------------------------------
SIM = [sys.executable, "-m", "pendgen", "simulate", "--system", "rotary", "--controller", "lqr"]


def _run_on_pty(argv: list[str]) -> str:
    """Run ``argv`` with stderr on a pseudo-terminal; what it wrote there."""
    master, slave = pty.openpty()
    # 24 x 80: a terminal of no size makes tqdm draw an empty bar
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))
    p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    p.wait(timeout=120)
    os.close(master)
    assert p.returncode == 0
    return b"".join(chunks).decode(errors="replace")


def test_simulate_progress_log_bar_and_quiet():
    log = subprocess.run([*SIM, "--duration", "3"], capture_output=True, text=True)
    assert log.returncode == 0
    lines = log.stderr.splitlines()
    assert lines and all(ln.startswith("pendgen simulate: ") for ln in lines)
    assert "\r" not in log.stderr  # no bar in a log
    quiet = subprocess.run([*SIM, "--duration", "3", "--quiet"], capture_output=True, text=True)
    assert quiet.returncode == 0 and quiet.stderr == ""
    # quiet silences progress, not the result (all but the wall time)
    assert quiet.stdout.split("wall time")[0] == log.stdout.split("wall time")[0]
    bar = _run_on_pty([*SIM, "--duration", "3"])
    assert "\r" in bar and "100%" in bar
    assert _run_on_pty([*SIM, "--duration", "3", "--quiet"]) == ""


ROA = [sys.executable, "-m", "pendgen", "roa", "--system", "rotary", "--controller", "lqr",
       "--tol", "5", "--basin", "3", "3", "--scheduler", "sync", "--format", "json"]  # fmt: skip


@pytest.mark.slow
def test_roa_progress_log_bar_and_quiet(tmp_path):
    log = subprocess.run([*ROA, "--out", str(tmp_path / "a")], capture_output=True, text=True)
    assert log.returncode == 0, log.stderr
    assert "pendgen roa: bisection" in log.stderr
    assert "basin: 9/9 runs" in log.stderr  # the study's final line in a log
    quiet = subprocess.run(
        [*ROA, "--out", str(tmp_path / "b"), "--quiet"], capture_output=True, text=True
    )
    assert quiet.returncode == 0 and quiet.stderr == ""
    bar = _run_on_pty([*ROA, "--out", str(tmp_path / "c")])
    assert "9/9" in bar and "\r" in bar  # tqdm's bar
