"""The sector ``[g1, K2]`` of the zero dynamics' nonlinearity ``psi = H tan(q_u)``.

:func:`sector_bound_K2` gives a rigorous upper bound ``K2`` of ``psi / q_u`` over the design
box (and a rigorous lower bound of its infimum, for the lower sector edge ``g1``) by interval
arithmetic; its docstring states the argument. :func:`sector_for` does so for every design
model of a system, with ``g1`` from the derived design.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Mapping
from dataclasses import dataclass
from itertools import product

import numpy as np
import sympy as sp
from mpmath import iv

from pendgen.core.errors import InputError
from pendgen.core.registry import get_system
from pendgen.design.stability.derived import design, substitute

__all__ = ["SectorBound", "sector_bound_K2", "sector_for"]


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
        """Return the bounds as JSON (the fields by name)."""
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
    *,
    rtol: float = 1e-9,
    n_initial: int = 256,
    max_intervals: int = 200_000,
) -> SectorBound:
    """Bound ``psi/q_u = H tan(q_u)/q_u`` rigorously over ``|q_u| <= angle_max`` and the rates.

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
    Hn = sp.expand(substitute(H, params))
    rates = sorted(rate_bounds, key=str)
    left = Hn.free_symbols - set(rates) - {angle}
    if left:
        raise InputError(
            f"H still depends on {sorted(map(str, left))}: give their bounds or values"
        )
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
                (
                    c
                    * sp.Mul(
                        *[rr**e for j, (rr, e) in enumerate(zip(rates, m, strict=True)) if j != i]
                    )
                )
                for m, c in zip(poly.monoms(), poly.coeffs(), strict=True)
                if m[i] == 2
            )
            lo = _enclose_min(
                sp.sympify(coeff),
                angle,
                full_range,
                {rr: iv.mpf([0, bounds[rr]]) for rr in rates if rr != r},
            )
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
        ub, smp = _branch_and_bound(
            Hn, angle, env_for(vert), rtol, n_initial, max_intervals, upper=True
        )
        hi_bound, hi_sample = max(hi_bound, ub), max(hi_sample, smp)
    lo_bound, lo_sample = math.inf, math.inf
    for vert in vertices_lo:
        lb, smp = _branch_and_bound(
            Hn, angle, env_for(vert), rtol, n_initial, max_intervals, upper=False
        )
        lo_bound, lo_sample = min(lo_bound, lb), min(lo_sample, smp)

    if multiaffine:
        mono = ", ".join(f"{k}: {'yes' if v else 'no'}" for k, v in monotone.items()) or "-"
        step1 = (
            "H is affine in each squared rate (checked on the derived expression), so the "
            f"extremes over the rates are at vertices of the squared-rate box; coefficient of "
            f"each squared rate proven >= 0 over the angle range (monotone) - {mono}"
        )
    else:
        step1 = (
            "H is not affine in the squared rates: the rates enter the interval "
            "enclosure as intervals and are branched on (relative slack 1e-3)"
        )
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


def _enclose_min(
    expr: sp.Expr, angle: sp.Symbol, qrange: tuple[float, float], env: dict, pieces: int = 512
) -> float:
    """Return a rigorous lower bound of ``expr`` over ``angle in qrange`` (others from ``env``)."""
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


def sector_for(
    system: str,
    params: Mapping[str, float],
    design_gains: Mapping[str, float],
    *,
    rtol: float = 1e-9,
) -> dict[str, tuple[SectorBound, float]]:
    """Return ``K2`` and ``g1`` of each design model of ``system``.

    Parameters
    ----------
    system : str
        A declared system (a built-in one or the active project's).
    params : mapping
        Parameter values (``Parameters.values``).
    design_gains : mapping
        The gains' ``design`` table: ``angle_max``, ``rate_max`` (the unactuated angle's rate)
        and, for the rotary system, ``phi_rate_max``.
    rtol : float
        Relative slack of the branch and bound (:func:`sector_bound_K2`).

    Returns
    -------
    dict
        Design model name -> ``(SectorBound, g1)`` with ``g1`` from ``sliding_design(...).g1``
        at the parameters.
    """
    out = {}
    for name in get_system(system).sliding_models:
        _, rf, sd = design(name)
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
        sb = sector_bound_K2(
            rf.H, sd.qu, float(design_gains["angle_max"]), bounds, params, rtol=rtol
        )
        g1 = float(substitute(sd.g1, params))
        out[name] = (sb, g1)
    return out
