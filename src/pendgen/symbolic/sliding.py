"""Sliding-mode design on a regular form, derived symbolically.

From a :class:`~pendgen.symbolic.regular_form.RegularForm` and the coupled sliding variable
(33)/(98)

    s = k (z' + a z) + (q_u' + b q_u)

this module derives, for any model handed to it:

* ``s_dot = drift(x) + gain(x) * u`` (34)/(99);
* the input that makes ``s_dot = v`` for a chosen ``v`` -- the correct counterpart of the
  paper's torque (41) and force (104);
* the linear part of the zero dynamics on ``s = 0`` as a Lur'e system with input
  ``u_z = -H tan(q_u)``: its transfer function ``G0(s)`` (58), the loop transformation
  ``G1 = (1 + K2 G0) / (1 + g1 G0)`` (59) and the numerator of ``Re G1(j w)`` (63);
* the lower sector slope ``g1`` of ``H tan(q_u)`` at the origin.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import sympy as sp

from pendgen.core.project import per_project
from pendgen.symbolic.models import get_model
from pendgen.symbolic.regular_form import RegularForm, regular_form

__all__ = ["SlidingDesign", "sliding_design", "sliding_of", "laplace_s", "omega"]

laplace_s = sp.Symbol("s")
omega = sp.Symbol("omega", real=True)
k, a, b = sp.symbols("k a b", positive=True)
v = sp.Symbol("v", real=True)
K2, g1 = sp.symbols("K2 g1", positive=True)


@dataclass(frozen=True)
class SlidingDesign:
    """The sliding surface, its dynamics and the law that imposes ``s_dot = v``.

    Attributes
    ----------
    rf : RegularForm
    states : list of Symbol
        ``[q_u, q_a, q_u_dot, q_a_dot]`` as plain symbols (the model's order is kept by the
        callers; this is only what the expressions use).
    """

    rf: RegularForm
    qu: sp.Symbol
    qud: sp.Symbol

    @cached_property
    def s(self) -> sp.Expr:
        """The coupled sliding variable (33)/(98)."""
        return k * (self.rf.z_dot + a * self.rf.z) + (self.qud + b * self.qu)

    @cached_property
    def s_dot_drift(self) -> sp.Expr:
        """Input-free part of ``s_dot``: ``k (z'' + a z') + v_s_drift + b q_u'``."""
        return k * (self.rf.z_ddot + a * self.rf.z_dot) + self.rf.v_s_drift + b * self.qud

    @property
    def s_dot_gain(self) -> sp.Expr:
        """Input gain of ``s_dot`` (= that of ``q_u''``)."""
        return self.rf.v_s_gain

    @cached_property
    def control(self) -> sp.Expr:
        """The input ``u`` that gives ``s_dot = v`` on the design model ((41), (104))."""
        return (v - self.s_dot_drift) / self.s_dot_gain

    @cached_property
    def g1(self) -> sp.Expr:
        """Slope of ``H tan(q_u)`` at ``q_u = 0`` with the rates at zero.

        The sector's lower bound (``g/Rc`` rotary, ``g`` cart-pole).
        """
        rest = {sym: 0 for sym in self.rf.z_ddot.free_symbols if str(sym).endswith("_dot")}
        return sp.simplify(sp.limit(self.rf.z_ddot.subs(rest) / self.qu, self.qu, 0))

    @cached_property
    def lure(self) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
        """``(A, B, C)`` of the zero dynamics' linear part, states ``(q_u, q_u', z)``.

        On ``s = 0`` (with ``s_dot = 0``): ``z' = -a z - (q_u' + b q_u)/k`` and
        ``q_u'' = -b q_u' - k (z'' + a z')`` where ``z'' = H tan q_u = -u_z``.
        """
        x1, x2, x3, uz = sp.symbols("x1 x2 x3 u_z", real=True)
        zdot = -a * x3 - (x2 + b * x1) / k
        x2dot = -b * x2 - k * (-uz + a * zdot)
        f = sp.Matrix([x2, sp.expand(x2dot), zdot])
        X = [x1, x2, x3]
        return f.jacobian(X), f.jacobian([uz]), sp.Matrix([[1, 0, 0]])

    @cached_property
    def G0(self) -> sp.Expr:
        """Transfer function from ``u_z`` to ``q_u`` of the zero dynamics (58)."""
        A, B, C = self.lure
        G = (C * (laplace_s * sp.eye(3) - A).inv() * B)[0, 0]
        return sp.factor(sp.cancel(G))

    @cached_property
    def G1(self) -> sp.Expr:
        """``(1 + K2 G0) / (1 + g1 G0)`` as one rational function (59)."""
        return sp.factor(sp.cancel((1 + K2 * self.G0) / (1 + g1 * self.G0)))

    @cached_property
    def re_G1_numerator(self) -> sp.Poly:
        """Numerator of ``Re G1(j w)`` over the positive ``|D(j w)|^2``, a polynomial in w (63)."""
        num, den = sp.fraction(sp.cancel(self.G1))
        Nj = sp.expand(num.subs(laplace_s, sp.I * omega))
        Dj = sp.expand(den.subs(laplace_s, sp.I * omega))
        re = sp.expand(sp.re(sp.expand(Nj * sp.conjugate(Dj))))
        # The numerator and denominator of G1 are monic up to a common factor; normalize so
        # that the leading coefficient is 1 like (63).
        p = sp.Poly(re, omega)
        return sp.Poly(sp.expand(re / p.LC()), omega)

    @cached_property
    def re_G1_denominator(self) -> sp.Expr:
        """``|D(j w)|^2`` (62), normalized like :attr:`re_G1_numerator`."""
        num, den = sp.fraction(sp.cancel(self.G1))
        Dj = sp.expand(den.subs(laplace_s, sp.I * omega))
        mag = sp.expand(Dj * sp.conjugate(Dj))
        return sp.expand(mag / sp.Poly(mag, omega).LC())


def sliding_design(rf: RegularForm) -> SlidingDesign:
    """The sliding-mode design on regular form ``rf`` (see the module docstring).

    Examples
    --------
    >>> from pendgen.symbolic.models import get_model
    >>> from pendgen.symbolic.regular_form import regular_form
    >>> d = sliding_design(regular_form(get_model("cartpole")))
    >>> d.G0
    k*(a + s)/(s**2*(b + s))
    """
    qu = sp.Symbol(rf.unactuated, real=True)
    qud = sp.Symbol(f"{rf.unactuated}_dot", real=True)
    return SlidingDesign(rf=rf, qu=qu, qud=qud)


@per_project
def sliding_of(model_name: str) -> SlidingDesign:
    """The sliding design on the regular form of model ``model_name``, derived once per project."""
    return sliding_design(regular_form(get_model(model_name)))
