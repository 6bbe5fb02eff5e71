"""Robustness: Monte Carlo over the plant parameters, the controllers keeping the nominal model.

Each run draws the *true* plant parameters independently and uniformly within
``±spread`` (default 20 %) of their nominal values -- masses ``M, m``, lengths ``l, Rc, Lc,
Rw``, inertias ``Iczz, Ipxx, Ipyy, Ipzz`` and motor constants ``Kt, Ra`` (gravity, the gear
ratio and the supply voltage stay nominal) -- while the controller is built from the nominal
parameters (``nominal_params`` of :func:`pendgen.simulate_many`). The same seeded
sample is used for every controller (common random numbers), so the comparison between
controllers is paired.

Physical validity: every drawn value is positive (the spread is below 100 %). The three
pendulum inertias are not drawn independently -- that would break the triangle inequality
of principal inertias for the slender bar of ``params.toml`` almost every time (its ``Ipzz``
is 0.3 % of the transverse inertias). Instead the *second moments of the mass distribution*
about the principal axes, ``Sx = (Ipyy + Ipzz - Ipxx) / 2`` and its permutations (all
``>= 0`` for a real body), are each scaled by an independent factor in ``1 ± spread`` and
the inertias rebuilt (``Ipxx = Sy + Sz``, ...): every drawn set is a physically realisable
body, and for the bar the two transverse inertias move together, as they do for any slender
rod whose length is uncertain.

A run *balances* when the pendulum has not fallen (``|angle| > fall_limit``) within the
horizon (default 5 s) from the ``nominal`` scenario's start (rotary: beta = 2 deg;
spherical: alpha = 1 deg, beta = 2 deg), ideal sensors, no disturbance.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from pendgen.core.errors import InputError
from pendgen.core.gains import load_gains
from pendgen.core.params import Parameters, load_params
from pendgen.core.registry import check_names
from pendgen.core.scenarios import load_scenario
from pendgen.runtime.layout import layout
from pendgen.sim.batch import simulate_many
from pendgen.sim.study import run_study, split_runs, study_threads

__all__ = [
    "PERTURBED",
    "perturb_parameters",
    "wilson_interval",
    "monte_carlo",
    "monte_carlo_task",
    "summarize",
]

PERTURBED = ("M", "m", "l", "Rc", "Lc", "Rw", "Iczz", "Ipxx", "Ipyy", "Ipzz", "Kt", "Ra")


def perturb_parameters(
    system: str,
    n: int,
    *,
    spread: float = 0.2,
    seed: int = 0,
    nominal: Parameters | None = None,
    keys: Sequence[str] = PERTURBED,
) -> tuple[np.ndarray, dict]:
    """Draw ``n`` physically valid parameter vectors around the nominal ones.

    Parameters
    ----------
    system : {"rotary", "spherical"}
    n : int
        Number of sets (>= 1).
    spread : float
        Relative half-width of the uniform distribution, ``0 <= spread < 1``.
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    nominal : Parameters, optional
        The centre (default parameters when omitted).
    keys : sequence of str
        Which parameters to perturb (those the system does not have are skipped).

    Returns
    -------
    p : ndarray, shape (n, len(layout(system).p))
        In the order of :attr:`pendgen.core.loop.LoopLayout.p`.
    info : dict
        ``perturbed`` (names), ``spread``, ``seed``, ``inertias`` (how they were drawn),
        ``n``.

    Raises
    ------
    InputError
        Unknown system, ``n < 1``, or a spread outside ``[0, 1)``.
    """
    check_names(system)
    if not isinstance(n, int | np.integer) or n < 1:
        raise InputError(f"Monte Carlo runs = {n!r} must be a positive integer")
    if not (0 <= spread < 1):
        raise InputError(f"spread = {spread!r} must be in [0, 1)")
    P = nominal if nominal is not None else load_params(system)
    names = layout(system).p
    base = np.array(P.vector(names), dtype=float)
    rng = np.random.default_rng(seed)
    cols = [i for i, k in enumerate(names) if k in keys]
    p = np.tile(base, (n, 1))
    p[:, cols] *= rng.uniform(1 - spread, 1 + spread, size=(n, len(cols)))
    ii = [names.index(k) for k in ("Ipxx", "Ipyy", "Ipzz")]
    if any(k in keys for k in ("Ipxx", "Ipyy", "Ipzz")):
        # Replace the independent draw on the inertias by one on the second moments.
        S = _second_moments(base[ii])
        p[:, ii] = _inertias(S[None, :] * rng.uniform(1 - spread, 1 + spread, size=(n, 3)))
    assert np.all(p > 0)
    return p, {
        "perturbed": [names[i] for i in cols],
        "spread": spread,
        "seed": seed,
        "inertias": "second moments Sx, Sy, Sz of the mass distribution scaled, inertias "
        "rebuilt (Ipxx = Sy + Sz, ...)",
        "n": n,
    }


def _second_moments(I: np.ndarray) -> np.ndarray:
    """``[Sx, Sy, Sz]`` (kg m^2) of principal inertias ``I = [Ixx, Iyy, Izz]``."""
    Ixx, Iyy, Izz = I
    S = 0.5 * np.array([Iyy + Izz - Ixx, Ixx + Izz - Iyy, Ixx + Iyy - Izz])
    if np.any(S < 0):
        raise InputError(f"inertias {list(I)} break the triangle inequality")
    return S


def _inertias(S: np.ndarray) -> np.ndarray:
    """Principal inertias from second moments, row-wise: ``[Sy + Sz, Sx + Sz, Sx + Sy]``."""
    Sx, Sy, Sz = S[..., 0], S[..., 1], S[..., 2]
    return np.stack([Sy + Sz, Sx + Sz, Sx + Sy], axis=-1)


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial fraction ``k / n`` (95 % for ``z = 1.96``)."""
    if n == 0:
        return (0.0, 1.0)
    ph = k / n
    den = 1 + z * z / n
    centre = (ph + z * z / (2 * n)) / den
    half = z * math.sqrt(ph * (1 - ph) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def monte_carlo(
    system: str,
    controllers: Sequence[str] = ("stsmc", "smc", "lqr"),
    *,
    n: int = 1024,
    spread: float = 0.2,
    seed: int = 0,
    duration: float = 5.0,
    scenario: str = "nominal",
    params: str | Path | Mapping | Parameters | None = None,
    gains: str | Path | Mapping | None = None,
    scheduler: str | None = None,
    out: str | Path | None = None,
    resume: bool = False,
    quiet: bool = True,
) -> dict:
    """Monte Carlo over plant parameters for each controller (batched compiled runs).

    The sample is drawn here (so it depends on ``seed`` only) and run as a study of
    :func:`pendgen.sim.study.run_study`: tasks of at most
    :data:`~pendgen.sim.study.TASK_RUNS` runs of one controller.

    Parameters
    ----------
    system : str
    controllers : sequence of str
    n : int
        Runs per controller (the same parameter sets for each).
    spread, seed :
        See :func:`perturb_parameters`.
    duration : float
        Horizon [s] (whole seconds are simulated).
    scenario : str
        Initial state and disturbance settings.
    params, gains : optional
        The nominal parameters (what the controller believes, and the centre of the
        sample) and gain overrides.
    scheduler : str, optional
        ``sync``, ``local``, ``tcp://HOST:PORT`` (see :func:`pendgen.sim.study.resolve_scheduler`).
    out : path-like, optional
        The study folder (task files); default: a temporary folder, removed afterwards.
    resume : bool
        Keep the valid task files already in ``out``.
    quiet : bool
        No progress output.

    Returns
    -------
    dict
        ``{"system", "n", "spread", "seed", "duration", "inertias", "perturbed",
        "controllers": {c: {"balanced": bool array, "max_abs": {signal: array [rad or m]},
        "wall_time"}}}``; ``wall_time`` is the study's wall time shared out by runs (the
        controllers' tasks run interleaved).
    """
    check_names(system, controllers)
    if not (duration > 0 and math.isfinite(duration)):
        raise InputError(f"Monte Carlo duration = {duration!r} must be a positive number")
    Pn = params if isinstance(params, Parameters) else load_params(system, params)
    G = load_gains(system, gains)
    p, info = perturb_parameters(system, n, spread=spread, seed=seed, nominal=Pn)
    sc = load_scenario(system, scenario)
    lay = layout(system)
    drawn = {k: p[:, lay.p.index(k)] for k in info["perturbed"]}
    res = {
        "system": system,
        "scenario": scenario,
        "duration": duration,
        "initial": sc["x0"],
        **info,
        "controllers": {},
    }
    common = {
        "system": system,
        "scenario": scenario,
        "duration": duration,
        "params": {k: Pn[k] for k in check_names(system).param_keys},
        "gains": G,
    }
    parts = split_runs(n)
    tasks = [
        common | {"controller": c, "drawn": {k: v[part].tolist() for k, v in drawn.items()}}
        for c in controllers
        for part in parts
    ]
    st = run_study(
        monte_carlo_task,
        tasks,
        out=out,
        seed=seed,
        scheduler=scheduler,
        resume=resume,
        quiet=quiet,
        label=f"Monte Carlo {system}",
        sizes=[len(part) for _ in controllers for part in parts],
    )
    for k, c in enumerate(controllers):
        mine = st.results[k * len(parts) : (k + 1) * len(parts)]
        res["controllers"][c] = {
            "balanced": np.array([b for r in mine for b in r["balanced"]], dtype=bool),
            "max_abs": {
                q: np.array([v for r in mine for v in r["max_abs"][q]], dtype=float)
                for q in lay.tracked
            },
            "wall_time": st.wall_time / len(controllers),
        }
    return res


def monte_carlo_task(task: dict, _seed: np.random.SeedSequence) -> dict:
    """One task of :func:`monte_carlo` (run by :func:`pendgen.sim.study.run_study`).

    The task's drawn plants under one controller (the sample is in the task: the seed is unused).
    """
    system = task["system"]
    Pn = load_params(system, task["params"])
    b = simulate_many(
        system,
        task["controller"],
        task["drawn"],
        scenario=task["scenario"],
        duration=task["duration"],
        params=Pn,
        nominal_params=Pn,
        gains=task["gains"],
        threads=study_threads(),
    )
    return {
        "balanced": (~b.fell).tolist(),
        "max_abs": {q: b.metrics["max_abs"][q].tolist() for q in layout(system).tracked},
    }


def _pct(a: np.ndarray, q: float) -> float | None:
    return float(np.percentile(a, q)) if a.size else None


def summarize(mc: dict) -> dict:
    """Per controller: the fraction balanced and the distribution of the deviation.

    The fraction balanced with its 95 % Wilson interval and the distribution (median, 95th
    percentile, max) of the maximum |deviation| over the balancing runs.

    Returns
    -------
    dict
        ``{controller: {"balanced": k, "n": n, "fraction": f, "ci95": [lo, hi],
        "max_abs": {signal: {"median", "p95", "max"}}}}`` in rad / m.
    """
    res = {}
    for c, r in mc["controllers"].items():
        ok = r["balanced"]
        k, n = int(ok.sum()), int(ok.size)
        res[c] = {
            "balanced": k,
            "n": n,
            "fraction": k / n,
            "ci95": list(wilson_interval(k, n)),
            "max_abs": {
                q: {
                    "median": _pct(v[ok], 50),
                    "p95": _pct(v[ok], 95),
                    "max": float(v[ok].max()) if k else None,
                }
                for q, v in r["max_abs"].items()
            },
        }
    return res
