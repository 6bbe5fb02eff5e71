"""Region of attraction: the batched bisection, and the measured boundary of real loops."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from pendgen.core.errors import InputError
from pendgen.sim.roa import RecoveryCriterion, bisect_boundary, recovers, region_of_attraction


def cubic_recovers(x0: np.ndarray, horizon: float = 30.0, h: float = 1e-3) -> np.ndarray:
    """x' = -x + x^3 from ``x0``, integrated by RK4 (vectorised); True where it reaches 0.

    The region of attraction of 0 is |x| < 1 in closed form: x(t)^2 = 1 / (1 + (1/x0^2 - 1)
    e^{2t}), which blows up in finite time for |x0| > 1. RK4 keeps the fixed point x = 1
    exactly, so the numerical classification is exact for a small step.
    """
    x = np.array(x0, dtype=float)
    alive = np.ones(x.shape, dtype=bool)

    def f(z):
        return -z + z**3

    for _ in range(int(horizon / h)):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = np.where(alive, x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), x)
        alive &= np.abs(x) < 10.0
        x = np.where(alive, x, 10.0)
    return alive & (np.abs(x) < 1e-3)


@pytest.mark.parametrize("n_per_call", [2, 7, 64])
def test_bisection_finds_the_cubic_boundary(n_per_call):
    tol = 1e-4
    calls = []

    def pred(x):
        calls.append(x.size)
        assert x.size == n_per_call  # every call is one batch of candidates
        return cubic_recovers(x)

    b = bisect_boundary(pred, 0.0, 2.5, tol=tol, n_per_call=n_per_call)
    assert b.status == "bracketed"
    assert b.lo - 1e-12 <= 1.0 <= b.hi + 1e-12  # (a candidate can land on 1 - eps)
    assert b.width <= tol
    assert abs(b.estimate - 1.0) <= tol
    # each call after the first shrinks the bracket by n + 1
    first = 2.5 / (n_per_call - 1)
    bound = 1 + math.ceil(math.log(first / tol) / math.log(n_per_call + 1))
    assert b.calls == len(calls) <= bound
    assert b.evaluations == sum(calls)


def test_bisection_negative_side_and_limits():
    # the basin is symmetric: the same search on -x finds -1
    b = bisect_boundary(lambda x: cubic_recovers(-x), 0.0, 3.0, tol=1e-3, n_per_call=16)
    assert abs(b.estimate - 1.0) <= 1e-3
    allr = bisect_boundary(lambda x: np.ones(x.size, bool), 0.0, 0.5, tol=1e-3, n_per_call=4)
    assert allr.status == "all-recover" and allr.estimate == 0.5
    none = bisect_boundary(lambda x: np.zeros(x.size, bool), 0.0, 0.5, tol=1e-3, n_per_call=4)
    assert none.status == "none-recover" and none.estimate == 0.0


@pytest.mark.parametrize(
    "args", [(1.0, 0.0, 1e-3, 8), (0.0, 1.0, 0.0, 8), (0.0, 1.0, 1e-3, 1), (0.0, math.nan, 1e-3, 8)]
)
def test_bisection_bad_input(args):
    lo, hi, tol, n = args
    with pytest.raises(InputError):
        bisect_boundary(lambda x: x < 0.5, lo, hi, tol=tol, n_per_call=n)


@pytest.mark.slow
def test_rotary_lqr_boundary_is_a_real_switch():
    """The measured boundary of the compiled loop: recovers just below, not just above."""
    tol = math.radians(0.5)
    res = region_of_attraction("rotary", ["lqr"], direction="beta", tol=tol)
    r = res.controllers["lqr"]
    assert r.status == "bracketed"
    lo, hi = (math.radians(v) for v in r.bracket_deg)
    assert hi - lo <= tol * (1 + 1e-9)
    assert 1.0 < r.boundary_deg < 70.0
    ok = recovers("rotary", "lqr", np.array([0.0, lo, hi]))
    assert ok.tolist() == [True, True, False]
    # a stricter criterion can only shrink the recovering set
    strict = recovers(
        "rotary", "lqr", np.array([lo]), criterion=RecoveryCriterion(band=math.radians(1e-6))
    )
    assert not strict[0]


def test_recovers_depends_on_the_gains():
    """The sliding surface of the paper's recipe (66) (k, a, b for the rotary K2 and g1;
    they saturate the 12 V motors) loses the pendulum where the default surface recovers:
    the predicate runs the loop with the gains it is given."""
    a = recovers("rotary", "stsmc", np.array([math.radians(3.0)]))
    b = recovers(
        "rotary",
        "stsmc",
        np.array([math.radians(3.0)]),
        gains={"stsmc": {"k": 344.7, "a": 35.9, "b": 379.2}},
    )
    assert a[0] and not b[0]


def test_cli_roa_writes_boundary_and_basin(tmp_path):
    out = tmp_path / "roa"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pendgen",
            "roa",
            "--system",
            "rotary",
            "--controller",
            "lqr",
            "--tol",
            "5",
            "--basin",
            "3",
            "2",
            "--out",
            str(out),
            "--format",
            "json",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    saved = json.loads((out / "roa.json").read_text())
    assert saved["controllers"]["lqr"]["bracket_deg"] == res["controllers"]["lqr"]["bracket_deg"]
    grid = np.array(saved["basin"]["recovers"]["lqr"])
    assert grid.shape == (2, 3)
    # the file is the API's result in its JSON form (to_dict), timings aside
    api = region_of_attraction("rotary", ["lqr"], tol=math.radians(5.0)).to_dict()
    untimed = {k: v for k, v in saved["controllers"]["lqr"].items() if k != "wall_time"}
    assert untimed == {k: v for k, v in api["controllers"]["lqr"].items() if k != "wall_time"}
    assert {k: v for k, v in saved.items() if k not in ("controllers", "basin")} == {
        k: v for k, v in api.items() if k != "controllers"
    }
    assert list(saved["basin"]) == [
        "angles_deg",
        "rates",
        "fraction",
        "recovers",
        "study",
        "figure",
    ]
    png = out / "roa_basin_rotary_beta.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob("*.pendgen-tmp"))


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--system", "planar"], "unknown system 'planar'"),
        (["--system", "rotary", "--controller", "pid"], "unknown controller 'pid'"),
        (["--system", "rotary", "--tol", "-1"], "--tol"),
        (["--system", "rotary", "--direction", "alpha"], "unknown direction 'alpha'"),
    ],
)
def test_cli_roa_bad_input(argv, needle):
    r = subprocess.run(
        [sys.executable, "-m", "pendgen", "roa", *argv], capture_output=True, text=True
    )
    assert r.returncode == 2
    assert needle in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
