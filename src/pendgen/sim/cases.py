"""Cases of a batch: every run's initial state, plant, controller model, gains and scenario.

:func:`resolve_cases` turns the ``cases`` mapping of :func:`pendgen.simulate_many` (names ->
arrays of one length n, or scalars broadcast) into the five matrices the generated loop
takes, one row per run, after checking every name and value. The names a case may set:

* initial values: the plant's states (``beta``, ``phi_dot``, ...), on top of the scenario's
  initial state (or the ``x0`` given);
* true-plant parameters: the system's parameters (``m``, ``l``, ``Rc``, ``V_max``, ...);
* the controller's model: ``nominal.<parameter>`` (default: the true value of that case);
* gains: the entries of the controller's gain vector (``k``, ``a``, ``b``, ``lambda``,
  ``W``, ``q``, ``eta``, ``boundary_layer``, the PD gains); for the LQR its weights
  ``Q_<state>`` and ``R_<input>`` (the gain is re-derived per case from them and the
  case's nominal parameters);
* scenario constants: ``d_Fx, d_Fy, d_tau, d_freq, fall_limit, t_ss, f_cut, pend_counts,
  motor_counts, Ts``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from pendgen.core.errors import InputError
from pendgen.core.gains import SCHEMA
from pendgen.core.loop import SCENARIO_ENTRIES, LoopLayout
from pendgen.core.params import Parameters, check_physical, derived
from pendgen.core.registry import check_names, model_function
from pendgen.runtime.gains import gain_names, lqr_gain
from pendgen.runtime.layout import layout
from pendgen.runtime.loader import signature

__all__ = ["ResolvedCases", "resolve_cases", "initial_states", "MAX_RUNS"]

#: Largest batch in one call (a 10^6-run study goes through the study runner in tasks).
MAX_RUNS = 1_000_000
_SETTABLE_SCENARIO = tuple(k for k in SCENARIO_ENTRIES if k != "sensors")
_POSITIVE_SCENARIO = ("fall_limit", "f_cut", "pend_counts", "motor_counts", "Ts")


@dataclass(frozen=True)
class ResolvedCases:
    """The per-run inputs of the generated loop, one row per run.

    Attributes
    ----------
    n : int
        Number of runs.
    S0, p, pn, gains, c : ndarray, shape (n, ...)
        Initial loop vector, true and nominal parameters (plus ``V_max``), gain vector and
        scenario vector, in the layout's and the generated functions' entry order.
    values : dict
        Every input by name, fully resolved, each an array of length n: the initial values,
        the true parameters, ``nominal.<name>``, the gains (and LQR weights) and the
        scenario constants.
    """

    n: int
    S0: np.ndarray
    p: np.ndarray
    pn: np.ndarray
    gains: np.ndarray
    c: np.ndarray
    values: dict[str, np.ndarray] = field(repr=False)


def _length(cases: Mapping[str, object]) -> int:
    n = None
    for k, v in cases.items():
        a = np.asarray(v)
        if a.ndim > 1:
            raise InputError(f"cases[{k!r}] must be a scalar or a 1-D array, got shape {a.shape}")
        if a.ndim == 1:
            if n is None:
                n = a.size
            elif a.size != n:
                raise InputError(
                    f"cases[{k!r}] has {a.size} values, the others {n}: one length for all"
                )
    n = 1 if n is None else n
    if not 1 <= n <= MAX_RUNS:
        raise InputError(f"a batch needs 1 to {MAX_RUNS} runs, got {n}")
    return n


def _numbers(name: str, v, n: int) -> np.ndarray:
    try:
        a = np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise InputError(f"cases[{name!r}] is not numeric") from None
    bad = ~np.isfinite(a)
    if bad.any():
        raise InputError(f"cases[{name!r}][{int(np.argmax(bad))}] is not a finite number")
    return a


def _lqr_weights(system: str) -> tuple[list[str], list[str]]:
    """``Q_<state>`` and ``R_<input>`` names of the LQR's diagonal weights."""
    entry = check_names(system)
    ports = signature(model_function(entry.design_model, "linearize"))["inputs"]
    return [f"Q_{x}" for x in ports["x0"]], [f"R_{u}" for u in ports["u0"]]


def initial_states(
    system: str, x0: Mapping[str, np.ndarray], c: Mapping[str, np.ndarray], n: int
) -> np.ndarray:
    """The loop vector ``S`` at t = 0 for each run, shape (n, len(S)).

    The encoders start at the true angle quantized (zeroed at rest upright), the dead
    reckoning at the true pose; the maxima at the initial values; the steady-state ranges
    empty.
    """
    lay = layout(system)
    S = np.zeros((n, len(lay.S)))
    col = {name: i for i, name in enumerate(lay.S)}
    for k, v in x0.items():
        S[:, col[k]] = v
    res = 2 * math.pi / np.asarray(c["pend_counts"], dtype=float)
    for q in lay.pendulum:
        S[:, col[f"{q}_prev"]] = res * np.floor(S[:, col[q]] / res + 0.5)
    for q in ("x", "y", "phi"):
        S[:, col[f"{q}_hat"]] = S[:, col[q]]
    S[:, col["t_fell"]] = -1.0
    for q in lay.tracked:
        S[:, col[f"maxabs_{q}"]] = np.abs(S[:, col[q]])
        S[:, col[f"ssmin_{q}"]] = math.inf
        S[:, col[f"ssmax_{q}"]] = -math.inf
    return S


