"""``pendgen study claims``: which unreported values decide each Section 5 claim.

The factors of ``data/factors.toml`` (geometry, masses, motor, encoder reading, velocity
filter, initial leans, the reading of "30 deg", disturbance amplitude, LQR weights, sliding
bandwidth, lambda and W) span the plausible space. SALib's Morris screening (default) or
Sobol's method samples it; every sample re-derives the gains from the gain rule
(:func:`pendgen.design.gain_rule.rule_gain_tables`), runs every claim's scenarios (both
systems, three controllers, ideal and encoder sensors: 24 closed loops) through
:func:`pendgen.simulate_many` batches, in tasks of :func:`pendgen.sim.study.run_study`, and
evaluates every claim as a margin (:mod:`pendgen.report.margins`). The sensitivity index of a
factor is Morris' ``mu*`` (Sobol: the total index ``ST``) of the claim's margin.

Outputs (``OUT``): ``study.json``, ``samples.jsonl`` (schemas in CONTRACT.md),
``sensitivity.png`` (bars per claim), ``hold_maps.png`` (hold fraction over the two deciding
factors), ``runs/`` (the study runner's task files, for ``--resume``).

Run keys of ``samples.jsonl`` (CONTRACT.md): ``"<system>/<scenario>/<controller>"``, with
``<scenario>`` always a scenario name; where a line holds runs of one system, scenario and
controller under both sensor models (the nominal runs: Tables 1, 2 ideal, Tables 3, 4 with
encoders) each key gets the model as a fourth part, ``"rotary/nominal/lqr/ideal"`` and
``"rotary/nominal/lqr/encoders"`` (:func:`run_key`). Every run records its ``scenario``,
``x0``, ``sensors`` (the model with the run's scenario constants, the mapping form of
:func:`pendgen.sim.jobs.sensor_spec`) and ``duration``, so ``pendgen.simulate`` reproduces it
from the line alone.
"""

from __future__ import annotations

import contextlib
import contextvars
import json
import math
import threading
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pendgen.core.errors import InputError
from pendgen.core.files import atomic_write, json_safe, prepare_folder, write_json
from pendgen.core.params import load_params
from pendgen.core.registry import PAPER_SYSTEMS
from pendgen.core.scenarios import load_scenario
from pendgen.design.gain_rule import RuleOptions, rule_gain_tables
from pendgen.report.claims import CLAIMS
from pendgen.report.factors import (
    Factor,
    factor_dicts,
    factors_from_dicts,
    factors_json,
    factors_path,
    load_factors,
)
from pendgen.report.feasibility import bound_expressions, planar_force_bound, yaw_torque_bound
from pendgen.report.margins import TIE_RTOL, claim_margins
from pendgen.runtime.layout import layout
from pendgen.sim.batch import simulate_many
from pendgen.sim.study import run_study, study_threads

__all__ = [
    "Factor",
    "ClaimsStudy",
    "load_factors",
    "sample_setup",
    "claims_task",
    "run_key",
    "factor_dicts",
    "factors_from_dicts",
    "factors_path",
    "run_claims_study",
    "CASES",
    "CONTROLLERS",
    "METHODS",
]

CONTROLLERS = ("lqr", "smc", "stsmc")
METHODS = ("morris", "sobol")
MORRIS_LEVELS = 4
SAMPLES_PER_TASK = 8
RECOVERY_BAND = math.radians(1.0)
#: (table key, system, scenario, sensors) of every claim's runs
CASES = (
    ("table1", "rotary", "nominal", "ideal"),
    ("disturbance_rotary", "rotary", "disturbance", "ideal"),
    ("large_angle_rotary", "rotary", "large-angle", "ideal"),
    ("table3", "rotary", "nominal", "encoders"),
    ("table2", "spherical", "nominal", "ideal"),
    ("disturbance_spherical", "spherical", "disturbance", "ideal"),
    ("large_angle_spherical", "spherical", "large-angle", "ideal"),
    ("table4", "spherical", "nominal", "encoders"),
)
_DERIVED = ("Mt", "ICzz")
_BAR = (0.010, 0.020)  # m: the bar's cross-section of params.toml (inertias follow l and m)


