"""pendgen: balance control of inverted pendulums on an omni robot, derived, verified, compiled.

The public API (see ``CONTRACT.md``): :func:`load`, :func:`list_functions`,
:func:`signature`, :func:`simulate`, :func:`as_nlsys`.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# Public name -> module that defines it. Imported on first use, so that ``import pendgen``
# stays fast (CasADi, SymPy and python-control load only when needed). Other modules add
# their entries here (e.g. ``"simulate": "pendgen.simulate"``).
_LAZY: dict[str, str] = {
    "load": "pendgen.runtime.loader",
    "list_functions": "pendgen.runtime.loader",
    "signature": "pendgen.runtime.loader",
    "as_nlsys": "pendgen.runtime.interop",
    "simulate": "pendgen.sim.simulation",
    "simulate_many": "pendgen.sim.batch",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'pendgen' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this hook
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
