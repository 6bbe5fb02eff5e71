"""Declarations: what a system and a model are, and how ``pendgen.toml`` declares them.

The dataclasses (:class:`System`, :class:`Model`, :class:`Actuator`, :class:`PD`) are the
facts every other module asks of a system; :func:`parse` reads them from the tables of a
``pendgen.toml``. One parser for both kinds of project: the package's own
(``pendgen/data/pendgen.toml``, the paper's systems, read by :mod:`pendgen.core.registry`)
and a user's (:mod:`pendgen.core.project`). The format is documented, every key, in
``docs/projects.md``; every error is one line naming the file, the table and the key.

Plain data (no SymPy, no CasADi), so that the runtime can use it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from pendgen.core.bases import BASES as _BASE_TABLE
from pendgen.core.bases import ROBOT_PARAMS, TORQUES, base_of
from pendgen.core.errors import InputError
from pendgen.core.toml_checks import file_in as _file
from pendgen.core.toml_checks import name_map as _name_map
from pendgen.core.toml_checks import names as _names
from pendgen.core.toml_checks import only as _only
from pendgen.core.toml_checks import table_of as _table
from pendgen.core.toml_checks import text as _str
from pendgen.core.toml_checks import where as _where
from pendgen.core.tomlfiles import read_toml

__all__ = [
    "Model",
    "System",
    "PD",
    "Actuator",
    "BASES",
    "ACTUATOR_KINDS",
    "MOTIONS",
    "CONTROLLERS",
    "SCENARIOS",
    "SENSORS",
    "ROBOT_PARAMS",
    "MODULE_PREFIX",
    "Declarations",
    "parse",
]

CONTROLLERS: tuple[str, ...] = ("stsmc", "smc", "lqr", "stsmc-printed")
SCENARIOS: tuple[str, ...] = ("nominal", "disturbance", "large-angle")
SENSORS: tuple[str, ...] = ("ideal", "encoders")
#: What a pendulum stands on: ``omni`` (the paper's three-wheeled robot, its motors and
#: inverse voltage map) or ``fixed`` (a fixed base, one actuator per actuated joint);
#: :mod:`pendgen.core.bases` holds what each one is.
BASES: tuple[str, ...] = tuple(_BASE_TABLE)
#: What a PD axis of the outer loop does to the robot (``outer_loop`` entries' ``motion``).
MOTIONS: tuple[str, ...] = ("translation", "rotation")
#: Actuators of a fixed base: an ideal source of the input (saturated at ``<input>_max``) or
#: a DC motor through a gear (``Kt, Ra, n`` and the voltage limit ``V_max``).
ACTUATOR_KINDS: tuple[str, ...] = ("ideal", "dc-motor")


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
    printed_law : str
        The paper's words for the sliding law designed on the model, with its equations
        (``"cart-pole laws (98)-(104)"``), where it prints them; quoted by the checks.
    world_frame : bool
        Its accelerations are ``A q' + B(q) u`` (a base such as the omni robot, (6)):
        ``<prefix>_forward`` and ``<prefix>_inverse`` are generated and ``pendgen show``
        prints ``A`` and ``B``.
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
    printed_law: str = ""
    world_frame: bool = False
    #: A project's model: the derivation's file (``derivation`` is then its module name).
    file: str | None = None
    #: The system whose actuators drive this model (a fixed-base plant: the derivation with
    #: its DC motors' voltages as inputs), or None for the derivation as it is.
    actuated_by: str | None = None


@dataclass(frozen=True)
class Actuator:
    """What produces one input of a fixed-base system's derivation.

    Attributes
    ----------
    input : str
        The derivation's input (a generalized force or torque, ``tau``).
    kind : str
        ``"ideal"`` (the input itself, saturated at ``<input>_max``) or ``"dc-motor"``
        (a voltage ``V_<input>``, torque ``n Kt (V - n Kt q_dot) / Ra`` on ``joint``,
        saturated at ``V_max``).
    joint : str
        The coordinate it drives (a DC motor's back-EMF turns with its rate).
    motor : str
        A DC motor's name, which suffixes its parameters (``Kt_<motor>``, ``Ra_<motor>``,
        ``n_<motor>``, ``V_max_<motor>``); empty: ``Kt, Ra, n, V_max`` (motors without a name
        share them: identical motors).
    """

    input: str
    kind: str
    joint: str
    motor: str = ""

    def _own(self, name: str) -> str:
        return f"{name}_{self.motor}" if self.motor else name

    @property
    def drive(self) -> str:
        """Name of the loop's drive signal: the voltage of a motor, else the input."""
        return f"V_{self.input}" if self.kind == "dc-motor" else f"u_{self.input}"

    @property
    def limit(self) -> str:
        """The parameter that bounds the drive signal."""
        return self._own("V_max") if self.kind == "dc-motor" else f"{self.input}_max"

    @property
    def params(self) -> tuple[str, ...]:
        """The parameters of the actuator besides its limit: ``Kt, Ra, n`` of a DC motor."""
        return tuple(self._own(k) for k in ("Kt", "Ra", "n")) if self.kind == "dc-motor" else ()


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
    motion : str
        ``"translation"`` (a force moves the robot) or ``"rotation"`` (a torque turns it):
        what the loop acts on, its gains' units and the words of its checks. Default (empty):
        what its command does (a torque of :data:`~pendgen.core.bases.TORQUES` turns it).
    printed : str
        The paper's equation of the loop, where it prints it (``"(42)"``); empty: none.
    """

    command: str
    coordinate: str
    rate_gain: str
    position_gain: str
    motion: str = ""
    printed: str = ""

    def __post_init__(self) -> None:
        """Default the motion to what the command does."""
        if not self.motion:
            turns = self.command in TORQUES
            object.__setattr__(self, "motion", "rotation" if turns else "translation")

    @property
    def rotation(self) -> bool:
        """A torque loop that turns the robot (else a force loop that moves it)."""
        return self.motion == "rotation"

    @property
    def inertia(self) -> str:
        """The derived parameter the loop acts on (``ICzz`` or ``Mt``).

        A torque loop turns the robot with the pendulum (its yaw inertia ``ICzz``); a force
        loop moves it (its mass ``Mt``).
        """
        return "ICzz" if self.rotation else "Mt"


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
        The PD loop around the balance controller; the balance controller commands the
        design model's inputs, the PD loop the others.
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
    printed_mirror : Mapping
        Name -> name: what the mirror swaps (``x = "y"``, ``Ipyy = "Ipxx"``, ...).
    fall_limit_key : str
        Scenario key of the fall limit (the same for every system today).
    in_paper : bool
        One of the paper's Section 5 systems (:data:`PAPER_SYSTEMS`): the report's tables,
        claims, studies and fit cover it.
    base : str
        What the pendulum stands on (:data:`BASES`).
    actuators : tuple of Actuator
        A fixed base's actuators, one per input of the design model, in its input order.
    files : Mapping
        A project's data files by kind (``params``, ``gains``, ``scenarios``).
    limits : Mapping
        A project's Bryson limits: the largest deviation of each state and input.
    nonnegative : tuple of str
        Parameters that may be zero (a thin rod's inertia about its own axis).
    project : str or None
        The root of the project that declares it; None for the built-in systems.
    units : Mapping
        A project's coordinate units by name (the pendulum angles are in rad).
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
    #: The names the printed law of the second sliding axis swaps (the first axis mirrored).
    printed_mirror: Mapping[str, str] = field(default_factory=dict)
    controllers: tuple[str, ...] = CONTROLLERS
    fall_limit_key: str = "fall_limit"
    in_paper: bool = True
    base: str = "omni"
    #: A fixed base: one actuator per input of the design model, in its input order.
    actuators: tuple[Actuator, ...] = ()
    #: A project's system: its data files (``params``, ``gains``, ``scenarios``: paths), its
    #: Bryson limits (state or input name -> largest deviation) and the parameters that may
    #: be zero; empty for the built-in systems, whose files are the package's.
    files: Mapping[str, str] = field(default_factory=dict)
    limits: Mapping[str, float] = field(default_factory=dict)
    nonnegative: tuple[str, ...] = ()
    project: str | None = None
    #: A project's coordinates' units (``rad``, ``m``), from its declaration.
    units: Mapping[str, str] = field(default_factory=dict)

    @property
    def prefix(self) -> str:
        """Prefix of the system's generated functions (``-`` becomes ``_``)."""
        return self.name.replace("-", "_")

    @property
    def outer_gains(self) -> tuple[str, ...]:
        """Names of the PD loop's gains, rate gain first per axis."""
        return tuple(n for pd in self.outer_loop for n in (pd.rate_gain, pd.position_gain))

    @property
    def commands(self) -> tuple[str, ...]:
        """What the controller asks of the base: ``Fx, Fy, tau`` (omni) or the inputs."""
        return base_of(self).commands(self)

    @property
    def drives(self) -> tuple[str, ...]:
        """The signals that drive the plant: the motor voltages, or the ideal inputs."""
        return base_of(self).drives(self)

    @property
    def drive_limits(self) -> tuple[str, ...]:
        """The parameters that bound the drive signals, after the plant's in the loop's ``p``."""
        return base_of(self).drive_limits(self)

    @property
    def models(self) -> tuple[str, ...]:
        """Every model the system uses: plant, design and sliding models, and its base's."""
        own = (self.plant_model, self.design_model, *self.sliding_models)
        return tuple(dict.fromkeys((*own, *base_of(self).models)))

    @property
    def extra_states(self) -> tuple[str, ...]:
        """States the loop integrates beside the plant's (the omni's wheel angles)."""
        return base_of(self).extra_states(self)

    @property
    def xc_size(self) -> int:
        """Length of the controller state (one integrator per sliding variable)."""
        return len(self.sliding_models)

    @property
    def param_tables(self) -> tuple[tuple[str, tuple[str, ...]], ...]:
        """The parameter tables the system reads and their keys.

        The omni base: ``[robot]`` (shared by the paper's systems), then its own table; a
        fixed base: its own table alone (its actuators' parameters belong to it).
        """
        return base_of(self).param_tables(self)

    @property
    def param_keys(self) -> tuple[str, ...]:
        """Every key of the system's parameters, in the order of its tables."""
        return tuple(k for _, keys in self.param_tables for k in keys)