def sample_setup(
    values: Mapping[str, float], factors: Sequence[Factor], *, gains: bool = True
) -> dict:
    """Everything one sample runs with, per system.

    ``params`` (every parameter, the overrides :func:`pendgen.core.params.load_params` takes),
    ``gains`` per controller (by the gain rule, from these params and the sample's rule constants;
    empty with ``gains=False``, for bounds that need the robot only), ``x0`` per scenario and
    the scenario constants ``constants`` per scenario.
    """
    by = {f.name: f for f in factors}
    out = {}
    for system in PAPER_SYSTEMS:
        P0 = load_params(system)
        pv = {k: v for k, v in P0.values.items() if k not in _DERIVED}
        opts = {}
        lean = math.degrees(load_scenario(system, "nominal")["x0"]["beta"])
        reading = 0.0
        dscale = 1.0
        consts: dict[str, float] = {}
        for name, v in values.items():
            f = by[name]
            if not f.applies(system):
                continue
            if f.kind == "param":
                pv[f.target] = v
            elif f.kind == "rule":
                opts[f.target] = v
            elif f.kind == "lean":
                lean = v
            elif f.kind == "scale":
                dscale = v
            elif f.target == "large_angle":
                reading = v
            else:
                consts[f.target] = v
        m, L = pv["m"], 2 * pv["l"]  # the bar of params.toml, pivot at one end
        pv["Ipxx"] = m * (L**2 + _BAR[0] ** 2) / 12
        pv["Ipyy"] = m * (L**2 + _BAR[1] ** 2) / 12
        pv["Ipzz"] = m * (_BAR[0] ** 2 + _BAR[1] ** 2) / 12
        P = load_params(system, pv)
        dist = dict(load_scenario(system, "disturbance")["c"])
        dkeys = ("d_tau",) if system == "rotary" else ("d_Fx", "d_Fy")
        dist_c = {k: dist[k] * dscale for k in dkeys}
        G = (
            rule_gain_tables(system, P, RuleOptions(disturbance=max(dist_c.values()), **opts))
            if gains
            else {}
        )
        lean_r = math.radians(lean)
        x_small = {"beta": lean_r} if system == "rotary" else {"alpha": lean_r / 2, "beta": lean_r}
        big = load_scenario(system, "large-angle")["x0"]
        if system == "spherical":
            big = {"alpha": big["alpha"] if reading < 0.5 else 0.0, "beta": big["beta"]}
        tabs = {}
        for c in CONTROLLERS if G else ():
            table = "smc" if c == "smc" else ("lqr" if c == "lqr" else "stsmc")
            tabs[c] = {table: G[table], "pd": G["pd"]}
        out[system] = {
            "params": pv,
            "gains": tabs,
            "x0": {"nominal": x_small, "disturbance": x_small, "large-angle": dict(big)},
            "constants": {
                "nominal": dict(consts),
                "disturbance": {**consts, **dist_c},
                "large-angle": dict(consts),
            },
        }
    return out


def _gain_cases(system: str, controller: str, tabs: Sequence[Mapping]) -> dict[str, list]:
    """The case arrays of the controller's gains over the samples of a task."""
    from pendgen.runtime.gains import gain_names
    from pendgen.sim.cases import _lqr_weights

    cases: dict[str, list] = {}
    if controller == "lqr":
        qn, rn = _lqr_weights(system)
        for j, w in enumerate(qn):
            cases[w] = [g["lqr"]["Q"][j] for g in tabs]
        for j, w in enumerate(rn):
            cases[w] = [g["lqr"]["R"][j] for g in tabs]
    table = "smc" if controller == "smc" else "stsmc"
    for g in gain_names(system, controller):
        if g == "Ts" or g.startswith("K_"):
            continue
        src = "pd" if g in tabs[0]["pd"] else table
        cases[g] = [t[src][g] for t in tabs]
    return cases


