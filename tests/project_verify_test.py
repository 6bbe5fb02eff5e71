"""``pendgen verify --project DIR``: a user's derivation against their paper's printed equations.

* the Furuta example (``examples/furuta/printed.toml``: Cazzolato and Prime's simplified
  equations of motion and upright linearization, retyped) verifies end to end: both equations
  of motion match, the linearization differs in exactly the entries the paper's pendulum
  state convention flips;
* one sign changed in one block of a copy turns exactly that entry into a mismatch;
* bad input is one line, exit 2, naming the file, the id and what to change;
* the generic derived names, the symbol map's assumptions and model expressions, and the
  project's ``printed`` key behave as documented.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import sympy as sp

from pendgen.cli import main
from pendgen.core.errors import InputError
from pendgen.core.project import load_project, using
from pendgen.paper import generic
from pendgen.paper import printed as P
from pendgen.symbolic.sliding import sliding_of

pytest.importorskip("antlr4")

ROOT = Path(__file__).resolve().parents[1]
FURUTA = ROOT / "examples" / "furuta"
TEXT = (FURUTA / "printed.toml").read_text(encoding="utf-8")
#: The verdicts documented in docs/projects.md (the worked example).
EXPECTED = {"eom.arm": "match", "eom.pendulum": "match", "A": "mismatch", "B": "mismatch"}


def _verify(capsys, project, *extra) -> tuple[int, dict, str]:
    code = main(["verify", "--project", str(project), "--format", "json", *extra])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if out.strip() else {}), err


def _copy(tmp_path: Path, text: str | None = None) -> Path:
    """The Furuta project without its generated code (verify does not need it)."""
    dst = tmp_path / "furuta"
    dst.mkdir(parents=True)
    for name in ("pendgen.toml", "derivations", "data"):
        src = FURUTA / name
        (shutil.copytree if src.is_dir() else shutil.copy)(src, dst / name)
    (dst / "printed.toml").write_text(TEXT if text is None else text, encoding="utf-8")
    return dst


def test_the_furuta_example_verifies_end_to_end(capsys):
    code, doc, _ = _verify(capsys, FURUTA)
    assert code == 0
    status = {e["id"]: e["status"] for e in doc["equations"]}
    assert status == EXPECTED
    assert doc["conventions"] == []  # the built-in paper's are not this paper's
    by_id = {e["id"]: e for e in doc["equations"]}
    # the linearization differs only where the paper's pendulum deviation theta_2 - pi = -alpha
    # flips a sign: A's (3,2) (alpha -> theta_ddot), B's row 4 (tau -> alpha_ddot)
    assert "(3,2):" in by_id["A"]["difference"] and "(4,2)" not in by_id["A"]["difference"]
    assert "row 4:" in by_id["B"]["difference"] and "row 3" not in by_id["B"]["difference"]


def _flip_first_plus(latex: str) -> str:
    i = latex.index(" + ")
    return latex[:i] + " - " + latex[i + 3 :]


@pytest.mark.parametrize("eid", ["eom.arm", "eom.pendulum"])
def test_one_sign_changed_turns_exactly_that_entry_into_a_mismatch(eid, tmp_path, capsys):
    start = TEXT.index(f'id = "{eid}"\n')
    i = TEXT.index("latex = '''", start) + len("latex = '''")
    j = TEXT.index("'''", i)
    proj = _copy(tmp_path, TEXT[:i] + _flip_first_plus(TEXT[i:j]) + TEXT[j:])
    with using(load_project(proj)):
        before = P.load(FURUTA / "printed.toml", models=["furuta", "furuta-plant"])
        after = P.load(proj / "printed.toml", models=["furuta", "furuta-plant"])
    assert not before.errors and not after.errors
    changed = [
        k
        for k in before.entries
        if sp.srepr(before.entries[k].printed) != sp.srepr(after.entries[k].printed)
    ]
    assert changed == [eid]
    code, doc, _ = _verify(capsys, proj)
    assert code == 0
    status = {e["id"]: e["status"] for e in doc["equations"]}
    assert status == {**EXPECTED, eid: "mismatch"}


@pytest.mark.parametrize(
    ("old", "new", "ids", "words"),
    [
        # an unknown symbol: the map entry to add
        ("m_2 L_1 l_2 \\cos \\theta_2 - m_2", "m_2 L_9 l_2 \\cos \\theta_2 - m_2",
         ["eom.arm"], ["unknown symbol", "L_{9}", "[[symbol]]"]),
        # a derived quantity that does not exist: the names that do
        ('derived = "furuta.eom.theta"', 'derived = "furuta.eom.beta"',
         ["eom.arm"], ["furuta.eom.beta", "not a derived quantity", "furuta.eom.theta",
          "furuta.eom.alpha", "furuta.mass_matrix.<q>.<q>", "q: theta, alpha"]),
        # the rate of a symbol mapped to an expression is not guessed: one line per entry
        ('latex = "\\\\dot{\\\\theta}_2"', 'latex = "\\\\dot{\\\\theta}_9"',
         ["eom.arm", "eom.pendulum"], ["unknown symbol", "theta}_{2}", "[[symbol]]"]),
    ],
)  # fmt: skip
def test_bad_project_entry_is_one_line_exit_2(old, new, ids, words, tmp_path, capsys):
    assert TEXT.count(old) == 1
    proj = _copy(tmp_path, TEXT.replace(old, new))
    code, doc, err = _verify(capsys, proj, "--equation", "A")
    assert code == 2
    assert [e["id"] for e in doc["equations"]] == ["A"]  # the others are still reported
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("pendgen: error:")]
    assert len(lines) == len(ids), err
    for eid, line in zip(ids, lines, strict=True):
        assert f"{proj / 'printed.toml'}: equation {eid}: " in line, line
        for w in words:
            assert w in line, (w, line)


def test_a_project_without_printed_equations_is_one_line(tmp_path, capsys):
    proj = _copy(tmp_path)
    (proj / "printed.toml").unlink()
    code, _, err = _verify(capsys, proj)
    assert code == 2
    (line,) = err.strip().splitlines()
    assert "declares no printed" in line and 'printed = "printed.toml"' in line


def test_the_printed_key_names_the_file(tmp_path):
    proj = _copy(tmp_path)
    (proj / "printed.toml").rename(proj / "paper.toml")
    decl = proj / "pendgen.toml"
    text = decl.read_text(encoding="utf-8")
    decl.write_text(text.replace("[project]\n", '[project]\nprinted = "paper.toml"\n', 1))
    assert load_project(proj).printed == (proj / "paper.toml").resolve()
    decl.write_text(text.replace("[project]\n", '[project]\nprinted = "nope.toml"\n', 1))
    with pytest.raises(InputError, match=r"\[project\] printed = 'nope.toml': no such file"):
        load_project(proj)
    decl.write_text(text)
    assert load_project(proj).printed is None  # neither declared nor beside pendgen.toml


def test_generic_names_are_the_models_own():
    with using(load_project(FURUTA)):
        m, l, r = (sp.Symbol(n, positive=True) for n in "m l r".split())
        alpha = sp.Symbol("alpha", real=True)
        assert generic.counterpart("furuta.mass_matrix.theta.alpha") == l * m * r * sp.cos(alpha)
        assert generic.counterpart("furuta.input_matrix.theta.tau") == 1
        assert generic.counterpart("furuta.input_matrix.alpha.tau") == 0
        A = generic.counterpart("furuta.linearization.A")
        assert A.shape == (4, 4)
        assert generic.counterpart("furuta.linearization.A.alpha_dot.alpha") == A[3, 1]
        names = generic.DerivedNames(["furuta"])
        assert "furuta.eom.alpha" in names and "furuta.eom.beta" not in names
        assert "furuta.mass_matrix.theta.tau" not in names  # tau is no coordinate
        assert "rotary.eom.beta" not in names  # another model
        with pytest.raises(KeyError):
            generic.counterpart("furuta.eom.beta")
        listed = generic.names_of("furuta")
        assert "furuta.mass_matrix.theta.alpha" in listed and len(listed) == len(set(listed))
        for name in listed:  # every listed name is accepted and resolves
            assert name in names
            if ".claim." in name:  # a claim is checked on the model's sliding design
                assert name.split(".claim.")[1] in generic.CLAIMS
                with pytest.raises(KeyError, match="is a claim"):
                    generic.counterpart(name)
            else:
                generic.counterpart(name)
        assert "furuta.inverse_dynamics" not in names  # one input, two coordinates
        assert sliding_of("furuta").rf is not None


_ONE = """
[[equation]]
id = "x"
kind = "expression"
latex = '''E = K_s \\hat{J}_0'''
derived = "furuta.determinant"

