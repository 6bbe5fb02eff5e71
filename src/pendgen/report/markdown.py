"""The Markdown renderer of the report (``index.md``).

:class:`~pendgen.report.content.Report` to GitHub-flavoured Markdown.

Pure layout: the content (every word and number) comes from
:func:`pendgen.report.document.build_report`; the HTML renderer
(:mod:`pendgen.report.html_render`) shows the same content.
"""

from __future__ import annotations

from pendgen.core.files import md_table
from pendgen.report.content import Block, Bullets, Claims, Figure, Paragraph, Report, Table

__all__ = ["render_markdown"]


def _verdict(v: bool | None) -> str:
    return "**holds**" if v is True else "**does not hold**" if v is False else "not evaluated"


def _block(b: Block) -> list[str]:
    """The lines of one block, ending with the blank line that separates it from the next."""
    if isinstance(b, Paragraph):
        return [b.text, ""]
    if isinstance(b, Bullets):
        return [f"- {item}" for item in b.items] + [""]
    if isinstance(b, Table):
        # md_table ends with a newline: joined, that is the blank line after the table
        return [md_table(b.headers, [[str(c) for c in row] for row in b.rows])]
    if isinstance(b, Figure):
        return [f"![{b.alt}]({b.path})", ""] + ([f"*{b.caption}*", ""] if b.caption else [])
    if isinstance(b, Claims):
        lines = []
        for c in b.items:
            lines.append(f"{c.id}. {c.statement}: {_verdict(c.verdict)}.  ")  # "  ": line break
            lines.append(f"   Evidence: {c.evidence}")
        return lines + [""]
    raise TypeError(f"no Markdown for {type(b).__name__}")


def render_markdown(report: Report) -> str:
    """The report as Markdown (figures linked relative to the file).

    Parameters
    ----------
    report : Report

    Returns
    -------
    str
        The text of ``index.md``.
    """
    lines: list[str] = []
    for sec in report.sections:
        lines += [f"{'#' * sec.level} {sec.title}", ""]
        for b in sec.blocks:
            lines += _block(b)
    return "\n".join(lines) + "\n"