def run_key(system: str, scenario: str, controller: str, sensors: str, cases: Sequence[str]) -> str:
    """The ``runs`` key of one run of a ``samples.jsonl`` line (module docstring).

    ``cases`` are the table keys of :data:`CASES` the line holds: the sensor model becomes
    a fourth part only where the line runs the same system and scenario under both models.

    Examples
    --------
    >>> run_key("rotary", "nominal", "lqr", "encoders", ["table1", "table3"])
    'rotary/nominal/lqr/encoders'
    >>> run_key("rotary", "large-angle", "lqr", "ideal", ["table1", "large_angle_rotary"])
    'rotary/large-angle/lqr'
    """
    models = {sn for key, sy, sc, sn in CASES if key in cases and (sy, sc) == (system, scenario)}
    base = f"{system}/{scenario}/{controller}"
    return f"{base}/{sensors}" if len(models) > 1 else base


def claims_task(task: dict, seed: np.random.SeedSequence) -> dict:
    """One task of the study: every claim's runs for the samples of ``task``.

    ``task``: ``{"first": index of its first sample, "values": [factor values per sample],
    "duration": seconds or None (the scenarios'), "factors": the box (:func:`factor_dicts`;
    absent: ``factors.toml``), "cases": table keys of :data:`CASES` to run (absent: all)}``.
    Returns ``{"lines": [...]}``, one ``samples.jsonl`` line per sample, with the margins of
    the claims whose tables were run. Importable by Dask workers (module level).
    """
    del seed  # deterministic runs: the samples are drawn by the driver
    factors = factors_from_dicts(task["factors"]) if task.get("factors") else load_factors()
    case_keys = list(task.get("cases") or [c[0] for c in CASES])
    unknown = [k for k in case_keys if k not in {c[0] for c in CASES}]
    if unknown:
        raise InputError(f"unknown case {unknown[0]!r}; known: {', '.join(c[0] for c in CASES)}")
    setups = [sample_setup(v, factors) for v in task["values"]]
    n = len(setups)
    lines = [
        {
            "index": task["first"] + i,
            "factors": task["values"][i],
            "params": {s: setups[i][s]["params"] for s in setups[i]},
            "gains": {s: setups[i][s]["gains"] for s in setups[i]},
            "runs": {},
        }
        for i in range(n)
    ]
    tables: list[dict] = [{} for _ in range(n)]
    threads = study_threads()
    for key, system, scenario, sensors in CASES:
        if key not in case_keys:
            continue
        sc = load_scenario(system, scenario)
        duration = float(task["duration"] or sc["duration"])
        lay = layout(system)
        x0s = [s[system]["x0"][scenario] for s in setups]
        consts = [s[system]["constants"][scenario] for s in setups]
        for i in range(n):
            tables[i].setdefault(key, {"system": system, "rows": {}})
        for c in CONTROLLERS:
            cases: dict[str, list] = {}
            for k in setups[0][system]["params"]:
                cases[k] = [s[system]["params"][k] for s in setups]
            for q in lay.pendulum:
                cases[q] = [x.get(q, 0.0) for x in x0s]
            for k in consts[0]:
                cases[k] = [cc[k] for cc in consts]
            cases.update(_gain_cases(system, c, [s[system]["gains"][c] for s in setups]))
            b = simulate_many(
                system, c, {k: np.asarray(v, dtype=float) for k, v in cases.items()},
                scenario=scenario, duration=duration, sensors=sensors, threads=threads,
                x0={q: 0.0 for q in lay.pendulum},
            )  # fmt: skip
            for i in range(n):
                ss = {
                    q: None if np.isnan(v[i]).any() else [float(v[i, 0]), float(v[i, 1])]
                    for q, v in b.metrics["steady_state_range"].items()
                }
                fell = bool(b.fell[i])
                row = {
                    "fell": fell,
                    "t_fell": float(b.t_fall[i]) if fell else None,
                    "max_deviation": {
                        q: float(v[i]) for q, v in b.metrics["max_deviation"].items()
                    },
                    "steady_state_range": ss,
                    "duration": duration,
                }
                row["recovered"] = (not fell) and all(
                    (w := ss[q]) is not None and max(abs(w[0]), abs(w[1])) <= RECOVERY_BAND
                    for q in lay.pendulum
                )
                tables[i][key]["rows"][c] = row
                lines[i]["runs"][run_key(system, scenario, c, sensors, case_keys)] = {
                    "scenario": scenario,
                    "x0": {q: float(x0s[i].get(q, 0.0)) for q in lay.pendulum},
                    "sensors": {"model": sensors, **consts[i]},
                    "duration": duration,
                    "fell": fell,
                    "recovered": row["recovered"],
                    "t_fell": row["t_fell"],
                    "max_abs": {q: float(v[i]) for q, v in b.metrics["max_abs"].items()},
                    "steady_state_range": ss,
                    "control_effort": float(b.metrics["control_effort"][i]),
                }
    fall = float(load_scenario("rotary", "nominal")["c"]["fall_limit"])
    for i in range(n):
        starts = {
            t: setups[i][sy]["x0"]["nominal"]
            for t, sy in (("table1", "rotary"), ("table2", "spherical"))
            if t in case_keys
        }
        ms = claim_margins(tables[i], fall_limit=fall, band=RECOVERY_BAND, starts=starts)
        lines[i]["claims"] = {str(m.id): m.verdict for m in ms}
        lines[i]["margins"] = {str(m.id): m.margin for m in ms}
        lines[i]["overshoot"] = {
            str(m.id): m.overshoot["margin"] for m in ms if m.overshoot is not None
        }
    return {"lines": lines}


