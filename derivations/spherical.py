"""Spherical inverted pendulum on the translating robot (paper Section 2.3).

Conventions
-----------
* The robot only translates (no yaw): its centre is at ``(x, y)`` in the world frame.
* A universal joint at the robot's centre. The rod's orientation is the world frame turned
  first by ``alpha`` about Y_W, then by ``-beta`` about the once-turned X axis, so the rod's
  unit vector is ``(sin(alpha) cos(beta), sin(beta), cos(alpha) cos(beta))``. Hence
  ``alpha > 0`` leans the rod towards +X and ``beta > 0`` towards +Y.
* **Words against equations**: the paper's text says alpha is "around the X_M axis" and beta
  "around the Y_M axis", but its equations (15)-(18) couple ``alpha`` with ``x`` and carry
  ``Ipyy`` with ``alpha''`` and ``Ipxx`` with ``beta''``: alpha is a rotation about Y and
  beta about X. We follow the equations.
* ``Ipxx, Ipyy, Ipzz``: the rod's central principal inertias about the rod's own axes
  (x_p the beta-swing axis, y_p the alpha-swing axis, z_p along the rod).
* ``M``: the robot without the pendulum; ``Fx, Fy``: planar forces on the robot (world frame).

Coordinates ``q = [x, alpha, y, beta]``, inputs ``u = [Fx, Fy]``.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics import mechanics as me

__all__ = ["model", "gimballed_rod"]

g, M, m, l, Ipxx, Ipyy, Ipzz = sp.symbols("g M m l Ipxx Ipyy Ipzz", positive=True)


def gimballed_rod(N, B, O, alpha, beta):
    """The rod on a universal joint at ``O``: turned by alpha about B.y, then -beta about x."""
    A = B.orientnew("A", "Axis", (alpha, B.y))
    P = A.orientnew("P", "Axis", (-beta, A.x))
    G = O.locatenew("G", l * P.z)
    G.v2pt_theory(O, N, P)
    rod = me.RigidBody("rod", G, P, m, (me.inertia(P, Ipxx, Ipyy, Ipzz), G))
    return rod, P, G


def model() -> dict:
    """The spherical pendulum, q = [x, alpha, y, beta], Q = [Fx, 0, Fy, 0]."""
    x, alpha, y, beta = me.dynamicsymbols("x alpha y beta")
    Fx, Fy = sp.symbols("Fx Fy", real=True)
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, x.diff() * N.x + y.diff() * N.y)
    robot = me.Particle("robot", O, M)
    rod, P, G = gimballed_rod(N, N, O, alpha, beta)
    return {
        "name": "spherical",
        "frame": N,
        "q": [x, alpha, y, beta],
        "bodies": [robot, rod],
        "potential": m * g * G.pos_from(O).dot(N.z),
        "forcelist": [(O, Fx * N.x + Fy * N.y)],
        "inputs": [Fx, Fy],
        "params": [g, M, m, l, Ipxx, Ipyy, Ipzz],
        "doc": __doc__,
    }
