"""One printed entry: what :mod:`pendgen.paper.verify` compares with the derivation."""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

__all__ = ["PrintedEquation", "KINDS"]

#: The kinds of entry.
KINDS = ("equation", "expression", "claim")


@dataclass(frozen=True)
class PrintedEquation:
    """One printed equation, as printed.

    Read from a ``printed.toml`` by :func:`pendgen.paper.printed.load`.

    Attributes
    ----------
    id : str
        The paper's equation number without parentheses (``"12"``, ``"Delta"``,
        ``"23.u2"``, ``"6.a1"`` for a coefficient printed under (6)).
    section : str
        The paper's section (``"2.2"``).
    title : str
        What the equation is, in a few words.
    kind : {"equation", "expression", "claim"}
        ``equation``: ``printed`` is a :class:`sympy.Eq`, an equation of motion compared up
        to a nonzero factor; ``expression``: ``printed`` is the right-hand side of
        ``quantity = printed`` (a scalar or a Matrix); ``claim``: ``printed`` is a tuple of
        relations, the hypotheses of a claim.
    printed : Expr, Matrix, Eq or tuple of Relational
        The printed equation, parsed.
    quantity : str
        What the expression is equal to (LaTeX), for ``expression`` entries.
    pivot : Symbol or None
        For an ``equation``: the acceleration whose coefficient normalizes the row.
    refs : dict
        Reference symbol -> id of the printed entry that defines it, or ``None`` where the
        paper gives no closed form (e.g. ``z_phi_dot``): then :attr:`free` names the derived
        quantity it stands for.
    free : dict
        Reference symbol -> the derived quantity a reference with no printed closed form
        stands for, on both sides of the comparison (``z_phi_dot`` ->
        ``"rotary.regular_form.z_dot"``).
    sources : tuple of str
        The printed equations this one is derived from in the paper, if any.
    paper_symbols : str
        The paper's own symbols in this entry and the pendgen symbol each becomes.
    note : str
        Reading of the printed text: ambiguities, literal readings (part of the verdict).
    derived : str
        The name of the derived counterpart it is compared with (a generic name,
        :mod:`pendgen.paper.generic`); empty: the id names it.
    latex : str
        The block as printed.
    reading : str
        How the block was read into ``printed`` (its part, row, substitutions), if not plainly.
    given : dict
        Model symbol -> value: the paper's simplifying assumptions (``J_a = 0``), applied to
        the derived counterpart before the comparison.
    derived_times : Expr or None
        A factor the derived counterpart is multiplied by before the comparison (a printed
        coefficient that is a fraction of a derived entry: ``b_1`` is half of ``B_w[1, 1]``).
    follows : dict
        How the entry follows from its printed ``sources`` (the consistency check):
        ``how`` (a key of :data:`pendgen.paper.derived.FOLLOWS`) and that recipe's
        arguments, symbols and expressions already read (``pick``, ``target``, ``input``,
        ``rates``, ``accelerations``, ``inputs``, ``given``); empty: it is not checked.
    """

    id: str
    section: str
    title: str
    kind: str
    printed: object
    quantity: str = ""
    pivot: sp.Symbol | None = None
    refs: dict = field(default_factory=dict)
    sources: tuple = ()
    paper_symbols: str = ""
    note: str = ""
    derived: str = ""
    latex: str = ""
    reading: str = ""
    given: dict = field(default_factory=dict)
    free: dict = field(default_factory=dict)
    derived_times: sp.Expr | None = None
    follows: dict = field(default_factory=dict)