#: Module name under which a project's derivation is recorded (manifest, source hashes):
#: the same on every machine, so that a project's ``generated/`` is byte-reproducible.
MODULE_PREFIX = "pendgen_project.derivations"
_FIXED_CONTROLLERS = ("lqr", "smc", "stsmc")


# -- parsing -----------------------------------------------------------------------------

#: The keys of an omni-base system alone, as the built-in systems declare it (a fixed base
#: derives its plant, design and sliding models, limits and weights from its actuators).
_OMNI_KEYS = (
    "plant_model", "design_model", "sliding_models", "outer_loop", "param_keys",
    "design_limits", "lqr_weights", "printed", "printed_mirror",
)  # fmt: skip
_SYSTEM_KEYS = (
    "derivation", "options", "base", "pendulum", "controllers", "actuators", "limits",
    "params", "gains", "scenarios", "nonnegative", "units", "doc", "in_paper", *_OMNI_KEYS,
)  # fmt: skip
_MODEL_KEYS = (
    "derivation", "module", "emit", "options", "prefix", "params_of", "numeric_solve",
    "regular_form", "showable", "printed_as", "printed_law", "world_frame",
)  # fmt: skip
#: The keys of ``[project]``.
_PROJECT_KEYS = ("name", "doc", "printed")


def _module_name(root: Path, file: Path) -> str:
    rel = file.relative_to(root).with_suffix("")
    parts = [p for p in rel.parts if p != "derivations"]
    return ".".join([MODULE_PREFIX, *parts]).replace("-", "_")


