"""The documentation runs: every ```python block of docs/ executes, every ```sh line that calls
pendgen exits 0 (or the block is marked ``<!-- not run: REASON -->``), and the CLI reference the
site generates covers every option of the parser."""

from __future__ import annotations

import argparse
import importlib.util
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if p.name != "erratum.md")  # erratum: generated
_BLOCK = re.compile(
    r"(?P<mark><!-- not run: (?P<why>[^>]*?) -->\n)?```(?P<lang>\w+)[^\n]*\n(?P<code>.*?)```",
    re.S,
)


def blocks(page: Path) -> list[tuple[str, str, str | None]]:
    """``(language, code, reason not run or None)`` of every fenced block of ``page``."""
    return [
        (m["lang"], m["code"], m["why"] if m["mark"] else None)
        for m in _BLOCK.finditer(page.read_text())
    ]


def _hook():
    spec = importlib.util.spec_from_file_location("pendgen_docs", DOCS / "hooks/pendgen_docs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_block_finder_sees_the_blocks():
    found = {lang for p in PAGES for lang, _, _ in blocks(p)}
    assert {"python", "sh"} <= found
    assert sum(lang == "python" for p in PAGES for lang, _, _ in blocks(p)) >= 6


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(DOCS)))
def test_code_blocks_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # blocks write files (mass.toml, run/, dsp/) here
    namespace: dict = {"__name__": "__docs__"}  # a page's python blocks share one namespace
    for lang, code, why in blocks(page):
        if why is not None:
            assert why.strip(), f"{page.name}: a block marked not run must say why"
            continue
        if lang == "python":
            exec(compile(code, f"{page.name}:python", "exec"), namespace)
        elif lang == "sh":
            for line in code.splitlines():
                line = line.split("  #")[0].strip()
                if not line:
                    continue
                assert line.startswith("pendgen "), (
                    f"{page.name}: `{line}` is not a pendgen call; mark the block "
                    "<!-- not run: REASON -->"
                )
                argv = [sys.executable, "-m", "pendgen", *shlex.split(line)[1:]]
                r = subprocess.run(argv, capture_output=True, text=True, timeout=300)
                assert r.returncode == 0, f"{page.name}: `{line}` -> {r.returncode}\n{r.stderr}"


def test_cli_reference_covers_every_option():
    from pendgen.cli.app import COMMANDS, build_parser

    ref = _hook().cli_reference()
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name in COMMANDS:
        assert f"## pendgen {name}" in ref
        for action in sub.choices[name]._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            for opt in action.option_strings:
                assert f"`{opt}`" in ref, (name, opt)


def test_public_api_parameters_are_documented():
    pytest.importorskip("griffe")
    _hook()._check_public_docs()  # raises naming the first undocumented parameter
