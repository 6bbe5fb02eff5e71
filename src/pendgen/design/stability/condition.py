"""One named inequality, and the exact and JSON forms of the numbers in it.

:class:`Condition` is what every check of :mod:`pendgen.design.stability` returns, one per
inequality of the paper; :func:`exact` turns a float into the rational the exact decisions
(Routh, real-root isolation) work with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp

__all__ = ["Condition", "exact", "json_number"]


@dataclass(frozen=True)
class Condition:
    """One named inequality and whether it holds.

    Attributes
    ----------
    id : str
        The paper's equation number (``"64.1"`` is the first line of (64)), or a name.
    text : str
        The inequality as written, e.g. ``"b^2 > k (K2 + g1)"``.
    holds : bool
    lhs, rhs : float
        Both sides, evaluated.
    required : bool
        Whether the verdict depends on it (False for the recipe (65)/(66), which only
        suggests one way to meet (64)).
    """

    id: str
    text: str
    holds: bool
    lhs: float
    rhs: float
    required: bool = True

    def as_dict(self) -> dict:
        """Return the condition as JSON: ``id, text, holds, lhs, rhs, required``."""
        return {
            "id": self.id,
            "text": self.text,
            "holds": bool(self.holds),
            "lhs": json_number(self.lhs),
            "rhs": json_number(self.rhs),
            "required": self.required,
        }


def json_number(x: float) -> float | str:
    """Return ``x`` as a float for JSON, ``inf`` and ``nan`` as the strings ``"inf"``, ``"nan"``.

    Examples
    --------
    >>> json_number(1), json_number(float("inf"))
    (1.0, 'inf')
    """
    x = float(x)
    return x if math.isfinite(x) else str(x)


def exact(x: float | int | sp.Basic) -> sp.Rational:
    """Return the exact rational value of a float (its binary value, no rounding).

    Raises
    ------
    ValueError
        For ``inf``, ``nan`` and booleans.

    Examples
    --------
    >>> exact(0.5)
    1/2
    """
    if isinstance(x, sp.Basic):
        if x.is_Rational:
            return x
        if x.is_Float:
            return sp.Rational(x)
        x = float(x)
    if isinstance(x, bool) or not math.isfinite(float(x)):
        raise ValueError(f"{x!r} has no exact rational value")
    return sp.Rational(x)
