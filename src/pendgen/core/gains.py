"""Controller gains: one TOML file beside the parameters, loaded and validated here.

The default file is ``pendgen/data/gains.toml``; its header states the rule each default
follows. The schema below is the single list of what a gain file must contain.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from types import MappingProxyType

from pendgen.core.errors import InputError
from pendgen.core.registry import SYSTEMS, System, get_system
from pendgen.core.tomlfiles import read_toml

__all__ = ["SCHEMA", "load_gains", "default_gains_path"]

_SLIDING = ("k", "a", "b")


def _schema(entry: System) -> dict[str, dict[str, object]]:
    """The tables and keys of one system's gains: kind "pos" (> 0), "nonneg" (>= 0), or an
    int n for a list of n positive numbers."""
    nq, nr = entry.lqr_weights
    return {
        "design": dict.fromkeys(entry.design_limits, "pos"),
        "stsmc": {**dict.fromkeys(_SLIDING, "pos"), "delta": "pos", "lambda": "pos", "W": "pos"},
        "smc": {
            **dict.fromkeys(_SLIDING, "pos"),
            "q": "nonneg",
            "eta": "pos",
            "boundary_layer": "nonneg",
        },
        "lqr": {"Q": nq, "R": nr},
        "pd": dict.fromkeys(entry.outer_gains, "pos"),
    }


#: system -> table -> key -> kind: the single list of what a gain file must contain.
SCHEMA: Mapping[str, dict[str, dict[str, object]]] = MappingProxyType(
    {name: _schema(entry) for name, entry in SYSTEMS.items()}
)


def default_gains_path() -> Path:
    """Path of the packaged default gain file."""
    return Path(str(resources.files("pendgen.data").joinpath("gains.toml")))


def _number(v, where: str, kind: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
        raise InputError(f"{where} = {v!r} is not a finite number")
    v = float(v)
    if kind == "pos" and v <= 0:
        raise InputError(f"{where} = {v!r} must be > 0")
    if kind == "nonneg" and v < 0:
        raise InputError(f"{where} = {v!r} must be >= 0")
    return v


def _validate(system: str, data: Mapping, where: str) -> dict:
    if system not in data or not isinstance(data[system], Mapping):
        raise InputError(f"{where}: missing table [{system}]")
    out: dict[str, dict] = {}
    for table, keys in SCHEMA[system].items():
        tab = data[system].get(table)
        if not isinstance(tab, Mapping):
            raise InputError(f"{where}: missing table [{system}.{table}]")
        for k in tab:
            if k not in keys:
                raise InputError(
                    f"{where}: unknown key [{system}.{table}] {k}; expected {', '.join(keys)}"
                )
        out[table] = {}
        for k, kind in keys.items():
            if k not in tab:
                raise InputError(f"{where}: missing key [{system}.{table}] {k}")
            label = f"{where}: [{system}.{table}] {k}"
            if isinstance(kind, int):
                val = tab[k]
                if not isinstance(val, list) or len(val) != kind:
                    raise InputError(f"{label} must be a list of {kind} numbers")
                out[table][k] = [_number(x, label, "pos") for x in val]
            else:
                out[table][k] = _number(tab[k], label, str(kind))
    for extra in data[system]:
        if extra not in SCHEMA[system]:
            raise InputError(f"{where}: unknown table [{system}.{extra}]")
    return out


def load_gains(system: str, source: str | Path | Mapping | None = None) -> dict:
    """Load and validate the gains of ``system``.

    Parameters
    ----------
    system : str
        A registered system.
    source : path, mapping or None
        A TOML file with a complete ``[<system>.*]`` set of tables; a nested mapping of
        overrides on the defaults (``{"stsmc": {"W": 50.0}}``); or None for the defaults.

    Returns
    -------
    dict
        ``{table: {key: value}}`` for the system.

    Raises
    ------
    InputError
        Unknown system, unreadable file, missing or unknown key, invalid value.

    Examples
    --------
    >>> load_gains("rotary", {"stsmc": {"W": 50.0}})["stsmc"]["W"]
    50.0
    """
    get_system(system)
    path = default_gains_path()
    where = str(path)
    if source is not None and not isinstance(source, Mapping):
        path = Path(source)
        where = str(path)
    _, data = read_toml(path, "gain")
    if isinstance(source, Mapping):
        data = {s: {t: dict(v) for t, v in tabs.items()} for s, tabs in data.items()}
        for table, over in source.items():
            if table not in SCHEMA[system] or not isinstance(over, Mapping):
                raise InputError(f"unknown gain table {table!r} for {system}")
            data[system][table].update(over)
        where = f"{path} (with overrides)"
    return _validate(system, data, where)