[[symbol]]
latex = "\\\\hat{J}_0"
model = "J_arm + m*r**2"

[[symbol]]
latex = "K_s"
model = "K_s"
"""


def test_assume_declares_a_model_symbol_with_its_assumptions(tmp_path):
    proj = load_project(FURUTA)

    def load(path):
        with using(proj):
            return P.load(path, models=["furuta"])

    with using(proj):
        symbols = generic.model_symbols(["furuta"])
    f = tmp_path / "p.toml"
    f.write_text(_ONE, encoding="utf-8")
    (err,) = load(f).errors
    assert "model symbol 'K_s' does not exist" in str(err) and "assume" in str(err)
    f.write_text(_ONE + 'assume = "positive"\n', encoding="utf-8")
    loaded = load(f)
    assert not loaded.errors
    expr = loaded.entries["x"].printed
    (K,) = [s for s in expr.free_symbols if s.name == "K_s"]
    assert K.is_positive
    J_arm, m, r = (symbols[n] for n in ("J_arm", "m", "r"))
    assert sp.expand(expr - K * (J_arm + m * r**2)) == 0
    # the model's own symbols keep the derivation's assumptions
    f.write_text(_ONE.replace('model = "K_s"', 'model = "J_a"') + 'assume = "positive"\n')
    with pytest.raises(InputError, match="has its own assumptions"):
        load(f)


@pytest.mark.parametrize("text", ["exit()", "m.__class__", "beta + 1", "__import__('os')"])
def test_a_model_expression_is_arithmetic_of_model_symbols_only(text, tmp_path):
    """Anything else is an unknown model symbol, never evaluated."""
    f = tmp_path / "p.toml"
    f.write_text(_ONE.replace('model = "J_arm + m*r**2"', f"model = {text!r}"), encoding="utf-8")
    with using(load_project(FURUTA)):
        (err,) = P.load(f, models=["furuta"]).errors
    assert "does not exist" in str(err)


# -- entries that follow from others, and references without a printed closed form ----------
def _printed_entry(eid: str, lhs_of: str, expr: sp.Expr, extra: str) -> str:
    """A ``[[equation]]`` printing ``expr`` in symbols of its own, and their map to the model's."""
    syms = sorted(expr.free_symbols, key=str)
    names = {s: f"S_{{{i}}}" for i, s in enumerate(syms, start=1)}
    latex = f"S_{{0}} = {sp.latex(expr, symbol_names=names)}"
    out = [
        f"\n[[equation]]\nid = \"{eid}\"\nkind = \"expression\"\nlatex = '''{latex}'''\n{extra}\n"
    ]
    for s, name in [(lhs_of, "S_{0}"), *names.items()]:
        out.append(f'\n[[symbol]]\nlatex = "{name}"\nmodel = "{s}"\nentries = ["{eid}"]\n')
    return "".join(out)


