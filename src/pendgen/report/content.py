"""The report as typed content: sections of paragraphs, tables, figures and claims.

One writer builds a :class:`Report` from the computed results
(:func:`pendgen.report.document.build_report`); renderers turn it into text
(:func:`pendgen.report.markdown.render_markdown`, :func:`pendgen.report.html_render.render_html`).
Nothing here computes or formats a number: text arrives ready, with the inline Markdown subset
both renderers understand (``**strong**``, ``*emphasis*``, ```code```, ``[text](link)``).
"""

from __future__ import annotations

import re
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
    "from_markdown_lines",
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
        """The cell text: ours, with the paper's value in parentheses when there is one."""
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


_HEADING = re.compile(r"^(#{1,6}) (.*)$")
_IMAGE = re.compile(r"^!\[([^\]]*)\]\(([^)]+)\)$")


def _cells(line: str) -> tuple[str, ...]:
    inner = line.strip()[1:-1]
    return tuple(c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", inner))


def from_markdown_lines(lines: list[str]) -> list[Section]:
    """Sections from the Markdown of a section module that writes text.

    Headings, one-line paragraphs, pipe tables, images with an optional ``*caption*`` line after
    them, so that both renderers show it.
    """
    out: list[Section] = []
    rows: list[str] = []

    def flush_table() -> None:
        if rows:
            head, body = _cells(rows[0]), [_cells(r) for r in rows[2:]]
            out[-1].add(Table(head, tuple(body)))
            rows.clear()

    for line in "\n".join(lines).split("\n"):
        if line.startswith("|"):
            rows.append(line)
            continue
        flush_table()
        if not line.strip():
            continue
        if m := _HEADING.match(line):
            out.append(Section(m[2], level=len(m[1])))
        elif not out:
            raise ValueError(f"text before the first heading: {line[:40]!r}")
        elif m := _IMAGE.match(line):
            out[-1].add(Figure(m[2], "", m[1]))
        elif (
            out[-1].blocks
            and isinstance(fig := out[-1].blocks[-1], Figure)
            and not fig.caption
            and line.startswith("*")
            and line.endswith("*")
        ):
            out[-1].blocks[-1] = Figure(fig.path, line[1:-1], fig.alt)
        else:
            out[-1].add(Paragraph(line))
    flush_table()
    return out
