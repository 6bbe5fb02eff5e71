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
computed from the runs of this invocation; only the paper's own values
(:data:`pendgen.paper.section5.PAPER`) are transcribed. This module runs and tabulates; the
claims are decided in :mod:`pendgen.report.claims`, the Markdown is written by
:mod:`pendgen.report.markdown`. A claim that does not hold under the documented parameters and
gains is reported as not holding -- a finding, not an error: the exit code is 0 whenever the
report was written (2 for bad input).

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
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

import numpy as np

from pendgen.runtime.layout import layout
from pendgen.sim import roa as roa_mod
from pendgen.sim import robustness as rb
from pendgen.report.claims import CLAIMS, evaluate_claims
from pendgen.core.errors import InputError
from pendgen.report.figures import (
    basin_figure,
    monte_carlo_figure,
    angles_figure,
    position_figure,
    printed_figure,
    trajectory_figure,
    trajectory_phi_figure,
)
from pendgen.core.gains import default_gains_path, load_gains
from pendgen.paper.section5 import PAPER
from pendgen.core.params import Parameters, default_path, load_params
from pendgen.core.files import atomic_write, prepare_folder, remove_stale_temporaries, write_json
from pendgen.report.markdown import PRINTED, git_commit, index_md
from pendgen.core.scenarios import default_scenarios_path
from pendgen.sim.simulation import SimulationResult, simulate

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
]

CONTROLLERS = ("lqr", "smc", "stsmc")  # the paper's order of rows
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
        mc_runs: int = 10_000,
        mc_duration: float = 5.0,
        mc_spread: float = 0.2,
        seed: int = 2024,
        roa_tol: float = 0.1,
        basin: tuple[int, int] = (61, 41),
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
        :func:`pendgen.core.gains.load_gains`, or a gain file per system), or one gain file for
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
    lay = layout(r.system)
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
            "signals": layout(system).tracked,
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
            for q in layout(system).tracked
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
            trajectory_phi_figure,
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
            trajectory_phi_figure,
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
            printed_figure(
                a,
                b,
                layout(system).pendulum + ["phi"],
                out / name,
                f"{system}, nominal: derived stsmc vs the printed law",
            )
            figs[f"printed-{system}"] = (name, f"{system}: stsmc vs stsmc-printed")
    return figs


# -- erratum (in a second process: it is pure SymPy work, ~20 s) --------------------------------
def erratum_summary() -> dict:
    """``pendgen verify`` over every transcribed equation: counts, mismatches, Markdown."""
    from pendgen.paper.verify import render, summary, verify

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
    *,
    scheduler: str | None = None,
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
    scheduler : str, optional
        Where the basin and Monte Carlo studies run (:func:`pendgen.sim.study.run_study`);
        the results do not depend on it.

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
                    name = f"roa_basin_{s}_beta.png"
                    b = roa_mod.basin_study(
                        s,
                        CONTROLLERS,
                        angles,
                        rates,
                        "beta",
                        None,
                        Ps[s],
                        Gs[s],
                        scheduler=scheduler,
                    )
                    basin_figure(
                        b["recovers"],
                        angles,
                        rates,
                        out / name,
                        title=f"{s}: recovering initial (beta, beta_dot)",
                        boundaries={c: v["boundary_deg"] for c, v in bis.items()},
                    )
                    roa["basin"][f"{s}-beta"] = b | {"figure": name}  # relative to index.md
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
                    scheduler=scheduler,
                )
                name = f"monte_carlo_{s}.png"
                monte_carlo_figure(r, out / name)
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
        sources={"params.toml": params, "gains.toml": gains},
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
    overridden,
    n_runs,
    sources: Mapping | None = None,
) -> list[Path]:
    files = []
    inputs = out / "inputs"
    inputs.mkdir(exist_ok=True)
    given = {k: v for k, v in (sources or {}).items() if isinstance(v, str | Path)}
    for src, name in (
        (given.get("params.toml", default_path()), "params.toml"),
        (given.get("gains.toml", default_gains_path()), "gains.toml"),
        (default_scenarios_path(), "scenarios.toml"),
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
        "commit": git_commit(),
        "n_runs": n_runs,
    }
    files.append(atomic_write(out / "index.md", index_md(ctx)))
    return files
