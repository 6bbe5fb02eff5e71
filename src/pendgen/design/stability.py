"""The paper's stability conditions, checked for given parameters and gains.

Everything here is computed from the derived design (``regular_form`` and ``sliding_design``),
never from the printed equations:

* **Super-twisting (40)** -- :func:`supertwisting_condition`: ``lambda > 2 delta`` and
  ``W > lambda (5 delta lambda + 4 delta^2) / (2 (lambda - 2 delta))``, the smallest such ``W``.
  The premise (37) ``|d| <= delta |s|^(1/2)`` asks the disturbance to vanish on the surface,
  which a persistent disturbance or a parameter error does not; :func:`levant_condition`
  checks the standard condition for a bounded-rate disturbance ``|d'| <= C`` instead, and
  :func:`estimate_disturbance` estimates ``|d|`` and ``C`` from a disturbance amplitude and
  a parameter uncertainty.
* **Sector bound** -- :func:`sector_bound_K2`: a rigorous upper bound ``K2`` of
  ``psi / q_u = H tan(q_u) / q_u`` over the design box (and a rigorous lower bound of its
  infimum, for the lower sector edge ``g1``), by interval arithmetic (see its docstring for the
  argument).
* **Sliding-surface conditions (60), (64)-(66)** -- :func:`sliding_conditions`, and the recipe
  :func:`feasible_sliding_parameters`.
* **Strict positive realness** of ``G1`` (59) -- :func:`spr_check`: Routh test of the
  denominator (:func:`routh_hurwitz`) and ``Re G1(j w) > 0`` decided exactly by real-root
  isolation of the numerator (63) in ``w^2`` with exact rationals, plus the numerical margin.
* **Linear check** -- :func:`linear_check`: eigenvalues of every controller's loop linearized
  at the upright equilibrium.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from itertools import product

import numpy as np
import sympy as sp
from mpmath import iv

from pendgen.core.errors import InputError
from pendgen.symbolic.mechanics import LagrangianModel
from pendgen.symbolic.models import get_model
from pendgen.symbolic.regular_form import RegularForm, regular_form
from pendgen.symbolic.sliding import K2 as K2_sym
from pendgen.symbolic.sliding import SlidingDesign, laplace_s, omega, sliding_design
from pendgen.symbolic.sliding import a as a_sym
from pendgen.symbolic.sliding import b as b_sym
from pendgen.symbolic.sliding import g1 as g1_sym
from pendgen.symbolic.sliding import k as k_sym
from pendgen.symbolic.sliding import v as v_sym

__all__ = [
    "Condition",
    "SupertwistingResult",
    "LevantResult",
    "DisturbanceEstimate",
    "SectorBound",
    "RouthResult",
    "SPRResult",
    "SlidingParameters",
    "LinearResult",
    "DESIGN_MODELS",
    "design",
    "smallest_W",
    "supertwisting_condition",
    "levant_condition",
    "estimate_disturbance",
    "sector_bound_K2",
    "sector_for",
    "routh_hurwitz",
    "spr_check",
    "sliding_conditions",
    "feasible_sliding_parameters",
    "linear_check",
    "sliding_linear_check",
    "lqr_linear_check",
    "pd_linear_check",
    "exact",
]

#: system -> the per-axis design models its sliding controllers are designed on.
DESIGN_MODELS: dict[str, tuple[str, ...]] = {
    "rotary": ("rotary",),
    "spherical": ("cartpole", "cartpole-y"),
}


@dataclass(frozen=True)
class Condition:
    """One named inequality and whether it holds.

    Attributes
    ----------
    id : str
        The paper's equation number (``"64.1"`` is the first line of (64)), or a name.
    text : str
        The inequality as written, e.g. ``"b^2 > k (K2 + g1)"``.
    holds : bool
    lhs, rhs : float
        Both sides, evaluated.
    required : bool
        Whether the verdict depends on it (False for the recipe (65)/(66), which only
        suggests one way to meet (64)).
    """

    id: str
    text: str
    holds: bool
    lhs: float
    rhs: float
    required: bool = True

    def as_dict(self) -> dict:
        return {
            "id": self.id,
            "text": self.text,
            "holds": bool(self.holds),
            "lhs": _num(self.lhs),
            "rhs": _num(self.rhs),
            "required": self.required,
        }


def _num(x: float) -> float | str:
    """A float for JSON (``inf``/``nan`` as strings)."""
    x = float(x)
    return x if math.isfinite(x) else str(x)


def exact(x: float | int | sp.Basic) -> sp.Rational:
    """The exact rational value of a float (its binary value, no rounding).

    >>> exact(0.5)
    1/2
    """
    if isinstance(x, sp.Basic):
        if x.is_Rational:
            return x
        if x.is_Float:
            return sp.Rational(x)
        x = float(x)
    if isinstance(x, bool) or not math.isfinite(float(x)):
        raise ValueError(f"{x!r} has no exact rational value")
    return sp.Rational(x)


# ------------------------------------------------------------------------------------------
# (40): super-twisting gains
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SupertwistingResult:
    """Condition (40) for ``lambda``, ``W`` and the bound ``delta`` of (37).

    Attributes
    ----------
    lam, W, delta : float
    lambda_min : float
        ``2 delta``; (40) asks ``lambda > lambda_min``.
    W_min : float
        ``lambda (5 delta lambda + 4 delta^2) / (2 (lambda - 2 delta))`` (``inf`` when
        ``lambda <= 2 delta``); (40) asks ``W > W_min``.
    conditions : list of Condition
        ``40.1`` (lambda) and ``40.2`` (W).
    """

    lam: float
    W: float
    delta: float
    lambda_min: float
    W_min: float
    conditions: list[Condition]

    @property
    def holds(self) -> bool:
        return all(c.holds for c in self.conditions)


def smallest_W(lam: float, delta: float) -> float:
    """The bound of (40): ``lambda (5 delta lambda + 4 delta^2) / (2 (lambda - 2 delta))``.

    Parameters
    ----------
    lam, delta : float
        ``lambda`` and the disturbance bound of (37), both > 0.

    Returns
    -------
    float
        The infimum of the ``W`` that (40) admits; ``inf`` when ``lambda <= 2 delta`` (then
        no ``W`` works).
    """
    if lam <= 2 * delta:
        return math.inf
    return lam * (5 * delta * lam + 4 * delta**2) / (2 * (lam - 2 * delta))


def supertwisting_condition(lam: float, W: float, delta: float) -> SupertwistingResult:
    """Check (40): ``lambda > 2 delta`` and ``W > smallest_W(lambda, delta)``.

    Parameters
    ----------
    lam, W : float
        The super-twisting gains of (38)-(39).
    delta : float
        The bound of (37), ``|d| <= delta |s|^(1/2)``.

    Returns
    -------
    SupertwistingResult

    Examples
    --------
    >>> r = supertwisting_condition(3.0, 30.0, 1.0)
    >>> r.holds, round(r.W_min, 3)
    (True, 28.5)
    """
    if min(lam, W, delta) <= 0:
        raise InputError(f"lambda, W, delta must be > 0 (got {lam}, {W}, {delta})")
    lmin = 2 * delta
    wmin = smallest_W(lam, delta)
    conds = [
        Condition("40.1", "lambda > 2 delta", lam > lmin, lam, lmin),
        Condition(
            "40.2",
            "W > lambda (5 delta lambda + 4 delta^2) / (2 (lambda - 2 delta))",
            W > wmin,
            W,
            wmin,
        ),
    ]
    return SupertwistingResult(lam, W, delta, lmin, wmin, conds)


@dataclass(frozen=True)
class LevantResult:
    """The standard super-twisting condition for a disturbance with ``|d'| <= C``.

    With ``s' = v + d``, ``v = -lambda |s|^(1/2) sgn s + v1``, ``v1' = -W sgn s``, the sufficient
    condition of Levant (1993, 1998) is ``W > C`` and ``lambda^2 >= 4 C (W + C) / (W - C)``;
    his recommended tuning ``lambda = 1.5 sqrt(C)``, ``W = 1.1 C`` is reported beside it (it works
    in practice but is not covered by that sufficient condition).

    Attributes
    ----------
    lam, W, C : float
    lambda_min : float
        ``sqrt(4 C (W + C) / (W - C))`` for the given ``W`` (``inf`` if ``W <= C``).
    recommended : tuple of float
        ``(1.5 sqrt(C), 1.1 C)``.
    conditions : list of Condition
    """

    lam: float
    W: float
    C: float
    lambda_min: float
    recommended: tuple[float, float]
    conditions: list[Condition]

    @property
    def holds(self) -> bool:
        return all(c.holds for c in self.conditions)


def levant_condition(lam: float, W: float, C: float) -> LevantResult:
    """Check ``W > C`` and ``lambda^2 >= 4 C (W + C) / (W - C)`` (see :class:`LevantResult`).

    Parameters
    ----------
    lam, W : float
        Super-twisting gains.
    C : float
        Bound on the disturbance's rate, ``|d'| <= C`` (>= 0).

    Returns
    -------
    LevantResult
    """
    if C < 0:
        raise InputError(f"C must be >= 0 (got {C})")
    lam_min = math.sqrt(4 * C * (W + C) / (W - C)) if W > C else math.inf
    conds = [
        Condition("Levant.1", "W > C", W > C, W, C),
        Condition(
            "Levant.2",
            "lambda^2 >= 4 C (W + C) / (W - C)",
            lam >= lam_min,
            lam**2,
            lam_min**2,
        ),
    ]
    return LevantResult(lam, W, C, lam_min, (1.5 * math.sqrt(C), 1.1 * C), conds)


# ------------------------------------------------------------------------------------------
# The derived designs, and numbers substituted into them
# ------------------------------------------------------------------------------------------


@cache
def design(model_name: str) -> tuple[LagrangianModel, RegularForm, SlidingDesign]:
    """The model, its regular form and its sliding design (cached per process).

    Parameters
    ----------
    model_name : str
        A design model: ``"rotary"``, ``"cartpole"`` or ``"cartpole-y"``.
    """
    model = get_model(model_name)
    rf = regular_form(model)
    return model, rf, sliding_design(rf)


def _param_subs(expr_or_syms, values: Mapping[str, float]) -> dict:
    """``{symbol: value}`` for every free symbol of ``expr`` named in ``values``."""
    syms = getattr(expr_or_syms, "free_symbols", expr_or_syms)
    return {s: float(values[str(s)]) for s in syms if str(s) in values}


def _num_matrix(Msym: sp.Matrix, values: Mapping[str, float]) -> np.ndarray:
    M = Msym.subs(_param_subs(Msym, values))
    return np.array(M.evalf(), dtype=float)


# ------------------------------------------------------------------------------------------
# Sector bound K2
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SectorBound:
    """Bounds of ``psi / q_u = H tan(q_u) / q_u`` over the design box.

    Attributes
    ----------
    K2 : float
        A rigorous upper bound of ``sup psi / q_u`` (interval arithmetic).
    K2_sampled : float
        The largest value found by point evaluation (a lower estimate of the sup); ``K2 -
        K2_sampled`` is the bound's slack.
    inf_bound : float
        A rigorous lower bound of ``inf psi / q_u`` (the lower edge of the sector).
    inf_sampled : float
        The smallest value found by point evaluation.
    angle_max : float
    rate_bounds : dict
        Rate name -> its bound, the box ``|rate| <= bound``.
    even_in_angle : bool
        ``H(-q_u) = H(q_u)`` symbolically (then only ``[0, angle_max]`` is searched).
    multiaffine : bool
        ``H`` depends on the rates only through their squares, affinely in each square
        (checked on the derived expression); then the extremes over the rates lie at the
        vertices of the squared-rate box.
    monotone : dict
        Rate name -> True when the coefficient of its square is proven >= 0 over the angle
        range (then the sup is at ``|rate| = bound`` and the inf at ``rate = 0``).
    vertices : int
        How many rate vertices were searched.
    argument : str
        The proof, in words.
    """

    K2: float
    K2_sampled: float
    inf_bound: float
    inf_sampled: float
    angle_max: float
    rate_bounds: dict
    even_in_angle: bool
    multiaffine: bool
    monotone: dict
    vertices: int
    argument: str

    def as_dict(self) -> dict:
        return {
            "K2": self.K2,
            "K2_sampled": self.K2_sampled,
            "inf_bound": self.inf_bound,
            "inf_sampled": self.inf_sampled,
            "angle_max": self.angle_max,
            "rate_bounds": dict(self.rate_bounds),
            "even_in_angle": self.even_in_angle,
            "multiaffine": self.multiaffine,
            "monotone": dict(self.monotone),
            "vertices": self.vertices,
            "argument": self.argument,
        }


_IV_FUNCS: dict = {
    sp.sin: iv.sin,
    sp.cos: iv.cos,
    sp.tan: iv.tan,
    sp.exp: iv.exp,
    sp.log: iv.log,
    sp.sec: lambda x: 1 / iv.cos(x),
}


def _iv_eval(expr: sp.Expr, env: Mapping[sp.Symbol, object]):
    """Enclosure of ``expr`` with mpmath interval arithmetic; ``env`` maps symbols to intervals."""
    if expr.is_Symbol:
        return env[expr]
    if expr.is_Integer:
        return iv.mpf(int(expr))
    if expr.is_Rational:
        return iv.mpf(int(expr.p)) / iv.mpf(int(expr.q))
    if expr.is_Float:  # its exact binary value, enclosed
        r = sp.Rational(expr)
        return iv.mpf(int(r.p)) / iv.mpf(int(r.q))
    if expr is sp.pi:
        return iv.pi
    if expr.is_Add:
        out = iv.mpf(0)
        for t in expr.args:
            out = out + _iv_eval(t, env)
        return out
    if expr.is_Mul:
        out = iv.mpf(1)
        for t in expr.args:
            out = out * _iv_eval(t, env)
        return out
    if expr.is_Pow:
        base, e = expr.args
        x = _iv_eval(base, env)
        if e.is_Integer:
            n = int(e)
            return x**n if n >= 0 else 1 / (x ** (-n))
        return x ** _iv_eval(e, env)
    if expr.func in _IV_FUNCS:
        return _IV_FUNCS[expr.func](_iv_eval(expr.args[0], env))
    raise InputError(f"no interval evaluation for {expr.func} in {expr}")


def _tan_over_q(lo: float, hi: float):
    """Enclosure of ``tan(q)/q`` over ``[lo, hi]``, ``|q| < pi/2``.

    ``tan(q)/q`` is even and increasing in ``|q|`` on ``(0, pi/2)`` (its derivative is
    ``(2q - sin 2q) / (2 q^2 cos^2 q) > 0``), with the value 1 at 0; so over the interval it lies
    between its values at the smallest and the largest ``|q|``.
    """
    amin = 0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi))
    amax = max(abs(lo), abs(hi))

    def at(x: float):
        if x == 0.0:
            return iv.mpf(1)
        X = iv.mpf(x)
        return iv.tan(X) / X

    return iv.mpf([at(amin).a, at(amax).b])


def sector_bound_K2(
    H: sp.Expr,
    angle: sp.Symbol,
    angle_max: float,
    rate_bounds: Mapping[sp.Symbol, float],
    params: Mapping[str, float],
    rtol: float = 1e-9,
    n_initial: int = 256,
    max_intervals: int = 200_000,
) -> SectorBound:
    """Rigorous bounds of ``psi/q_u = H tan(q_u)/q_u`` over ``|q_u| <= angle_max`` and the box
    of rates.

    The argument, each step checked on the derived ``H`` rather than assumed:

    1. After the parameters are substituted, ``H`` is written as a polynomial in the rates. If
       every monomial has exponents 0 or 2 only (checked), ``H`` is affine in each squared rate
       ``r_i = rate_i^2 in [0, R_i^2]``, so for fixed ``q_u`` its sup and inf over the rate box
       are attained at a vertex of the ``r`` box. If, moreover, the coefficient of ``r_i`` is
       proven ``>= 0`` for all ``|q_u| <= angle_max`` (by an interval enclosure), ``psi/q_u`` is
       nondecreasing in ``r_i``: the sup is at ``r_i = R_i^2`` and the inf at ``r_i = 0``, and only
       that vertex is searched. Otherwise both ends of ``r_i`` are. If ``H`` is not of this
       form, the rates enter the interval evaluation as intervals (still rigorous, coarser).
    2. ``psi/q_u = H(q_u, r) * tan(q_u)/q_u``. ``tan(q)/q`` is even and increasing in ``|q|``
       on ``(0, pi/2)``, so on a sub-interval it is enclosed by its end values (no ``0/0``).
       If ``H`` is even in ``q_u`` (checked symbolically), only ``[0, angle_max]`` is covered.
    3. Branch and bound: ``[0, angle_max]`` is cut into ``n_initial`` pieces; each is enclosed by
       interval arithmetic (``mpmath.iv``, outward rounding) and bisected while its upper
       (lower) end exceeds the best point value by more than ``rtol``. ``K2`` is the largest
       upper end over the final pieces: an upper bound of the sup by construction.

    Parameters
    ----------
    H : Expr
        ``z'' / tan(q_u)`` from :func:`~pendgen.symbolic.regular_form.regular_form`.
    angle : Symbol
        ``q_u``.
    angle_max : float
        The half-width of the angle range, ``< pi/2``.
    rate_bounds : mapping
        Rate symbol -> bound ``R_i`` (the box ``|rate_i| <= R_i``). Every rate in ``H`` must be
        bounded.
    params : mapping
        Parameter name -> value, for the other symbols of ``H``.
    rtol : float
        Relative slack the branch and bound aims for.
    n_initial, max_intervals : int
        Initial pieces and a cap on the pieces processed.

    Returns
    -------
    SectorBound

    Raises
    ------
    InputError
        ``angle_max`` not in ``(0, pi/2)``; an unbounded symbol left in ``H``.
    """
    if not 0 < angle_max < math.pi / 2:
        raise InputError(f"angle_max = {angle_max} must lie in (0, pi/2) (the singularity of (41))")
    Hn = sp.expand(H.subs(_param_subs(H, params)))
    rates = sorted(rate_bounds, key=str)
    left = Hn.free_symbols - set(rates) - {angle}
    if left:
        raise InputError(
            f"H still depends on {sorted(map(str, left))}: give their bounds or values")
    rates = [r for r in rates if Hn.has(r)]
    bounds = {r: float(rate_bounds[r]) for r in rates}
    even = sp.simplify(Hn.subs(angle, -angle) - Hn) == 0

    # Step 1: structure in the rates.
    poly = sp.Poly(Hn, *rates) if rates else None
    multiaffine = poly is not None and all(e in (0, 2) for m in poly.monoms() for e in m)
    monotone: dict[str, bool] = {}
    full_range = (-angle_max, angle_max)
    if multiaffine:
        # coefficient of r_i: collect the monomials containing rate_i^2, divide it out, and
        # bound the rest over the angle range and the other squared rates >= 0.
        choices = []
        for i, r in enumerate(rates):
            coeff = sum(
                (c * sp.Mul(*[rr ** e for j, (rr, e) in enumerate(zip(rates, m, strict=True))
                               if j != i]))
                for m, c in zip(poly.monoms(), poly.coeffs(), strict=True)
                if m[i] == 2
            )
            lo = _enclose_min(sp.sympify(coeff), angle, full_range, {
                rr: iv.mpf([0, bounds[rr]]) for rr in rates if rr != r})
            monotone[str(r)] = bool(lo >= 0)
            choices.append([bounds[r]] if monotone[str(r)] else [0.0, bounds[r]])
        vertices_hi = [dict(zip(rates, v, strict=True)) for v in product(*choices)]
        lo_choices = [[0.0] if monotone[str(r)] else [0.0, bounds[r]] for r in rates]
        vertices_lo = [dict(zip(rates, v, strict=True)) for v in product(*lo_choices)]
    else:
        for r in rates:
            monotone[str(r)] = False
        vertices_hi = vertices_lo = [None]

    qrange = (0.0, angle_max) if even else full_range
    if not multiaffine:
        # Branching on the rates too: first-order enclosures cluster around an interior
        # extremum, so the slack aimed for is coarser (the bound stays rigorous).
        rtol = max(rtol, 1e-3)
        max_intervals = min(max_intervals, 20_000)

    def env_for(vertex):
        box = {angle: qrange}
        if vertex is None:  # rates as intervals, branched on too
            box.update({r: (-bounds[r], bounds[r]) for r in rates})
        else:
            box.update({r: (v, v) for r, v in vertex.items()})
        return box

    hi_bound, hi_sample = -math.inf, -math.inf
    for vert in vertices_hi:
        ub, smp = _branch_and_bound(Hn, angle, env_for(vert), rtol, n_initial,
                                    max_intervals, upper=True)
        hi_bound, hi_sample = max(hi_bound, ub), max(hi_sample, smp)
    lo_bound, lo_sample = math.inf, math.inf
    for vert in vertices_lo:
        lb, smp = _branch_and_bound(Hn, angle, env_for(vert), rtol, n_initial,
                                    max_intervals, upper=False)
        lo_bound, lo_sample = min(lo_bound, lb), min(lo_sample, smp)

    if multiaffine:
        mono = ", ".join(f"{k}: {'yes' if v else 'no'}" for k, v in monotone.items()) or "-"
        step1 = (
            "H is affine in each squared rate (checked on the derived expression), so the "
            f"extremes over the rates are at vertices of the squared-rate box; coefficient of "
            f"each squared rate proven >= 0 over the angle range (monotone) - {mono}"
        )
    else:
        step1 = ("H is not affine in the squared rates: the rates enter the interval "
                 "enclosure as intervals and are branched on (relative slack 1e-3)")
    argument = (
        f"{step1}. psi/q_u = H * tan(q_u)/q_u with tan(q)/q even and increasing in |q| on "
        f"(0, pi/2); H {'even' if even else 'not even'} in q_u (symbolic check); "
        f"interval branch and bound (mpmath.iv) over q_u in "
        f"[{qrange[0]:.6g}, {qrange[1]:.6g}] gives rigorous enclosures."
    )
    return SectorBound(
        K2=float(hi_bound),
        K2_sampled=float(hi_sample),
        inf_bound=float(lo_bound),
        inf_sampled=float(lo_sample),
        angle_max=float(angle_max),
        rate_bounds={str(r): bounds[r] for r in rates},
        even_in_angle=bool(even),
        multiaffine=bool(multiaffine),
        monotone=monotone,
        vertices=len(vertices_hi),
        argument=argument,
    )


def _enclose_min(expr: sp.Expr, angle: sp.Symbol, qrange: tuple[float, float], env: dict,
                 pieces: int = 512) -> float:
    """A rigorous lower bound of ``expr`` over ``angle in qrange`` (others given by ``env``)."""
    if not expr.has(angle):
        return float(_iv_eval(expr, env).a)
    edges = np.linspace(qrange[0], qrange[1], pieces + 1)
    lo = math.inf
    for q0, q1 in zip(edges[:-1], edges[1:], strict=True):
        e = dict(env)
        e[angle] = iv.mpf([float(q0), float(q1)])
        lo = min(lo, float(_iv_eval(expr, e).a))
    return lo


def _branch_and_bound(Hn, angle, box, rtol, n_initial, max_intervals, upper):
    """Rigorous ``(bound, sampled)`` of the sup (``upper``) or inf of ``H tan(q)/q`` over a box.

    ``box`` maps ``angle`` and every other free symbol of ``Hn`` to ``(lo, hi)`` (degenerate for
    a fixed value). Best-first branch and bound: the box with the worst enclosure end is
    bisected along its relatively widest side until that end is within ``rtol`` of the best
    point value found (the box centres); the bound returned is the worst enclosure end left,
    so it is rigorous whenever the search stops (also at ``max_intervals``).
    """
    import heapq

    syms = [angle, *sorted(Hn.free_symbols - {angle}, key=str)]
    fnum = sp.lambdify(syms, Hn, "math")
    sign = 1.0 if upper else -1.0
    width0 = {x: (box[x][1] - box[x][0]) or 1.0 for x in syms}

    def point(b: dict) -> float:
        c = [0.5 * (b[x][0] + b[x][1]) for x in syms]
        q = c[0]
        t = 1.0 if q == 0 else math.tan(q) / q
        return float(fnum(*c)) * t

    def enclose(b: dict) -> float:
        env = {x: iv.mpf([b[x][0], b[x][1]]) for x in syms}
        enc = _iv_eval(Hn, env) * _tan_over_q(*b[angle])
        return float(enc.b) if upper else float(enc.a)

    q0, q1 = box[angle]
    edges = np.linspace(q0, q1, n_initial + 1)
    heap = []
    best = -math.inf
    counter = 0
    for a_, b_ in zip(edges[:-1], edges[1:], strict=True):
        bx = dict(box)
        bx[angle] = (float(a_), float(b_))
        # also the box's end points in the angle, where extremes often sit
        for qq in (float(a_), float(b_)):
            pb = dict(bx)
            pb[angle] = (qq, qq)
            best = max(best, sign * point(pb))
        best = max(best, sign * point(bx))
        heapq.heappush(heap, (-sign * enclose(bx), counter, bx))
        counter += 1
    processed = 0
    while heap:
        neg_end, _, bx = heap[0]
        end = -neg_end
        if end <= best + rtol * max(1.0, abs(best)) or processed >= max_intervals:
            break
        heapq.heappop(heap)
        processed += 1
        x = max(syms, key=lambda y: (bx[y][1] - bx[y][0]) / width0[y])
        lo_, hi_ = bx[x]
        if hi_ - lo_ <= 1e-15 * max(1.0, abs(lo_)):
            heapq.heappush(heap, (neg_end, counter, bx))
            counter += 1
            break
        mid = 0.5 * (lo_ + hi_)
        for part in ((lo_, mid), (mid, hi_)):
            nb = dict(bx)
            nb[x] = part
            best = max(best, sign * point(nb))
            heapq.heappush(heap, (-sign * enclose(nb), counter, nb))
            counter += 1
    bound = -heap[0][0] if heap else best
    return sign * bound, sign * best


def sector_for(system: str, params: Mapping[str, float], design_gains: Mapping[str, float],
               rtol: float = 1e-9) -> dict[str, tuple[SectorBound, float]]:
    """``K2`` and ``g1`` of each design model of ``system``.

    Parameters
    ----------
    system : {"rotary", "spherical"}
    params : mapping
        Parameter values (``Parameters.values``).
    design_gains : mapping
        The gains' ``design`` table: ``angle_max``, ``rate_max`` (the unactuated angle's rate)
        and, for the rotary system, ``phi_rate_max``.

    Returns
    -------
    dict
        Design model name -> ``(SectorBound, g1)`` with ``g1`` from ``sliding_design(...).g1``
        at the parameters.
    """
    out = {}
    for name in DESIGN_MODELS[system]:
        model, rf, sd = design(name)
        if rf.H is None:
            raise InputError(f"{name}: z'' is not of the form H tan(q_u); no sector bound")
        bounds = {}
        for sym in rf.H.free_symbols:
            nm = str(sym)
            if not nm.endswith("_dot"):
                continue
            base = nm[: -len("_dot")]
            key = "rate_max" if base == rf.unactuated else f"{base}_rate_max"
            if key not in design_gains:
                raise InputError(f"the [design] table lacks {key} (bound on |{nm}|)")
            bounds[sym] = float(design_gains[key])
        sb = sector_bound_K2(rf.H, sd.qu, float(design_gains["angle_max"]), bounds, params,
                             rtol=rtol)
        g1 = float(sd.g1.subs(_param_subs(sd.g1, params)))
        out[name] = (sb, g1)
    return out


# ------------------------------------------------------------------------------------------
# Routh-Hurwitz and strict positive realness
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RouthResult:
    """The Routh array's first column of a real polynomial.

    Attributes
    ----------
    hurwitz : bool
        All roots in the open left half plane (every first-column entry > 0 after making the
        leading coefficient positive).
    first_column : list
        Exact first-column entries.
    sign_changes : int
        Roots in the right half plane (when no entry is zero).
    zero_entry : bool
        A zero appeared in the first column (roots on the imaginary axis or a symmetric
        pair): not Hurwitz.
    """

    hurwitz: bool
    first_column: list
    sign_changes: int
    zero_entry: bool


def routh_hurwitz(coeffs: Sequence) -> RouthResult:
    """Routh test of ``c0 s^n + c1 s^(n-1) + ... + cn`` in exact arithmetic.

    Parameters
    ----------
    coeffs : sequence
        Coefficients, highest power first; floats are converted exactly.

    Returns
    -------
    RouthResult

    Examples
    --------
    >>> routh_hurwitz([1, 2, 3, 1]).hurwitz     # s^3 + 2 s^2 + 3 s + 1
    True
    >>> routh_hurwitz([1, 1, 1, 5]).sign_changes
    2
    """
    c = [exact(x) for x in coeffs]
    while c and c[0] == 0:
        c.pop(0)
    if not c:
        raise ValueError("the zero polynomial")
    if c[0] < 0:
        c = [-x for x in c]
    n = len(c) - 1
    if n == 0:
        return RouthResult(True, [c[0]], 0, False)
    row0 = c[0::2]
    row1 = c[1::2]
    width = len(row0)
    row1 = row1 + [sp.Integer(0)] * (width - len(row1))
    rows = [row0, row1]
    zero = False
    for _ in range(n - 1):
        r0, r1 = rows[-2], rows[-1]
        if r1[0] == 0:
            zero = True
            break
        new = [(r1[0] * r0[j + 1] - r0[0] * r1[j + 1]) / r1[0] for j in range(width - 1)]
        new.append(sp.Integer(0))
        rows.append(new)
    first = [r[0] for r in rows]
    if zero:
        changes = sum(1 for x, y in zip(first[:-1], first[1:], strict=True)
                      if x != 0 and y != 0 and (x > 0) != (y > 0))
        return RouthResult(False, first, changes, True)
    changes = sum(1 for x, y in zip(first[:-1], first[1:], strict=True) if (x > 0) != (y > 0))
    return RouthResult(all(x > 0 for x in first), first, changes, False)


@dataclass(frozen=True)
class SPRResult:
    """Strict positive realness of ``G1 = N/D`` (59) for numbers ``k, a, b, K2, g1``.

    Attributes
    ----------
    denominator, numerator : list of Rational
        Coefficients of ``D(s)`` and ``N(s)`` (highest first), exact.
    routh : RouthResult
        Of ``D``: ``G1`` analytic in ``Re s >= 0`` iff Hurwitz.
    re_numerator : list of Rational
        ``P(x)``, the numerator (63) of ``Re G1(j w)`` in ``x = w^2`` (highest first).
    re_positive : bool
        ``P(x) > 0`` for every ``x >= 0``, decided exactly: ``P(0) > 0`` and no real root of
        ``P`` in ``[0, inf)`` (Sturm / real-root isolation of ``sympy.Poly`` with rational
        coefficients).
    bad_frequencies : list of (float, float)
        Isolating intervals in ``w`` of the roots of ``Re G1(j w)`` for ``w >= 0`` (refined to
        1e-9 in ``w^2``; empty when positive).
    min_re : float
        ``min_w Re G1(j w)``, found numerically (log grid and refinement).
    w_at_min : float
    spr : bool
        ``routh.hurwitz and re_positive`` (and ``G1(inf) = 1 > 0`` from the monic ``N``, ``D``).
    """

    denominator: list
    numerator: list
    routh: RouthResult
    re_numerator: list
    re_positive: bool
    bad_frequencies: list
    min_re: float
    w_at_min: float
    spr: bool

    def as_dict(self) -> dict:
        return {
            "spr": self.spr,
            "denominator_hurwitz": self.routh.hurwitz,
            "routh_first_column": [float(x) for x in self.routh.first_column],
            "re_positive": self.re_positive,
            "re_numerator_in_w2": [float(x) for x in self.re_numerator],
            "bad_frequencies": [list(map(float, iv_)) for iv_ in self.bad_frequencies],
            "min_re_G1": _num(self.min_re),
            "w_at_min": _num(self.w_at_min),
        }


@cache
def _G1_polys() -> tuple[sp.Poly, sp.Poly, sp.Poly]:
    """Numerator, denominator of ``G1`` in ``s`` and ``Re`` numerator in ``omega``, derived.

    ``G1`` is the same rational function of ``(k, a, b, K2, g1)`` for every design model (the
    zero dynamics' linear part does not depend on the plant); taken from the cart-pole
    design, whose derivation is the cheapest, and checked equal for the rotary one by the
    tests.
    """
    _, _, sd = design("cartpole")
    num, den = sp.fraction(sp.cancel(sd.G1))
    Np, Dp = sp.Poly(num, laplace_s), sp.Poly(den, laplace_s)
    lc = Dp.LC()
    return sp.Poly(Np.as_expr() / lc, laplace_s), sp.Poly(Dp.as_expr() / lc, laplace_s), \
        sd.re_G1_numerator


def spr_check(k: float, a: float, b: float, K2: float, g1: float) -> SPRResult:
    """Decide exactly whether ``G1(s) = (s^2 (s+b) + K2 k (s+a)) / (s^2 (s+b) + g1 k (s+a))`` is
    strictly positive real.

    ``G1`` is taken from the derived :attr:`~pendgen.symbolic.sliding.SlidingDesign.G1` and its
    ``Re G1(j w)`` numerator from
    :attr:`~pendgen.symbolic.sliding.SlidingDesign.re_G1_numerator` (63);
    the floats are converted to exact rationals (their binary values), so the decision has no
    rounding: Routh on ``D``, then ``P(w^2) > 0`` on ``[0, inf)`` by real-root isolation.
    ``G1(inf) = 1``, so no condition at infinity is needed beyond these.

    Parameters
    ----------
    k, a, b, K2, g1 : float

    Returns
    -------
    SPRResult
    """
    Np, Dp, Rp = _G1_polys()
    vals = {k_sym: exact(k), a_sym: exact(a), b_sym: exact(b), K2_sym: exact(K2),
            g1_sym: exact(g1)}
    N = [exact(sp.sympify(c).subs(vals)) for c in Np.all_coeffs()]
    D = [exact(sp.sympify(c).subs(vals)) for c in Dp.all_coeffs()]
    routh = routh_hurwitz(D)
    R = sp.Poly(Rp.as_expr().subs(vals), omega)
    coeffs = R.all_coeffs()[::-1]  # lowest first, in omega
    if any(c != 0 for c in coeffs[1::2]):
        raise AssertionError("Re G1(j w) numerator has odd powers of w")
    x = sp.Symbol("x")
    P = sp.Poly(sum(c * x**i for i, c in enumerate(coeffs[0::2])), x)
    lc_pos = P.LC() > 0
    n_nonneg = P.count_roots(0, None)
    re_pos = bool(lc_pos and P.eval(0) > 0 and n_nonneg == 0)
    bad = []
    for (lo, hi), _mult in P.intervals(inf=0, eps=sp.Rational(1, 10**9)):
        bad.append((math.sqrt(max(float(lo), 0.0)), math.sqrt(float(hi))))
    # numerical margin
    Nf = np.array([float(c) for c in N])
    Df = np.array([float(c) for c in D])

    def re_g1(w):
        s = 1j * np.asarray(w, dtype=float)
        return np.real(np.polyval(Nf, s) / np.polyval(Df, s))

    scale = max(abs(float(b)), math.sqrt(abs(k * K2)), math.sqrt(abs(k * g1)), abs(a), 1.0)
    ws = np.concatenate([[0.0], np.logspace(-6, 6, 20001) * scale])
    with np.errstate(all="ignore"):
        vals_ = re_g1(ws)
    vals_ = np.where(np.isfinite(vals_), vals_, -np.inf)
    i = int(np.argmin(vals_))
    w_min, m_min = float(ws[i]), float(vals_[i])
    if 0 < i < len(ws) - 1 and math.isfinite(m_min):
        from scipy.optimize import minimize_scalar

        res = minimize_scalar(lambda w: float(re_g1(w)), bounds=(ws[i - 1], ws[i + 1]),
                              method="bounded", options={"xatol": 1e-12 * scale})
        if res.fun < m_min:
            w_min, m_min = float(res.x), float(res.fun)
    return SPRResult(
        denominator=D,
        numerator=N,
        routh=routh,
        re_numerator=P.all_coeffs(),
        re_positive=re_pos,
        bad_frequencies=bad,
        min_re=m_min,
        w_at_min=w_min,
        spr=bool(routh.hurwitz and re_pos),
    )


# ------------------------------------------------------------------------------------------
# (60), (64)-(66) and a feasible choice
# ------------------------------------------------------------------------------------------


def sliding_conditions(k: float, a: float, b: float, K2: float, g1: float,
                       k_rtol: float = 1e-3) -> list[Condition]:
    """The paper's conditions on ``k, a, b`` for the sector ``[g1, K2]``.

    (60) (``k > 0``, ``b > a > 0``: ``D`` Hurwitz) and (64) (``b^2 > k (K2 + g1)``, ``K2 g1 k^2 >
    b k a (K2 + g1)``: every coefficient of (63) positive) are required; (66) -- one way to meet
    (64), with ``k = K2 + g1`` -- is reported with ``required = False`` (``k`` equal to
    ``K2 + g1`` within the relative tolerance ``k_rtol``).

    Parameters
    ----------
    k, a, b : float
        The sliding variable's parameters (33)/(98).
    K2, g1 : float
        The sector.
    k_rtol : float
        Tolerance of the equality in (66).

    Returns
    -------
    list of Condition
        Ids ``60.1``, ``60.2``, ``64.1``, ``64.2``, ``66.1`` ... ``66.4``, and ``sector`` (``K2 >
        g1 > 0``, required, without which (66) cannot be met).
    """
    s = K2 + g1
    return [
        Condition("sector", "K2 > g1 > 0", K2 > g1 > 0, K2, g1),
        Condition("60.1", "k > 0", k > 0, k, 0.0),
        Condition("60.2", "b > a > 0", b > a > 0, b, a),
        Condition("64.1", "b^2 > k (K2 + g1)", b * b > k * s, b * b, k * s),
        Condition("64.2", "K2 g1 k^2 > b k a (K2 + g1)", K2 * g1 * k * k > b * k * a * s,
                  K2 * g1 * k * k, b * k * a * s),
        Condition("66.1", "b > a > 0", b > a > 0, b, a, required=False),
        Condition("66.2", "k = K2 + g1", abs(k - s) <= k_rtol * s, k, s, required=False),
        Condition("66.3", "b > K2 + g1", b > s, b, s, required=False),
        Condition("66.4", "a b < K2 g1", a * b < K2 * g1, a * b, K2 * g1, required=False),
    ]


@dataclass(frozen=True)
class SlidingParameters:
    """A choice of ``(k, a, b)`` and the rule it came from."""

    k: float
    a: float
    b: float
    rule: str

    def as_dict(self) -> dict:
        return {"k": self.k, "a": self.a, "b": self.b, "rule": self.rule}


def feasible_sliding_parameters(K2: float, g1: float, margin: float = 1.1,
                                a_fraction: float = 0.5) -> SlidingParameters:
    """``(k, a, b)`` meeting (66), hence (60) and (64), for the sector ``[g1, K2]``.

    ``k = K2 + g1``, ``b = margin (K2 + g1)``, ``a = a_fraction K2 g1 / b``. Then ``b > K2 + g1``
    (``margin > 1``), ``a b = a_fraction K2 g1 < K2 g1`` (``a_fraction < 1``), and ``b > a``
    because ``b^2 = margin^2 (K2 + g1)^2 >= 4 margin^2 K2 g1 > a_fraction K2 g1 = a b``.

    Parameters
    ----------
    K2, g1 : float
        Upper and lower sector slopes, ``K2 >= g1 > 0``.
    margin : float
        ``b / (K2 + g1)``, > 1.
    a_fraction : float
        ``a b / (K2 g1)``, in (0, 1).

    Returns
    -------
    SlidingParameters

    Raises
    ------
    ValueError
        For ``g1 <= 0``, ``K2 < g1``, ``margin <= 1`` or ``a_fraction`` outside (0, 1).

    Examples
    --------
    >>> p = feasible_sliding_parameters(200.0, 100.0)
    >>> p.k, round(p.b, 6), round(p.a, 6)
    (300.0, 330.0, 30.30303)
    """
    if not (g1 > 0 and K2 >= g1):
        raise ValueError(f"need K2 >= g1 > 0 (got K2 = {K2}, g1 = {g1})")
    if not margin > 1:
        raise ValueError(f"margin must be > 1 (got {margin})")
    if not 0 < a_fraction < 1:
        raise ValueError(f"a_fraction must be in (0, 1) (got {a_fraction})")
    k = K2 + g1
    b = margin * (K2 + g1)
    a = a_fraction * K2 * g1 / b
    conds = sliding_conditions(k, a, b, K2, g1)
    failed = [c.id for c in conds if not c.holds]
    if failed:  # pragma: no cover - excluded by the argument above, up to rounding
        raise ValueError(f"rounding broke {failed} for K2 = {K2}, g1 = {g1}")
    rule = (f"(66): k = K2 + g1, b = {margin:g} (K2 + g1), a = {a_fraction:g} K2 g1 / b")
    return SlidingParameters(k=float(k), a=float(a), b=float(b), rule=rule)


# ------------------------------------------------------------------------------------------
# Disturbance estimate for the super-twisting gains
# ------------------------------------------------------------------------------------------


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
        raise InputError("disturbance amplitude and frequency must be >= 0 and the "
                         "uncertainty in [0, 1)")
    model, rf, sd = design(model_name)
    states = model.states
    gvals = {k_sym: float(sliding["k"]), a_sym: float(sliding["a"]), b_sym: float(sliding["b"])}
    psyms = [p for p in model.params]
    nominal = {p: float(params[str(p)]) for p in psyms}
    s_expr = sd.s.subs(gvals).subs(nominal)
    grad_s = sp.Matrix([s_expr]).jacobian(states)
    u_nom = sd.control.subs({v_sym: 0, **gvals}).subs(nominal)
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
        """d with v = 0 and d1 = 0, and the true x', at the columns of x."""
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


# ------------------------------------------------------------------------------------------
# Linear check at the upright equilibrium
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LinearResult:
    """Eigenvalues of one controller's loop linearized at the upright equilibrium.

    Attributes
    ----------
    controller : str
        ``stsmc``, ``smc``, ``lqr``, ``pd``.
    model : str
        The model the loop is linearized on.
    eigenvalues : list of complex
        Of the full linearized loop.
    decisive : list of complex
        The eigenvalues that decide local stability (for the super-twisting loop, without
        the marginal one along ``s``, which the finite-time reaching handles).
    stable : bool
        ``max Re(decisive) < 0``.
    predicted : list of complex
        For the sliding loops: roots of ``s^2 (s + b) + g1 k (s + a)`` (the reduced-order
        sliding dynamics) plus the surface pole; empty otherwise.
    what : str
        Precisely what is linearized.
    gain : list of list of float
        The linear state feedback ``u = -K x`` (LQR) or the control law's Jacobian
        ``u ~ J x`` (sliding).
    """

    controller: str
    model: str
    eigenvalues: list
    decisive: list
    stable: bool
    predicted: list
    what: str
    gain: list

    def as_dict(self) -> dict:
        def cx(z):
            return [float(np.real(z)), float(np.imag(z))]

        return {
            "controller": self.controller,
            "model": self.model,
            "eigenvalues": [cx(z) for z in self.eigenvalues],
            "decisive": [cx(z) for z in self.decisive],
            "predicted": [cx(z) for z in self.predicted],
            "max_real": float(max(np.real(self.decisive))) if self.decisive else None,
            "stable": self.stable,
            "what": self.what,
            "gain": self.gain,
        }


def _vectorized(args: Sequence[sp.Symbol], exprs: Sequence[sp.Expr]) -> Callable:
    """``fun(*arrays) -> list of arrays``, every output broadcast to the inputs' shape."""
    funs = [sp.lambdify(list(args), e, "numpy") for e in exprs]

    def fun(*vals):
        shape = np.broadcast(*[np.asarray(v) for v in vals]).shape
        return [np.broadcast_to(np.asarray(f(*vals), dtype=float), shape) for f in funs]

    return fun


def _jacobian_at_zero(fun: Callable, n: int) -> np.ndarray:
    """Jacobian at 0 by complex step (exact to rounding for analytic ``fun``)."""
    h = 1e-30
    J = np.zeros(n)
    for j in range(n):
        x = np.zeros(n, dtype=complex)
        x[j] = 1j * h
        val = complex(fun(x))
        if not np.isfinite(val):  # pragma: no cover - fall back to central differences
            e = np.zeros(n)
            e[j] = 1e-7
            J[j] = (float(fun(e)) - float(fun(-e))) / 2e-7
        else:
            J[j] = val.imag / h
    return J


def _sorted(eigs) -> list:
    return sorted((complex(z) for z in eigs), key=lambda z: (z.real, z.imag))


def _sliding_feedback(model_name: str, params: Mapping[str, float], k: float, a: float,
                      b: float, c: float) -> np.ndarray:
    """Jacobian at 0 of the control law with ``v = -c s``, on the model's state order."""
    model, rf, sd = design(model_name)
    gv = {k_sym: k, a_sym: a, b_sym: b}
    law = sd.control.subs(v_sym, -c * sd.s).subs(gv)
    law = law.subs(_param_subs(law, params))
    fun = sp.lambdify([model.states], law, "numpy")
    return _jacobian_at_zero(lambda x: fun(list(x)), len(model.states))


def sliding_linear_check(system: str, params: Mapping[str, float], k: float, a: float,
                         b: float, c: float, controller: str) -> list[LinearResult]:
    """Linearize the sliding-mode loop at upright, on each design model and (spherical) the
    coupled spherical model.

    The control law is the derived one
    (:attr:`~pendgen.symbolic.sliding.SlidingDesign.control`) with
    ``v = -c s``: the equivalent control (``s' = 0``) plus a linear reaching term. On the
    design model ``s' = -c s`` exactly, so the linear loop's eigenvalues are ``-c`` (the surface
    pole) and the three of the sliding dynamics, the roots of ``s^2 (s + b) + g1 k (s + a)`` =
    ``1 + g1 G0`` (the Lur'e system (55)-(57) with ``psi`` replaced by its slope ``g1`` at 0).
    ``c = 0`` is the super-twisting case: the term ``-lambda |s|^(1/2) sgn s + v1`` is not
    differentiable at ``s = 0``, so only the equivalent control is linearized; the eigenvalue 0
    along ``s`` is left to the finite-time reaching and only the sliding dynamics decide.

    Parameters
    ----------
    system : {"rotary", "spherical"}
    params : mapping
    k, a, b : float
    c : float
        Linear reaching gain (``q`` of the conventional SMC; 0 for the super-twisting).
    controller : str
        Label.

    Returns
    -------
    list of LinearResult
        One per design model; for ``spherical`` also the loop on the coupled ``spherical``
        model with both axes' laws.
    """
    out = []
    gains_by_model = {}
    for name in DESIGN_MODELS[system]:
        model, rf, sd = design(name)
        A, B = model.linearize()
        An, Bn = _num_matrix(A, params), _num_matrix(B, params)
        J = _sliding_feedback(name, params, k, a, b, c)
        gains_by_model[name] = J
        eig = _sorted(np.linalg.eigvals(An + Bn @ J[None, :]))
        g1 = float(sd.g1.subs(_param_subs(sd.g1, params)))
        red = _sorted(np.roots([1.0, b, g1 * k, g1 * k * a]))
        predicted = _sorted([*red, -c])
        if c > 0:
            decisive = eig
        else:
            # drop the eigenvalue closest to 0 (the s direction)
            i0 = int(np.argmin(np.abs(eig)))
            decisive = [z for i, z in enumerate(eig) if i != i0]
        stable = bool(max(z.real for z in decisive) < 0)
        what = (
            f"{name} model, u = derived control law with v = -{c:g} s (equivalent control + "
            "linear reaching); eigenvalues = {-c} + roots of s^2 (s+b) + g1 k (s+a)"
            if c > 0 else
            f"{name} model, u = equivalent control (v = 0; the super-twisting term is not "
            "differentiable at s = 0): eigenvalue 0 along s (finite-time reaching), the others "
            "= roots of s^2 (s+b) + g1 k (s+a), the linear sliding dynamics"
        )
        out.append(LinearResult(controller, name, eig, decisive, stable, predicted, what,
                                [J.tolist()]))
    if system == "spherical":
        model = get_model("spherical")
        A, B = model.linearize()
        An, Bn = _num_matrix(A, params), _num_matrix(B, params)
        Kc = np.zeros((2, len(model.states)))
        names = model.state_names
        for row, name in enumerate(DESIGN_MODELS[system]):
            dm = design(name)[0]
            for j, nm in enumerate(dm.state_names):
                Kc[row, names.index(nm)] = gains_by_model[name][j]
        eig = _sorted(np.linalg.eigvals(An + Bn @ Kc))
        if c > 0:
            decisive = eig
        else:
            idx = np.argsort(np.abs(eig))[:2]
            decisive = [z for i, z in enumerate(eig) if i not in set(idx.tolist())]
        stable = bool(max(z.real for z in decisive) < 0)
        pred = sorted((z for r in out for z in r.predicted), key=lambda z: (z.real, z.imag))
        out.append(LinearResult(
            controller, "spherical", eig, decisive, stable, pred,
            "coupled spherical model (15)-(18) linearized at upright, Fx and Fy from the "
            "per-axis cart-pole laws (98)-(104)" + (" with v = 0" if c == 0 else
                                                    f" with v = -{c:g} s"),
            Kc.tolist()))
    return out


def lqr_linear_check(system: str, params: Mapping[str, float], Q: Sequence[float],
                     R: Sequence[float]) -> LinearResult:
    """LQR on the linearized design model, ``K = control.lqr(A, B, diag(Q), diag(R))``.

    The model is ``rotary`` (x = [beta, phi, beta_dot, phi_dot]) or ``spherical`` (x = [x, alpha,
    y, beta, x_dot, alpha_dot, y_dot, beta_dot]); the loop ``A - B K``.
    """
    import control

    model = get_model(system)
    A, B = model.linearize()
    An, Bn = _num_matrix(A, params), _num_matrix(B, params)
    if len(Q) != An.shape[0] or len(R) != Bn.shape[1]:
        raise InputError(f"lqr: Q needs {An.shape[0]} and R {Bn.shape[1]} entries")
    K, _, _ = control.lqr(An, Bn, np.diag(Q), np.diag(R))
    K = np.asarray(K, dtype=float)
    eig = _sorted(np.linalg.eigvals(An - Bn @ K))
    return LinearResult(
        "lqr", system, eig, eig, bool(max(z.real for z in eig) < 0), [],
        f"{system} model linearized at upright, u = -K x, K = control.lqr(A, B, diag(Q), "
        f"diag(R)), x = {model.state_names}",
        K.tolist())


def pd_linear_check(system: str, params: Mapping[str, float],
                    pd: Mapping[str, float]) -> list[LinearResult]:
    """The decoupled PD loops: translation (42) for the rotary system (``Mt s^2 + K1 s + K2``
    per axis, the robot with the pendulum as one mass) and rotation (105) for the spherical
    one (``ICzz s^2 + Kphi1 s + Kphi2``)."""
    out = []
    if system == "rotary":
        mass = float(params["Mt"])
        for ax in ("x", "y"):
            K1, K2_ = float(pd[f"K{ax}1"]), float(pd[f"K{ax}2"])
            eig = _sorted(np.roots([mass, K1, K2_]))
            out.append(LinearResult(
                "pd", f"translation-{ax}", eig, eig, bool(max(z.real for z in eig) < 0), [],
                f"(42) F{ax} = -K{ax}1 {ax}_dot - K{ax}2 {ax} on Mt {ax}'' = F{ax}; decoupled "
                "from the pendulum in the design model (robot centre fixed)", [[K1, K2_]]))
    else:
        inertia = float(params["ICzz"])
        K1, K2_ = float(pd["Kphi1"]), float(pd["Kphi2"])
        eig = _sorted(np.roots([inertia, K1, K2_]))
        out.append(LinearResult(
            "pd", "rotation-phi", eig, eig, bool(max(z.real for z in eig) < 0), [],
            "(105) tau = -Kphi1 phi_dot - Kphi2 phi on ICzz phi'' = tau (rotation decoupled at "
            "upright)", [[K1, K2_]]))
    return out


def linear_check(system: str, params: Mapping[str, float],
                 gains: Mapping[str, Mapping]) -> list[LinearResult]:
    """Every controller's linearized loop at upright (see the ``*_linear_check`` functions).

    Parameters
    ----------
    system : {"rotary", "spherical"}
    params : mapping
        Parameter values.
    gains : mapping
        As returned by :func:`~pendgen.core.gains.load_gains`.

    Returns
    -------
    list of LinearResult
        ``stsmc`` (v = 0), ``smc`` (v = -q s), ``lqr`` and ``pd``.
    """
    if system not in DESIGN_MODELS:
        raise InputError(f"unknown system {system!r}; known systems: {', '.join(DESIGN_MODELS)}")
    out = []
    st = gains["stsmc"]
    out += sliding_linear_check(system, params, st["k"], st["a"], st["b"], 0.0, "stsmc")
    sm = gains["smc"]
    out += sliding_linear_check(system, params, sm["k"], sm["a"], sm["b"], float(sm["q"]), "smc")
    out.append(lqr_linear_check(system, params, gains["lqr"]["Q"], gains["lqr"]["R"]))
    out += pd_linear_check(system, params, gains["pd"])
    return out