def _model(root: Path, path: Path, name: str, tab: Mapping, derivations: dict) -> Model:
    """A ``[models.NAME]`` table as a :class:`Model`.

    Its derivation is a file of the project, or a ``module`` of ``pendgen.derivations`` (the
    package's own, or a built-in mechanism a project reuses).
    """
    table = f"models.{name}"
    _only(tab, _MODEL_KEYS, path, table)
    options = _table(tab.get("options", {}), path, f"{table}.options")
    flags = {}
    for k in ("numeric_solve", "regular_form", "showable", "emit", "world_frame"):
        v = tab.get(k, k in ("showable", "emit"))
        if not isinstance(v, bool):
            raise InputError(f"{_where(path, table, k)} = {v!r} must be true or false")
        flags[k] = v
    if "module" in tab:
        module, file = _str(tab, "module", path, table), None
    else:
        f = _file(root, _str(tab, "derivation", path, table), path, table, "derivation")
        module, file = _module_name(root, f), str(f)
        derivations[module] = f
    return Model(
        name=name,
        derivation=module,
        options=MappingProxyType(dict(options)),
        prefix=_str(tab, "prefix", path, table, name.replace("-", "_")) if flags["emit"] else None,
        params_of=_str(tab, "params_of", path, table, None),
        printed_as=_str(tab, "printed_as", path, table, ""),
        printed_law=_str(tab, "printed_law", path, table, ""),
        file=file,
        numeric_solve=flags["numeric_solve"],
        regular_form=flags["regular_form"],
        showable=flags["showable"],
        world_frame=flags["world_frame"],
    )


