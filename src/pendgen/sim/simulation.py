"""Closed-loop simulation: scenarios, runs, batches and their metrics.

:func:`simulate` runs one closed loop (the compiled chunk function of
:mod:`pendgen.build.closed_loop`, loaded through :func:`pendgen.load` when the generated code is
present) and returns a :class:`SimulationResult`; :func:`simulate_batch` runs many initial
states or parameter sets through the threaded batch function and returns their metrics.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from pendgen.core.errors import InputError
from pendgen.core.gains import load_gains
from pendgen.core.loop import BATCH, CHUNK, SCENARIO_ENTRIES
from pendgen.core.params import Parameters, load_params
from pendgen.core.registry import SCENARIOS, SENSORS, check_choice, check_names, function_name
from pendgen.core.scenarios import load_scenario
from pendgen.runtime.gains import gain_vector
from pendgen.runtime.layout import layout
from pendgen.runtime.loader import load

__all__ = [
    "SimulationResult",
    "simulate",
    "simulate_batch",
    "initial_state",
    "SIGNAL_UNITS",
]

SIGNAL_UNITS = {
    "t": "s",
    "x": "m",
    "y": "m",
    "phi": "rad",
    "alpha": "rad",
    "beta": "rad",
    "x_dot": "m/s",
    "y_dot": "m/s",
    "phi_dot": "rad/s",
    "alpha_dot": "rad/s",
    "beta_dot": "rad/s",
    "Fx": "N",
    "Fy": "N",
    "tau": "N m",
    "u1": "V",
    "u2": "V",
    "u3": "V",
    "s0": "rad/s",
    "s1": "rad/s",
    "fell": "1",
}


def initial_state(system: str, x0: Mapping[str, float], c: Mapping[str, float]) -> np.ndarray:
    """The loop's accumulated vector ``S`` at t = 0 for plant initial values ``x0``."""
    lay = layout(system)
    unknown = [k for k in x0 if k not in lay.plant_states]
    if unknown:
        raise InputError(
            f"unknown initial state {', '.join(unknown)}; the {system} plant's "
            f"states are {', '.join(lay.plant_states)}"
        )
    S = dict.fromkeys(lay.S, 0.0)
    for k, v in x0.items():
        if not isinstance(v, int | float) or not math.isfinite(v):
            raise InputError(f"initial value {k} = {v!r} is not a finite number")
        S[k] = float(v)
    res = 2 * math.pi / c["pend_counts"]
    for q in lay.pendulum:  # the encoders start at the true angle (zeroed at rest upright)
        S[f"{q}_prev"] = res * math.floor(S[q] / res + 0.5)
    S["x_hat"], S["y_hat"], S["phi_hat"] = S["x"], S["y"], S["phi"]
    S["t_fell"] = -1.0
    for q in lay.tracked:
        S[f"maxabs_{q}"] = abs(S[q])
        S[f"ssmin_{q}"] = math.inf
        S[f"ssmax_{q}"] = -math.inf
    return np.array([S[n] for n in lay.S], dtype=float)


@dataclass
class SimulationResult:
    """One closed-loop run.

    Attributes
    ----------
    t : ndarray
        Sample times [s].
    signals : dict
        Signal name -> array (units in :data:`SIGNAL_UNITS`; ``meas_*`` are measurements).
    metrics : dict
        The numbers written to ``metrics.json``.
    fell : bool
    """

    system: str
    controller: str
    scenario: str
    sensors: str
    t: np.ndarray
    signals: dict
    metrics: dict
    fell: bool
    params: Parameters | None = None
    gains: dict = field(default_factory=dict)
    wall_time: float = 0.0


def _resolve(system, controller, params, gains, nominal_params):
    check_names(system, [controller])
    P = params if isinstance(params, Parameters) else load_params(system, params)
    Pn = (
        nominal_params
        if isinstance(nominal_params, Parameters)
        else load_params(system, nominal_params)
        if nominal_params is not None
        else P
    )
    G = gains if _is_validated_gains(gains) else load_gains(system, gains)
    return P, Pn, G


def _is_validated_gains(g) -> bool:
    return isinstance(g, Mapping) and "design" in g and "pd" in g and "stsmc" in g


def _functions(system: str, controller: str, kind: str) -> ca.Function:
    """The compiled loop function from ``generated/`` (kind: chunk, run or batch)."""
    return load(function_name(system, controller, kind))