# -- sampling and analysis ----------------------------------------------------------------------
def _problem(factors: Sequence[Factor]) -> dict:
    return {
        "num_vars": len(factors),
        "names": [f.name for f in factors],
        "bounds": [[0.0, 1.0]] * len(factors),
    }


def _sample(factors, method: str, samples: int, seed: int) -> np.ndarray:
    """Unit-cube samples of the chosen method.

    Morris ``samples`` trajectories of k + 1 points, or Sobol ``samples`` base points (a power of
    two) x (k + 2).
    """
    problem = _problem(factors)
    if method == "morris":
        from SALib.sample import morris

        return morris.sample(problem, samples, num_levels=MORRIS_LEVELS, seed=seed)
    from SALib.sample import sobol

    return sobol.sample(problem, samples, calc_second_order=False, seed=seed)


def _morris(factors, X: np.ndarray, Y: np.ndarray) -> dict[str, float]:
    """Morris ``mu*`` of ``Y`` per factor (a constant margin: all 0)."""
    if np.ptp(Y) == 0:
        return {f.name: 0.0 for f in factors}
    from SALib.analyze import morris

    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        # one trajectory gives one elementary effect per factor: SALib's sigma (ddof=1)
        # is then undefined and NumPy warns; only mu_star is used
        warnings.filterwarnings("ignore", "Degrees of freedom", RuntimeWarning)
        r = morris.analyze(_problem(factors), X, Y, num_levels=MORRIS_LEVELS)
    return {
        f.name: float(v) if np.isfinite(v) else 0.0
        for f, v in zip(factors, r["mu_star"], strict=True)
    }


def _sobol(factors, Y: np.ndarray, seed: int = 0) -> dict[str, dict[str, float]]:
    """Sobol' first-order and total indices with SALib's bootstrap 95 % half-widths.

    ``{"S1", "S1_conf", "ST", "ST_conf"}``, each factor -> number (a constant margin: all 0).
    """
    names = [f.name for f in factors]
    if np.ptp(Y) == 0:
        return {k: dict.fromkeys(names, 0.0) for k in ("S1", "S1_conf", "ST", "ST_conf")}
    from SALib.analyze import sobol

    with np.errstate(invalid="ignore", divide="ignore"):
        r = sobol.analyze(_problem(factors), Y, calc_second_order=False, num_resamples=200,
                          conf_level=0.95, seed=seed)  # fmt: skip
    return {
        k: {n: (float(v) if np.isfinite(v) else 0.0) for n, v in zip(names, r[k], strict=True)}
        for k in ("S1", "S1_conf", "ST", "ST_conf")
    }