def _actuators(tab: Mapping, path: Path, table: str) -> tuple[Actuator, ...]:
    out = []
    for inp, spec in _table(tab, path, table).items():
        where = f"{table}.{inp}"
        spec = _table(spec, path, where)
        _only(spec, ("kind", "joint", "motor"), path, where)
        kind = _str(spec, "kind", path, where)
        if kind not in ACTUATOR_KINDS:
            raise InputError(
                f"{_where(path, where, 'kind')} = {kind!r}; expected one of "
                f"{', '.join(ACTUATOR_KINDS)}"
            )
        motor = _str(spec, "motor", path, where, "")
        if motor and (kind != "dc-motor" or not motor.isidentifier()):
            raise InputError(
                f"{_where(path, where, 'motor')} = {motor!r}: a dc-motor's name, letters, "
                "digits and _ (it suffixes the motor's parameters)"
            )
        joint = _str(spec, "joint", path, where)
        out.append(Actuator(input=inp, kind=kind, joint=joint, motor=motor))
    if not out:
        raise InputError(f"{_where(path, table)}: a fixed base needs one actuator per input")
    return tuple(out)


def _limits(tab: Any, path: Path, table: str) -> Mapping[str, float]:
    out = {}
    for k, v in _table(tab, path, table).items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
            raise InputError(f"{_where(path, table, k)} = {v!r} must be a finite number > 0")
        out[k] = float(v)
    return MappingProxyType(out)


def _param_keys(params_file: Path, system: str) -> tuple[str, ...]:
    _, data = read_toml(params_file, "parameter")
    tab = data.get(system)
    if not isinstance(tab, Mapping) or not tab:
        raise InputError(f"{params_file}: no [{system}] table of parameters")
    return tuple(tab)


def _data_files(root: Path, path: Path, tab: Mapping, table: str) -> dict[str, str]:
    """The system's data files by kind.

    The parameter and scenario files must exist; the gain file is the rule's to write
    (``pendgen regenerate``), so it need not exist yet.
    """
    files = {}
    for kind in ("params", "scenarios", "gains"):
        rel = _str(tab, kind, path, table, f"data/{kind}.toml")
        files[kind] = str(_file(root, rel, path, table, kind) if kind != "gains" else root / rel)
    return files


