"""The CasADi side of each base (:mod:`pendgen.core.bases`): what the loop asks of it.

One object per kind of base behind one interface (:class:`PlantBase`, :data:`PLANT_BASES`):

* :meth:`~PlantBase.loop_xdot`: the plant's rates in the loop, with the states the base adds
  (the omni robot's wheel angles, from the derived rolling constraint (2));
* :meth:`~PlantBase.inverse_map`: commanded ``w`` -> drive signals, with the nominal
  parameters and the measured state (the omni robot's derived (23); a DC motor's
  ``V = Ra w / (n Kt) + n Kt q_dot``);
* :meth:`~PlantBase.saturate`: the drive signals clipped to their limits;
* :meth:`~PlantBase.readings` and :meth:`~PlantBase.reckon`: what the encoders read, and the
  pose the omni robot dead-reckons from its motor encoders.

:mod:`pendgen.build.closed_loop` assembles the loop from these without knowing the base.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import casadi as ca
import sympy as sp

from pendgen.build.functions import polynomial_form
from pendgen.build.translate import Translator
from pendgen.core.bases import WHEELS, base_of
from pendgen.core.loop import LoopLayout
from pendgen.core.project import per_project
from pendgen.core.registry import get_system, model_function
from pendgen.symbolic.mechanics import to_plain
from pendgen.symbolic.models import get_model

__all__ = ["PlantBase", "OmniPlant", "FixedPlant", "PLANT_BASES", "plant_base", "resolution"]


def _model_function(name: str) -> ca.Function:
    """A generated model function (``omni_inverse``) from the registry."""
    from pendgen.build.catalog import build

    return build(name).function


def resolution(counts):
    """Angle of one encoder count [rad] for ``counts`` counts per revolution."""
    return 2 * ca.pi / counts


def _quantize(x, counts):
    # res * round(x / res): the count an encoder reads (see pendgen.build.dsp), times res.
    res = resolution(counts)
    return res * ca.floor(x / res + 0.5)


class PlantBase(Protocol):
    """The CasADi pieces of one kind of base."""

    def loop_xdot(self, system: str, x, u, p, ode: Callable):
        """The loop plant's rates: the plant ODE's ``[q', q'']`` and the base's own states."""
        ...

    def inverse_map(self, system: str, y, w, p):
        """Drive signals from the commands ``w`` (nominal ``p``, measured ``y``)."""
        ...

    def saturate(self, system: str, u_cmd, P: dict):
        """The drive signals clipped to their limits (``P``: the loop's parameters by name)."""
        ...

    def readings(self, system: str, lay: LoopLayout, xa, P: dict, c: dict) -> tuple[list, list]:
        """The encoders' angles: the encoded coordinates', and the base's motors'."""
        ...

    def reckon(self, system: str, lay: LoopLayout, w_meas, sens, i: int, p, Ts, alpha_f):
        """Dead reckoning: the reckoned coordinates and rates, and that part of the memory."""
        ...


def _base_model(system: str) -> str:
    """The model of ``system``'s base itself (its inverse map's), as the base declares it."""
    (name,) = base_of(get_system(system)).models
    return name


@per_project
def _wheel_jacobian(system: str) -> ca.Function:
    """``W(phi)`` with ``omega = W(phi) [x_dot, y_dot, phi_dot]`` (the derived (2))."""
    plant = get_model(get_system(system).plant_model)
    # the pose's rates, in the base model's coordinates (x, y and the yaw phi, last)
    pose = get_model(_base_model(system)).coordinate_names
    rates = [sp.Symbol(f"{c}_dot", real=True) for c in pose]
    speeds = sp.Matrix([sp.expand(to_plain(w, plant.q)) for w in plant.extra["wheel_speeds"]])
    W = speeds.jacobian(rates)
    phi = ca.SX.sym("phi")
    p = ca.SX.sym("p", len(plant.params))
    table = {sp.Symbol(pose[-1], real=True): phi}
    table.update({s: p[i] for i, s in enumerate(plant.params)})
    tr = Translator(table)
    Wn = ca.SX(3, 3)
    for i in range(3):
        for j in range(3):
            Wn[i, j] = tr(W[i, j])
    return ca.Function("wheel_jacobian", [phi, p], [Wn])


@dataclass(frozen=True)
class OmniPlant:
    """The omni robot: wheel angles, the derived inverse voltage map, dead reckoning."""

    def loop_xdot(self, system: str, x, u, p, ode: Callable):
        """The loop plant's rates: the plant ODE's ``[q', q'']`` and the base's own states."""
        plant = get_model(get_system(system).plant_model)
        n = len(plant.q)
        table = {s: x[i] for i, s in enumerate(plant.states)}
        table.update({s: p[i] for i, s in enumerate(plant.params)})
        tr = Translator(table)
        # The same polynomial form as the plant ODE: 1/Rw and the geometry become
        # coefficients computed once per sample instead of divisions in every RK stage.
        gens = [f(q) for q in plant.qs for f in (sp.sin, sp.cos)] + list(plant.qds)
        wheels = sp.Matrix([to_plain(w, plant.q) for w in plant.extra["wheel_speeds"]])
        speeds = polynomial_form(wheels, gens, tr)
        return ca.vertcat(ode(x[: 2 * n], u, p), speeds)

    def inverse_map(self, system: str, y, w, p):
        """The generated ``omni_inverse`` (the correct (23), derived from the omni model).

        With the robot-with-pendulum mass ``Mt`` and yaw inertia ``ICzz`` read off the plant's
        mass matrix at the upright (``M + m`` and ``Iczz + Ipzz + m Rc^2`` for the paper's
        rotary); both cancel, so the wheels deliver exactly ``w`` with the nominal motor
        constants.
        """
        plant = get_model(get_system(system).plant_model)
        P = {str(s): p[i] for i, s in enumerate(plant.params)}
        Y = {str(s): y[i] for i, s in enumerate(plant.states)}
        base_model = _base_model(system)  # the base declares it (Base.models)
        omni = get_model(base_model)
        # The robot with its pendulum as one rigid body at the upright: the plant's own
        # inertia along the base's coordinates (its mass matrix at q = 0), whatever the
        # derivation calls its masses, inertias and offsets.
        upright = plant.mass_matrix.subs({q: 0 for q in plant.qs})
        tr = Translator({s: p[i] for i, s in enumerate(plant.params)})
        at = {n: i for i, n in enumerate(plant.coordinate_names)}
        x, _, yaw = (at[n] for n in omni.coordinate_names)
        P["Mt"] = tr(upright[x, x])
        P["ICzz"] = tr(upright[yaw, yaw])
        x_omni = ca.vertcat(*[Y[n] for n in omni.state_names])
        p_omni = ca.vertcat(*[P[n] for n in omni.param_names])
        return _model_function(model_function(base_model, "inverse"))(x_omni, w, p_omni)

    def saturate(self, system: str, u_cmd, P: dict):
        """The drive signals clipped to their limits."""
        Vmax = P["V_max"]
        return ca.fmin(Vmax, ca.fmax(-Vmax, u_cmd))

    def readings(self, system: str, lay: LoopLayout, xa, P: dict, c: dict) -> tuple[list, list]:
        """The encoders' angles: the encoded coordinates', and the base's motors'."""
        st = {n: xa[i] for i, n in enumerate(lay.plant_states)}
        wheels = [xa[len(lay.plant_states) + i] for i in range(len(WHEELS))]
        pend_meas = [_quantize(st[q], c["pend_counts"]) for q in lay.pendulum]
        wheel_counts = c["motor_counts"] * P["n"]
        return pend_meas, [_quantize(th, wheel_counts) for th in wheels]

    def reckon(self, system: str, lay: LoopLayout, w_meas, sens, i: int, p, Ts, alpha_f):
        """Dead reckoning: the reckoned coordinates, their rates, that part of the memory."""
        w_prev = [sens[i + k] for k in range(3)]
        i += 3
        x_hat, y_hat, phi_hat = sens[i], sens[i + 1], sens[i + 2]
        pose_rate_f = [sens[i + 3], sens[i + 4], sens[i + 5]]
        dtheta = ca.vertcat(*[wm - wp for wm, wp in zip(w_meas, w_prev, strict=True)])
        # First a heading increment at the old heading, then the translation at the mid
        # heading.
        W = _wheel_jacobian(system)
        d0 = ca.solve(W(phi_hat, p[: lay.n_plant]), dtheta)
        dpose = ca.solve(W(phi_hat + d0[2] / 2, p[: lay.n_plant]), dtheta)
        pose = [x_hat + dpose[0], y_hat + dpose[1], phi_hat + dpose[2]]
        pose_rate = [rf + alpha_f * (dpose[k] / Ts - rf) for k, rf in enumerate(pose_rate_f)]
        return pose, pose_rate, [*w_meas, *pose, *pose_rate]


@dataclass(frozen=True)
class FixedPlant:
    """A fixed base: the plant with its actuators, nothing beside; an encoder per joint."""

    def loop_xdot(self, system: str, x, u, p, ode: Callable):
        """The loop plant's rates: the plant ODE's ``[q', q'']`` and the base's own states."""
        return ode(x, u, p)

    def inverse_map(self, system: str, y, w, p):
        """Per actuator: an ideal one's input as commanded, a DC motor's voltage.

        A DC motor through a gear of ratio ``n`` gives ``n Kt (V - n Kt q_dot) / Ra`` on its
        joint, so ``V = Ra w / (n Kt) + n Kt q_dot`` (nominal constants; they cancel on a
        plant with the same constants).
        """
        entry = get_system(system)
        plant = get_model(entry.plant_model)
        P = {str(s): p[i] for i, s in enumerate(plant.params)}
        Y = {str(s): y[i] for i, s in enumerate(plant.states)}
        drive = []
        for i, a in enumerate(entry.actuators):
            if a.kind == "dc-motor":
                Kt, Ra, n = (P[k] for k in a.params)
                nKt = n * Kt
                drive.append(Ra * w[i] / nKt + nKt * Y[f"{a.joint}_dot"])
            else:
                drive.append(w[i])
        return ca.vertcat(*drive)

    def saturate(self, system: str, u_cmd, P: dict):
        """The drive signals clipped to their limits."""
        lim = [P[a.limit] for a in get_system(system).actuators]
        return ca.vertcat(*[ca.fmin(m, ca.fmax(-m, u_cmd[i])) for i, m in enumerate(lim)])

    def readings(self, system: str, lay: LoopLayout, xa, P: dict, c: dict) -> tuple[list, list]:
        """The encoders' angles: the encoded coordinates', and the base's motors'."""
        st = {n: xa[i] for i, n in enumerate(lay.plant_states)}
        return [_quantize(st[q], c["pend_counts"]) for q in lay.encoded], []

    def reckon(self, system: str, lay: LoopLayout, w_meas, sens, i: int, p, Ts, alpha_f):
        """Dead reckoning: the reckoned coordinates, their rates, that part of the memory."""
        return [], [], []


#: The CasADi side of each base of :data:`pendgen.core.bases.BASES`, by name.
PLANT_BASES: dict[str, PlantBase] = {"omni": OmniPlant(), "fixed": FixedPlant()}


def plant_base(system: str) -> PlantBase:
    """The :class:`PlantBase` of the base ``system`` stands on."""
    return PLANT_BASES[get_system(system).base]
