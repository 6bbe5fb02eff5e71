"""The derived side of a comparison: counterparts by generic name, and what printed sources give.

Nothing here is typed from a paper, and nothing knows a paper's models: each counterpart is
an engine result named generically (:mod:`pendgen.paper.generic`: ``<model>.eom.<q>``,
``<model>.regular_form.H`` ...), and the recipes that *solve printed equations* (to tell
whether a printed consequence follows from the printed equations it comes from) are named by
the entry itself (its ``follows``) and apply the engine's own operations to the printed
sources.
"""

from __future__ import annotations

import types
from collections.abc import Callable, Mapping
from typing import NamedTuple

import sympy as sp

from pendgen.core.errors import InputError
from pendgen.paper.entry import PrintedEquation
from pendgen.paper.generic import counterpart, inverse
from pendgen.symbolic.mechanics import LagrangianModel

__all__ = [
    "Engine",
    "ENGINE",
    "FOLLOWS",
    "Recipe",
    "solve_accelerations",
    "solve_input",
    "inverse",
    "from_printed",
]


def solve_accelerations(residuals: list[sp.Expr], qdds: list[sp.Symbol]) -> sp.Matrix:
    """``q''`` from residual equations ``M q'' - F = 0``, by the engine's own operation.

    The mass matrix is the Jacobian of the residuals with respect to the accelerations and
    ``F = M q'' - residual``; then :meth:`LagrangianModel.accelerations` (adjugate over the
    determinant) is applied to them, exactly as for a derived model.
    """
    R = sp.Matrix([sp.expand(r) for r in residuals])
    Mm = R.jacobian(qdds)
    F = (Mm * sp.Matrix(qdds) - R).applyfunc(sp.expand)
    return LagrangianModel.accelerations(types.SimpleNamespace(mass_matrix=Mm, forcing=F))


def mass_determinant(residuals: list[sp.Expr], qdds: list[sp.Symbol]) -> sp.Expr:
    """``det M`` of residual equations, as :attr:`LagrangianModel.determinant` computes it."""
    R = sp.Matrix([sp.expand(r) for r in residuals])
    Mm = R.jacobian(qdds)
    return LagrangianModel.determinant.func(types.SimpleNamespace(mass_matrix=Mm))


def solve_input(expr: sp.Expr, target: sp.Expr, u: sp.Symbol) -> sp.Expr:
    """The ``u`` that makes ``expr = target`` for ``expr`` affine in ``u``."""
    e = sp.expand(expr - target)
    gain = sp.diff(e, u)
    if gain.has(u) or gain == 0:
        raise ValueError(f"not affine in {u}")
    return -(e - gain * u) / gain


class Engine:
    """The derived side of the comparisons, of the active project (its caches are per project)."""

    def counterpart(self, name: str):
        """The derived quantity of the generic ``name`` (:mod:`pendgen.paper.generic`).

        An Expr or a Matrix (a residual for ``<model>.eom.<q>``).

        Raises
        ------
        InputError
            When no model of the active project has the quantity ``name``.
        """
        try:
            return counterpart(name)
        except KeyError as exc:
            raise InputError(str(exc.args[0])) from None


# -- from the printed sources -------------------------------------------------------------------
def _accelerations(entry: PrintedEquation, srcs: list, printed: Callable) -> sp.Expr:
    # the unknowns are the sources' own accelerations, in their order (their pivots)
    qdds = [s.pivot for s in srcs]
    pick = entry.follows["pick"]
    if pick not in qdds:
        raise InputError(f"follows: pick = {pick} is none of its sources' pivots {qdds}")
    acc = solve_accelerations([printed(s.id) for s in srcs], qdds)
    return acc[qdds.index(pick)]


def _determinant(entry: PrintedEquation, srcs: list, printed: Callable) -> sp.Expr:  # noqa: ARG001
    return mass_determinant([printed(s.id) for s in srcs], [s.pivot for s in srcs])


def _same(entry: PrintedEquation, srcs: list, printed: Callable) -> sp.Expr:  # noqa: ARG001
    return printed(srcs[0].id)


def _input(entry: PrintedEquation, srcs: list, printed: Callable) -> sp.Expr:
    f = entry.follows
    return solve_input(printed(srcs[0].id), f["target"], f["input"])


def _world_frame_input(entry: PrintedEquation, srcs: list, printed: Callable) -> sp.Expr:
    # q'' = A q' + B u solved for u: u = B^-1 (q'' - A q')
    f = entry.follows
    A, B = printed(srcs[0].id), printed(srcs[1].id)
    U = inverse(B) * (sp.Matrix(f["accelerations"]) - A * sp.Matrix(f["rates"]))
    return sp.expand(U[f["inputs"].index(f["pick"])])


class Recipe(NamedTuple):
    """One way an entry follows from its printed sources (``follows = { how = ... }``)."""

    #: ``fn(entry, sources, printed) -> value``: the engine operation on the printed sources.
    fn: Callable
    #: How many sources it takes (``None``: any, at least one).
    sources: int | None
    #: Its arguments and the kind of each: ``symbol(s)`` (model symbols) or
    #: ``expression(s)`` (expressions of them); every one is required.
    args: Mapping[str, str]


#: What an entry's ``follows = { how = ... }`` may name.
FOLLOWS: Mapping[str, Recipe] = {
    "accelerations": Recipe(_accelerations, None, {"pick": "symbol"}),
    "determinant": Recipe(_determinant, None, {}),
    "same": Recipe(_same, 1, {}),
    "input": Recipe(_input, None, {"target": "expression", "input": "symbol"}),
    "world_frame_input": Recipe(
        _world_frame_input,
        2,
        {"rates": "symbols", "accelerations": "expressions", "inputs": "symbols", "pick": "symbol"},
    ),
}


def from_printed(entry: PrintedEquation, printed: Callable[[str], object], entries: dict):
    """What ``entry`` should be if it followed from its printed sources, as its ``follows`` says.

    ``printed(id)`` returns the printed value of an entry (its references resolved with the
    printed entries); for an ``equation`` the residual ``lhs - rhs``. Returns ``None`` when
    the entry names no recipe.
    """
    if not entry.follows:
        return None
    missing = [s for s in entry.sources if s not in entries]
    if missing:
        raise InputError(f"its sources {', '.join(missing)} are not in the printed file")
    val = FOLLOWS[entry.follows["how"]].fn(entry, [entries[s] for s in entry.sources], printed)
    given = entry.follows.get("given")
    return val.xreplace(given) if given else val


#: The process-wide engine.
ENGINE = Engine()
