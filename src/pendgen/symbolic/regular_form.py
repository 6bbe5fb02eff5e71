"""Regular form of an underactuated two-coordinate system, derived automatically.

For a model with one unactuated coordinate ``q_u`` and one actuated ``q_a`` whose unactuated
equation reads ``m_uu(q_u) q_u'' + m_ua(q_u) q_a'' + f_u(q, q') = 0``, the change of variables

    z = q_a - varphi(q_u),   varphi'(q_u) = -m_uu(q_u) / m_ua(q_u)

makes ``z''`` free of the input: substituting ``q_a''`` from the unactuated equation, the
``q_u''`` terms cancel by the choice of ``varphi'``. ``varphi`` is integrated symbolically;
``z''`` is then returned as ``H tan(q_u)`` where it has that form. This is the paper's
(26)-(30) for the rotary pendulum and (91)-(95) for the cart-pole, but nothing here knows
those models.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import sympy as sp

from pendgen.core.errors import InputError
from pendgen.symbolic.mechanics import LagrangianModel

__all__ = ["RegularForm", "regular_form"]


@dataclass(frozen=True)
class RegularForm:
    """The regular form ``z'' = H tan(q_u)``, ``q_u'' = v_s(x, u)``.

    Attributes
    ----------
    unactuated, actuated : str
        Names of ``q_u`` and ``q_a``.
    varphi : Expr
        ``varphi(q_u)`` (``varphi(0) = 0``).
    dvarphi : Expr
        ``varphi'(q_u) = -m_uu / m_ua``.
    z, z_dot, z_ddot : Expr
        The new coordinate, its rate and its acceleration (free of the input).
    H : Expr or None
        ``z'' / tan(q_u)`` when that is regular at ``q_u = 0``, else None.
    v_s : Expr
        ``q_u''`` as a function of the state and the input (affine in the input).
    v_s_drift, v_s_gain : Expr
        ``v_s = v_s_drift + v_s_gain * u``.
    """

    unactuated: str
    actuated: str
    input: sp.Symbol
    varphi: sp.Expr
    dvarphi: sp.Expr
    z: sp.Expr
    z_dot: sp.Expr
    z_ddot: sp.Expr
    H: sp.Expr | None
    v_s: sp.Expr
    v_s_drift: sp.Expr
    v_s_gain: sp.Expr


def _simplify_trig(e: sp.Expr) -> sp.Expr:
    """Targeted simplification: cancel, then trigsimp; never a blind ``simplify``."""
    e = sp.cancel(sp.together(e))
    return sp.factor_terms(sp.trigsimp(e))


def _integrate_from_zero(f: sp.Expr, x: sp.Symbol) -> sp.Expr:
    """``int_0^x f`` in a real closed form, checked by differentiation.

    Negative powers of ``cos`` are rewritten as ``sec`` first so that SymPy's manual
    integrator returns real forms such as ``log(tan(x) + sec(x))`` rather than logarithms
    of negative numbers.
    """
    t = sp.Dummy("t", real=True)
    g = f.subs(x, t)
    g_sec = g.replace(
        lambda e: e.is_Pow and e.base.func == sp.cos and e.exp.is_negative,
        lambda e: sp.sec(e.base.args[0]) ** (-e.exp),
    )
    prim = sp.integrate(g_sec, t, manual=True)
    if prim.has(sp.Integral) or prim.has(sp.I):
        prim = sp.integrate(g, t)
    if prim.has(sp.Integral):
        raise InputError(f"cannot integrate varphi' = {f} in closed form")
    F = prim.subs(t, x) - prim.subs(t, 0)
    residual = sp.diff(F, x) - f
    if sp.simplify(residual.rewrite(sp.cos)) != 0:
        raise InputError(f"integration of varphi' = {f} failed its check")
    if F.has(sp.I):
        raise InputError(f"varphi = {F} is not real")
    return F


def regular_form(model: LagrangianModel, unactuated: str | None = None) -> RegularForm:
    """Derive the regular form of a two-coordinate model with one unactuated coordinate.

    Parameters
    ----------
    model : LagrangianModel
        Exactly two coordinates and one input.
    unactuated : str, optional
        The unactuated coordinate; found from the input matrix when omitted.

    Returns
    -------
    RegularForm

    Raises
    ------
    InputError
        When the model is not of that shape, or ``m_uu / m_ua`` depends on more than
        ``q_u`` (then no ``varphi(q_u)`` exists).

    Examples
    --------
    >>> from pendgen.symbolic.models import get_model
    >>> rf = regular_form(get_model("cartpole"))
    >>> rf.unactuated, rf.actuated
    ('alpha', 'x')
    """
    with _fixed_sympy_random():
        return _regular_form(model, unactuated)


@contextmanager
def _fixed_sympy_random(seed: int = 0) -> Iterator[None]:
    """SymPy's random generator seeded for the derivation, its state restored after.

    ``simplify``/``trigsimp`` factor polynomials by Wang's algorithm, which draws evaluation
    points from ``sympy.core.random``'s process-wide generator, seeded from the system, so
    each process takes its own path. The rotary's regular form usually takes 2 s; one
    clean-clone test run spent minutes in that factoring. Seeded, every process takes the
    same path.
    """
    from sympy.core import random as sympy_random

    state = sympy_random.rng.getstate(), sympy_random._assumptions_rng.getstate()
    sympy_random.seed(seed)
    try:
        yield
    finally:
        sympy_random.rng.setstate(state[0])
        sympy_random._assumptions_rng.setstate(state[1])


def _regular_form(model: LagrangianModel, unactuated: str | None) -> RegularForm:
    names = model.coordinate_names
    if len(names) != 2 or len(model.inputs) != 1:
        raise InputError(
            f"regular form needs two coordinates and one input; {model.name} has "
            f"{len(names)} coordinates and {len(model.inputs)} inputs"
        )
    if unactuated is None:
        un = model.unactuated
        if len(un) != 1:
            raise InputError(f"{model.name}: expected one unactuated coordinate, found {un}")
        iu = un[0]
    else:
        iu = names.index(unactuated)
    ia = 1 - iu
    qu, qa = model.qs[iu], model.qs[ia]
    qud, qad = model.qds[iu], model.qds[ia]
    qudd, qadd = model.qdds[iu], model.qdds[ia]
    u = model.inputs[0]

    eq_u = model.equations[iu]
    if eq_u.has(u):
        raise InputError(f"{model.name}: the equation of {names[iu]} carries the input")
    m_uu = sp.expand(eq_u.coeff(qudd))
    m_ua = sp.expand(eq_u.coeff(qadd))
    f_u = sp.expand(eq_u - m_uu * qudd - m_ua * qadd)
    ratio = _simplify_trig(-m_uu / m_ua)
    if ratio.free_symbols & (set(model.states) - {qu}):
        raise InputError(
            f"{model.name}: -m_uu/m_ua = {ratio} depends on more than {qu}; no varphi({qu})"
        )
    varphi = _integrate_from_zero(ratio, qu)
    dvarphi = ratio
    d2varphi = _simplify_trig(sp.diff(ratio, qu))

    z = qa - varphi
    z_dot = qad - dvarphi * qud
    # q_a'' from the unactuated equation; the q_u'' terms cancel by the choice of varphi'.
    qadd_sol = -(m_uu * qudd + f_u) / m_ua
    z_ddot = _simplify_trig(sp.expand(qadd_sol - dvarphi * qudd - d2varphi * qud**2))
    if z_ddot.has(qudd) or z_ddot.has(u):
        raise InputError(f"{model.name}: z'' still depends on {qudd} or the input")

    H = _simplify_trig(z_ddot / sp.tan(qu))
    H = sp.simplify(H) if H.count_ops() < 120 else H
    # H must be regular at q_u = 0 for z'' = H tan(q_u) to be the form sought.
    if sp.limit(H.subs({s: 0 for s in model.qds}), qu, 0) in (sp.oo, -sp.oo, sp.zoo, sp.nan):
        H = None

    qdd = model.accelerations()
    v_s = sp.expand(qdd[iu])
    v_s_gain = sp.simplify(sp.diff(v_s, u))
    v_s_drift = v_s.subs(u, 0)  # exact: v_s is affine in u
    return RegularForm(
        unactuated=names[iu],
        actuated=names[ia],
        input=u,
        varphi=varphi,
        dvarphi=dvarphi,
        z=z,
        z_dot=z_dot,
        z_ddot=z_ddot,
        H=H,
        v_s=v_s,
        v_s_drift=v_s_drift,
        v_s_gain=v_s_gain,
    )