def _pvec(system: str, P: Parameters) -> np.ndarray:
    return np.array(P.vector(layout(system).p), dtype=float)


def _metrics_from_S(system: str, S: np.ndarray) -> dict:
    lay = layout(system)
    get = {n: float(S[i]) for i, n in enumerate(lay.S)}
    ss = {}
    for q in lay.tracked:
        lo, hi = get[f"ssmin_{q}"], get[f"ssmax_{q}"]
        ss[q] = [lo, hi] if math.isfinite(lo) and math.isfinite(hi) else None
    fell = get["fell"] > 0.5
    return {
        "fell": fell,
        "t_fell": get["t_fell"] if fell else None,
        "max_abs": {q: get[f"maxabs_{q}"] for q in lay.tracked},
        "steady_state_range": ss,
        "control_effort": get["effort"],
        "chattering": {n: get[f"tv_{n}"] for n in ("Fx", "Fy", "tau")},
    }


def simulate(
    system: str,
    controller: str,
    scenario: str = "nominal",
    duration: float | None = None,
    x0: Mapping[str, float] | None = None,
    params: str | Path | Mapping | Parameters | None = None,
    gains: str | Path | Mapping | None = None,
    sensors: str = "ideal",
    nominal_params: str | Path | Mapping | Parameters | None = None,
    progress: bool = False,
    function: ca.Function | None = None,
) -> SimulationResult:
    """Run one closed loop.

    Parameters
    ----------
    system : {"rotary", "spherical"}
    controller : {"stsmc", "smc", "lqr", "stsmc-printed"}
    scenario : {"nominal", "disturbance", "large-angle"}
    duration : float, optional
        Seconds (rounded up to whole 1 s chunks); the scenario's (10 s) by default.
    x0 : dict, optional
        Initial plant values by name (e.g. ``{"beta": 0.05}``), the rest zero; the
        scenario's by default.
    params : path, dict or Parameters, optional
        The *true* plant parameters (path, or overrides on the defaults).
    gains : path or dict, optional
        Gain file, or nested overrides on the default gains.
    sensors : {"ideal", "encoders"}
    nominal_params : optional
        The parameters the controller believes; the true ones by default.
    progress : bool
        Print a progress bar on stderr for runs longer than a second.
    function : casadi.Function, optional
        A chunk function to use instead of the compiled one (tests compare the two).

    Returns
    -------
    SimulationResult

    Examples
    --------
    >>> r = simulate("rotary", "lqr", duration=1.0)   # doctest: +SKIP
    >>> r.fell
    False
    """
    check_choice("scenario", scenario, SCENARIOS)
    check_choice("sensors", sensors, SENSORS)
    P, Pn, G = _resolve(system, controller, params, gains, nominal_params)
    sc = load_scenario(system, scenario)
    c = dict(sc["c"])
    c["sensors"] = 1.0 if sensors == "encoders" else 0.0
    dur = sc["duration"] if duration is None else float(duration)
    if not (dur > 0 and math.isfinite(dur)):
        raise InputError(f"duration = {duration!r} must be a positive number of seconds")
    S = initial_state(system, sc["x0"] if x0 is None else x0, c)
    lay = layout(system)
    fun = function if function is not None else _functions(system, controller, "chunk")
    gvec = gain_vector(system, controller, G, Pn, Ts=c["Ts"])
    cvec = np.array([c[k] for k in SCENARIO_ENTRIES], dtype=float)
    p, pn = _pvec(system, P), _pvec(system, Pn)
    chunk_s = CHUNK * c["Ts"]
    n_chunks = max(1, math.ceil(dur / chunk_s - 1e-9))
    Ys = []
    t0 = time.perf_counter()
    show = progress and n_chunks > 1
    for i in range(n_chunks):
        S_end, Y = fun(S, p, pn, gvec, cvec)
        S = np.array(S_end).ravel()
        Ys.append(np.array(Y))
        if show:
            done = (i + 1) / n_chunks
            bar = "#" * int(30 * done)
            sys.stderr.write(f"\r{system}/{controller} [{bar:<30}] {100 * done:3.0f}%")
            sys.stderr.flush()
        if S[lay.s_index("fell")] > 0.5:
            break
    if show:
        sys.stderr.write("\n")
    wall = time.perf_counter() - t0
    Y = np.hstack(Ys)
    fell_row = lay.Y.index("fell")
    keep = Y.shape[1]
    if S[lay.s_index("fell")] > 0.5:
        # Keep the samples up to and including the one at which the fall was detected.
        keep = int(np.argmax(Y[fell_row] > 0.5)) + 1
    Y = Y[:, :keep]
    t = np.concatenate([[0.0], Y[0]])
    x_init = _initial_plant_values(system, sc["x0"] if x0 is None else x0)
    signals = {}
    for i, n in enumerate(lay.Y):
        if n == "t":
            continue
        row = Y[i]
        first = x_init.get(n, row[0] if n not in ("fell",) else 0.0)
        signals[n] = np.concatenate([[first], row])
    metrics = _metrics_from_S(system, S)
    metrics.update(_trajectory_metrics(system, t, signals, c))
    return SimulationResult(
        system=system,
        controller=controller,
        scenario=scenario,
        sensors=sensors,
        t=t,
        signals=signals,
        metrics=metrics,
        fell=bool(metrics["fell"]),
        params=P,
        gains=G,
        wall_time=wall,
    )


