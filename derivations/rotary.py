"""Rotary inverted pendulum on the rotating robot (paper Section 2.2), as geometry and energy.

Conventions
-----------
* The robot only turns (``phi`` about Z_W, counter-clockwise positive); its centre is fixed.
* The pivot ``o'`` sits at distance ``Rc`` from the robot's centre on the body axis ``x'``
  (along ``O_w o'``). The rod swings about ``x'``, in the vertical plane perpendicular to it.
* ``beta`` is the rod's angle from the upward vertical, **positive when the rod leans in the
  direction the pivot moves for positive phi** (towards +y' = the tangential direction). The
  pendulum frame is the body frame turned by ``-beta`` about ``x'``. This is the sign under
  which the paper's (11) holds (the coupling term ``+m l Rc cos(beta) phi''``).
* ``Ipxx, Ipyy, Ipzz`` are the rod's central principal inertias about the pendulum axes
  ``x'`` (the swing axis), ``y'`` and ``z'`` (along the rod).
* ``Iczz``: the robot's own yaw inertia about its centre; ``tau`` is the yaw torque the wheels
  put on the robot (Q = [0, tau], eq. 10).

Coordinates ``q = [beta, phi]``, input ``u = [tau]``.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics import mechanics as me

__all__ = ["model", "pendulum_on_pivot"]

g, m, l, Rc, Ipxx, Ipyy, Ipzz, Iczz = sp.symbols("g m l Rc Ipxx Ipyy Ipzz Iczz", positive=True)


def pendulum_on_pivot(N, B, O, beta):
    """The rod pivoted at ``O + Rc B.x``, swinging by ``beta`` about ``B.x``.

    Returns the pendulum rigid body, its frame and its centre of mass.
    """
    P = B.orientnew("P", "Axis", (-beta, B.x))
    pivot = O.locatenew("pivot", Rc * B.x)
    pivot.v2pt_theory(O, N, B)
    G = pivot.locatenew("G", l * P.z)
    G.v2pt_theory(pivot, N, P)
    rod = me.RigidBody("rod", G, P, m, (me.inertia(P, Ipxx, Ipyy, Ipzz), G))
    return rod, P, G


def model() -> dict:
    """The rotary pendulum, q = [beta, phi], Q = [0, tau] (see the module docstring)."""
    beta, phi = me.dynamicsymbols("beta phi")
    tau = sp.Symbol("tau", real=True)
    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Axis", (phi, N.z))
    B.set_ang_vel(N, phi.diff() * N.z)
    O = me.Point("O")
    O.set_vel(N, 0)
    robot = me.RigidBody(
        "robot", O, B, sp.Symbol("M", positive=True), (me.inertia(B, 0, 0, Iczz), O)
    )
    rod, P, G = pendulum_on_pivot(N, B, O, beta)
    return {
        "name": "rotary",
        "frame": N,
        "q": [beta, phi],
        "bodies": [robot, rod],
        "potential": m * g * G.pos_from(O).dot(N.z),
        "forcelist": [(B, tau * N.z)],
        "inputs": [tau],
        "params": [g, m, l, Rc, Ipxx, Ipyy, Ipzz, Iczz],
        "doc": __doc__,
    }
