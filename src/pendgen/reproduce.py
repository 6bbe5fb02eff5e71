"""``pendgen reproduce``: every simulation of the paper's Section 5, as a readable report.

``pendgen reproduce --out DIR`` runs the paper's scenarios for both systems and all
controllers (compiled loops; the many-run parts batched) and writes into ``DIR``:

* ``index.md`` -- the report, figures inline: Tables 1 and 2 (maximum deviations, full plant,
  ideal sensors) beside the paper's numbers; analogues of Tables 3 and 4 (steady-state
  oscillation ranges) from the ``encoders`` sensor model -- *simulation with sensor effects,
  not experiment*; Figures 6-22 analogues; the paper's nine claims, each with its evidence
  and ``holds``; the printed (41)/(104) controller against the derived one; the measured
  region of attraction; a Monte Carlo over plant parameters; the parameter and gain files
  with their provenance; the erratum summary of ``pendgen verify``;
* ``claims.json``, ``tables.json`` (every number the tables and claims use, SI units),
  ``roa.json``, ``monte_carlo.json``, ``erratum.md``, ``inputs/`` (the files used), the PNGs.

Every file is written atomically (temporary file + :func:`os.replace`). The numbers are
computed from the runs of this invocation; only the paper's own values (:data:`PAPER`) are
transcribed. A claim that does not hold under the documented parameters and gains is reported
as not holding -- a finding, not an error: the exit code is 0 whenever the report was written
(2 for bad input).

Definitions (used by the tables and the claims)
-----------------------------------------------
* *maximum deviation*: the signed value of a signal at its largest ``|.|`` over the run
  (rad / m; tables in degrees);
* *steady-state range*: ``[min, max]`` over ``t >= t_ss`` (5 s) to the end (10 s); its
  *width* ``max - min`` is the oscillation the claims compare;
* *balances*: the pendulum never passed the fall limit (75 deg) during the run;
* *recovers* (large-angle runs): balances **and** every pendulum angle stays within
  ±1 deg over the steady-state window;
* "smallest" / "largest" / "less": strict comparison of the unrounded values (of ``|.|``
  for maximum deviations).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

import numpy as np

from . import closed_loop as cl
from . import roa as roa_mod
from . import robustness as rb
from .errors import InputError
from .figures import _LABEL, angles_figure, position_figure, trajectory_figure
from .gains import default_gains_path, load_gains
from .params import Parameters, default_path, load_params
from .report import (
    ANGLES,
    atomic_write,
    fmt_range,
    fmt_value,
    md_table,
    prepare_folder,
    remove_stale_temporaries,
    save_figure,
    write_json,
)
from .simulation import SimulationResult, _scenario_path, simulate

__all__ = [
    "PAPER",
    "CONTROLLERS",
    "CLAIMS",
    "RECOVERY_BAND",
    "Settings",
    "run_section5",
    "build_tables",
    "evaluate_claims",
    "reproduce",
    "configure",
    "run",
]

# -- the paper's numbers ------------------------------------------------------------------------
#: The paper's Tables 1-4 (Section 5), transcribed by hand: angles in DEGREES, positions in m.
#: Tables 1, 2: maximum deviations (simulation). Tables 3, 4: EXPERIMENT -- steady-state
#: oscillation ranges [lo, hi] of the angles ("±5°" is [-5, 5]) and maximum position
#: deviations. These are the only numbers in this module that are not computed.
PAPER: dict = {
    "source": "paper Section 5, Tables 1-4 (transcribed; angles in degrees, positions in m)",
    "table1": {  # rotary, simulation, maximum deviations
        "lqr": {"beta": -4.0, "phi": 88.0, "x": 0.050, "y": 0.040},
        "smc": {"beta": -3.9, "phi": 70.0, "x": 0.018, "y": 0.011},
        "stsmc": {"beta": -2.1, "phi": 48.0, "x": 0.007, "y": 0.007},
    },
    "table2": {  # spherical, simulation, maximum deviations
        "lqr": {"alpha": -2.2, "beta": -5.0, "phi": 1.1, "x": 0.14, "y": 0.29},
        "smc": {"alpha": -2.2, "beta": -4.5, "phi": 0.4, "x": 0.09, "y": 0.19},
        "stsmc": {"alpha": -1.6, "beta": -2.9, "phi": 0.1, "x": 0.10, "y": 0.20},
    },
    "table3": {  # rotary, EXPERIMENT: steady-state ranges (angles), max deviation (x, y)
        "lqr": {"beta": [-5.0, 5.0], "phi": [-40.0, 30.0], "x": 0.020, "y": 0.016},
        "smc": {"beta": [-3.0, 3.0], "phi": [-75.0, 30.0], "x": 0.008, "y": 0.005},
        "stsmc": {"beta": [-2.0, 2.0], "phi": [-20.0, 30.0], "x": 0.007, "y": 0.003},
    },
    "table4": {  # spherical, EXPERIMENT
        "lqr": {
            "alpha": [-3.0, 3.0],
            "beta": [-2.5, 2.5],
            "phi": [-0.65, 0.65],
            "x": 0.020,
            "y": 0.019,
        },
        "smc": {
            "alpha": [-2.0, 2.0],
            "beta": [-2.0, 2.0],
            "phi": [-0.48, 0.48],
            "x": 0.015,
            "y": 0.021,
        },
        "stsmc": {
            "alpha": [-1.0, 1.0],
            "beta": [-1.0, 1.0],
            "phi": [-0.30, 0.30],
            "x": 0.009,
            "y": 0.013,
        },
    },
}

CONTROLLERS = ("lqr", "smc", "stsmc")  # the paper's order of rows
PRINTED = "stsmc-printed"
RECOVERY_BAND = math.radians(1.0)  # rad: "recovers" = within +-1 deg over the ss window

# (key, system, scenario, sensors, title)
_CASES = [
    (
        "table1",
        "rotary",
        "nominal",
        "ideal",
        "Table 1 - rotary: maximum deviations (simulation, ideal sensors)",
    ),
    (
        "disturbance_rotary",
        "rotary",
        "disturbance",
        "ideal",
        "Rotary with the 10 rad/s torque disturbance: steady-state ranges (ideal sensors)",
    ),
    ("large_angle_rotary", "rotary", "large-angle", "ideal", "Rotary from 40° (Figure 10)"),
    (
        "table3",
        "rotary",
        "nominal",
        "encoders",
        "Table 3 analogue - rotary: steady-state ranges, SIMULATION with sensor effects",
    ),
    (
        "table2",
        "spherical",
        "nominal",
        "ideal",
        "Table 2 - spherical: maximum deviations (simulation, ideal sensors)",
    ),
    (
        "disturbance_spherical",
        "spherical",
        "disturbance",
        "ideal",
        "Spherical with the 10 rad/s force disturbances: steady-state ranges (ideal sensors)",
    ),
    (
        "large_angle_spherical",
        "spherical",
        "large-angle",
        "ideal",
        "Spherical from 30° on alpha and beta (Figure 16)",
    ),
    (
        "table4",
        "spherical",
        "nominal",
        "encoders",
        "Table 4 analogue - spherical: steady-state ranges, SIMULATION with sensor effects",
    ),
]


# -- settings -----------------------------------------------------------------------------------
class Settings:
    """Sizes of one reproduction (defaults: the full report).

    Parameters
    ----------
    duration : float or None
        Length of the Section 5 runs [s]; ``None``: the scenarios' (10 s). Steady-state
        ranges need more than ``t_ss`` = 5 s.
    mc_runs : int
        Monte Carlo runs per controller and system (0 skips the Monte Carlo).
    mc_duration : float
        Monte Carlo horizon [s].
    mc_spread, seed :
        Relative parameter spread and the seed of the Monte Carlo.
    roa_tol : float
        Bisection tolerance [deg] (0 skips the region of attraction).
    basin : tuple of int
        Basin grid (angles, rates); ``(0, 0)`` skips it.
    erratum : bool
        Run ``pendgen verify`` for the erratum summary (about 20 s, in a second process).
    """

    def __init__(
        self,
        duration: float | None = None,
        mc_runs: int = 1000,
        mc_duration: float = 5.0,
        mc_spread: float = 0.2,
        seed: int = 2024,
        roa_tol: float = 0.1,
        basin: tuple[int, int] = (21, 13),
        erratum: bool = True,
    ) -> None:
        if duration is not None and not (math.isfinite(duration) and duration > 0):
            raise InputError(f"--duration = {duration!r} must be a positive number of seconds")
        if mc_runs < 0:
            raise InputError(f"--mc-runs = {mc_runs} must be >= 0")
        if not (math.isfinite(mc_duration) and mc_duration > 0):
            raise InputError(f"--mc-duration = {mc_duration!r} must be a positive number")
        if not (0 <= mc_spread < 1):
            raise InputError(f"--mc-spread = {mc_spread!r} must be in [0, 1)")
        if roa_tol < 0 or not math.isfinite(roa_tol):
            raise InputError(f"--roa-tol = {roa_tol!r} must be >= 0 (0 skips it)")
        if len(basin) != 2 or min(basin) < 0 or (min(basin) < 2 and max(basin) > 0):
            raise InputError(f"--basin {basin}: need two sizes >= 2 (or 0 0 to skip)")
        self.duration = duration
        self.mc_runs = int(mc_runs)
        self.mc_duration = float(mc_duration)
        self.mc_spread = float(mc_spread)
        self.seed = int(seed)
        self.roa_tol = float(roa_tol)
        self.basin = (int(basin[0]), int(basin[1]))
        self.erratum = bool(erratum)

    @classmethod
    def quick(cls) -> Settings:
        """Small sizes for smoke tests: 6 s runs, 64 Monte Carlo runs of 2 s, a coarse ROA."""
        return cls(
            duration=6.0, mc_runs=64, mc_duration=2.0, roa_tol=2.0, basin=(8, 8), erratum=False
        )

    def as_dict(self) -> dict:
        """The settings, for the report."""
        return dict(vars(self))


# -- runs ---------------------------------------------------------------------------------------
def _per_system(source, system: str):
    """``source`` is None, a per-system mapping ``{"rotary": ..., "spherical": ...}``, or a
    path used for both systems."""
    if source is None:
        return None
    if isinstance(source, Mapping):
        unknown = [k for k in source if k not in ("rotary", "spherical")]
        if unknown:
            raise InputError(f"overrides must be keyed by system; unknown {', '.join(unknown)}")
        return source.get(system)
    return source


def _params(system: str, source) -> Parameters:
    return source if isinstance(source, Parameters) else load_params(system, source)


def run_section5(
    gains: Mapping | str | Path | None = None,
    params: Mapping | str | Path | None = None,
    duration: float | None = None,
    systems: Sequence[str] = ("rotary", "spherical"),
    printed: bool = True,
) -> dict[tuple, SimulationResult]:
    """Every Section 5 run: both systems, all scenarios, ideal and encoder sensors.

    Parameters
    ----------
    gains : mapping, path or None
        ``{"rotary": overrides, "spherical": overrides}`` (nested gain overrides as for
        :func:`pendgen.gains.load_gains`, or a gain file per system), or one gain file for
        both; the packaged defaults when None.
    params : mapping, path or None
        The same for the physical parameters.
    duration : float, optional
        Seconds per run (the scenarios' 10 s by default).
    systems : sequence of str
    printed : bool
        Also run the ``stsmc-printed`` controller.

    Returns
    -------
    dict
        ``(system, scenario, sensors, controller) -> SimulationResult``.
    """
    out = {}
    ctrls = CONTROLLERS + ((PRINTED,) if printed else ())
    for _key, system, scenario, sensors, _title in _CASES:
        if system not in systems:
            continue
        P = _params(system, _per_system(params, system))
        G = load_gains(system, _per_system(gains, system))
        for c in ctrls:
            out[(system, scenario, sensors, c)] = simulate(
                system, c, scenario=scenario, duration=duration, params=P, gains=G, sensors=sensors
            )
    return out


def _row(r: SimulationResult) -> dict:
    m = r.metrics
    lay = cl.layout(r.system)
    ss = m["steady_state_range"]
    recovered = (not r.fell) and all(
        ss[q] is not None and max(abs(ss[q][0]), abs(ss[q][1])) <= RECOVERY_BAND
        for q in lay.pendulum
    )
    return {
        "fell": bool(r.fell),
        "t_fell": m["t_fell"],
        "recovered": bool(recovered),
        "max_deviation": dict(m["max_deviation"]),
        "steady_state_range": {q: (None if v is None else list(v)) for q, v in ss.items()},
        "settling_time": dict(m["settling_time"]),
        "control_effort": m["control_effort"],
        "saturated_fraction": _saturated_fraction(r),
        "duration": m["duration"],
    }


def _saturated_fraction(r: SimulationResult) -> float | None:
    """Fraction of the samples (up to a fall) in which some motor voltage sat at +-V_max."""
    if r.params is None or not all(k in r.signals for k in ("u1", "u2", "u3")):
        return None
    vmax = r.params.values["V_max"]
    n = r.t.size
    if r.fell and r.metrics["t_fell"] is not None:
        n = max(1, int(np.searchsorted(r.t, r.metrics["t_fell"], side="right")))
    u = np.abs(np.vstack([r.signals[k][:n] for k in ("u1", "u2", "u3")]))
    return float(np.mean(np.any(u >= vmax * (1 - 1e-9), axis=0)))


def build_tables(runs: Mapping[tuple, SimulationResult]) -> dict:
    """The tables (numbers in SI: rad, m) from the runs of :func:`run_section5`.

    Returns
    -------
    dict
        ``{key: {"title", "system", "scenario", "sensors", "signals", "rows": {controller:
        row}, "paper": ...}}`` for the keys of :data:`_CASES` present, plus ``"printed"``
        (stsmc against stsmc-printed per case). A row holds ``fell``, ``t_fell``,
        ``recovered``, ``max_deviation``, ``steady_state_range``, ``settling_time``,
        ``control_effort``, ``duration``.
    """
    tables: dict = {}
    for key, system, scenario, sensors, title in _CASES:
        rows = {
            c: _row(runs[(system, scenario, sensors, c)])
            for c in CONTROLLERS
            if (system, scenario, sensors, c) in runs
        }
        if not rows:
            continue
        tables[key] = {
            "title": title,
            "system": system,
            "scenario": scenario,
            "sensors": sensors,
            "signals": cl.layout(system).tracked,
            "rows": rows,
            "paper": PAPER.get(key),
            "recovery_band_rad": RECOVERY_BAND,
        }
    printed = {}
    for key, system, scenario, sensors, _title in _CASES:
        a, b = (runs.get((system, scenario, sensors, c)) for c in ("stsmc", PRINTED))
        if a is None or b is None:
            continue
        n = min(a.t.size, b.t.size)
        diff = {
            q: float(np.max(np.abs(a.signals[q][:n] - b.signals[q][:n])))
            for q in cl.layout(system).tracked
        }
        printed[key] = {
            "system": system,
            "scenario": scenario,
            "sensors": sensors,
            "stsmc": _row(a),
            PRINTED: _row(b),
            "max_abs_difference": diff,
        }
    if printed:
        tables["printed"] = printed
    return tables


# -- claims -------------------------------------------------------------------------------------
def _width(row: dict, q: str) -> float | None:
    v = row["steady_state_range"].get(q)
    return None if v is None else v[1] - v[0]


def _absdev(row: dict, q: str) -> float:
    return abs(row["max_deviation"][q])


def _all_balance(t: dict) -> tuple[bool, dict]:
    ev = {c: {"fell": r["fell"], "t_fell": r["t_fell"]} for c, r in t["rows"].items()}
    return all(not r["fell"] for r in t["rows"].values()), ev


def _smallest(
    t: dict, signals: Sequence[str], best: str, measure: Callable, largest: bool = False
) -> tuple[bool, dict]:
    """Is ``best`` strictly the smallest (or largest) of the rows in each signal?"""
    key = "width" if measure is _width else "values"  # what the evidence numbers are
    ev, ok = {}, True
    for q in signals:
        vals = {c: measure(r, q) for c, r in t["rows"].items()}
        if any(v is None for v in vals.values()):
            ev[q] = {key: vals, "holds": False, "note": "no steady-state data"}
            ok = False
            continue
        others = [v for c, v in vals.items() if c != best]
        h = all(vals[best] > o for o in others) if largest else all(vals[best] < o for o in others)
        ev[q] = {key: vals, "holds": h}
        ok = ok and h
    return ok, ev


def _less_than(
    t: dict, signals: Sequence[str], better: Sequence[str], than: str
) -> tuple[bool, dict]:
    ev, ok = {}, True
    for q in signals:
        vals = {c: _width(r, q) for c, r in t["rows"].items()}
        if any(v is None for v in vals.values()):
            ev[q] = {"width": vals, "holds": False, "note": "no steady-state data"}
            ok = False
            continue
        h = all(vals[b] < vals[than] for b in better)
        ev[q] = {"width": vals, "holds": h}
        ok = ok and h
    return ok, ev


def _only_recovers(t: dict, who: str) -> tuple[bool, dict]:
    ev = {
        c: {
            "fell": r["fell"],
            "t_fell": r["t_fell"],
            "recovered": r["recovered"],
            "steady_state_range": {
                q: r["steady_state_range"][q] for q in cl.layout(t["system"]).pendulum
            },
        }
        for c, r in t["rows"].items()
    }
    ok = all(r["recovered"] == (c == who) for c, r in t["rows"].items())
    return ok, ev


def _c1(T):
    return _all_balance(T["table1"])


def _c2(T):
    return _smallest(T["table1"], ["beta", "phi", "x", "y"], "stsmc", _absdev)


def _c3(T):
    t = T["disturbance_rotary"]
    bal, ev_b = _all_balance(t)
    less, ev_l = _less_than(t, ["beta", "phi"], ["smc", "stsmc"], "lqr")
    return bal and less, {"balance": ev_b, "steady_state_width": ev_l}


def _c4(T):
    return _only_recovers(T["large_angle_rotary"], "stsmc")


def _c5(T):
    return _all_balance(T["table2"])


def _c6(T):
    a, ev_a = _smallest(T["table2"], ["alpha", "beta", "phi"], "stsmc", _absdev)
    b, ev_b = _smallest(T["table2"], ["x", "y"], "lqr", _absdev, largest=True)
    return a and b, {"stsmc_smallest": ev_a, "lqr_largest_position": ev_b}


def _c7(T):
    t = T["disturbance_spherical"]
    bal, ev_b = _all_balance(t)
    less, ev_l = _less_than(t, ["alpha", "beta", "x", "y"], ["smc", "stsmc"], "lqr")
    return bal and less, {"balance": ev_b, "steady_state_width": ev_l}


def _c8(T):
    return _only_recovers(T["large_angle_spherical"], "stsmc")


def _c9(T):
    a, ev_a = _smallest(T["table3"], ["beta", "phi"], "stsmc", _width)
    b, ev_b = _smallest(T["table4"], ["alpha", "beta", "phi"], "stsmc", _width)
    return a and b, {"table3": ev_a, "table4": ev_b}


#: (id, statement, the tables it needs, evaluator)
CLAIMS: list[tuple[int, str, tuple[str, ...], Callable]] = [
    (1, "rotary, nominal: all three controllers balance", ("table1",), _c1),
    (
        2,
        "rotary, nominal: the second-order SMC has the smallest maximum deviation of beta, "
        "phi, x and y",
        ("table1",),
        _c2,
    ),
    (
        3,
        "rotary, 10 rad/s disturbance: all balance, and both SMCs oscillate less in beta and "
        "phi at steady state than LQR",
        ("disturbance_rotary",),
        _c3,
    ),
    (4, "rotary: from 40 degrees only the second-order SMC recovers", ("large_angle_rotary",), _c4),
    (5, "spherical, nominal: all three controllers balance", ("table2",), _c5),
    (
        6,
        "spherical, nominal: the second-order SMC has the smallest maximum deviation of alpha, "
        "beta and phi, and LQR the largest position deviation (x and y)",
        ("table2",),
        _c6,
    ),
    (
        7,
        "spherical, disturbance: all balance, and both SMCs oscillate less than LQR in the "
        "angles (alpha, beta) and the robot position (x, y) at steady state",
        ("disturbance_spherical",),
        _c7,
    ),
    (
        8,
        "spherical: from 30 degrees only the second-order SMC recovers",
        ("large_angle_spherical",),
        _c8,
    ),
    (
        9,
        "with sensor effects (encoders), the second-order SMC has the smallest steady-state "
        "oscillation ranges of Tables 3 and 4 (rotary beta, phi; spherical alpha, beta, phi)",
        ("table3", "table4"),
        _c9,
    ),
]


def evaluate_claims(tables: Mapping) -> list[dict]:
    """Each claim of :data:`CLAIMS` with ``holds`` and its evidence, from ``tables``.

    Returns
    -------
    list of dict
        ``{"id", "claim", "tables", "holds", "evidence"}``; a claim whose tables are missing
        has ``holds = None``.
    """
    out = []
    for cid, text, needs, fn in CLAIMS:
        if not all(k in tables for k in needs):
            out.append(
                {
                    "id": cid,
                    "claim": text,
                    "tables": list(needs),
                    "holds": None,
                    "evidence": {"note": "tables not computed"},
                }
            )
            continue
        holds, ev = fn(tables)
        out.append(
            {"id": cid, "claim": text, "tables": list(needs), "holds": bool(holds), "evidence": ev}
        )
    return out


# -- figures ------------------------------------------------------------------------------------
def _trajectory_phi_figure(results: Sequence[SimulationResult], path: Path, title: str) -> Path:
    """(a) the X-Y trajectory and (b) phi against time (Figures 13 and 22)."""
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for r in results:
        lab = _LABEL.get(r.controller, r.controller) + (" (fell)" if r.fell else "")
        a.plot(r.signals["x"], r.signals["y"], lw=1, label=lab)
        b.plot(r.t, np.degrees(r.signals["phi"]), lw=1, label=lab)
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.set_aspect("equal", adjustable="datalim")
    a.set_title("(a) trajectory", fontsize=9)
    b.set_xlabel("time [s]")
    b.set_ylabel(r"$\phi$ [deg]")
    b.set_title("(b) rotation angle", fontsize=9)
    for ax in (a, b):
        ax.grid(alpha=0.3)
    a.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def _printed_figure(a: SimulationResult, b: SimulationResult, path: Path, title: str) -> Path:
    """Pendulum angles of stsmc and stsmc-printed overlaid, and their difference."""
    import matplotlib.pyplot as plt

    qs = cl.layout(a.system).pendulum + ["phi"]
    fig, axes = plt.subplots(len(qs) + 1, 1, figsize=(7, 2.0 * (len(qs) + 1)), sharex=True)
    n = min(a.t.size, b.t.size)
    for ax, q in zip(axes, qs, strict=False):
        for r in (a, b):
            ax.plot(r.t, np.degrees(r.signals[q]), lw=1, label=_LABEL[r.controller])
        ax.set_ylabel(f"{q} [deg]")
        ax.grid(alpha=0.3)
    for q in qs:
        axes[-1].plot(a.t[:n], np.degrees(b.signals[q][:n] - a.signals[q][:n]), lw=1, label=q)
    axes[-1].set_ylabel("printed - derived [deg]")
    axes[-1].set_xlabel("time [s]")
    axes[-1].legend(fontsize=8)
    axes[-1].grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def _figures(runs: Mapping[tuple, SimulationResult], out: Path) -> dict[str, tuple[str, str]]:
    """The Figures 6-22 analogues; ``{name: (file, caption)}``."""

    def rs(system, scenario, sensors):
        return [
            runs[(system, scenario, sensors, c)]
            for c in CONTROLLERS
            if (system, scenario, sensors, c) in runs
        ]

    spec = [
        (
            "6",
            angles_figure,
            ("rotary", "nominal", "ideal"),
            "rotary, nominal: pendulum angle beta and robot rotation phi",
        ),
        ("7", position_figure, ("rotary", "nominal", "ideal"), "rotary, nominal: robot x, y"),
        (
            "8",
            trajectory_figure,
            ("rotary", "nominal", "ideal"),
            "rotary, nominal: robot trajectory in the X-Y plane",
        ),
        (
            "9",
            angles_figure,
            ("rotary", "disturbance", "ideal"),
            "rotary, 10 rad/s torque disturbance: beta and phi",
        ),
        ("10", angles_figure, ("rotary", "large-angle", "ideal"), "rotary from beta = 40°"),
        (
            "11",
            angles_figure,
            ("spherical", "nominal", "ideal"),
            "spherical, nominal: alpha, beta (and phi)",
        ),
        (
            "12",
            position_figure,
            ("spherical", "nominal", "ideal"),
            "spherical, nominal: robot x, y",
        ),
        (
            "13",
            _trajectory_phi_figure,
            ("spherical", "nominal", "ideal"),
            "spherical, nominal: (a) trajectory, (b) rotation angle phi",
        ),
        (
            "14",
            angles_figure,
            ("spherical", "disturbance", "ideal"),
            "spherical, 10 rad/s force disturbances: alpha, beta",
        ),
        (
            "15",
            position_figure,
            ("spherical", "disturbance", "ideal"),
            "spherical, disturbances: robot x, y",
        ),
        (
            "16",
            angles_figure,
            ("spherical", "large-angle", "ideal"),
            "spherical from alpha = beta = 30°",
        ),
        (
            "17",
            angles_figure,
            ("rotary", "nominal", "encoders"),
            "rotary with sensor effects (simulation): beta, phi",
        ),
        (
            "18",
            position_figure,
            ("rotary", "nominal", "encoders"),
            "rotary with sensor effects (simulation): x, y",
        ),
        (
            "19",
            trajectory_figure,
            ("rotary", "nominal", "encoders"),
            "rotary with sensor effects (simulation): trajectory",
        ),
        (
            "20",
            angles_figure,
            ("spherical", "nominal", "encoders"),
            "spherical with sensor effects (simulation): alpha, beta",
        ),
        (
            "21",
            position_figure,
            ("spherical", "nominal", "encoders"),
            "spherical with sensor effects (simulation): x, y",
        ),
        (
            "22",
            _trajectory_phi_figure,
            ("spherical", "nominal", "encoders"),
            "spherical with sensor effects (simulation): (a) trajectory, (b) phi",
        ),
    ]
    figs = {}
    for num, fn, case, caption in spec:
        res = rs(*case)
        if not res:
            continue
        name = f"fig{int(num):02d}_{case[0]}_{case[1]}_{case[2]}.png"
        fn(res, out / name, f"Figure {num} analogue: {caption}")
        figs[num] = (name, caption)
    for system in ("rotary", "spherical"):
        a, b = (runs.get((system, "nominal", "ideal", c)) for c in ("stsmc", PRINTED))
        if a is not None and b is not None:
            name = f"printed_{system}_nominal.png"
            _printed_figure(
                a, b, out / name, f"{system}, nominal: derived stsmc vs the printed law"
            )
            figs[f"printed-{system}"] = (name, f"{system}: stsmc vs stsmc-printed")
    return figs


# -- erratum (in a second process: it is pure SymPy work, ~20 s) --------------------------------
def erratum_summary() -> dict:
    """``pendgen verify`` over every transcribed equation: counts, mismatches, Markdown."""
    from .paper.verify import render, summary, verify

    res = verify()
    return {
        "summary": summary(res),
        "mismatches": [
            {"id": r.id, "section": r.entry.section, "title": r.entry.title, "note": r.short}
            for r in res
            if r.status == "mismatch"
        ],
        "markdown": render(res, "markdown"),
    }


# -- Markdown -----------------------------------------------------------------------------------
def _deg(v: float) -> str:
    return f"{math.degrees(v):.2f}°"


def _fell(row: dict) -> str:
    return f"fell at {row['t_fell']:.2f} s" if row["fell"] else ""


def _cell_maxdev(q: str, row: dict, paper: Mapping | None) -> str:
    ours = fmt_value(q, row["max_deviation"][q])
    if paper is None:
        return ours
    pv = paper[q]
    ref = f"{pv:+.1f}°" if q in ANGLES else f"{pv:.3f} m"
    return f"{ours} ({ref})"


def _cell_range(q: str, row: dict, paper: Mapping | None) -> str:
    v = row["steady_state_range"].get(q)
    ours = "-" if v is None else fmt_range(q, v[0], v[1])
    if paper is None or q not in paper:
        return ours
    pv = paper[q]
    ref = f"{pv[0]:+g}° to {pv[1]:+g}°" if isinstance(pv, list) else f"{pv:.3f} m"
    return f"{ours} ({ref})"


def _maxdev_table(t: dict) -> str:
    sigs = t["signals"]
    rows = []
    for c, r in t["rows"].items():
        rows.append(
            [_LABEL[c]]
            + [_cell_maxdev(q, r, t["paper"] and t["paper"][c]) for q in sigs]
            + [_fell(r) or "balanced"]
        )
    return md_table(
        ["controller"] + [f"max dev {q} — ours (paper)" for q in sigs] + ["outcome"], rows
    )


def _range_table(t: dict, paper: bool = True, with_pos: bool = True) -> str:
    lay = cl.layout(t["system"])
    angs = lay.pendulum + ["phi"]
    rows = []
    for c, r in t["rows"].items():
        p = t["paper"][c] if (paper and t["paper"]) else None
        cells = [_cell_range(q, r, p) for q in angs]
        cells += [f"{_deg(_width(r, q))}" if _width(r, q) is not None else "-" for q in angs]
        if with_pos:
            cells += [
                _cell_maxdev(q, r, p) if p else fmt_value(q, r["max_deviation"][q])
                for q in ("x", "y")
            ]
        rows.append([_LABEL[c]] + cells + [_fell(r) or "balanced"])
    head = ["controller"] + [
        f"ss range {q}" + (" — sim (paper exp.)" if paper else "") for q in angs
    ]
    head += [f"width {q}" for q in angs]
    if with_pos:
        head += [f"max dev {q}" + (" — sim (paper exp.)" if paper else "") for q in ("x", "y")]
    return md_table(head + ["outcome"], rows)


def _large_angle_table(t: dict) -> str:
    lay = cl.layout(t["system"])
    rows = []
    for c, r in t["rows"].items():
        ss = r["steady_state_range"]
        rows.append(
            [_LABEL[c], "yes" if r["recovered"] else "no", _fell(r) or "no"]
            + ["-" if r["saturated_fraction"] is None else f"{100 * r['saturated_fraction']:.0f}%"]
            + [fmt_value(q, r["max_deviation"][q]) for q in lay.tracked]
            + ["-" if ss[q] is None else fmt_range(q, *ss[q]) for q in lay.pendulum]
        )
    return md_table(
        ["controller", "recovers", "fell", "samples at ±V_max"]
        + [f"max dev {q}" for q in lay.tracked]
        + [f"ss range {q}" for q in lay.pendulum],
        rows,
    )


def _printed_table(p: Mapping) -> str:
    rows = []
    for e in p.values():
        lay = cl.layout(e["system"])
        case = f"{e['system']} {e['scenario']} ({e['sensors']})"
        for c in ("stsmc", PRINTED):
            r = e[c]
            rows.append(
                [case if c == "stsmc" else "", _LABEL[c], _fell(r) or "balanced"]
                + [fmt_value(q, r["max_deviation"][q]) for q in lay.tracked]
            )
        rows.append(
            ["", "max \\|printed − derived\\| over the run", ""]
            + [
                (
                    _deg(e["max_abs_difference"][q])
                    if q in ANGLES
                    else f"{e['max_abs_difference'][q]:.4f} m"
                )
                for q in lay.tracked
            ]
        )
    return md_table(
        [
            "case",
            "controller",
            "outcome",
            "max dev 1",
            "max dev 2",
            "max dev 3",
            "max dev 4",
            "max dev 5",
        ],
        _pad(rows, 8),
    )


def _printed_summary(p: Mapping) -> str:
    """One sentence per system: are the printed and derived runs the same, and how far apart?"""
    out = []
    for system in ("rotary", "spherical"):
        cases = [e for e in p.values() if e["system"] == system and e["sensors"] == "ideal"]
        if not cases:
            continue
        pend = cl.layout(system).pendulum
        worst = max(e["max_abs_difference"][q] for e in cases for q in pend)
        if worst == 0.0:
            out.append(
                f"{system}: the printed law gives bit-identical runs (ideal sensors): the "
                "printed equations it is built from agree with the derivation (see the "
                "erratum), up to rearrangement."
            )
        else:
            out.append(
                f"{system}: the printed law's runs differ from the derived law's by up to "
                f"{math.degrees(worst):.3f}° in the pendulum angle (ideal sensors)."
            )
    return " ".join(out)


def _pad(rows: list[list], n: int) -> list[list]:
    return [r + [""] * (n - len(r)) for r in rows]


def _num(q: str, v: float | None) -> str:
    if v is None:
        return "-"
    return _deg(v) if q in ANGLES else f"{v:.4f} m"


def _claim_numbers(c: dict) -> str:
    """A short evidence line with the key numbers of a claim."""
    ev = c["evidence"]
    bits = []

    def walk(e, prefix=""):
        if not isinstance(e, Mapping):
            return
        if "values" in e or "width" in e:
            vals = e.get("values", e.get("width"))
            q = prefix.split(".")[-1]
            kind = "|max dev|" if "values" in e else "width"
            txt = ", ".join(f"{k} {_num(q, v)}" for k, v in vals.items())
            bits.append(f"{q} {kind}: {txt} [{'✓' if e['holds'] else '✗'}]")
            return
        if "fell" in e and "t_fell" in e:
            return
        for k, v in e.items():
            walk(v, f"{prefix}.{k}" if prefix else k)

    walk(ev)
    fells = []

    def falls(e):
        if isinstance(e, Mapping):
            if "fell" in e and "t_fell" in e:
                return True
            return any(falls(v) for v in e.values())
        return False

    def collect(e, name=""):
        if isinstance(e, Mapping):
            if "fell" in e and "t_fell" in e:
                s = f"{name}: " + (f"fell at {e['t_fell']:.2f} s" if e["fell"] else "up")
                if "recovered" in e:
                    s += ", recovered" if e["recovered"] else ", not recovered"
                fells.append(s)
                return
            for k, v in e.items():
                collect(v, k)

    if falls(ev):
        collect(ev)
    return "; ".join(fells + bits)


def _provenance_md(P: Parameters) -> str:
    rows = []
    for k in list(P.provenance) + [k for k in P.values if k not in P.provenance]:
        if k not in P.values:
            continue
        unit, src = P.provenance.get(k, ("", "derived (pendgen.params)"))
        rows.append([f"`{k}`", f"{P.values[k]:.6g}", unit, src])
    return md_table(["parameter", "value", "unit", "source"], rows)


def _gain_provenance(system: str) -> dict:
    """``{(table, key): (unit, how)}`` from the comments of the default gain file."""
    import re

    pat = re.compile(r"^\s*(\w+)\s*=\s*[^#]*#\s*(?P<unit>[^|]*)\|\s*(?P<how>.*)$")
    sec = None
    out = {}
    for line in default_gains_path().read_text().splitlines():
        m = re.match(r"^\s*\[(\w+)\.(\w+)\]", line)
        if m:
            sec = (m.group(1), m.group(2))
            continue
        m = pat.match(line)
        if m and sec and sec[0] == system:
            out[(sec[1], m.group(1))] = (m.group("unit").strip(), m.group("how").strip())
    return out


def _gains_md(system: str, G: Mapping, overridden: bool) -> str:
    prov = _gain_provenance(system)
    rows = []
    for table, tab in G.items():
        for k, v in tab.items():
            unit, how = prov.get((table, k), ("", ""))
            val = ", ".join(f"{x:.6g}" for x in v) if isinstance(v, list) else f"{v:.6g}"
            rows.append(
                [
                    f"`{table}.{k}`",
                    val,
                    unit,
                    how + (" (this run may override it)" if overridden else ""),
                ]
            )
    return md_table(["gain", "value", "unit", "rule"], rows)


def _git_commit() -> str:
    try:
        here = Path(__file__).resolve().parents[2]
        r = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--", "src", "generated"],
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
        return (
            r.stdout.strip() + (" (with local changes)" if dirty else "")
            if r.returncode == 0
            else "unknown"
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _holds(h) -> str:
    return "**holds**" if h is True else "**does not hold**" if h is False else "not evaluated"


def _index_md(ctx: dict) -> str:
    T, claims, figs, st = ctx["tables"], ctx["claims"], ctx["figures"], ctx["settings"]
    L = [
        "# pendgen: reproduction of Section 5",
        "",
        "Paper: *Balance Control of a Configurable Inverted Pendulum on an Omni-Directional "
        "Wheeled Mobile Robot*. Every number below comes from the closed-loop runs of this "
        "invocation (`pendgen reproduce`): the full plant (robot translating and turning, "
        "pendulum, motors with back-EMF, voltage saturation at ±V_max), the controllers "
        "derived by pendgen, compiled loops at the paper's 1 kHz. Only the values in "
        "parentheses marked *paper* are transcribed from the paper.",
        "",
        f"- generated {time.strftime('%Y-%m-%d %H:%M:%S')} by pendgen commit "
        f"{ctx['commit']}, Python {platform.python_version()}, {platform.machine()}",
        f"- wall time {ctx['wall_time']:.1f} s ("
        + ", ".join(f"{k} {v:.1f} s" for k, v in ctx["phases"].items())
        + ")",
        f"- Section 5 runs: {ctx['n_runs']} closed loops of "
        f"{st['duration'] or 10.0:g} s; settings: `{st}`",
        "- machine-readable: [claims.json](claims.json), [tables.json](tables.json), "
        "[roa.json](roa.json), [monte_carlo.json](monte_carlo.json); inputs in "
        "[inputs/](inputs/)",
        "",
        "**Definitions.** *Maximum deviation*: the signed value at the largest |.| over the run. "
        "*Steady-state range*: [min, max] over t ≥ 5 s to the end; its *width* is the "
        "oscillation the claims compare. *Balances*: never beyond the 75° fall limit. "
        "*Recovers*: balances and every pendulum angle within ±1° over the steady-state "
        "window. Comparisons are strict, on unrounded values (|.| for maximum deviations). "
        "The paper gives no parameters, gains or initial states: ours are documented in "
        "`params.toml`, `gains.toml` (written by a stated rule, never tuned per claim) and "
        "`scenarios.toml` (nominal start: 2° lean), reproduced below.",
        "",
        "## The claims",
        "",
    ]
    n_hold = sum(1 for c in claims if c["holds"] is True)
    L.append(
        f"{n_hold} of {len(claims)} claims hold under our parameters and gains. A claim "
        "that does not hold is a finding about this model and these gains, not an error."
    )
    L.append("")
    for c in claims:
        L.append(f"{c['id']}. {c['claim']}: {_holds(c['holds'])}.  ")
        L.append(f"   Evidence: {_claim_numbers(c)}")
    L += [""]

    def fig(num):
        if num in figs:
            name, cap = figs[num]
            return [
                f"![Figure {num} analogue]({name})",
                "",
                f"*Figure {num} analogue — {cap}.*",
                "",
            ]
        return []

    def sec_rotary():
        out = ["## Rotary inverted pendulum (paper 5.1)", ""]
        if "table1" in T:
            out += [
                f"### {T['table1']['title']}",
                "",
                "Ours, with the paper's Table 1 in parentheses (paper: simulation).",
                "",
                _maxdev_table(T["table1"]),
            ]
        for n in ("6", "7", "8"):
            out += fig(n)
        if "disturbance_rotary" in T:
            out += [
                f"### {T['disturbance_rotary']['title']}",
                "",
                "The paper has no table for this case (only Figure 9).",
                "",
                _range_table(T["disturbance_rotary"], paper=False, with_pos=False),
            ]
        out += fig("9")
        if "large_angle_rotary" in T:
            out += [
                f"### {T['large_angle_rotary']['title']}",
                "",
                _large_angle_table(T["large_angle_rotary"]),
            ]
        out += fig("10")
        return out

    def sec_spherical():
        out = ["## Spherical inverted pendulum (paper 5.2)", ""]
        if "table2" in T:
            out += [
                f"### {T['table2']['title']}",
                "",
                "Ours, with the paper's Table 2 in parentheses (paper: simulation).",
                "",
                _maxdev_table(T["table2"]),
            ]
        for n in ("11", "12", "13"):
            out += fig(n)
        if "disturbance_spherical" in T:
            out += [
                f"### {T['disturbance_spherical']['title']}",
                "",
                _range_table(T["disturbance_spherical"], paper=False, with_pos=False),
            ]
        for n in ("14", "15"):
            out += fig(n)
        if "large_angle_spherical" in T:
            out += [
                f"### {T['large_angle_spherical']['title']}",
                "",
                _large_angle_table(T["large_angle_spherical"]),
            ]
        out += fig("16")
        return out

    L += sec_rotary() + sec_spherical()
    L += [
        "## Tables 3 and 4 analogues: simulation with sensor effects (paper 5.3, 5.4)",
        "",
        "**These are simulations, not experiments.** The paper's Tables 3 and 4 are "
        "measured on the real robot; ours are the nominal runs with the `encoders` sensor "
        "model (pendulum encoders 2000 counts/rev, motor encoders 500 counts/rev, "
        "velocities by differences through a 30 Hz low-pass, dead reckoning of the robot "
        "pose), everything else as in Tables 1 and 2. The paper's experimental values are "
        "in parentheses for orientation only. Figures plot the true states.",
        "",
    ]
    for key, nums in (("table3", ("17", "18", "19")), ("table4", ("20", "21", "22"))):
        if key in T:
            L += [f"### {T[key]['title']}", "", _range_table(T[key])]
        for n in nums:
            L += fig(n)
    if "printed" in T:
        L += [
            "## The printed super-twisting law in the loop",
            "",
            "`stsmc-printed` is the super-twisting controller built from the paper's "
            "equations as printed ((41) with its printed H (30) for the rotary system, (104) "
            "and (95) for the spherical one); `stsmc` uses the derived, correct counterparts. "
            "Same gains, same plant. (Max-dev columns: the tracked signals "
            + ", ".join(f"{s}: {', '.join(cl.layout(s).tracked)}" for s in ("rotary", "spherical"))
            + ".)",
            "",
            _printed_table(T["printed"]),
            _printed_summary(T["printed"]),
            "",
        ]
        for s in ("rotary", "spherical"):
            L += fig(f"printed-{s}")
    L += _roa_md(ctx.get("roa"), st)
    L += _mc_md(ctx.get("mc"))
    L += ["## Parameters, gains and scenarios used", ""]
    for s in ("rotary", "spherical"):
        P, G = ctx["params"][s], ctx["gains"][s]
        L += [
            f"### {s}: physical parameters (from `{P.source}`)",
            "",
            _provenance_md(P),
            f"### {s}: gains",
            "",
            _gains_md(s, G, ctx["gains_overridden"]),
            "",
        ]
    L += [
        "Files: [inputs/params.toml](inputs/params.toml), "
        "[inputs/gains.toml](inputs/gains.toml), [inputs/scenarios.toml]"
        "(inputs/scenarios.toml) (the packaged defaults); [inputs/effective.json]"
        "(inputs/effective.json) holds the values actually used (with any overrides).",
        "",
    ]
    L += _erratum_md(ctx.get("erratum"))
    return "\n".join(L) + "\n"


def _roa_md(roa: dict | None, st: Mapping) -> list[str]:
    if not roa:
        return ["## Region of attraction", "", "Not computed (`--roa-tol 0`).", ""]
    first = next(iter(roa["bisection"].values()))
    L = [
        "## Region of attraction (beyond the paper)",
        "",
        "The paper shows one start each (40° rotary, 30° spherical). Here the largest "
        "initial deviation each controller recovers from is measured by bisection over "
        f"batched compiled runs (64 candidates per call, tolerance {first['tol_deg']:g}°). "
        f"Recovery: {first['criterion']}. Search range 0 to the fall limit "
        f"({first['search_deg'][1]:.1f}°). The spherical system is probed along beta "
        "(alpha = 0) and along the diagonal alpha = beta (the paper's Figure 16 start).",
        "",
    ]
    rows = []
    for r in roa["bisection"].values():
        for c, v in r["controllers"].items():
            rows.append(
                [
                    r["system"],
                    r["direction"],
                    _LABEL.get(c, c),
                    f"{v['boundary_deg']:.2f}°",
                    f"[{v['bracket_deg'][0]:.2f}°, {v['bracket_deg'][1]:.2f}°]",
                    v["status"],
                    str(v["runs"]),
                ]
            )
    L += [
        md_table(
            ["system", "direction", "controller", "largest recovered", "bracket", "status", "runs"],
            rows,
        )
    ]
    for key, b in roa.get("basin", {}).items():
        L += [
            f"![basin {key}]({b['figure']})",
            "",
            f"*Basin of attraction, {key}: initial angle × initial rate "
            f"({len(b['angles_deg'])} × {len(b['rates'])} grid, same criterion; blue "
            "recovers, dashed lines ± the bisection boundary at zero rate). Fraction of the "
            "grid recovering: "
            + ", ".join(f"{_LABEL.get(c, c)} {100 * f:.0f}%" for c, f in b["fraction"].items())
            + ".*",
            "",
        ]
    return L


def _mc_md(mc: dict | None) -> list[str]:
    if not mc:
        return ["## Robustness: Monte Carlo", "", "Not computed (`--mc-runs 0`).", ""]
    any_ = next(iter(mc.values()))
    L = [
        "## Robustness: Monte Carlo over plant parameters (beyond the paper)",
        "",
        f"{any_['n']} plants per system, the same seeded sample (seed {any_['seed']}) for "
        f"every controller: {', '.join(any_['perturbed'])} drawn independently and "
        f"uniformly within ±{100 * any_['spread']:.0f}% of nominal (g, n, V_max nominal); "
        "the controllers keep the nominal model. The pendulum inertias are drawn as a physical "
        "body: the second moments of its mass distribution scaled within the same spread "
        "and the inertias rebuilt from them (so the triangle inequality always holds; for "
        "the slender bar the two transverse inertias move together). Each run starts "
        f"from the nominal scenario's lean and lasts {any_['duration']:g} s (ideal sensors, "
        "no disturbance); *balances* = never beyond the fall limit. Max |deviation| over "
        "the balancing runs.",
        "",
    ]
    rows = []
    for s, m in mc.items():
        for c, v in m["summary"].items():
            lay = cl.layout(s)
            cells = []
            for q in lay.pendulum + ["x", "y"]:
                d = v["max_abs"][q]
                if d["median"] is None:
                    cells.append("-")
                elif q in ANGLES:
                    cells.append(f"{_deg(d['median'])} / {_deg(d['p95'])}")
                else:
                    cells.append(f"{d['median']:.4f} / {d['p95']:.4f} m")
            rows.append(
                [
                    s,
                    _LABEL.get(c, c),
                    f"{v['balanced']}/{v['n']}",
                    f"{100 * v['fraction']:.1f}% [{100 * v['ci95'][0]:.1f}, "
                    f"{100 * v['ci95'][1]:.1f}]",
                ]
                + [
                    ", ".join(
                        f"{q}: {x}" for q, x in zip(lay.pendulum + ["x", "y"], cells, strict=True)
                    )
                ]
            )
    L += [
        md_table(
            [
                "system",
                "controller",
                "balanced",
                "fraction [95% CI]",
                "max |dev| median / 95th percentile",
            ],
            rows,
        )
    ]
    for s, m in mc.items():
        L += [
            f"![Monte Carlo {s}]({m['figure']})",
            "",
            f"*Monte Carlo, {s}: maximum |deviation| per controller over the balancing "
            "runs (box: quartiles, whiskers 5–95 %).*",
            "",
        ]
    return L


def _erratum_md(e: dict | None) -> list[str]:
    L = ["## Erratum summary (`pendgen verify`)", ""]
    if e is None:
        return L + ["Not run (`--no-erratum`); `pendgen verify --format markdown` prints it.", ""]
    if "error" in e:
        return L + [f"`pendgen verify` failed: {e['error']}", ""]
    s = e["summary"]
    L += [
        f"{s['match']} transcribed equations match the derivation, **{s['mismatch']}** do "
        f"not, {s['not-comparable']} could not be compared. The full erratum (conventions, "
        "corrections, claims): [erratum.md](erratum.md). The mismatches:",
        "",
    ]
    L += [
        md_table(
            ["eq.", "section", "what", "note"],
            [[f"({m['id']})", m["section"], m["title"], m["note"]] for m in e["mismatches"]],
        )
    ]
    return L


# -- driver -------------------------------------------------------------------------------------
def _log(msg: str) -> None:
    sys.stderr.write(f"pendgen reproduce: {msg}\n")
    sys.stderr.flush()


def reproduce(
    out: str | Path,
    settings: Settings | None = None,
    gains: Mapping | str | Path | None = None,
    params: Mapping | str | Path | None = None,
    log: Callable[[str], None] = _log,
) -> dict:
    """Run everything and write the report into ``out``.

    Parameters
    ----------
    out : path-like
        Output folder (created).
    settings : Settings, optional
        Sizes (the full report by default).
    gains, params : optional
        Per-system overrides, as for :func:`run_section5` (used everywhere: Section 5 runs,
        region of attraction, Monte Carlo).
    log : callable
        Progress messages.

    Returns
    -------
    dict
        ``tables``, ``claims``, ``roa``, ``mc``, ``wall_time``, ``phases``, ``files``.
    """
    st = settings or Settings()
    out = prepare_folder(out)
    remove_stale_temporaries(out)
    t_start = time.perf_counter()
    phases: dict[str, float] = {}
    Ps = {s: _params(s, _per_system(params, s)) for s in ("rotary", "spherical")}
    Gs = {s: load_gains(s, _per_system(gains, s)) for s in ("rotary", "spherical")}

    pool, fut = None, None
    if st.erratum:
        pool = ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn"))
        fut: Future | None = pool.submit(erratum_summary)
    try:
        t0 = time.perf_counter()
        runs = run_section5(Gs, Ps, st.duration)
        phases["section 5 runs"] = time.perf_counter() - t0
        log(f"{len(runs)} Section 5 runs in {phases['section 5 runs']:.1f} s")
        tables = build_tables(runs)
        claims = evaluate_claims(tables)

        t0 = time.perf_counter()
        figs = _figures(runs, out)
        phases["figures"] = time.perf_counter() - t0
        log(f"{len(figs)} figures in {phases['figures']:.1f} s")

        roa = None
        if st.roa_tol > 0:
            t0 = time.perf_counter()
            roa = {"bisection": {}, "basin": {}}
            tol = math.radians(st.roa_tol)
            for s, d in (("rotary", "beta"), ("spherical", "beta"), ("spherical", "diagonal")):
                roa["bisection"][f"{s}-{d}"] = roa_mod.region_of_attraction(
                    s, CONTROLLERS, d, tol, params=Ps[s], gains=Gs[s]
                )
            if min(st.basin) >= 2:
                for s in ("rotary", "spherical"):
                    bis = roa["bisection"][f"{s}-beta"]["controllers"]
                    top = max(v["boundary_deg"] for v in bis.values())
                    lim = math.radians(min(75.0, max(10.0, 1.6 * top)))
                    angles = np.linspace(-lim, lim, st.basin[0])
                    rates = np.linspace(-6.0, 6.0, st.basin[1])
                    grids = {
                        c: roa_mod.basin(s, c, angles, rates, "beta", None, Ps[s], Gs[s])
                        for c in CONTROLLERS
                    }
                    name = f"roa_basin_{s}_beta.png"
                    roa_mod.basin_figure(
                        grids,
                        angles,
                        rates,
                        out / name,
                        title=f"{s}: recovering initial (beta, beta_dot)",
                        boundaries={c: v["boundary_deg"] for c, v in bis.items()},
                    )
                    roa["basin"][f"{s}-beta"] = {
                        "figure": name,
                        "angles_deg": np.degrees(angles),
                        "rates": rates,
                        "fraction": {c: float(g.mean()) for c, g in grids.items()},
                        "recovers": grids,
                    }
            phases["region of attraction"] = time.perf_counter() - t0
            log(f"region of attraction in {phases['region of attraction']:.1f} s")

        mc = None
        if st.mc_runs > 0:
            t0 = time.perf_counter()
            mc = {}
            for s in ("rotary", "spherical"):
                r = rb.monte_carlo(
                    s,
                    CONTROLLERS,
                    st.mc_runs,
                    st.mc_spread,
                    st.seed,
                    st.mc_duration,
                    params=Ps[s],
                    gains=Gs[s],
                )
                name = f"monte_carlo_{s}.png"
                rb.monte_carlo_figure(r, out / name)
                mc[s] = {k: v for k, v in r.items() if k != "controllers"}
                mc[s]["summary"] = rb.summarize(r)
                mc[s]["figure"] = name
                mc[s]["runs"] = r["controllers"]
            phases["Monte Carlo"] = time.perf_counter() - t0
            log(
                f"Monte Carlo ({st.mc_runs} runs x 3 controllers x 2 systems) in "
                f"{phases['Monte Carlo']:.1f} s"
            )

        erratum = None
        if fut is not None:
            t0 = time.perf_counter()
            try:
                erratum = fut.result()
            except Exception as exc:  # a failure of verify must not lose the report
                erratum = {"error": f"{type(exc).__name__}: {exc}"}
            phases["waiting for verify"] = time.perf_counter() - t0
    finally:
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)

    files = _write(
        out,
        tables,
        claims,
        figs,
        roa,
        mc,
        erratum,
        Ps,
        Gs,
        st,
        phases,
        t_start,
        gains is not None,
        len(runs),
    )
    wall = time.perf_counter() - t_start
    log(f"report written to {out / 'index.md'} in {wall:.1f} s")
    return {
        "tables": tables,
        "claims": claims,
        "roa": roa,
        "mc": mc,
        "wall_time": wall,
        "phases": phases,
        "files": files,
    }


def _write(
    out, tables, claims, figs, roa, mc, erratum, Ps, Gs, st, phases, t_start, overridden, n_runs
) -> list[Path]:
    files = []
    inputs = out / "inputs"
    inputs.mkdir(exist_ok=True)
    for src, name in (
        (default_path(), "params.toml"),
        (default_gains_path(), "gains.toml"),
        (_scenario_path(), "scenarios.toml"),
    ):
        files.append(atomic_write(inputs / name, Path(src).read_bytes()))
    files.append(
        write_json(
            inputs / "effective.json",
            {
                s: {"params": Ps[s].values, "params_source": Ps[s].source, "gains": Gs[s]}
                for s in Ps
            },
        )
    )
    files.append(
        write_json(
            out / "tables.json",
            {"paper": PAPER, "tables": tables, "units": "rad, m, s (paper: deg, m)"},
        )
    )
    files.append(write_json(out / "claims.json", {"claims": claims}))
    if roa is not None:
        files.append(write_json(out / "roa.json", roa))
    if mc is not None:
        files.append(write_json(out / "monte_carlo.json", mc))
    if erratum is not None and "markdown" in erratum:
        files.append(atomic_write(out / "erratum.md", erratum["markdown"]))
    wall = time.perf_counter() - t_start
    ctx = {
        "tables": tables,
        "claims": claims,
        "figures": figs,
        "settings": st.as_dict(),
        "roa": roa,
        "mc": mc,
        "erratum": erratum,
        "params": Ps,
        "gains": Gs,
        "gains_overridden": overridden,
        "phases": phases,
        "wall_time": wall,
        "commit": _git_commit(),
        "n_runs": n_runs,
    }
    files.append(atomic_write(out / "index.md", _index_md(ctx)))
    return files


# -- CLI ----------------------------------------------------------------------------------------
def configure(p: argparse.ArgumentParser) -> None:
    """Arguments of ``pendgen reproduce``."""
    p.add_argument("--out", default="report", help="output folder (default: report/)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="small sizes for a smoke test (6 s runs, 64 Monte Carlo runs of 2 s, "
        "ROA tolerance 2 deg, 8 x 8 basin, no erratum); later options win",
    )
    p.add_argument("--duration", type=float, help="seconds per Section 5 run (default 10)")
    p.add_argument(
        "--mc-runs", type=int, help="Monte Carlo runs per controller (default 1000; 0 skips)"
    )
    p.add_argument("--mc-duration", type=float, help="Monte Carlo horizon [s] (default 5)")
    p.add_argument("--mc-spread", type=float, help="relative parameter spread (default 0.2)")
    p.add_argument("--seed", type=int, help="Monte Carlo seed (default 2024)")
    p.add_argument(
        "--roa-tol", type=float, help="ROA bisection tolerance [deg] (default 0.1; 0 skips the ROA)"
    )
    p.add_argument(
        "--basin",
        nargs=2,
        type=int,
        metavar=("N_ANGLE", "N_RATE"),
        help="basin grid (default 21 13: zero angle and rate on the grid; 0 0 skips)",
    )
    p.add_argument("--no-erratum", action="store_true", help="skip pendgen verify (~20 s)")


def _settings_from(args: argparse.Namespace) -> Settings:
    base = Settings.quick() if args.quick else Settings()
    kw = base.as_dict()
    for name, attr in (
        ("duration", "duration"),
        ("mc_runs", "mc_runs"),
        ("mc_duration", "mc_duration"),
        ("mc_spread", "mc_spread"),
        ("seed", "seed"),
        ("roa_tol", "roa_tol"),
        ("basin", "basin"),
    ):
        v = getattr(args, name, None)
        if v is not None:
            kw[attr] = tuple(v) if name == "basin" else v
    if args.no_erratum:
        kw["erratum"] = False
    return Settings(**kw)


def run(args: argparse.Namespace) -> int:
    """``pendgen reproduce``: write the report; exit 0 (2 for bad input)."""
    st = _settings_from(args)
    res = reproduce(args.out, st)
    for c in res["claims"]:
        mark = {True: "holds", False: "does not hold", None: "not evaluated"}[c["holds"]]
        print(f"claim {c['id']}: {mark} -- {c['claim']}")
    print(f"report: {Path(args.out) / 'index.md'} ({res['wall_time']:.1f} s)")
    return 0
