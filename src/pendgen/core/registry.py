"""The registry: every model and every system of pendgen, declared once.

Each fact about a configuration lives in its :class:`System` entry (and each derived model in
its :class:`Model` entry); every other module asks this one. Adding a configuration is one
derivation file under ``derivations/``, one entry here and its data (``params.toml``,
``gains.toml``, ``scenarios.toml``). The generated function of a system is named by
:func:`function_name`, of a model by :func:`model_function`: nowhere else.

This module is plain data (no SymPy, no CasADi), so that the runtime can use it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from pendgen.core.errors import InputError

__all__ = [
    "Model",
    "System",
    "PD",
    "MODELS",
    "SYSTEMS",
    "PAPER_SYSTEMS",
    "CONTROLLERS",
    "SCENARIOS",
    "SENSORS",
    "ROBOT_PARAMS",
    "get_model_entry",
    "get_system",
    "check_names",
    "check_choice",
    "function_name",
    "model_function",
]

CONTROLLERS: tuple[str, ...] = ("stsmc", "smc", "lqr", "stsmc-printed")
SCENARIOS: tuple[str, ...] = ("nominal", "disturbance", "large-angle")
SENSORS: tuple[str, ...] = ("ideal", "encoders")
#: Parameters of the robot, shared by every system (the ``[robot]`` table of params.toml).
ROBOT_PARAMS: tuple[str, ...] = ("g", "M", "Iczz", "Lc", "Rw", "Kt", "Ra", "n", "V_max")


@dataclass(frozen=True)
class Model:
    """A derived model: which derivation builds it and what is generated from it.

    Attributes
    ----------
    name : str
        The CLI name (``"rotary-plant"``).
    derivation : str
        The module under ``pendgen.derivations`` whose ``model(**options)`` builds it.
    options : Mapping
        Keyword arguments of that ``model()``.
    prefix : str or None
        Prefix of its generated functions (``rotary_plant`` -> ``rotary_plant_ode``); None
        for a model that is derived but not emitted on its own.
    params_of : str or None
        The system whose parameter table holds its default parameters.
    numeric_solve : bool
        Its ODE solves ``M q'' = F`` numerically instead of a symbolic inverse (the plants).
    regular_form : bool
        A ``<prefix>_regular`` function is generated (the single-input design models).
    showable : bool
        ``pendgen show`` renders it.
    printed_as : str
        The paper's equations of the model, where it prints them (``"(15)-(18)"``).
    """

    name: str
    derivation: str
    options: Mapping[str, str] = field(default_factory=dict)
    prefix: str | None = None
    params_of: str | None = None
    numeric_solve: bool = False
    regular_form: bool = False
    showable: bool = False
    printed_as: str = ""


@dataclass(frozen=True)
class PD:
    """One axis of the PD loop around the balance controller: ``command = -Kd q' - Kp q``.

    Attributes
    ----------
    command : str
        Which of ``Fx, Fy, tau`` it drives.
    coordinate : str
        The robot coordinate it holds at zero.
    rate_gain, position_gain : str
        Names of its gains in ``gains.toml`` (``[<system>.pd]``).
    """

    command: str
    coordinate: str
    rate_gain: str
    position_gain: str


@dataclass(frozen=True)
class System:
    """A configuration of pendulum and robot, with everything the pipeline needs of it.

    Attributes
    ----------
    name : str
        The CLI name (``"rotary"``).
    plant_model : str
        The full plant (robot, pendulum, motors) the closed loops integrate.
    design_model : str
        The model the LQR is designed on (its linearization at the upright).
    sliding_models : tuple of str
        The design model of each sliding variable (one super-twisting integrator each).
    pendulum : tuple of str
        The pendulum angles: fall check, encoders, settling time.
    outer_loop : tuple of PD
        The PD loop around the balance controller ((42) rotary, (105) spherical); the
        balance controller commands the design model's inputs, the PD loop the others.
    params : tuple of str
        The keys of its own table in ``params.toml`` (besides :data:`ROBOT_PARAMS`).
    design_limits : tuple of str
        The ``[<system>.design]`` keys of the gain rule (the state box it designs for).
    lqr_weights : tuple of int
        Lengths of the LQR's diagonal ``Q`` and ``R`` (the design model's states and
        inputs; a test checks them against the derived model).
    printed : tuple of str
        For ``stsmc-printed``: the printed law, the printed varphi, the actuated and the
        unactuated coordinate of the first axis (the second axis, if any, is its mirror).
    fall_limit_key : str
        Scenario key of the fall limit (the same for every system today).
    in_paper : bool
        One of the paper's Section 5 systems (:data:`PAPER_SYSTEMS`): the report's tables,
        claims, studies and fit cover it.
    """

    name: str
    plant_model: str
    design_model: str
    sliding_models: tuple[str, ...]
    pendulum: tuple[str, ...]
    outer_loop: tuple[PD, ...]
    params: tuple[str, ...]
    design_limits: tuple[str, ...]
    lqr_weights: tuple[int, int]
    printed: tuple[str, str, str, str]
    controllers: tuple[str, ...] = CONTROLLERS
    fall_limit_key: str = "fall_limit"
    in_paper: bool = True

    @property
    def prefix(self) -> str:
        """Prefix of the system's generated functions (``-`` becomes ``_``)."""
        return self.name.replace("-", "_")

    @property
    def outer_gains(self) -> tuple[str, ...]:
        """Names of the PD loop's gains, rate gain first per axis."""
        return tuple(n for pd in self.outer_loop for n in (pd.rate_gain, pd.position_gain))

    @property
    def tracked(self) -> tuple[str, ...]:
        """Signals whose maximum and steady-state range the loop accumulates."""
        return (*self.pendulum, "phi", "x", "y")

    @property
    def xc_size(self) -> int:
        """Length of the controller state (one integrator per sliding variable)."""
        return len(self.sliding_models)

    @property
    def param_keys(self) -> tuple[str, ...]:
        """Every key of the system's parameters: the robot's, then its own."""
        return (*ROBOT_PARAMS, *self.params)