def _fixed_system(
    root: Path, path: Path, name: str, tab: Mapping, derivations: dict, models: dict
) -> System:
    """A fixed-base system: its design model is the derivation, its plant the actuated one."""
    table = f"systems.{name}"
    design = _model(
        root,
        path,
        name,
        {k: tab[k] for k in ("derivation", "module", "options") if k in tab},
        derivations,
    )
    design = Model(**{**design.__dict__, "params_of": name, "regular_form": False})
    controllers = _names(tab, "controllers", path, table, ("lqr",))
    for c in controllers:
        if c not in _FIXED_CONTROLLERS:
            raise InputError(
                f"{_where(path, table, 'controllers')}: {c!r}; a fixed base has "
                f"{', '.join(_FIXED_CONTROLLERS)}"
            )
    sliding = any(c in ("smc", "stsmc") for c in controllers)
    design = Model(**{**design.__dict__, "regular_form": sliding})
    plant = Model(
        name=f"{name}-plant",
        derivation=design.derivation,
        options=design.options,
        prefix=f"{design.prefix}_plant",
        params_of=name,
        file=design.file,
        actuated_by=name,
        showable=True,
    )
    if plant.name in models or design.name in models:
        raise InputError(f"{_where(path, table)}: a model of the name {name!r} exists already")
    models[design.name] = design
    models[plant.name] = plant
    actuators = _actuators(tab.get("actuators", {}), path, f"{table}.actuators")
    files = _data_files(root, path, tab, table)
    limits = _limits(tab.get("limits", {}), path, f"{table}.limits")
    lacking = [a.input for a in actuators if a.input not in limits]
    if "lqr" in controllers and (lacking or len(limits) <= len(actuators)):
        raise InputError(
            f"{_where(path, table + '.limits')}: Bryson's rule of the LQR needs the largest "
            f"deviation of every state and input ({', '.join(lacking) or 'the states'} missing)"
        )
    return System(
        name=name,
        plant_model=plant.name,
        design_model=design.name,
        sliding_models=(design.name,) if sliding else (),
        pendulum=_names(tab, "pendulum", path, table),
        outer_loop=(),
        params=_param_keys(Path(files["params"]), name),
        # the sliding design's box: the lean, its rate, the actuated joints' rates
        design_limits=("angle_max", "rate_max", *(f"{a.joint}_rate_max" for a in actuators))
        if sliding
        else (),
        lqr_weights=(len(limits) - len(actuators), len(actuators)),
        printed=("", "", "", ""),
        controllers=controllers,
        in_paper=False,
        base="fixed",
        actuators=actuators,
        files=MappingProxyType(files),
        limits=limits,
        nonnegative=_names(tab, "nonnegative", path, table, ()),
        project=str(root),
        units=_units(tab, path, table),
    )


def _units(tab: Mapping, path: Path, table: str) -> Mapping[str, str]:
    """``units = {q = "rad", x = "m"}``: the unit of each coordinate (pendulum angles: rad)."""
    pend = {q: "rad" for q in _names(tab, "pendulum", path, table)}
    return MappingProxyType(pend | _name_map(tab, "units", path, table, names=False))


def _omni_system(root: Path, path: Path, name: str, tab: Mapping, builtin: bool) -> System:
    """A system on the omni base, declared in full as the built-in ones are."""
    table = f"systems.{name}"
    outer = []
    for i, pd in enumerate(tab.get("outer_loop", [])):
        where = f"{table}.outer_loop[{i}]"
        pd = _table(pd, path, where)
        keys = ("command", "coordinate", "rate_gain", "position_gain")
        _only(pd, (*keys, "motion", "printed"), path, where)
        # default (empty): what the command does, decided by PD itself
        motion = _str(pd, "motion", path, where, "")
        if motion and motion not in MOTIONS:
            raise InputError(
                f"{_where(path, where, 'motion')} = {motion!r}; expected one of "
                f"{', '.join(MOTIONS)}"
            )
        command, coordinate, rate_gain, position_gain = (_str(pd, k, path, where) for k in keys)
        equation = _str(pd, "printed", path, where, "")
        outer.append(PD(command, coordinate, rate_gain, position_gain, motion, equation))
    weights = tab.get("lqr_weights")
    if not (
        isinstance(weights, list) and len(weights) == 2 and all(type(w) is int for w in weights)
    ):
        raise InputError(f"{_where(path, table, 'lqr_weights')} must be two whole numbers")
    printed = _names(tab, "printed", path, table, ("", "", "", ""))
    files = {} if builtin else _data_files(root, path, tab, table)  # the package's data
    in_paper = tab.get("in_paper", False)
    if not isinstance(in_paper, bool):
        raise InputError(f"{_where(path, table, 'in_paper')} = {in_paper!r} must be true or false")
    return System(
        name=name,
        plant_model=_str(tab, "plant_model", path, table),
        design_model=_str(tab, "design_model", path, table),
        sliding_models=_names(tab, "sliding_models", path, table),
        pendulum=_names(tab, "pendulum", path, table),
        outer_loop=tuple(outer),
        params=_names(tab, "param_keys", path, table),
        design_limits=_names(tab, "design_limits", path, table),
        lqr_weights=(weights[0], weights[1]),
        printed=(printed + ("", "", "", ""))[:4],  # type: ignore[arg-type]
        printed_mirror=MappingProxyType(_name_map(tab, "printed_mirror", path, table)),
        controllers=_names(tab, "controllers", path, table, CONTROLLERS),
        in_paper=in_paper,
        base="omni",
        files=MappingProxyType(files),
        project=None if builtin else str(root),
    )


