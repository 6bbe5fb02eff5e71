"""Spherical pendulum mounted off-centre on the omni robot (paper Section 4, "off-center").

The paper says the gimbal "can be mounted on the center or off-center of the platform" but
models only the centred mount. Off-centre, the pivot rides on a circle of radius ``Rc`` when
the robot turns, so the yaw couples with both pendulum angles.

Conventions
-----------
* Robot: rigid body of mass ``M`` (without the pendulum) and yaw inertia ``Iczz`` about its
  centre, centre at ``(x, y)``, heading ``phi``; the body frame is the world frame turned by
  ``phi`` about Z (see ``omni``).
* Pivot: the universal joint sits at ``Rc`` along the body x axis.
* Rod: the body frame turned by ``alpha`` about the body y axis, then by ``-beta`` about the
  once-turned x axis (the centred ``spherical`` convention, carried by the robot); ``l`` from
  the pivot to the rod's centre of mass; ``Ipxx`` about the rod frame's x (beta swing),
  ``Ipyy`` about its y (alpha swing), ``Ipzz`` along the rod.
* Drive: ``drive="forces"`` (``Fx, Fy`` in the world frame at the robot centre, yaw torque
  ``tau``) or ``drive="voltages"`` (the three wheels of ``omni`` with back-EMF,
  ``u = [u1, u2, u3]``).

With ``Rc = 0`` and the yaw held this is the centred ``spherical`` model (checked in the tests).

Coordinates ``q = [x, y, phi, alpha, beta]``.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics import mechanics as me

from . import omni, rotary, spherical

__all__ = ["model", "offset_gimbal"]

M, Iczz = sp.symbols("M Iczz", positive=True)
Rc = rotary.Rc


def offset_gimbal(N, B, O, alpha, beta):
    """The gimballed rod of ``spherical`` with its joint at ``O + Rc B.x``."""
    pivot = O.locatenew("pivot", Rc * B.x)
    pivot.v2pt_theory(O, N, B)
    return spherical.gimballed_rod(N, B, pivot, alpha, beta)


def model(drive: str = "forces") -> dict:
    """The off-centre spherical pendulum on the robot, q = [x, y, phi, alpha, beta]."""
    N, B, O, chassis, (x, y, phi) = omni.rigid_body_robot("robot", M, Iczz)
    alpha, beta = me.dynamicsymbols("alpha beta")
    rod, P, G = offset_gimbal(N, B, O, alpha, beta)
    if drive == "forces":
        Fx, Fy, tau = sp.symbols("Fx Fy tau", real=True)
        forcelist = [(O, Fx * N.x + Fy * N.y), (B, tau * N.z)]
        inputs, extra, motors = [Fx, Fy, tau], {}, []
    else:
        forcelist, inputs, speeds = omni.wheel_forces(N, B, O, drive)
        extra, motors = {"wheel_speeds": speeds}, [omni.Lc, omni.Rw, omni.Kt, omni.Ra, omni.n]
    s = spherical
    return {
        "name": "spherical_offset" if drive == "forces" else "spherical_offset_plant",
        "frame": N,
        "q": [x, y, phi, alpha, beta],
        "bodies": [chassis, rod],
        "potential": s.m * s.g * G.pos_from(O).dot(N.z),
        "forcelist": forcelist,
        "inputs": inputs,
        "params": [s.g, M, s.m, s.l, Rc, s.Ipxx, s.Ipyy, s.Ipzz, Iczz, *motors],
        "extra": extra,
        "doc": __doc__,
    }