MODELS: Mapping[str, Model] = MappingProxyType(
    {
        m.name: m
        for m in (
            Model("omni", "omni", {"drive": "voltages"}, "omni", "rotary", showable=True),
            Model("omni-forces", "omni", {"drive": "forces"}),
            Model("rotary", "rotary", {}, "rotary", "rotary", regular_form=True, showable=True),
            Model(
                "spherical",
                "spherical",
                {},
                "spherical",
                "spherical",
                showable=True,
                printed_as="(15)-(18)",
            ),
            Model(
                "cartpole",
                "cartpole",
                {"axis": "x"},
                "cartpole",
                "spherical",
                regular_form=True,
                showable=True,
            ),
            Model("cartpole-y", "cartpole", {"axis": "y"}),
            Model(
                "rotary-plant",
                "rotary_plant",
                {"drive": "voltages"},
                "rotary_plant",
                "rotary",
                numeric_solve=True,
                showable=True,
            ),
            Model("rotary-plant-forces", "rotary_plant", {"drive": "forces"}),
            Model(
                "spherical-plant",
                "spherical_plant",
                {"drive": "voltages"},
                "spherical_plant",
                "spherical",
                numeric_solve=True,
                showable=True,
            ),
            Model("spherical-plant-forces", "spherical_plant", {"drive": "forces"}),
            Model(
                "spherical-offset",
                "spherical_offset",
                {"drive": "forces"},
                "spherical_offset",
                "spherical-offset",
                numeric_solve=True,  # 5 dof: no symbolic inverse of M
                showable=True,
            ),
            Model(
                "spherical-offset-plant",
                "spherical_offset_plant",
                {"drive": "voltages"},
                "spherical_offset_plant",
                "spherical-offset",
                numeric_solve=True,
                showable=True,
            ),
        )
    }
)

