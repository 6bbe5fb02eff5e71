"""Strict positive realness of ``G1`` (59), decided exactly, and the Routh test it uses.

:func:`spr_check` decides whether ``G1`` is strictly positive real: Routh test of its
denominator (:func:`routh_hurwitz`) and ``Re G1(j w) > 0`` by real-root isolation of the
numerator (63) in ``w^2``, both in exact rationals; the numerical margin ``min Re G1(j w)``
is reported beside the decision.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from pendgen.core.project import per_project
from pendgen.design.stability.condition import exact, json_number
from pendgen.design.stability.derived import design
from pendgen.symbolic.sliding import K2 as K2_sym
from pendgen.symbolic.sliding import a as a_sym
from pendgen.symbolic.sliding import b as b_sym
from pendgen.symbolic.sliding import g1 as g1_sym
from pendgen.symbolic.sliding import k as k_sym
from pendgen.symbolic.sliding import laplace_s, omega

__all__ = ["RouthResult", "SPRResult", "routh_hurwitz", "spr_check"]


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
        changes = sum(
            1
            for x, y in zip(first[:-1], first[1:], strict=True)
            if x != 0 and y != 0 and (x > 0) != (y > 0)
        )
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
        """Return the decision as JSON (see ``pendgen check-gains --format json``)."""
        return {
            "spr": self.spr,
            "denominator_hurwitz": self.routh.hurwitz,
            "routh_first_column": [float(x) for x in self.routh.first_column],
            "re_positive": self.re_positive,
            "re_numerator_in_w2": [float(x) for x in self.re_numerator],
            "bad_frequencies": [list(map(float, iv_)) for iv_ in self.bad_frequencies],
            "min_re_G1": json_number(self.min_re),
            "w_at_min": json_number(self.w_at_min),
        }


@per_project
def _G1_polys(model: str) -> tuple[sp.Poly, sp.Poly, sp.Poly]:
    """Numerator, denominator of ``G1`` in ``s`` and ``Re`` numerator in ``omega``, derived.

    From the sliding design of ``model``, the one the numbers belong to: ``G1`` comes out the
    same rational function of ``(k, a, b, K2, g1)`` for every design model the tests derive
    (the zero dynamics' linear part does not depend on the plant), but the decision is that
    of the design being checked, not of another one that happens to agree.
    """
    _, _, sd = design(model)
    num, den = sp.fraction(sp.cancel(sd.G1))
    Np, Dp = sp.Poly(num, laplace_s), sp.Poly(den, laplace_s)
    lc = Dp.LC()
    return (
        sp.Poly(Np.as_expr() / lc, laplace_s),
        sp.Poly(Dp.as_expr() / lc, laplace_s),
        sd.re_G1_numerator,
    )


def spr_check(k: float, a: float, b: float, K2: float, g1: float, *, model: str) -> SPRResult:
    """Decide exactly whether ``G1`` (59) of the design ``model`` is strictly positive real.

    ``G1(s) = (s^2 (s+b) + K2 k (s+a)) / (s^2 (s+b) + g1 k (s+a))``.

    ``G1`` is taken from the derived :attr:`~pendgen.symbolic.sliding.SlidingDesign.G1` and its
    ``Re G1(j w)`` numerator from
    :attr:`~pendgen.symbolic.sliding.SlidingDesign.re_G1_numerator` (63);
    the floats are converted to exact rationals (their binary values), so the decision has no
    rounding: Routh on ``D``, then ``P(w^2) > 0`` on ``[0, inf)`` by real-root isolation.
    ``G1(inf) = 1``, so no condition at infinity is needed beyond these.

    Parameters
    ----------
    k, a, b, K2, g1 : float
    model : str
        The sliding model whose design ``G1`` is taken from (one of a system's
        ``sliding_models``; the sector bound ``K2`` and ``g1`` are that model's).

    Returns
    -------
    SPRResult
    """
    Np, Dp, Rp = _G1_polys(model)
    vals = {k_sym: exact(k), a_sym: exact(a), b_sym: exact(b), K2_sym: exact(K2), g1_sym: exact(g1)}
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
        from scipy.optimize import minimize_scalar  # only when refining: keeps import light

        res = minimize_scalar(
            lambda w: float(re_g1(w)),
            bounds=(ws[i - 1], ws[i + 1]),
            method="bounded",
            options={"xatol": 1e-12 * scale},
        )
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
