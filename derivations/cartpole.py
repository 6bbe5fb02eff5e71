"""Planar cart-pole, the decoupled axes of the spherical pendulum (paper (85)-(88)).

Written on its own, as a cart and a rod in a vertical plane; a test shows it is the exact
restriction of the spherical model to ``beta = 0`` (axis "x") or ``alpha = 0`` (axis "y").

Conventions
-----------
* Axis "x": ``q = [x, alpha]``, the rod swings in the X-Z plane about Y, ``alpha > 0``
  leaning towards +X, swing inertia ``Ipyy``; input ``Fx``. This is (85)-(86).
* Axis "y": ``q = [y, beta]``, swing in the Y-Z plane about X, ``beta > 0`` towards +Y,
  swing inertia ``Ipxx``; input ``Fy``. This is (87)-(88).
* ``M`` is the cart (robot) mass without the pendulum, ``l`` pivot to centre of mass.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics import mechanics as me

__all__ = ["model"]

g, M, m, l, Ipxx, Ipyy = sp.symbols("g M m l Ipxx Ipyy", positive=True)


def model(axis: str = "x") -> dict:
    """The cart-pole along ``axis`` ("x": q = [x, alpha]; "y": q = [y, beta])."""
    if axis not in ("x", "y"):
        raise ValueError(f"unknown axis {axis!r}: expected 'x' or 'y'")
    pos_name, ang_name, force_name, I_swing = (
        ("x", "alpha", "Fx", Ipyy) if axis == "x" else ("y", "beta", "Fy", Ipxx)
    )
    s, theta = me.dynamicsymbols(f"{pos_name} {ang_name}")
    F = sp.Symbol(force_name, real=True)
    N = me.ReferenceFrame("N")
    e = N.x if axis == "x" else N.y  # the cart's rail
    swing_axis = e.cross(N.z) * -1  # about which a positive angle leans the rod towards +e
    O = me.Point("O")
    O.set_vel(N, s.diff() * e)
    P = N.orientnew("P", "Axis", (theta, swing_axis))
    G = O.locatenew("G", l * P.z)
    G.v2pt_theory(O, N, P)
    # In plane motion only the swing-axis inertia enters, so the dyadic carries only it.
    rod = me.RigidBody("rod", G, P, m, (I_swing * (swing_axis.outer(swing_axis)), G))
    cart = me.Particle("cart", O, M)
    return {
        "name": f"cartpole_{axis}",
        "frame": N,
        "q": [s, theta],
        "bodies": [cart, rod],
        "potential": m * g * G.pos_from(O).dot(N.z),
        "forcelist": [(O, F * e)],
        "inputs": [F],
        "params": [g, M, m, l, I_swing],
        "doc": __doc__,
    }