SYSTEMS: Mapping[str, System] = MappingProxyType(
    {
        s.name: s
        for s in (
            System(
                name="rotary",
                plant_model="rotary-plant",
                design_model="rotary",
                sliding_models=("rotary",),
                pendulum=("beta",),
                outer_loop=(PD("Fx", "x", "Kx1", "Kx2"), PD("Fy", "y", "Ky1", "Ky2")),
                params=("m", "l", "Rc", "Ipxx", "Ipyy", "Ipzz"),
                design_limits=("angle_max", "rate_max", "phi_rate_max"),
                lqr_weights=(4, 1),
                printed=("41", "27", "phi", "beta"),
            ),
            System(
                name="spherical",
                plant_model="spherical-plant",
                design_model="spherical",
                sliding_models=("cartpole", "cartpole-y"),
                pendulum=("alpha", "beta"),
                outer_loop=(PD("tau", "phi", "Kphi1", "Kphi2"),),
                params=("m", "l", "Ipxx", "Ipyy", "Ipzz"),
                design_limits=("angle_max", "rate_max"),
                lqr_weights=(8, 2),
                printed=("104", "92", "x", "alpha"),
            ),
            System(
                # The gimbal off-centre (paper Section 4): the sliding modes keep the paper's
                # decoupled cart-pole design, the LQR is designed on the off-centre model.
                name="spherical-offset",
                plant_model="spherical-offset-plant",
                design_model="spherical-offset",
                sliding_models=("cartpole", "cartpole-y"),
                pendulum=("alpha", "beta"),
                outer_loop=(PD("tau", "phi", "Kphi1", "Kphi2"),),
                params=("m", "l", "Rc", "Ipxx", "Ipyy", "Ipzz"),
                design_limits=("angle_max", "rate_max"),
                lqr_weights=(10, 3),
                printed=("104", "92", "x", "alpha"),
                controllers=("stsmc", "smc", "lqr"),
                in_paper=False,
            ),
        )
    }
)

#: The systems of the paper's Section 5 (its tables, figures and claims), in its order.
PAPER_SYSTEMS: tuple[str, ...] = tuple(n for n, s in SYSTEMS.items() if s.in_paper)


def _known(kind: str, name: str, known: Iterable[str]) -> InputError:
    known = list(known)
    return InputError(f"unknown {kind} {name!r}; known {kind}s: {', '.join(known)}")


def check_choice(kind: str, name: str, known: Iterable[str]) -> str:
    """Return ``name`` if it is one of ``known``, else raise one clear :class:`InputError`."""
    known = tuple(known)
    if name not in known:
        raise _known(kind, name, known)
    return name


def get_model_entry(name: str) -> Model:
    """The :class:`Model` called ``name`` (CLI spelling); :class:`InputError` if unknown."""
    try:
        return MODELS[name]
    except KeyError:
        raise _known("model", name, MODELS) from None


def get_system(name: str) -> System:
    """The :class:`System` called ``name``; :class:`InputError` naming the known ones."""
    try:
        return SYSTEMS[name]
    except KeyError:
        raise _known("system", name, SYSTEMS) from None


def check_names(system: str, controllers: Iterable[str] = ()) -> System:
    """Check a system name and controller names; return the system's entry.

    Raises
    ------
    InputError
        Naming the unknown system or controller and the known ones.
    """
    entry = get_system(system)
    for c in controllers:
        check_choice("controller", c, entry.controllers)
    return entry


def function_name(system: str, controller: str | None, kind: str) -> str:
    """The name of a generated function of ``system``: the one rule that names them.

    >>> function_name("rotary", "stsmc-printed", "chunk")
    'rotary_stsmc_printed_chunk'
    >>> function_name("spherical", None, "loop_plant")
    'spherical_loop_plant'
    """
    prefix = get_system(system).prefix
    if controller is None:
        return f"{prefix}_{kind}"
    return f"{prefix}_{controller.replace('-', '_')}_{kind}"


def model_function(model: str, kind: str) -> str:
    """The name of a generated function of a model.

    >>> model_function("rotary-plant", "ode")
    'rotary_plant_ode'
    """
    prefix = get_model_entry(model).prefix
    if prefix is None:
        raise InputError(f"model {model!r} has no generated functions")
    return f"{prefix}_{kind}"