def _furuta(name: str) -> sp.Expr:
    """The Furuta example's derived ``name`` for a slender rod (``J_a = 0``, as its paper)."""
    with using(load_project(FURUTA)):
        val = generic.counterpart(name)
    return val.subs({s: 0 for s in val.free_symbols if s.name == "J_a"})


def test_an_entry_that_follows_from_the_printed_equations_of_motion(tmp_path, capsys):
    # the arm's and the pendulum's accelerations, printed as the derivation solves them; the
    # paper would say "solving (eom.arm), (eom.pendulum) gives ...": `follows` does the same
    # with the printed equations, which tells a slip made here from one inherited
    acc = _furuta("furuta.acceleration.alpha")
    extra = (
        'derived = "furuta.acceleration.alpha"\ngiven = { J_a = 0 }\n'
        'sources = ["eom.arm", "eom.pendulum"]\n'
        'follows = { how = "accelerations", pick = "alpha_ddot" }'
    )
    text = TEXT + _printed_entry("acc.alpha", "alpha_ddot", acc, extra)
    code, doc, err = _verify(capsys, _copy(tmp_path / "a", text), "--equation", "acc.alpha")
    assert code == 0, err
    (e,) = doc["equations"]
    assert e["status"] == "match"
    assert "consistent with the printed (eom.arm) + (eom.pendulum)" in e["note"]
    # a slip in a source: the entry still matches the derivation, but no longer follows
    start = text.index('id = "eom.pendulum"\n')
    i = text.index("latex = '''", start) + len("latex = '''")
    j = text.index("'''", i)
    slipped = text[:i] + _flip_first_plus(text[i:j]) + text[j:]
    code, doc, err = _verify(capsys, _copy(tmp_path / "b", slipped), "--equation", "acc.alpha")
    assert code == 0, err
    (e,) = doc["equations"]
    assert e["status"] == "match"
    assert "inconsistent with the printed (eom.arm) + (eom.pendulum)" in e["note"]


