"""The HTML renderer of the report (``index.html``): one self-contained page.

The same :class:`~pendgen.report.content.Report` as ``index.md``
(:func:`pendgen.report.markdown.render_markdown`), laid out for a browser: a table of contents,
the claims coloured by verdict with their evidence, the paper's values set apart beside ours,
figures with captions. Inline CSS, images linked relative to the page, no external URL (the
report is read offline, from a folder or an archive).
"""

from __future__ import annotations

import html
import re

from pendgen.report.content import (
    Block,
    Bullets,
    Claims,
    Figure,
    Paragraph,
    Report,
    Section,
    Table,
    Value,
)

__all__ = ["render_html", "inline_html", "anchors"]

_CSS = """
body { font-family: system-ui, sans-serif; line-height: 1.45; color: #1b1b1b;
       max-width: 72rem; margin: 0 auto; padding: 1rem 1.5rem 4rem; }
h1 { font-size: 1.7rem; } h2 { margin-top: 2.5rem; border-bottom: 1px solid #ccc; }
code { background: #f2f2f2; padding: 0 .2em; border-radius: 3px; font-size: .9em; }
nav#contents { background: #f7f7f9; border: 1px solid #ddd; padding: .5rem 1.5rem; }
nav#contents h2 { margin-top: .5rem; border: none; }
nav#contents ol ol { font-size: .92em; }
.table-wrap { overflow-x: auto; margin: 1rem 0; }
table { border-collapse: collapse; font-size: .88rem; }
caption { caption-side: top; text-align: left; font-style: italic; padding: .3rem 0; }
th, td { border: 1px solid #ccc; padding: .25rem .5rem; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
tbody tr:nth-child(even) { background: #fafafa; }
.paper { color: #6a5acd; white-space: nowrap; }
figure { margin: 1.5rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-style: italic; font-size: .9rem; color: #444; }
ol.claims { padding-left: 0; list-style: none; }
ol.claims li { border-left: .45rem solid; padding: .4rem .8rem; margin: .5rem 0; }
ol.claims li.holds { border-color: #2e7d32; background: #edf7ee; }
ol.claims li.fails { border-color: #c62828; background: #fdeeee; }
ol.claims li.open { border-color: #9e9e9e; background: #f4f4f4; }
.verdict { font-weight: bold; text-transform: uppercase; font-size: .8rem; margin-right: .5em; }
li.holds .verdict { color: #2e7d32; } li.fails .verdict { color: #c62828; }
li.open .verdict { color: #616161; }
.evidence { font-size: .85rem; color: #333; margin-top: .2rem; }
"""

_CODE = re.compile(r"(`[^`]*`)")
_LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")
_STRONG = re.compile(r"\*\*(.+?)\*\*")
_EM = re.compile(r"(?<![\w*])\*(?![\s*])(.+?)(?<![\s*])\*(?![\w*])")


def inline_html(text: str) -> str:
    """The inline Markdown of the content model as HTML (escaped; code spans kept verbatim)."""
    parts = _CODE.split(text)
    out = []
    for i, p in enumerate(parts):
        if i % 2:  # a code span: no markup inside
            out.append(f"<code>{html.escape(p[1:-1])}</code>")
            continue
        p = html.escape(p, quote=False)
        p = _LINK.sub(lambda m: f'<a href="{html.escape(m[2])}">{m[1]}</a>', p)
        p = _STRONG.sub(r"<strong>\1</strong>", p)
        out.append(_EM.sub(r"<em>\1</em>", p))
    return "".join(out)


def _slug(title: str) -> str:
    s = re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")
    return s or "section"


def anchors(report: Report) -> list[str]:
    """One unique ``id`` per section, in order (from the titles)."""
    seen: dict[str, int] = {}
    out = []
    for sec in report.sections:
        base = _slug(sec.title)
        seen[base] = seen.get(base, 0) + 1
        out.append(base if seen[base] == 1 else f"{base}-{seen[base]}")
    return out


