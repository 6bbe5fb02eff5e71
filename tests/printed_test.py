"""The printed equations as data (pendgen/data/printed.toml) and ``pendgen paper extract``.

* every entry of printed.toml parses (the transition check against the hand transcription,
  47 of 47 equal tree for tree, ran until that transcription was deleted; the committed
  erratum, which a test regenerates, holds the verdicts since);
* every ``latex`` is a display block of the paper, character for character (never retyped);
* one sign changed in one block of a copy turns that entry, and only it, into a mismatch
  under ``pendgen verify --printed COPY``;
* bad input (a block that does not parse, an unknown symbol, a derived quantity that does
  not exist) is one line each, exit 2, with the other entries still reported;
* ``pendgen paper extract`` finds every numbered display equation of Sections 2 and 3.
"""

from __future__ import annotations

import json
import re
import tomllib
from importlib import resources
from pathlib import Path

import pytest
import sympy as sp

from pendgen.cli import main
from pendgen.cli.paper import draft
from pendgen.paper import printed as P
from pendgen.paper.latex import display_blocks

pytest.importorskip("antlr4")

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT.parent / "shared" / "paper" / "paper.md"
TEXT = resources.files("pendgen").joinpath("data/printed.toml").read_text("utf-8")
needs_paper = pytest.mark.skipif(not PAPER.exists(), reason=f"{PAPER} is absent")


@pytest.fixture(scope="module")
def entries():
    return P.builtin()


def test_every_entry_parses(entries):
    assert not P.load().errors
    assert len(entries) == 47 and "Delta" in entries and "23.u2" in entries


def test_latex_is_copied_from_the_paper():
    data = tomllib.loads(TEXT)
    if not PAPER.exists():
        pytest.skip(f"{PAPER} is absent")
    blocks = {b.latex for b in display_blocks(PAPER.read_text(encoding="utf-8"))}
    for e in data["equation"]:
        assert e["latex"] in blocks, e["id"]
        for w in e.get("where", []):
            assert w in blocks, e["id"]


def test_every_key_is_documented():
    doc = (ROOT / "docs" / "printed.md").read_text(encoding="utf-8")
    for key in sorted(P.ENTRY_KEYS | P.SYMBOL_KEYS):
        assert f"`{key}`" in doc, key


# -- one sign changed ------------------------------------------------------------------------
def _flip_first_plus(latex: str) -> str:
    """The block with its first ' + ' turned into ' - '."""
    i = latex.index(" + ")
    return latex[:i] + " - " + latex[i + 3 :]


def _with_block(eid: str, new_latex: str) -> str:
    """printed.toml's text with entry ``eid``'s latex replaced (nothing else changes)."""
    data = tomllib.loads(TEXT)
    (entry,) = [e for e in data["equation"] if e["id"] == eid]
    old = "latex = '''" + entry["latex"] + "'''"
    assert TEXT.count(old) >= 1
    start = TEXT.index(f'id = "{eid}"\n')
    i = TEXT.index(old, start)
    return TEXT[:i] + "latex = '''" + new_latex + "'''" + TEXT[i + len(old) :]


@pytest.mark.parametrize("eid", ["11", "Delta", "58", "95", "17"])
def test_one_sign_changed_turns_exactly_that_entry_into_a_mismatch(eid, tmp_path, capsys):
    """Every other entry parses into the same tree as before, and a verdict depends only on
    its entry's own printed value (references are compared with their derived values), so
    only ``eid`` can change; verify shows that it does: match before, mismatch after."""
    data = tomllib.loads(TEXT)
    (entry,) = [e for e in data["equation"] if e["id"] == eid]
    copy = tmp_path / "printed.toml"
    copy.write_text(_with_block(eid, _flip_first_plus(entry["latex"])), encoding="utf-8")
    before, after = P.builtin(), P.load(copy)
    assert not after.errors
    changed = [
        i for i in before if sp.srepr(before[i].printed) != sp.srepr(after.entries[i].printed)
    ]
    assert changed == [eid]
    status = {}
    for path in (None, copy):
        args = ["verify", "--equation", eid, "--format", "json"]
        assert main(args + ([] if path is None else ["--printed", str(path)])) == 0
        doc = json.loads(capsys.readouterr().out)
        status[path] = doc["equations"][0]["status"]
    assert status == {None: "match", copy: "mismatch"}


