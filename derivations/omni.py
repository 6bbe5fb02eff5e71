"""Three-wheeled omni-directional robot (paper Section 2.1), written as geometry and energy.

Conventions
-----------
* World frame ``N`` (X_W, Y_W, Z_W up). Robot body frame ``B`` is ``N`` turned by ``phi``
  about Z (counter-clockwise seen from above is positive).
* Wheel 1 sits on the body's -Y_M axis (``Y_M`` "aligned to wheel 1"), wheels 2 and 3 at
  +-120 degrees from it, all at radius ``Lc``; wheel 2 is at ``delta_c = 30`` degrees from
  X_M. Wheel i pushes along the unit vector ``d_i`` tangent to the chassis circle,
  counter-clockwise: ``d_1 = X_M``, ``d_2 = (-1/2, sqrt(3)/2)``, ``d_3 = (-1/2, -sqrt(3)/2)``.
  These are the columns of the paper's force matrix in (1).
* Rolling without slip along ``d_i`` (free rollers across it): the wheel spin is
  ``omega_i = (d_i . v_contact_i) / Rw`` -- this is what gives (2).
* DC motor through a gear of ratio ``n`` (motor turns ``n`` times per wheel turn), electrical
  dynamics neglected (3): wheel torque ``n (Kt/Ra) (u - Kt n omega_i)``, rim force
  ``f_i = wheel torque / Rw``: (5). Wheel and rotor inertias are neglected, as in the paper.
* The body is one rigid body of mass ``Mt`` and yaw inertia ``ICzz``: the robot *with*
  whatever it carries, as in (1) and (6). (The paper writes ``I_czz`` there and ``I_Czz`` in
  (21)-(23) for the same quantity.)

Coordinates ``q = [x, y, phi]`` (world frame), inputs the three motor voltages
``u = [u1, u2, u3]`` (``drive="voltages"``) or the three rim forces ``f = [f1, f2, f3]``
(``drive="forces"``).
"""

from __future__ import annotations

import sympy as sp
from sympy.physics import mechanics as me

__all__ = ["model", "wheel_geometry", "wheel_forces", "rigid_body_robot"]

g, Mt, ICzz, Lc, Rw, Kt, Ra, n = sp.symbols("g Mt ICzz Lc Rw Kt Ra n", positive=True)


def wheel_geometry(B: me.ReferenceFrame, Lc: sp.Expr = Lc):
    """Contact-point offsets and drive directions of the three wheels in body frame ``B``.

    Returns
    -------
    list of (Vector, Vector)
        ``(r_i, d_i)`` with ``r_i`` from the robot centre to wheel i's contact point and
        ``d_i`` the unit direction in which wheel i pushes.
    """
    s3 = sp.sqrt(3) / 2
    dirs = [B.x, -B.x / 2 + s3 * B.y, -B.x / 2 - s3 * B.y]
    # The contact point lies a quarter turn clockwise from the drive direction, so that a
    # positive rim force gives a positive (counter-clockwise) yaw torque Lc * f_i.
    offsets = [Lc * (d.dot(B.y) * B.x - d.dot(B.x) * B.y) for d in dirs]
    return list(zip(offsets, dirs, strict=True))


def wheel_forces(N, B, O, drive: str, Lc=Lc, Rw=Rw, Kt=Kt, Ra=Ra, n=n):
    """Force list (LagrangesMethod style) of the three wheels acting on the robot at ``O``.

    Parameters
    ----------
    N, B : ReferenceFrame
        World and robot body frames.
    O : Point
        The robot centre, with its velocity in ``N`` set.
    drive : {"voltages", "forces"}
        Inputs are motor voltages (with back-EMF) or rim forces.

    Returns
    -------
    forcelist : list of (Point, Vector)
    inputs : list of Symbol
    wheel_speeds : list of Expr
        Wheel spin rates ``omega_i`` (rad/s) as functions of the coordinates' rates.
    """
    forcelist, inputs, speeds = [], [], []
    for i, (r, d) in enumerate(wheel_geometry(B, Lc), start=1):
        W = O.locatenew(f"W{i}", r)
        W.v2pt_theory(O, N, B)
        omega = W.vel(N).dot(d) / Rw  # rolling without slip along d (eq. 2)
        speeds.append(omega)
        if drive == "voltages":
            u = sp.Symbol(f"u{i}", real=True)
            f = n * Kt / (Rw * Ra) * u - n**2 * Kt**2 / (Rw * Ra) * omega  # eq. (3)-(5)
        elif drive == "forces":
            u = sp.Symbol(f"f{i}", real=True)
            f = u
        else:
            raise ValueError(f"unknown drive {drive!r}: expected 'voltages' or 'forces'")
        inputs.append(u)
        forcelist.append((W, f * d))
    return forcelist, inputs, speeds


def rigid_body_robot(name: str, mass, yaw_inertia):
    """The robot chassis: frames, centre point and rigid body, with q = [x, y, phi]."""
    x, y, phi = me.dynamicsymbols("x y phi")
    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Axis", (phi, N.z))
    B.set_ang_vel(N, phi.diff() * N.z)
    Wo = me.Point("Wo")
    Wo.set_vel(N, 0)
    O = Wo.locatenew("O", x * N.x + y * N.y)
    O.set_vel(N, x.diff() * N.x + y.diff() * N.y)
    body = me.RigidBody(name, O, B, mass, (me.inertia(B, 0, 0, yaw_inertia), O))
    return N, B, O, body, [x, y, phi]


def model(drive: str = "voltages") -> dict:
    """The omni robot as a Lagrangian model (see the module docstring for conventions)."""
    N, B, O, chassis, q = rigid_body_robot("chassis", Mt, ICzz)
    forcelist, inputs, speeds = wheel_forces(N, B, O, drive)
    # each wheel's rim force along its drive direction (5), a quantity of its own for `verify`;
    # trig-simplified so that it reads as the paper's sin(phi + pi/6) rows
    rims = [
        sp.trigsimp(F.dot(d)) for (_, F), (_, d) in zip(forcelist, wheel_geometry(B), strict=True)
    ]
    return {
        "name": "omni",
        "frame": N,
        "q": q,
        "bodies": [chassis],
        "potential": 0,
        "forcelist": forcelist,
        "inputs": inputs,
        "params": [Mt, ICzz, Lc, Rw, Kt, Ra, n],
        "extra": {"wheel_speeds": speeds, "rim_forces": rims},
        "doc": __doc__,
    }