def resolve_cases(
    system: str,
    controller: str,
    cases: Mapping[str, object],
    *,
    x0: Mapping[str, float],
    c: Mapping[str, float],
    params: Parameters,
    nominal: Parameters | None,
    gains: Mapping[str, Mapping],
) -> ResolvedCases:
    """Check and broadcast ``cases`` on top of the base values; see the module docstring.

    Parameters
    ----------
    system, controller : str
        Registered names.
    cases : mapping
        Name -> scalar or 1-D array (one length for all arrays).
    x0, c : mapping
        The base initial values and scenario constants (the scenario's).
    params, nominal : Parameters
        The base true and nominal parameters (``nominal`` None: the true ones per case).
    gains : mapping
        The base gain tables (:func:`pendgen.core.gains.load_gains`).

    Raises
    ------
    InputError
        An unknown name (the known ones listed by kind), arrays of different lengths, a
        value that is not finite, or a non-physical one (the key and the case index named).
    """
    entry = check_names(system, [controller])
    lay: LoopLayout = layout(system)
    n = _length(cases)
    gnames = [g for g in gain_names(system, controller) if g != "Ts"]
    qnames, rnames = _lqr_weights(system) if controller == "lqr" else ([], [])
    settable_gains = [g for g in gnames if not g.startswith("K_")] + qnames + rnames
    pkeys = list(entry.param_keys)
    groups = {
        "initial value": list(lay.plant_states),
        "parameter": pkeys,
        "nominal parameter": [f"nominal.{k}" for k in pkeys],
        "gain": settable_gains,
        "scenario constant": list(_SETTABLE_SCENARIO),
    }
    known = {name for names in groups.values() for name in names}
    for k in cases:
        if k not in known:
            listing = "; ".join(f"{g}s: {', '.join(v)}" for g, v in groups.items())
            raise InputError(f"unknown case name {k!r} for {system}/{controller} ({listing})")
    unknown = [k for k in x0 if k not in lay.plant_states]
    if unknown:
        raise InputError(
            f"unknown initial state {', '.join(unknown)}; the {system} plant's "
            f"states are {', '.join(lay.plant_states)}"
        )
    for k, x in x0.items():
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise InputError(f"initial value {k} = {x!r} is not a finite number")
    val = {k: _numbers(k, v, n) for k, v in cases.items()}

    def pick(name: str, base: float) -> np.ndarray:
        return val[name] if name in val else np.full(n, float(base))

    X0 = {q: pick(q, x0.get(q, 0.0)) for q in lay.plant_states}
    C = {k: pick(k, c[k]) for k in SCENARIO_ENTRIES if k != "sensors"}
    C["sensors"] = np.full(n, float(c["sensors"]))
    for k in _POSITIVE_SCENARIO:
        if (C[k] <= 0).any():
            raise InputError(f"cases[{k!r}][{int(np.argmax(C[k] <= 0))}] must be > 0")
    P = {k: pick(k, params[k]) for k in pkeys}
    check_physical(P, where=f"{system} plant parameters")
    Pn = {
        k: val.get(f"nominal.{k}", P[k] if nominal is None else np.full(n, nominal[k]))
        for k in pkeys
    }
    check_physical(Pn, where=f"{system} nominal parameters")
    P.update(derived(P))
    Pn.update(derived(Pn))

    table = gains["smc"] if controller == "smc" else gains["stsmc"]
    base_gain = {**gains["pd"], **(table if controller != "lqr" else {})}
    kinds = {**SCHEMA[system]["pd"], **SCHEMA[system]["smc" if controller == "smc" else "stsmc"]}
    G = {g: pick(g, base_gain[g]) for g in gnames if not g.startswith("K_")}
    for g, arr in G.items():
        low = arr < 0 if kinds.get(g) == "nonneg" else arr <= 0
        if low.any():
            rule = ">= 0" if kinds.get(g) == "nonneg" else "> 0"
            raise InputError(f"cases[{g!r}][{int(np.argmax(low))}] must be {rule}")
    if controller == "lqr":
        W = {w: pick(w, b) for w, b in zip(qnames, gains["lqr"]["Q"], strict=True)}
        W.update({w: pick(w, b) for w, b in zip(rnames, gains["lqr"]["R"], strict=True)})
        for w, arr in W.items():
            if (arr <= 0).any():
                raise InputError(f"cases[{w!r}][{int(np.argmax(arr <= 0))}] must be > 0")
        G.update(_lqr_gains(system, gnames, Pn, W, qnames, rnames))
    G["Ts"] = C["Ts"]

    p_names = lay.p
    values = {**X0, **P, **{f"nominal.{k}": v for k, v in Pn.items()}, **G, **C}
    if controller == "lqr":
        values.update(W)
    return ResolvedCases(
        n=n,
        S0=initial_states(system, X0, C, n),
        p=np.column_stack([P[k] for k in p_names]),
        pn=np.column_stack([Pn[k] for k in p_names]),
        gains=np.column_stack([G[g] for g in gain_names(system, controller)]),
        c=np.column_stack([C[k] for k in SCENARIO_ENTRIES]),
        values=values,
    )


def _lqr_gains(system, gnames, Pn, W, qnames, rnames) -> dict[str, np.ndarray]:
    """Per-case LQR gain entries ``K_<input>_<state>``, each unique case solved once."""
    knames = [g for g in gnames if g.startswith("K_")]
    keys = list(Pn) + qnames + rnames
    rows = np.column_stack([Pn[k] for k in Pn] + [W[w] for w in qnames + rnames])
    uniq, inverse = np.unique(rows, axis=0, return_inverse=True)
    K = np.empty((uniq.shape[0], len(knames)))
    for i, row in enumerate(uniq):
        d = dict(zip(keys, row, strict=True))
        P = Parameters(system=system, values=d, provenance={}, source="cases")
        K[i] = lqr_gain(system, P, [d[q] for q in qnames], [d[r] for r in rnames]).ravel()
    K = K[np.asarray(inverse).ravel()]
    return {k: K[:, j] for j, k in enumerate(knames)}