# -- bad input -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("eid", "edit", "words"),
    [
        (
            "27",
            lambda t: t.replace(r"\ln \frac{1 + \tan(\beta/2)}", r"\ln \frac{1 + \tan(\beta/2}", 1),
            ["27", "does not parse", "fix"],
        ),
        (
            "30",
            lambda t: t.replace(r"\frac{g}{R_c}", r"\frac{g}{R_q}", 1),
            ["30", "unknown symbol", "R_{q}", "[[symbol]]"],
        ),
        (
            "58",
            lambda t: t.replace('"rotary.sliding.G0"', '"rotary.sliding.G7"', 1),
            ["58", "rotary.sliding.G7", "not a derived quantity", "rotary.sliding.G0"],
        ),
    ],
)
def test_bad_entry_is_one_line_and_the_others_are_reported(eid, edit, words, tmp_path, capsys):
    copy = tmp_path / "bad.toml"
    text = edit(TEXT)
    assert text != TEXT
    copy.write_text(text, encoding="utf-8")
    loaded = P.load(copy)
    assert [str(e).split(": equation ")[1].split(":")[0] for e in loaded.errors] == [eid]
    assert eid not in loaded.entries and len(loaded.entries) == len(P.load().entries) - 1
    code = main(["verify", "--printed", str(copy), "--equation", "11", "--format", "json"])
    out, err = capsys.readouterr()
    assert code == 2
    assert [e["id"] for e in json.loads(out)["equations"]] == ["11"]  # still reported
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(copy) in lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_unreadable_file_is_one_line(tmp_path, capsys):
    bad = tmp_path / "x.toml"
    bad.write_text("[[equation]\n", encoding="utf-8")
    assert main(["verify", "--printed", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not valid TOML" in err[0]


# -- pendgen paper extract -------------------------------------------------------------------
@needs_paper
def test_extract_finds_every_numbered_equation_of_sections_2_and_3():
    text = PAPER.read_text(encoding="utf-8")
    doc = tomllib.loads(draft(text, source="paper.md"))
    # what a reader sees: the numbers printed in Sections 2 and 3, by a plain regex
    body = text[text.index("## 2. ") : text.index("## 5. ")]
    body = body[: body.index("#### 4.")] if "#### 4." in body else body
    printed = set(re.findall(r"\\tag\{(\d+)\}", body)) | set(re.findall(r"\\quad \((\d+)\)", body))
    found = {e["id"]: e for e in doc["equation"]}
    assert printed and printed <= set(found)
    assert printed == {str(n) for n in range(1, 106)}
    for n in printed:
        assert found[n]["section"].split(".")[0] in ("2", "3"), n
        assert found[n]["latex"] in text  # copied, not retyped
    assert any(s["latex"] == "I_{p_{xx}}" and s["model"] == "" for s in doc["symbol"])


@needs_paper
def test_the_whole_paper_parses_but_for_what_no_rule_reads():
    """94 of the paper's 110 display blocks parse with the built-in symbol map (82 before the
    rules ``operators`` and argument lists); the rest need rules not written yet: partial
    derivatives, integrals, norms, a condition after a comma (``t \\geq t_0``)."""
    from pendgen.paper.latex import LatexError, SymbolTable, parse_expr, split_number, statements

    table = SymbolTable()
    for s in tomllib.loads(TEXT)["symbol"]:
        if not s.get("entries"):
            table.add(s["latex"], s["model"], applied=bool(s.get("applied", False)))
    blocks = display_blocks(PAPER.read_text(encoding="utf-8"))
    parsed = 0
    for b in blocks:
        try:
            for st in statements(split_number(b.latex)[0]):
                for m in st.members:
                    if m.strip():
                        parse_expr(m, table)
        except LatexError:
            continue
        parsed += 1
    assert len(blocks) == 110 and parsed >= 94


def test_extract_lists_only_unknown_symbols():
    text = "## 2. Model\n\n$$a = b c_1 \\tag{1}$$\n"
    doc = tomllib.loads(draft(text, symbols=[{"latex": "b", "model": "b"}]))
    assert [e["id"] for e in doc["equation"]] == ["1"]
    assert [s["latex"] for s in doc["symbol"]] == ["a", "c_{1}"]


def test_extract_cli(tmp_path, capsys):
    paper = tmp_path / "p.md"
    paper.write_text("# 3. X\n\n$$y = \\frac{1}{2} x, \\quad (7)$$\n", encoding="utf-8")
    assert main(["paper", "extract", str(paper)]) == 0
    doc = tomllib.loads(capsys.readouterr().out)
    assert doc["equation"][0]["id"] == "7" and doc["equation"][0]["section"] == "3"
    assert main(["paper", "extract", str(tmp_path / "missing.md")]) == 2
