"""Full rotary plant: the robot translating and turning, the rotary pendulum, three motors.

This is what the rotary closed loop is simulated on. The reduced model (``rotary``) is its
exact restriction to ``x = y = 0`` (checked in the tests), with ``tau`` the wheels' yaw
torque.

Conventions
-----------
* Robot: rigid body of mass ``M`` (without the pendulum) and yaw inertia ``Iczz``, centre at
  ``(x, y)``, heading ``phi`` (see ``omni``).
* Pendulum: as in ``rotary`` -- pivot at ``Rc`` along the body X axis, ``beta`` about that
  axis, positive towards the pivot's direction of motion for positive ``phi``.
* Drive: ``drive="voltages"`` -- the three wheels of ``omni`` with motor back-EMF, inputs
  ``u = [u1, u2, u3]``; ``drive="forces"`` -- a planar force ``(Fx, Fy)`` (world frame) at
  the robot centre and a yaw torque ``tau``, the generalized forces the wheels produce.

Coordinates ``q = [x, y, phi, beta]``.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics import mechanics as me

from . import omni, rotary

__all__ = ["model"]

M, Iczz = sp.symbols("M Iczz", positive=True)


def model(drive: str = "voltages") -> dict:
    """The rotary full plant, q = [x, y, phi, beta] (see the module docstring)."""
    N, B, O, chassis, (x, y, phi) = omni.rigid_body_robot("robot", M, Iczz)
    beta = me.dynamicsymbols("beta")
    rod, P, G = rotary.pendulum_on_pivot(N, B, O, beta)
    if drive == "forces":
        Fx, Fy, tau = sp.symbols("Fx Fy tau", real=True)
        forcelist = [(O, Fx * N.x + Fy * N.y), (B, tau * N.z)]
        inputs, extra = [Fx, Fy, tau], {}
    else:
        forcelist, inputs, speeds = omni.wheel_forces(N, B, O, drive)
        extra = {"wheel_speeds": speeds}
    return {
        "name": "rotary_plant",
        "frame": N,
        "q": [x, y, phi, beta],
        "bodies": [chassis, rod],
        "potential": rotary.m * rotary.g * G.pos_from(O).dot(N.z),
        "forcelist": forcelist,
        "inputs": inputs,
        "params": [
            rotary.g,
            M,
            rotary.m,
            rotary.l,
            rotary.Rc,
            rotary.Ipxx,
            rotary.Ipyy,
            rotary.Ipzz,
            Iczz,
        ]
        + ([] if drive == "forces" else [omni.Lc, omni.Rw, omni.Kt, omni.Ra, omni.n]),
        "extra": extra,
        "doc": __doc__,
    }