def test_a_reference_to_a_derived_quantity_the_paper_does_not_print(tmp_path, capsys):
    # theta'' printed over the determinant, which the paper names but does not print: the
    # reference is the derivation's own det M, for the verdict and for the printed check alike
    acc = _furuta("furuta.acceleration.theta")
    det = _furuta("furuta.determinant")
    num = sp.factor(sp.cancel(acc * det))
    delta = sp.Symbol("Delta")
    for wrong, status in ((1, "match"), (-1, "mismatch")):
        extra = (
            'derived = "furuta.acceleration.theta"\ngiven = { J_a = 0 }\n'
            'refs = { Delta = { derived = "furuta.determinant" } }'
        )
        entry = _printed_entry("acc.theta", "theta_ddot", wrong * num / delta, extra)
        # Delta is a reference: a symbol of the paper's own, not of the model
        entry = entry.replace('model = "Delta"\n', 'model = "Delta"\nassume = "real"\n')
        proj = _copy(tmp_path / status, TEXT + entry)
        code, doc, err = _verify(capsys, proj, "--equation", "acc.theta")
        assert code == 0, err
        assert [e["status"] for e in doc["equations"]] == [status]


@pytest.mark.parametrize(
    ("follows", "words"),
    [
        ('{ how = "magic" }', ["follows", "accelerations", "determinant"]),
        ('{ how = "accelerations" }', ["follows (accelerations)", "missing pick"]),
        ('{ how = "accelerations", pick = "zeta_ddot" }', ["pick", "zeta_ddot"]),
        ('{ how = "same" }', ["follows (same) needs 1 sources"]),
    ],
)
def test_a_bad_follows_is_one_line_exit_2(follows, words, tmp_path, capsys):
    acc = _furuta("furuta.acceleration.alpha")
    extra = (
        'derived = "furuta.acceleration.alpha"\ngiven = { J_a = 0 }\n'
        f'sources = ["eom.arm", "eom.pendulum"]\nfollows = {follows}'
    )
    proj = _copy(tmp_path, TEXT + _printed_entry("acc.alpha", "alpha_ddot", acc, extra))
    code, doc, err = _verify(capsys, proj)
    assert code == 2
    assert {e["id"] for e in doc["equations"]} == set(EXPECTED)  # the others are reported
    (line,) = [ln for ln in err.strip().splitlines() if ln.startswith("pendgen: error:")]
    assert f"{proj / 'printed.toml'}: equation acc.alpha: " in line, line
    for w in words:
        assert w in line, (w, line)