def _initial_plant_values(system: str, x0: Mapping[str, float]) -> dict:
    """Initial values of the plant states (zero unless given), for the t = 0 sample."""
    lay = layout(system)
    return {n: float(x0.get(n, 0.0)) for n in lay.plant_states}


def _trajectory_metrics(system: str, t: np.ndarray, sig: dict, c: Mapping) -> dict:
    lay = layout(system)
    maxdev = {}
    for q in lay.tracked:
        k = int(np.argmax(np.abs(sig[q])))
        maxdev[q] = float(sig[q][k])
    settle = {}
    band = math.radians(1.0)
    for q in lay.pendulum:
        outside = np.nonzero(np.abs(sig[q]) > band)[0]
        if sig["fell"][-1] > 0.5:
            settle[q] = None
        elif outside.size == 0:
            settle[q] = 0.0
        else:
            last = outside[-1]
            settle[q] = float(t[last + 1]) if last + 1 < t.size else None
    return {
        "max_deviation": maxdev,
        "settling_time": settle,
        "settling_band_rad": band,
        "duration": float(t[-1]),
        "units": {q: SIGNAL_UNITS[q] for q in lay.tracked}
        | {
            "control_effort": "V^2 s",
            "chattering": "N or N m (total variation)",
            "settling_time": "s",
        },
    }


def simulate_batch(
    system: str,
    controller: str,
    S0: np.ndarray,
    p: np.ndarray,
    scenario: str = "nominal",
    duration: float = 10.0,
    nominal_params: Parameters | None = None,
    gains: Mapping | None = None,
    sensors: str = "ideal",
    function: ca.Function | None = None,
) -> list[dict]:
    """Run many closed loops at once (threaded batch function), return their metrics.

    Parameters
    ----------
    S0 : ndarray, shape (n_runs, nS)
        Initial loop vectors (see :func:`initial_state`).
    p : ndarray, shape (n_runs, np) or (np,)
        True plant parameters per run (a Monte Carlo sample), or one set for all.
    """
    sc = load_scenario(system, scenario)
    c = dict(sc["c"])
    c["sensors"] = 1.0 if sensors == "encoders" else 0.0
    Pn = nominal_params if nominal_params is not None else load_params(system)
    G = gains if _is_validated_gains(gains) else load_gains(system, gains)
    gvec = gain_vector(system, controller, G, Pn, Ts=c["Ts"])
    cvec = np.array([c[k] for k in SCENARIO_ENTRIES], dtype=float)
    pn = _pvec(system, Pn)
    fun = function if function is not None else _functions(system, controller, "batch")
    n = S0.shape[0]
    p = np.broadcast_to(p, (n, pn.size))
    B = BATCH
    out = np.empty_like(S0)
    n_chunks = max(1, math.ceil(duration / (CHUNK * c["Ts"]) - 1e-9))
    for start in range(0, n, B):
        stop = min(n, start + B)
        Sb = np.zeros((S0.shape[1], B))
        pb = np.tile(pn[:, None], (1, B))
        Sb[:, : stop - start] = S0[start:stop].T
        Sb[:, stop - start :] = S0[start : start + 1].T  # padding runs, discarded
        pb[:, : stop - start] = p[start:stop].T
        for _ in range(n_chunks):
            Sb = np.array(fun(Sb, pb, pn, gvec, cvec))
        out[start:stop] = Sb[:, : stop - start].T
    return [_metrics_from_S(system, out[i]) for i in range(n)]
