"""The registry of models: a name -> the derivation module that builds it.

Models are derived once per process and cached; deriving all of them takes seconds.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from functools import cache

from pendgen.core.errors import InputError
from pendgen.symbolic.mechanics import LagrangianModel

__all__ = ["MODELS", "get_model", "model_names"]

# CLI name -> (derivations module, keyword arguments of its ``model()``)
MODELS: dict[str, tuple[str, dict]] = {
    "omni": ("omni", {"drive": "voltages"}),
    "omni-forces": ("omni", {"drive": "forces"}),
    "rotary": ("rotary", {}),
    "spherical": ("spherical", {}),
    "cartpole": ("cartpole", {"axis": "x"}),
    "cartpole-y": ("cartpole", {"axis": "y"}),
    "rotary-plant": ("rotary_plant", {"drive": "voltages"}),
    "rotary-plant-forces": ("rotary_plant", {"drive": "forces"}),
    "spherical-plant": ("spherical_plant", {"drive": "voltages"}),
    "spherical-plant-forces": ("spherical_plant", {"drive": "forces"}),
}


def model_names() -> list[str]:
    """Names accepted by :func:`get_model`."""
    return list(MODELS)


def _builder(name: str) -> Callable[[], dict]:
    module, kwargs = MODELS[name]
    mod = importlib.import_module(f"pendgen.derivations.{module}")
    return lambda: mod.model(**kwargs)


@cache
def get_model(name: str) -> LagrangianModel:
    """The model called ``name``, built from its derivation module.

    Parameters
    ----------
    name : str
        One of :func:`model_names`.

    Returns
    -------
    LagrangianModel

    Raises
    ------
    InputError
        For an unknown name.
    """
    if name not in MODELS:
        raise InputError(f"unknown model {name!r}; known models: {', '.join(MODELS)}")
    return LagrangianModel.from_dict(_builder(name)())