@dataclass(frozen=True)
class Declarations:
    """What one ``pendgen.toml`` declares.

    Attributes
    ----------
    name, doc : str
        ``[project] name`` and ``doc``.
    models, systems : Mapping
        By name.
    derivations : Mapping
        A user project's derivation files by their manifest module names
        (:data:`MODULE_PREFIX`); empty for the package's own.
    printed : Path or None
        ``[project] printed``: the file of the paper's printed equations the project's
        derivation is checked against (``pendgen verify --project``), if declared.
    """

    name: str
    doc: str
    models: Mapping[str, Model]
    systems: Mapping[str, System]
    derivations: Mapping[str, Path] = field(default_factory=dict)
    printed: Path | None = None


def parse(
    data: Mapping,
    file: Path,
    *,
    builtin: bool = False,
    known_models: Mapping[str, Model] | None = None,
) -> Declarations:
    """The declarations of a parsed ``pendgen.toml`` (``data``, read from ``file``).

    Parameters
    ----------
    data : mapping
        The TOML tables.
    file : Path
        Where they were read (the root of relative paths, and the messages).
    builtin : bool
        The package's own declarations: derivations are modules of ``pendgen.derivations``,
        the data files are the package's, the systems may be the paper's (``in_paper``).
    known_models : mapping, optional
        Models a system may name besides the file's own (a user project: the built-in ones).

    Raises
    ------
    InputError
        One line naming the file, the table and the key.
    """
    root = file.parent
    _only(data, ("project", "systems", "models"), file, "(top level)")
    head = _table(data.get("project", {}), file, "project")
    _only(head, _PROJECT_KEYS, file, "project")
    name = _str(head, "name", file, "project")
    printed = _str(head, "printed", file, "project", None)
    systems: dict[str, System] = {}
    models: dict[str, Model] = {}
    derivations: dict[str, Path] = {}
    for mname, tab in _table(data.get("models", {}), file, "models").items():
        models[mname] = _model(root, file, mname, _table(tab, file, f"models.{mname}"), derivations)
    declared = _table(data.get("systems", {}), file, "systems")
    if not declared:
        raise InputError(f"{file}: [systems] declares no system; add a [systems.NAME] table")
    for sname, tab in declared.items():
        table = f"systems.{sname}"
        tab = _table(tab, file, table)
        _only(tab, _SYSTEM_KEYS, file, table)
        if not sname.replace("-", "_").isidentifier():
            raise InputError(f"{_where(file, table)}: {sname!r} is not a valid system name")
        base = _str(tab, "base", file, table, "fixed")
        if base not in BASES:
            raise InputError(
                f"{_where(file, table, 'base')} = {base!r}; expected one of {', '.join(BASES)}"
            )
        if base == "fixed":
            omni_only = [k for k in _OMNI_KEYS if k in tab]
            if omni_only:  # read by the omni base alone: never silently ignored
                raise InputError(
                    f"{_where(file, table, omni_only[0])}: a key of the omni base; a fixed "
                    "base takes its models from the derivation and its limits from [limits] "
                    '(drop it, or declare base = "omni")'
                )
            systems[sname] = _fixed_system(root, file, sname, tab, derivations, models)
        else:
            systems[sname] = _omni_system(root, file, sname, tab, builtin)
    for s in systems.values():
        for m in (s.plant_model, s.design_model, *s.sliding_models):
            if m not in models and m not in (known_models or {}):
                raise InputError(f"{file}: [systems.{s.name}] names an undeclared model {m!r}")
    return Declarations(
        name=name,
        doc=str(head.get("doc", "")),
        models=MappingProxyType(models),
        systems=MappingProxyType(systems),
        derivations=MappingProxyType(derivations),
        printed=None if printed is None else _file(root, printed, file, "project", "printed"),
    )


def read(file: Path, *, builtin: bool = False, known_models=None) -> Declarations:
    """:func:`parse` of the TOML file ``file``."""
    _, data = read_toml(file, "project")
    return parse(data, file, builtin=builtin, known_models=known_models)