def _deciding(indices: Mapping[str, float], share: float = 0.1) -> list[str]:
    """Factors with an index at least ``share`` of the largest, ranked."""
    top = max(indices.values(), default=0.0)
    if top <= 0:
        return []
    return [k for k, v in sorted(indices.items(), key=lambda kv: -kv[1]) if v >= share * top]


def _warm_bounds() -> None:
    """Start deriving the claim 4/8 bounds (seconds of SymPy, once per machine) in a thread.

    It runs while the study waits: on another process's derivation or compile (the quick
    fit beside it derives the gain rule's expressions meanwhile), or in the C of the runs.
    :func:`_analyze` then finds the result, or waits for it (a lock per stored entry); an
    error is raised there, by its own call.
    """
    ctx = contextvars.copy_context()  # the active project is a context variable

    def derive() -> None:
        with contextlib.suppress(Exception):
            ctx.run(bound_expressions)

    threading.Thread(target=derive, name="pendgen-bounds", daemon=True).start()


def default_feasibility() -> dict[str, dict]:
    """Claims 4 and 8's bounds under the documented parameters."""
    beta0 = load_scenario("rotary", "large-angle")["x0"]["beta"]
    b4 = yaw_torque_bound(load_params("rotary"), beta0)
    x = load_scenario("spherical", "large-angle")["x0"]
    b8 = planar_force_bound(load_params("spherical"), x["alpha"], x["beta"])
    return {"4": b4.as_dict(), "8": b8.as_dict()}


def _sample_feasibility(line: Mapping) -> dict[str, bool]:
    pr = load_params("rotary", line["params"]["rotary"])
    b4 = yaw_torque_bound(pr, line["runs"]["rotary/large-angle/stsmc"]["x0"]["beta"])
    ps = load_params("spherical", line["params"]["spherical"])
    x = line["runs"]["spherical/large-angle/stsmc"]["x0"]
    b8 = planar_force_bound(ps, x["alpha"], x["beta"])
    return {"4": b4.feasible, "8": b8.feasible}


@dataclass(frozen=True)
class ClaimsStudy:
    """What :func:`run_claims_study` returns.

    Attributes
    ----------
    study : dict
        The content of ``study.json``.
    lines : list of dict
        The lines of ``samples.jsonl``.
    files : list of Path
    wall_time : float
    computed, reused : int
        Tasks computed in this call, and loaded from the store (``resume``).
    """

    study: dict
    lines: list
    files: list
    wall_time: float
    computed: int = 0
    reused: int = 0


