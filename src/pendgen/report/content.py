"""The report as typed content: sections of paragraphs, tables, figures and claims.

One writer builds a :class:`Report` from the computed results
(:func:`pendgen.report.document.build_report`); renderers turn it into text
(:func:`pendgen.report.markdown.render_markdown`, :func:`pendgen.report.html_render.render_html`).
Nothing here computes or formats a number: text arrives ready, with the inline Markdown subset
both renderers understand (``**strong**``, ``*emphasis*``, ```code```, ``[text](link)``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "Paragraph",
    "Bullets",
    "Value",
    "Table",
    "Figure",
    "ClaimView",
    "Claims",
    "Block",
    "Section",
    "Report",
]


@dataclass(frozen=True)
class Paragraph:
    """A paragraph of inline-Markdown text."""

    text: str


@dataclass(frozen=True)
class Bullets:
    """A bulleted list, one inline-Markdown item each."""

    items: tuple[str, ...]


@dataclass(frozen=True)
class Value:
    """A table cell of ours beside the paper's value (``paper`` None: ours alone).

    >>> str(Value("+2.00°", "+4.0°")), str(Value("0.001 m"))
    ('+2.00° (+4.0°)', '0.001 m')
    """

    ours: str
    paper: str | None = None

    def __str__(self) -> str:
        return self.ours if self.paper is None else f"{self.ours} ({self.paper})"


@dataclass(frozen=True)
class Table:
    """A table; cells are inline-Markdown strings or :class:`Value` (ours beside the paper's).

    ``caption`` is shown above the table by the HTML renderer only (Markdown keeps the heading
    or paragraph before it).
    """

    headers: tuple[str, ...]
    rows: tuple[tuple[str | Value, ...], ...]
    caption: str = ""


@dataclass(frozen=True)
class Figure:
    """An image beside the report (``path`` relative to it) with alternative text and caption."""

    path: str
    caption: str
    alt: str = ""


@dataclass(frozen=True)
class ClaimView:
    """One claim as shown: ``verdict`` True (holds), False (does not hold) or None."""

    id: int
    statement: str
    verdict: bool | None
    evidence: str

    @property
    def verdict_text(self) -> str:
        """``holds``, ``does not hold`` or ``not evaluated``."""
        return {True: "holds", False: "does not hold", None: "not evaluated"}[self.verdict]


@dataclass(frozen=True)
class Claims:
    """The list of claims, in order."""

    items: tuple[ClaimView, ...]


Block = Paragraph | Bullets | Table | Figure | Claims


@dataclass
class Section:
    """A heading (``level`` 1-3) and its blocks, in reading order."""

    title: str
    level: int = 2
    blocks: list[Block] = field(default_factory=list)

    def add(self, *blocks: Block) -> Section:
        """Append blocks; returns the section (for chaining)."""
        self.blocks.extend(blocks)
        return self


@dataclass
class Report:
    """A whole report: ``title`` is the first section's heading; sections in reading order."""

    title: str
    sections: list[Section] = field(default_factory=list)

    @property
    def claims(self) -> tuple[ClaimView, ...]:
        """Every claim shown anywhere in the report."""
        return tuple(
            c for s in self.sections for b in s.blocks if isinstance(b, Claims) for c in b.items
        )
