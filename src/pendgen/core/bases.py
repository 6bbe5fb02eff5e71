"""What a pendulum stands on: the bases a declaration names (``base = "omni" | "fixed"``).

A small table of bases behind one interface (:class:`Base`, :data:`BASES`), as PyDy keeps
its code-generation backends: each base says what its controller commands, which signals
drive the plant and what bounds them, which states the loop integrates beside the plant's,
where its parameters live and what its sensors read. The CasADi side of each base (its
plant in the loop, inverse map, saturation and dead reckoning) is
:mod:`pendgen.build.bases`. A new kind of base is one more entry in each table.

Plain data (no SymPy, no CasADi), so that the runtime can use it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

__all__ = [
    "Base",
    "Sensing",
    "OmniBase",
    "FixedBase",
    "BASES",
    "base_of",
    "WHEELS",
    "COMMANDS",
    "TORQUES",
    "VOLTAGES",
    "ROBOT_PARAMS",
]


class _Actuator(Protocol):
    """What a base reads of an actuator (:class:`pendgen.core.declarations.Actuator`)."""

    @property
    def input(self) -> str: ...
    @property
    def drive(self) -> str: ...
    @property
    def limit(self) -> str: ...


class System(Protocol):
    """What a base reads of a system (:class:`pendgen.core.declarations.System`).

    A protocol, so that a declaration can ask its base without the two modules importing
    each other.
    """

    @property
    def name(self) -> str: ...
    @property
    def base(self) -> str: ...
    @property
    def params(self) -> tuple[str, ...]: ...
    @property
    def pendulum(self) -> tuple[str, ...]: ...
    @property
    def actuators(self) -> Sequence[_Actuator]: ...


#: The omni robot's wheel angles (integrated beside the plant for the motor encoders).
WHEELS: tuple[str, ...] = ("theta1", "theta2", "theta3")
#: What a controller asks of the omni robot: world-frame forces and the yaw torque.
COMMANDS: tuple[str, ...] = ("Fx", "Fy", "tau")
#: The commands that turn the robot (a torque) rather than move it (a force).
TORQUES: tuple[str, ...] = ("tau",)
#: The omni robot's motor voltages.
VOLTAGES: tuple[str, ...] = ("u1", "u2", "u3")
#: Parameters of the omni robot, shared by the systems on it (the ``[robot]`` table).
ROBOT_PARAMS: tuple[str, ...] = ("g", "M", "Iczz", "Lc", "Rw", "Kt", "Ra", "n", "V_max")


@dataclass(frozen=True)
class Sensing:
    """What a base's sensors read, and the loop's sensor memory.

    Attributes
    ----------
    tracked : tuple of str
        Signals whose maximum and steady-state range the loop accumulates.
    encoded : tuple of str
        Coordinates read by an encoder of ``pend_counts`` counts per revolution.
    reckoned : tuple of str
        Coordinates found by dead reckoning from the motor encoders (the omni robot's pose).
    memory : tuple of str
        The sensor memory's entries, in order.
    motor_encoders : tuple of str
        The motor encoders the dead reckoning reads (the DSP step's count inputs).
    """

    tracked: tuple[str, ...]
    encoded: tuple[str, ...]
    reckoned: tuple[str, ...]
    memory: tuple[str, ...]
    motor_encoders: tuple[str, ...] = ()


class Base(Protocol):
    """The facts of one kind of base, for a system that stands on it."""

    @property
    def name(self) -> str:
        """The base's name, as a declaration's ``base`` gives it."""
        ...

    @property
    def models(self) -> tuple[str, ...]:
        """The models of the base itself that a system on it uses (its inverse map's)."""
        ...

    def commands(self, system: System) -> tuple[str, ...]:
        """What the controller asks of the base."""
        ...

    def drives(self, system: System) -> tuple[str, ...]:
        """The signals that drive the plant."""
        ...

    def drive_limits(self, system: System) -> tuple[str, ...]:
        """The parameters that bound the drive signals."""
        ...

    def extra_states(self, system: System) -> tuple[str, ...]:
        """States the loop integrates beside the plant's."""
        ...

    def param_tables(self, system: System) -> tuple[tuple[str, tuple[str, ...]], ...]:
        """The parameter tables the system reads, and their keys."""
        ...

    def sensing(self, system: System, coordinates: Sequence[str]) -> Sensing:
        """What the sensors read, given the plant's coordinates."""
        ...


def _rates(names: Sequence[str]) -> list[str]:
    return [f"{q}_prev" for q in names] + [f"{q}_rate_f" for q in names]


@dataclass(frozen=True)
class OmniBase:
    """The paper's three-wheeled omni robot: three wheel motors and an inverse voltage map.

    The controller commands ``Fx, Fy, tau``; the voltages ``u1..u3`` drive the plant, bounded
    by ``V_max``; the wheel angles are integrated beside the plant for the motor encoders,
    from which the pose is dead-reckoned; the pendulum angles have encoders of their own.
    """

    name: str = "omni"
    #: Its inverse map is the ``omni`` model's.
    models: tuple[str, ...] = ("omni",)

    def commands(self, system: System) -> tuple[str, ...]:
        """What the controller asks of the base."""
        return COMMANDS

    def drives(self, system: System) -> tuple[str, ...]:
        """The signals that drive the plant."""
        return VOLTAGES

    def drive_limits(self, system: System) -> tuple[str, ...]:
        """The parameters that bound the drive signals."""
        return ("V_max",)

    def extra_states(self, system: System) -> tuple[str, ...]:
        """States the loop integrates beside the plant's."""
        return WHEELS

    def param_tables(self, system: System) -> tuple[tuple[str, tuple[str, ...]], ...]:
        """The parameter tables the system reads, and their keys."""
        return (("robot", ROBOT_PARAMS), (system.name, system.params))

    def sensing(self, system: System, coordinates: Sequence[str]) -> Sensing:
        """What the sensors read, given the plant's coordinates."""
        pend = tuple(system.pendulum)
        reckoned = ("x", "y", "phi")
        memory = (
            *_rates(pend),
            *(f"{w}_prev" for w in WHEELS),
            *(f"{q}_hat" for q in reckoned),
            *(f"{q}_rate_f" for q in reckoned),
        )
        motors = tuple(f"motor{i + 1}" for i in range(len(WHEELS)))
        return Sensing((*pend, "phi", "x", "y"), pend, reckoned, memory, motors)


@dataclass(frozen=True)
class FixedBase:
    """A fixed base: one actuator per input of the derivation (:class:`Actuator`).

    An ideal actuator gives its input (bounded by ``<input>_max``), a DC motor its torque
    from a voltage (bounded by ``V_max``); an encoder sits on every joint.
    """

    name: str = "fixed"
    models: tuple[str, ...] = ()

    def commands(self, system: System) -> tuple[str, ...]:
        """What the controller asks of the base."""
        return tuple(a.input for a in system.actuators)

    def drives(self, system: System) -> tuple[str, ...]:
        """The signals that drive the plant."""
        return tuple(a.drive for a in system.actuators)

    def drive_limits(self, system: System) -> tuple[str, ...]:
        """The parameters that bound the drive signals."""
        return tuple(dict.fromkeys(a.limit for a in system.actuators))

    def extra_states(self, system: System) -> tuple[str, ...]:
        """States the loop integrates beside the plant's."""
        return ()

    def param_tables(self, system: System) -> tuple[tuple[str, tuple[str, ...]], ...]:
        """The parameter tables the system reads, and their keys."""
        return ((system.name, system.params),)

    def sensing(self, system: System, coordinates: Sequence[str]) -> Sensing:
        """What the sensors read, given the plant's coordinates."""
        pend = list(system.pendulum)
        tracked = (*pend, *(q for q in coordinates if q not in pend))
        return Sensing(tracked, tracked, (), tuple(_rates(tracked)))


#: The bases a declaration may name, by ``base``.
BASES: dict[str, Base] = {b.name: b for b in (OmniBase(), FixedBase())}


def base_of(system: System) -> Base:
    """The :class:`Base` that ``system`` stands on."""
    return BASES[system.base]
