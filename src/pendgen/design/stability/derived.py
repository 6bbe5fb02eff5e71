"""The derived sliding designs, and numbers substituted into them.

Every check of :mod:`pendgen.design.stability` starts from the derived design of a model
(:func:`design`, cached) and puts parameter values into its expressions with
:func:`substitute`, the one helper that does so.
"""

from __future__ import annotations

from collections.abc import Mapping

import sympy as sp

from pendgen.core.project import per_project
from pendgen.symbolic.mechanics import LagrangianModel
from pendgen.symbolic.models import get_model
from pendgen.symbolic.regular_form import RegularForm
from pendgen.symbolic.sliding import SlidingDesign, sliding_of

__all__ = ["design", "substitute"]


@per_project
def design(model_name: str) -> tuple[LagrangianModel, RegularForm, SlidingDesign]:
    """Return the model, its regular form and its sliding design (cached per process).

    Parameters
    ----------
    model_name : str
        A design model: ``"rotary"``, ``"cartpole"`` or ``"cartpole-y"``.

    Returns
    -------
    tuple
        ``(LagrangianModel, RegularForm, SlidingDesign)``.
    """
    sd = sliding_of(model_name)
    return get_model(model_name), sd.rf, sd


def substitute(expr: sp.Basic, values: Mapping[str, float]) -> sp.Basic:
    """Put the values of ``values`` into ``expr``, by symbol name.

    Parameters
    ----------
    expr : Expr or Matrix
        A SymPy expression or matrix.
    values : mapping
        Name -> number; names that are not free symbols of ``expr`` are ignored, free symbols
        without a value stay symbolic.

    Returns
    -------
    Expr or Matrix
        ``expr`` with every named free symbol replaced by ``float(value)``; ``float()`` or
        ``numpy.array(..., dtype=float)`` of it gives the number once none is left.

    Examples
    --------
    >>> m, l, q = sp.symbols("m l q")
    >>> substitute(m * l * q, {"m": 2, "l": 0.5})
    1.0*q
    """
    subs = {s: float(values[str(s)]) for s in expr.free_symbols if str(s) in values}
    return expr.subs(subs)
