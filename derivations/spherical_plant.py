"""Full spherical plant: the robot translating and turning, the spherical pendulum, motors.

This is what the spherical closed loop is simulated on. The reduced model (``spherical``) is
its exact restriction to ``phi = 0`` (checked in the tests).

Conventions
-----------
* Robot: rigid body of mass ``M`` (without the pendulum) and yaw inertia ``Iczz``, centre at
  ``(x, y)``, heading ``phi`` (see ``omni``).
* Pendulum: universal joint at the robot centre, mounted on the robot, so its two axes turn
  with ``phi``: the rod frame is the body frame turned by ``alpha`` about the body Y axis,
  then by ``-beta`` about the once-turned X axis (as in ``spherical``).
* Drive: ``drive="voltages"`` (three wheels with back-EMF, ``u = [u1, u2, u3]``) or
  ``drive="forces"`` (``Fx, Fy`` in the world frame at the centre, yaw torque ``tau``).

Coordinates ``q = [x, y, phi, alpha, beta]``.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics import mechanics as me

from . import omni, spherical

__all__ = ["model"]

M, Iczz = sp.symbols("M Iczz", positive=True)


def model(drive: str = "voltages") -> dict:
    """The spherical full plant, q = [x, y, phi, alpha, beta] (see the module docstring)."""
    N, B, O, chassis, (x, y, phi) = omni.rigid_body_robot("robot", M, Iczz)
    alpha, beta = me.dynamicsymbols("alpha beta")
    rod, P, G = spherical.gimballed_rod(N, B, O, alpha, beta)
    if drive == "forces":
        Fx, Fy, tau = sp.symbols("Fx Fy tau", real=True)
        forcelist = [(O, Fx * N.x + Fy * N.y), (B, tau * N.z)]
        inputs, extra = [Fx, Fy, tau], {}
    else:
        forcelist, inputs, speeds = omni.wheel_forces(N, B, O, drive)
        extra = {"wheel_speeds": speeds}
    return {
        "name": "spherical_plant",
        "frame": N,
        "q": [x, y, phi, alpha, beta],
        "bodies": [chassis, rod],
        "potential": spherical.m * spherical.g * G.pos_from(O).dot(N.z),
        "forcelist": forcelist,
        "inputs": inputs,
        "params": [
            spherical.g,
            M,
            spherical.m,
            spherical.l,
            spherical.Ipxx,
            spherical.Ipyy,
            spherical.Ipzz,
            Iczz,
        ]
        + ([] if drive == "forces" else [omni.Lc, omni.Rw, omni.Kt, omni.Ra, omni.n]),
        "extra": extra,
        "doc": __doc__,
    }