def _cell(c: str | Value, tag: str = "td") -> str:
    if isinstance(c, Value):
        body = inline_html(c.ours)
        if c.paper is not None:
            body += f' <span class="paper" title="paper">({inline_html(c.paper)})</span>'
    else:
        body = inline_html(c)
    return f"<{tag}>{body}</{tag}>"


def _block(b: Block) -> str:
    if isinstance(b, Paragraph):
        return f"<p>{inline_html(b.text)}</p>"
    if isinstance(b, Bullets):
        return "<ul>" + "".join(f"<li>{inline_html(i)}</li>" for i in b.items) + "</ul>"
    if isinstance(b, Table):
        cap = f"<caption>{inline_html(b.caption)}</caption>" if b.caption else ""
        head = "<tr>" + "".join(_cell(h, "th") for h in b.headers) + "</tr>"
        body = "".join("<tr>" + "".join(_cell(c) for c in row) + "</tr>" for row in b.rows)
        return (
            f'<div class="table-wrap"><table>{cap}<thead>{head}</thead>'
            f"<tbody>{body}</tbody></table></div>"
        )
    if isinstance(b, Figure):
        return (
            f'<figure><img src="{html.escape(b.path)}" alt="{html.escape(b.alt)}">'
            f"<figcaption>{inline_html(b.caption)}</figcaption></figure>"
        )
    if isinstance(b, Claims):
        items = []
        for c in b.items:
            cls = {True: "holds", False: "fails", None: "open"}[c.verdict]
            items.append(
                f'<li class="claim {cls}" id="claim-{c.id}"><span class="verdict">'
                f"{c.verdict_text}</span><strong>{c.id}.</strong> {inline_html(c.statement)}"
                f'<div class="evidence">Evidence: {inline_html(c.evidence)}</div></li>'
            )
        return '<ol class="claims">' + "".join(items) + "</ol>"
    raise TypeError(f"no HTML for {type(b).__name__}")


def _contents(sections: list[tuple[Section, str]]) -> str:
    """Nested list of links: level-2 sections, the deeper sections after each under it."""
    groups: list[tuple[str, list[str]]] = []
    for sec, aid in sections:
        link = f'<a href="#{aid}">{inline_html(sec.title)}</a>'
        if sec.level <= 2 or not groups:
            groups.append((link, []))
        else:
            groups[-1][1].append(link)
    items = "".join(
        f"<li>{top}"
        + (f"<ol>{''.join(f'<li>{s}</li>' for s in subs)}</ol>" if subs else "")
        + "</li>"
        for top, subs in groups
    )
    return f'<nav id="contents"><h2>Contents</h2><ol>{items}</ol></nav>'


def render_html(report: Report) -> str:
    """The report as one self-contained HTML page.

    Parameters
    ----------
    report : Report

    Returns
    -------
    str
        The text of ``index.html``: a table of contents of every section below the title,
        claims coloured by verdict, images linked relative to the page.
    """
    body: list[str] = []
    listed: list[tuple[Section, str]] = []
    at = 0  # the contents follow the title and its introduction
    for sec, aid in zip(report.sections, anchors(report), strict=True):
        level = min(max(sec.level, 1), 6)
        body.append(f'<section id="{aid}"><h{level}>{inline_html(sec.title)}</h{level}>')
        body += [_block(b) for b in sec.blocks]
        body.append("</section>")
        if level == 1 and not listed:
            at = len(body)
        else:
            listed.append((sec, aid))
    body.insert(at, _contents(listed))
    page = "\n".join(body)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        # no favicon request: a missing one would be a 404 in the console
        '<link rel="icon" href="data:,">\n'
        f"<title>{html.escape(report.title)}</title>\n<style>{_CSS}</style>\n</head>\n"
        f"<body>\n{page}\n</body>\n</html>\n"
    )