def run_claims_study(
    *,
    out: str | Path,
    method: str = "morris",
    samples: int = 10,
    seed: int = 2024,
    duration: float | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    quiet: bool = False,
    plots: bool = True,
    factors: Sequence[Factor] | None = None,
    target_width: float | None = None,
    max_samples: int = 1024,
) -> ClaimsStudy:
    """Sample the factor space, run every claim per sample, write the study into ``out``.

    Parameters
    ----------
    out : path-like
        Output folder (created).
    method : {"morris", "sobol"}
    samples : int
        Morris: trajectories (``samples x (k + 1)`` points); Sobol: base samples, a power
        of two (``samples x (k + 2)`` points).
    seed : int
        Seed of the sampling.
    duration : float, optional
        Seconds per run; None: the scenarios' (10 s), as ``pendgen.simulate`` defaults to.
    scheduler, resume, quiet :
        As for :func:`pendgen.sim.study.run_study`.
    plots : bool
        Write ``sensitivity.png`` and ``hold_maps.png``.
    factors : sequence of Factor, optional
        The factor box (default: all of ``factors.toml``; a file: :func:`load_factors`).
    target_width : float, optional
        Sobol only: double the base samples (the points of the smaller study are the first
        ones of the larger, so they are reused) until the 95 % bootstrap interval of every
        claim's top factor (largest ``ST``) is narrower than this, or ``max_samples`` is
        reached; ``study.json`` says which (``convergence``).
    max_samples : int
        Largest base sample of ``target_width`` (a power of two).
    """
    if target_width is not None and (method != "sobol" or not target_width > 0):
        raise InputError("a target interval width needs --method sobol and a width > 0")
    if method not in METHODS:
        raise InputError(f"--method {method!r}: choose one of {', '.join(METHODS)}")
    if not isinstance(samples, int) or samples < 1:
        raise InputError(f"--samples {samples!r} must be a positive integer")
    if method == "sobol" and samples & (samples - 1):
        raise InputError(f"--samples {samples} must be a power of two for Sobol' sampling")
    if duration is not None and not (math.isfinite(duration) and duration > 5.0):
        raise InputError(f"duration = {duration!r} must exceed the 5 s steady-state start")
    t0 = time.perf_counter()
    fs = list(factors) if factors is not None else load_factors()
    out = prepare_folder(out)
    _warm_bounds()
    rounds: list[dict] = []
    while True:
        U, lines, res = _run_samples(fs, method, samples, seed, duration, out, scheduler,
                                     resume or bool(rounds), quiet)  # fmt: skip
        study = _analyze(fs, method, samples, U, lines)
        widths = {k: c["top_interval_width"] for k, c in study["claims"].items()
                  if "top_interval_width" in c}  # fmt: skip
        rounds.append({"base_samples": samples, "points": len(lines),
                       "computed_points": min(res.computed * SAMPLES_PER_TASK, len(lines)),
                       "seconds": time.perf_counter() - t0,
                       "widest": max(widths.values(), default=0.0), "widths": widths})  # fmt: skip
        if target_width is None or rounds[-1]["widest"] < target_width or samples >= max_samples:
            break
        samples *= 2
    if target_width is not None:
        study["convergence"] = {
            "target_width": target_width,
            "reached": rounds[-1]["widest"] < target_width,
            "rounds": rounds,
            "where": res.scheduler,
            "unreached": _projection(rounds, target_width, len(fs)),
        }
    files = [write_json(out / "study.json", study)]
    text = "".join(json.dumps(json_safe(ln), allow_nan=False) + "\n" for ln in lines)
    files.append(atomic_write(out / "samples.jsonl", text))
    if plots:
        from pendgen.report.figures_study import hold_map_figure, sensitivity_figure

        files.append(sensitivity_figure(study, out / "sensitivity.png"))
        files.append(hold_map_figure(study, fs, U, lines, out / "hold_maps.png"))
    return ClaimsStudy(
        study=study, lines=lines, files=files, wall_time=time.perf_counter() - t0,
        computed=res.computed, reused=res.reused,
    )  # fmt: skip


def _projection(rounds: Sequence[Mapping], target: float, k: int) -> dict[str, dict]:
    """For each claim whose top-factor interval is still wider than ``target``: what it needs.

    A bootstrap interval narrows as ``N ** -0.5`` with the base sample ``N`` (the central
    limit rate), so the last round's width ``w`` projects to ``N * (w / target) ** 2``,
    rounded up to a power of two (Sobol' base samples); its points are ``N (k + 2)``, and
    ``hours_here`` is the time the points beyond those already held would take at the rate
    this study computed its own (the store keeps them: ``--resume`` with a larger
    ``--max-samples`` computes only those; None when every task was reused).
    ``observed_rate`` is the exponent the rounds themselves show,
    ``ln(w_first / w_last) / ln(N_last / N_first)`` (None with one round). Near 0.5 the
    projection is the rounds' own trend. Well above it (a margin whose variance sits in rare
    points, still being found as ``N`` grows) the early widths were inflated, and the
    projection from the last width at ``N ** -0.5`` is the cautious one; well below it, the
    projection is optimistic.
    """
    last, first = rounds[-1], rounds[0]
    computed = sum(r["computed_points"] for r in rounds)
    spent = last["seconds"]
    out = {}
    for cid, w in last["widths"].items():
        if w < target:
            continue
        need = 2 ** math.ceil(math.log2(last["base_samples"] * (w / target) ** 2))
        rate = None
        w0 = first["widths"].get(cid, 0.0)
        if len(rounds) > 1 and w > 0 and w0 > 0:
            rate = math.log(w0 / w) / math.log(last["base_samples"] / first["base_samples"])
        out[cid] = {
            "width": w,
            "base_samples_needed": need,
            "points_needed": need * (k + 2),
            "hours_here": (need * (k + 2) - last["points"]) * spent / computed / 3600
            if computed
            else None,
            "observed_rate": rate,
        }
    return out


