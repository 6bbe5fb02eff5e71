"""pendgen: balance control of inverted pendulums on an omni robot, derived, verified, compiled.

The public API (see ``CONTRACT.md``): :func:`load`, :func:`list_functions`,
:func:`signature`, :func:`simulate`, :func:`as_nlsys`.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
