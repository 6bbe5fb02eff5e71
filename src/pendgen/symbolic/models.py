"""The derived models: each registered model built from its derivation module.

Models are derived once per process and cached; deriving all of them takes seconds.
"""

from __future__ import annotations

import importlib
from functools import cache

from pendgen.core.registry import MODELS, get_model_entry
from pendgen.symbolic.mechanics import LagrangianModel

__all__ = ["get_model", "model_names"]


def model_names() -> list[str]:
    """Names accepted by :func:`get_model` (the registry's models)."""
    return list(MODELS)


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
    entry = get_model_entry(name)
    mod = importlib.import_module(f"pendgen.derivations.{entry.derivation}")
    return LagrangianModel.from_dict(mod.model(**entry.options))