def _tail_share(m: np.ndarray, top: float = 1e-3) -> float:
    """Share of the variance of ``m`` in its largest ``top`` fraction of squared deviations.

    About 0.012 for a normal sample at the default 0.1 %; near 1 when a few rare points (a
    claim that holds, or a run that survives, in a small corner of the box) carry the
    variance, and with it the Sobol' estimates and their intervals.
    """
    d = np.sort((m - m.mean()) ** 2)[::-1]
    total = float(d.sum())
    return float(d[: max(1, int(top * len(d)))].sum() / total) if total > 0 else 0.0


def _run_samples(fs, method, samples, seed, duration, out, scheduler, resume, quiet):
    """The sample points and their lines (one :func:`run_study` of ``claims_task`` tasks)."""
    box = factor_dicts(fs)
    U = _sample(fs, method, samples, seed)
    values = [{f.name: f.value(float(u)) for f, u in zip(fs, row, strict=True)} for row in U]
    tasks: list[dict] = [
        {
            "first": a,
            "values": values[a : a + SAMPLES_PER_TASK],
            "duration": duration,
            "factors": box,
        }
        for a in range(0, len(values), SAMPLES_PER_TASK)
    ]
    sizes = [len(t["values"]) * len(CASES) * len(CONTROLLERS) for t in tasks]
    res = run_study(
        claims_task, tasks, out=out / "runs", seed=seed, scheduler=scheduler, resume=resume,
        quiet=quiet, label="study claims", sizes=sizes,
    )  # fmt: skip
    lines = [ln for r in res.results for ln in r["lines"]]
    return U, lines, res


def _analyze(fs, method, samples, U, lines) -> dict:
    feas_default = default_feasibility()
    feas_samples = [_sample_feasibility(ln) for ln in lines]
    claims = {}
    for cid, text, _needs, _fn in CLAIMS:
        k = str(cid)
        m = np.array([ln["margins"][k] for ln in lines], dtype=float)
        v = [ln["claims"][k] for ln in lines]
        sob = _sobol(fs, m) if method == "sobol" else None
        idx = _morris(fs, U, m) if sob is None else sob["ST"]
        entry = {
            "statement": text,
            "hold_fraction": float(np.mean([x is True for x in v])),
            "tie_fraction": float(np.mean([x == "tie" for x in v])),
            "margin": {
                "min": float(m.min()),
                "median": float(np.median(m)),
                "max": float(m.max()),
            },
            "indices": idx,
            "deciding_factors": _deciding(idx),
            "feasibility": None,
        }
        if sob is not None:
            top = max(sob["ST"], key=lambda n: sob["ST"][n])
            # SALib's *_conf is the half-width of the interval
            entry |= {"sobol": sob, "top_factor": top,
                      "top_interval_width": 2 * sob["ST_conf"][top],
                      "margin_tail_share": _tail_share(m)}  # fmt: skip
        if k in feas_default:
            entry["feasibility"] = feas_default[k] | {
                "feasible_fraction": float(np.mean([f[k] for f in feas_samples]))
            }
        if cid in (2, 6):
            o = np.array([ln["overshoot"][k] for ln in lines], dtype=float)
            entry["overshoot"] = {
                "hold_fraction": float(np.mean(o > TIE_RTOL)),
                "margin": {"min": float(o.min()), "median": float(np.median(o)),
                           "max": float(o.max())},
            }  # fmt: skip
        claims[k] = entry
    return {
        "factors": factors_json(fs),
        "method": method,
        "samples": int(len(lines)),
        "trajectories_or_base": int(samples),
        "index": "Morris mu* of the margin" if method == "morris" else "Sobol total index ST",
        "tolerance": TIE_RTOL,
        "claims": claims,
    }
