"""An estimate of the matched disturbance ``d`` in ``s' = v + d`` and of its rate ``d'``.

(37) bounds ``|d| <= delta |s|^(1/2)``, which a persistent disturbance or a parameter error
cannot meet; :func:`estimate_disturbance` estimates ``max |d|`` and ``C = max |d'|`` by sampling
the design box, for the Levant condition
(:func:`~pendgen.design.stability.supertwisting.levant_condition`) instead.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import product

import numpy as np
import sympy as sp

from pendgen.core.errors import InputError
from pendgen.design.stability.derived import design, substitute
from pendgen.symbolic.sliding import a as a_sym
from pendgen.symbolic.sliding import b as b_sym
from pendgen.symbolic.sliding import k as k_sym
from pendgen.symbolic.sliding import v as v_sym

__all__ = ["DisturbanceEstimate", "estimate_disturbance"]


@dataclass(frozen=True)
class DisturbanceEstimate:
    """An estimate of the matched disturbance ``d`` in ``s' = v + d`` and of its rate.

    Attributes
    ----------
    d_max : float
        Estimated ``max |d|`` over the design box (with ``v = 0``).
    d_on_surface : float
        Estimated ``max |d|`` on the surface ``s = 0`` near the origin -- nonzero whenever the
        disturbance is, which is why (37) cannot hold.
    C : float
        Estimated ``max |d'|`` over the design box: the bound the Levant condition needs.
    C_on_surface : float
        The same on ``s = 0`` only (what keeps the sliding mode once reached).
    gain_ratio : tuple of float
        Range of ``(true input gain) / (nominal input gain)`` of ``s'`` over the samples: the
        multiplicative error on ``v`` that the estimate leaves out.
    assumptions : list of str
    """

    d_max: float
    d_on_surface: float
    C: float
    C_on_surface: float
    gain_ratio: tuple[float, float]
    assumptions: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        """Return the estimate as JSON (the fields by name)."""
        return {
            "d_max": self.d_max,
            "d_on_surface": self.d_on_surface,
            "C": self.C,
            "C_on_surface": self.C_on_surface,
            "gain_ratio": list(self.gain_ratio),
            "assumptions": list(self.assumptions),
        }


def estimate_disturbance(
    model_name: str,
    params: Mapping[str, float],
    sliding: Mapping[str, float],
    design_gains: Mapping[str, float],
    *,
    amplitude: float = 0.0,
    frequency: float = 0.0,
    rel_uncertainty: float = 0.0,
    samples: int = 4000,
    seed: int = 0,
) -> DisturbanceEstimate:
    """Estimate ``|d|`` and ``|d'|`` for ``s' = v + d`` on a design model, by sampling.

    The controller computes ``s`` and the input from the nominal parameters; the plant has
    the parameters scaled by factors in ``[1 - rel_uncertainty, 1 + rel_uncertainty]`` (every
    corner of that box is tried) and an input disturbance ``d1(t)`` (torque or force, added to
    the input) with ``|d1| <= amplitude`` and ``|d1'| <= amplitude * frequency`` (a sinusoid of
    angular frequency ``frequency``). Then, with ``v = 0``,

        d(x, t) = grad s_nom(x) . f_true(x, u_nom(x)) + (ds'/du)_true(x) d1(t)

    and ``d' = grad_x d . x' + (ds'/du)_true d1'``. Both are maximized over random states in
    the design box (``|q_u| <= angle_max``, rates within their bounds, the actuated coordinate
    at 0 -- ``s'`` does not depend on it except through ``z``, whose ``a k z`` term is sampled
    over ``|z| <= 1``). It is an estimate from samples, not a proven bound.

    Parameters
    ----------
    model_name : str
        A design model (``"rotary"``, ``"cartpole"``, ``"cartpole-y"``).
    params : mapping
        Nominal parameter values.
    sliding : mapping
        ``k``, ``a``, ``b``.
    design_gains : mapping
        The ``design`` table (``angle_max``, ``rate_max``, ``phi_rate_max``).
    amplitude, frequency : float
        Of the input disturbance ``d1``.
    rel_uncertainty : float
        Relative parameter uncertainty (0.1 = 10 %); ``g`` is kept exact.
    samples : int
    seed : int

    Returns
    -------
    DisturbanceEstimate
    """
    if amplitude < 0 or frequency < 0 or not 0 <= rel_uncertainty < 1:
        raise InputError(
            "disturbance amplitude and frequency must be >= 0 and the uncertainty in [0, 1)"
        )
    model, rf, sd = design(model_name)
    states = model.states
    gvals = {k_sym: float(sliding["k"]), a_sym: float(sliding["a"]), b_sym: float(sliding["b"])}
    psyms = list(model.params)
    nominal = {p: float(params[str(p)]) for p in psyms}
    s_expr = substitute(sd.s.subs(gvals), params)
    grad_s = sp.Matrix([s_expr]).jacobian(states)
    u_nom = substitute(sd.control.subs({v_sym: 0, **gvals}), params)
    qdd = model.accelerations()
    u = model.inputs[0]
    f_sym = sp.Matrix([*model.qds, *qdd])
    gain_sym = sd.s_dot_gain
    n = len(states)
    f_fun = _vectorized([*states, u, *psyms], list(f_sym))
    gs_fun = _vectorized(states, list(grad_s))
    s_fun = _vectorized(states, [s_expr])
    u_fun = _vectorized(states, [u_nom])
    gain_fun = _vectorized([*states, *psyms], [gain_sym])

    rng = np.random.default_rng(seed)
    qmax = float(design_gains["angle_max"])
    names = model.state_names
    iu = names.index(rf.unactuated)
    iud = names.index(f"{rf.unactuated}_dot")
    ia = names.index(rf.actuated)
    lo = np.zeros(n)
    hi = np.zeros(n)
    lo[iu], hi[iu] = -qmax, qmax
    for j, nm in enumerate(names):
        if nm.endswith("_dot"):
            base = nm[:-4]
            key = "rate_max" if base == rf.unactuated else f"{base}_rate_max"
            r = float(design_gains.get(key, design_gains["rate_max"]))
            lo[j], hi[j] = -r, r
    lo[ia], hi[ia] = -1.0, 1.0
    X = rng.uniform(lo, hi, size=(samples, n)).T  # (n, samples)
    # Points on the surface s = 0: s is affine in the unactuated rate; solve for it and keep
    # the points that stay inside the box.
    X0, X1 = X.copy(), X.copy()
    X0[iud], X1[iud] = 0.0, 1.0
    s0, s1 = s_fun(*X0)[0], s_fun(*X1)[0]
    Xs = X0.copy()
    Xs[iud] = -s0 / (s1 - s0)
    Xs = Xs[:, np.abs(Xs[iud]) <= hi[iud]]
    Xs = np.concatenate([np.zeros((n, 1)), Xs], axis=1)  # the origin is on the surface

    corners = [nominal]
    if rel_uncertainty > 0:
        perturbed = [p for p in psyms if str(p) != "g"]
        for signs in product((-1.0, 1.0), repeat=len(perturbed)):
            c = dict(nominal)
            for p, sgn in zip(perturbed, signs, strict=True):
                c[p] = nominal[p] * (1 + sgn * rel_uncertainty)
            corners.append(c)

    def d_of(x, pv):
        """Return d (with v = 0, d1 = 0) and the true x' at the columns of x."""
        fx = np.array(f_fun(*x, u_fun(*x)[0], *pv))
        return np.einsum("ij,ij->j", np.array(gs_fun(*x)), fx), fx

    pn = [nominal[p] for p in psyms]
    g_nom = gain_fun(*X, *pn)[0]
    d_max = d_surf = c_max = 0.0
    ratio_lo, ratio_hi = math.inf, -math.inf
    c_surf = 0.0
    h = 1e-5

    def rate(x, fx, pv):
        """|d'| at the columns of x (central differences along x')."""
        dd = np.zeros(x.shape[1])
        gd = np.zeros(x.shape[1])
        for j in range(n):
            E = np.zeros((n, 1))
            E[j] = h
            dd += (d_of(x + E, pv)[0] - d_of(x - E, pv)[0]) / (2 * h) * fx[j]
            gd += (gain_fun(*(x + E), *pv)[0] - gain_fun(*(x - E), *pv)[0]) / (2 * h) * fx[j]
        g_ = gain_fun(*x, *pv)[0]
        return np.abs(dd) + np.abs(gd) * amplitude + np.abs(g_) * amplitude * frequency

    for pc in corners:
        pv = [pc[p] for p in psyms]
        d0, fx = d_of(X, pv)
        g_true = gain_fun(*X, *pv)[0]
        ratio = g_true / g_nom
        ratio_lo, ratio_hi = min(ratio_lo, ratio.min()), max(ratio_hi, ratio.max())
        d_max = max(d_max, float(np.max(np.abs(d0) + np.abs(g_true) * amplitude)))
        ds, fxs = d_of(Xs, pv)
        gs_ = gain_fun(*Xs, *pv)[0]
        d_surf = max(d_surf, float(np.max(np.abs(ds) + np.abs(gs_) * amplitude)))
        # d' = grad d . x' + (grad gain . x') d1 + gain d1'
        c_max = max(c_max, float(np.max(rate(X, fx, pv))))
        c_surf = max(c_surf, float(np.max(rate(Xs, fxs, pv))))
    assumptions = [
        f"design model {model_name}: s and the input computed from the nominal parameters, "
        "v = 0 (the equivalent-control regime)",
        f"input disturbance |d1| <= {amplitude:g}, |d1'| <= {amplitude * frequency:g} "
        f"(sinusoid of {frequency:g} rad/s), added to the input",
        f"parameters within +-{100 * rel_uncertainty:g} % of nominal (all corners of that box; "
        "g exact)",
        f"states sampled uniformly in the design box, {X.shape[1]} points ({Xs.shape[1]} on "
        "s = 0); the actuated coordinate "
        "in [-1, 1]; an estimate from samples, not a proven bound",
        "the multiplicative error (gain_ratio - 1) v of the input gain is not included",
        "(37) |d| <= delta |s|^(1/2) needs d = 0 on s = 0; a disturbance that does not vanish "
        "there (d_on_surface > 0) admits no finite delta: the Levant condition on |d'| <= C "
        "is checked instead",
    ]
    return DisturbanceEstimate(
        d_max=d_max,
        d_on_surface=d_surf,
        C=c_max,
        C_on_surface=c_surf,
        gain_ratio=(float(ratio_lo), float(ratio_hi)),
        assumptions=assumptions,
    )


def _vectorized(args: Sequence[sp.Symbol], exprs: Sequence[sp.Expr]) -> Callable:
    """``fun(*arrays) -> list of arrays``, every output broadcast to the inputs' shape."""
    funs = [sp.lambdify(list(args), e, "numpy") for e in exprs]

    def fun(*vals):
        shape = np.broadcast(*[np.asarray(v) for v in vals]).shape
        return [np.broadcast_to(np.asarray(f(*vals), dtype=float), shape) for f in funs]

    return fun
