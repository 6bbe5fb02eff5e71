"""MkDocs hook of the pendgen site: what is generated rather than written twice.

* ``<!-- pendgen:cli -->`` in a page becomes the CLI reference, built from
  :func:`pendgen.cli.app.build_parser` (every subcommand, every option, its default);
* ``<!-- pendgen:include PATH -->`` becomes the text of ``PATH`` (relative to the repository
  root), its links to the benchmark README pointing at the benchmarks page.
* Before the build, every parameter of the public API must be documented in its numpydoc
  ``Parameters`` section (griffe parses them; an undocumented one fails the build).
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from mkdocs.exceptions import PluginError

ROOT = Path(__file__).resolve().parents[2]
_INCLUDE = re.compile(r"<!-- pendgen:include (\S+) -->")
#: The public API (CONTRACT.md): module -> names; their parameters must all be documented.
PUBLIC = {
    "pendgen.runtime.loader": ("load", "list_functions", "signature"),
    "pendgen.runtime.interop": ("as_nlsys",),
    "pendgen.sim.simulation": ("simulate",),
    "pendgen.sim.batch": ("simulate_many",),
    "pendgen.core.params": ("load_params",),
    "pendgen.core.gains": ("load_gains", "gain_origins"),
}


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _option_rows(parser: argparse.ArgumentParser) -> list[str]:
    rows = ["| option | value | default | what |", "| --- | --- | --- | --- |"]
    for a in parser._actions:
        if isinstance(a, argparse._HelpAction):
            continue
        name = ", ".join(f"`{s}`" for s in a.option_strings) or f"`{a.dest}`"
        if a.nargs == 0:
            value = ""
        elif a.choices:
            value = " \\| ".join(f"`{c}`" for c in a.choices)
        elif isinstance(a.metavar, tuple):
            value = " ".join(a.metavar)
        else:
            value = a.metavar or (a.dest.upper() if a.option_strings else "")
            if a.nargs in ("+", "*"):
                value += " ..."
        default = "" if a.default in (None, False, argparse.SUPPRESS) else f"`{a.default}`"
        if a.required:
            default = "required"
        help_ = (a.help or "") % {"default": a.default} if a.help else ""
        rows.append(f"| {name} | {_cell(value)} | {_cell(default)} | {_cell(help_)} |")
    return rows


def cli_reference() -> str:
    """The CLI reference in Markdown: one section per subcommand of ``build_parser()``."""
    from pendgen.cli.app import COMMANDS, build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = []
    for name, (_, help_) in COMMANDS.items():
        p = sub.choices[name]
        usage = " ".join(p.format_usage().split())
        out += [f"## pendgen {name}", "", _cell(help_) + ".", "", "```text", usage, "```", ""]
        out += _option_rows(p) + [""]
    return "\n".join(out)


def _include(match: re.Match) -> str:
    text = (ROOT / match.group(1)).read_text()
    return text.replace("](benchmarks/README.md)", "](#method)").replace(
        "](README.md)", "](#method)"
    )


def _check_public_docs() -> None:
    import griffe

    missing = []
    for module, names in PUBLIC.items():
        mod = griffe.load(module, search_paths=[str(ROOT / "src")], docstring_parser="numpy")
        for name in names:
            fn = mod[name]
            documented = set()
            for sec in fn.docstring.parse("numpy") if fn.docstring else []:
                if sec.kind.value == "parameters":
                    for p in sec.value:
                        documented.update(n.strip() for n in p.name.split(","))
            for p in fn.parameters:
                if p.name not in ("self", "cls") and p.name.lstrip("*") not in documented:
                    missing.append(f"{module}.{name}: parameter {p.name!r}")
    if missing:
        raise PluginError("undocumented public parameters: " + "; ".join(missing))


def on_pre_build(config) -> None:
    _check_public_docs()


def on_page_markdown(markdown: str, page, config, files) -> str:
    if "<!-- pendgen:cli -->" in markdown:
        markdown = markdown.replace("<!-- pendgen:cli -->", cli_reference())
    return _INCLUDE.sub(_include, markdown)
