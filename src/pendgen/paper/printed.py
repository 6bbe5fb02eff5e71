"""The printed equations as data: ``printed.toml`` -> :class:`PrintedEquation` entries.

A ``printed.toml`` (format: ``docs/printed.md``) holds, per entry, the display block exactly
as the paper prints it, what it is compared with, and how an ambiguous block is read; and one
symbol map, paper symbol -> model symbol, with the reason. This module parses every block
through :mod:`pendgen.paper.latex` and applies the entry's reading, which lives in its data
(keys ``statement``, ``member``, ``row``, ``combine``, ``part``, ``where``, ``stack``), never
in code. The built-in paper's file is ``pendgen/data/printed.toml``
(:data:`BUILTIN`).

Bad input is one :class:`~pendgen.core.errors.InputError` per entry, naming the file, the id
and what to change; :func:`load` collects them (``Printed.errors``) so that the other entries
are still compared, and :func:`load_strict` raises the first.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path

import sympy as sp

from pendgen.core.errors import InputError
from pendgen.paper.entry import KINDS, PrintedEquation
from pendgen.paper.latex import (
    LatexError,
    Statement,
    SymbolTable,
    parse_expr,
    split_number,
    statements,
    symbol_key,
)
from pendgen.paper.symbols import CLAIM_SYMBOLS, SYMBOLS

__all__ = [
    "Printed",
    "BUILTIN",
    "load",
    "load_strict",
    "builtin",
    "ENTRY_KEYS",
    "SYMBOL_KEYS",
    "ASSUMPTIONS",
    "default_path",
]

#: The built-in paper's file, inside the package.
BUILTIN = "pendgen/data/printed.toml"

#: Every key an ``[[equation]]`` table may have (``docs/printed.md`` documents each).
ENTRY_KEYS = {
    "id", "section", "title", "kind", "latex", "derived", "quantity", "pivot", "refs",
    "sources", "paper_symbols", "note", "reading", "statement", "member", "row", "combine",
    "part", "where", "stack", "column", "given", "derived_times", "follows",
}  # fmt: skip
#: Every key a ``[[symbol]]`` table may have.
SYMBOL_KEYS = {"latex", "model", "reason", "entries", "applied", "assume"}
#: The assumptions ``assume`` may give a model symbol the map declares.
ASSUMPTIONS = ("positive", "nonnegative", "negative", "real", "nonzero", "integer")
_REQUIRED = ("id", "kind", "latex")
_OPS = {"=": sp.Eq, "<": sp.Lt, ">": sp.Gt, "<=": sp.Le, ">=": sp.Ge}


@dataclass
class Printed:
    """The entries of one ``printed.toml``.

    Attributes
    ----------
    path : str
        The file, as given (for messages).
    entries : dict
        ``id -> PrintedEquation``, in the file's order, the entries that could be read.
    errors : list of InputError
        One per entry that could not be read (the others are still in ``entries``).
    title : str
        The paper's title (``[paper] title``), if given.
    """

    path: str
    entries: dict[str, PrintedEquation] = field(default_factory=dict)
    errors: list[InputError] = field(default_factory=list)
    title: str = ""


def default_path() -> Path:
    """The built-in paper's ``printed.toml`` (package data)."""
    return Path(str(resources.files("pendgen.data").joinpath("printed.toml")))


def _read(path: str | Path | None) -> tuple[str, dict]:
    if path is None:
        text = default_path().read_text("utf-8")
        name = BUILTIN
    else:
        name = str(path)
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as exc:
            raise InputError(f"{name}: cannot read the printed equations: {exc}") from None
    try:
        return name, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{name}: not valid TOML: {exc}") from None


def _tables(name: str, data: dict) -> tuple[list[dict], list[dict]]:
    eqs, syms = data.get("equation", []), data.get("symbol", [])
    if not isinstance(eqs, list) or not eqs:
        raise InputError(f"{name}: no [[equation]] table")
    if not isinstance(syms, list):
        raise InputError(f"{name}: 'symbol' must be an array of [[symbol]] tables")
    for i, s in enumerate(syms):
        bad = set(s) - SYMBOL_KEYS
        missing = {"latex", "model"} - set(s)
        if bad or missing:
            what = f"unknown key(s) {sorted(bad)}" if bad else f"missing {sorted(missing)}"
            raise InputError(
                f"{name}: [[symbol]] number {i + 1} ({s.get('latex', '?')!r}): {what}; keys "
                f"are {', '.join(sorted(SYMBOL_KEYS))}"
            )
    return eqs, syms


def _table_for(name: str, eid: str, syms: list[dict]) -> SymbolTable:
    """The symbol map in force for entry ``eid``: the general entries, then its own."""
    table = SymbolTable()
    for scoped in (False, True):
        for s in syms:
            entries = s.get("entries")
            if bool(entries) != scoped or (scoped and eid not in entries):
                continue
            try:
                table.add(s["latex"], s["model"], applied=bool(s.get("applied", False)))
            except LatexError as exc:
                raise InputError(f"{name}: [[symbol]] {s['latex']!r}: {exc}") from None
    return table


def _member(name, e, st: Statement) -> str:
    which = e.get("member", "last")
    if which == "last":
        return st.members[-1]
    if which == "first":
        return st.members[0]
    if isinstance(which, int) and 1 <= which <= len(st.members):
        return st.members[which - 1]
    raise InputError(
        f'{name}: equation {e["id"]}: member = {which!r}; use "first", "last" or 1..'
        f"{len(st.members)}"
    )


def _statement(name, e, sts: list[Statement]) -> Statement:
    want = e.get("statement")
    if want is None:
        if len(sts) != 1:
            lhss = ", ".join(repr(s.lhs) for s in sts)
            raise InputError(
                f"{name}: equation {e['id']}: the block has {len(sts)} statements ({lhss}); "
                'add statement = "<its left-hand side>"'
            )
        return sts[0]
    for st in sts:
        if st.lhs.replace(" ", "") == str(want).replace(" ", ""):
            return st
    lhss = ", ".join(repr(s.lhs) for s in sts)
    raise InputError(
        f"{name}: equation {e['id']}: no statement with left-hand side {want!r}; the block "
        f"has {lhss}"
    )


def _declared(name: str, syms: list[dict], universe: dict) -> dict[str, sp.Symbol]:
    """The model symbols: ``universe`` and those the map declares with ``assume``."""
    out = dict(universe)
    for s in syms:
        if "assume" not in s:
            continue
        what = s["assume"]
        what = [what] if isinstance(what, str) else what
        where = f"{name}: [[symbol]] {s['latex']!r}"
        if not isinstance(what, list) or not all(a in ASSUMPTIONS for a in what):
            raise InputError(f"{where}: assume = {s['assume']!r}; use any of {ASSUMPTIONS}")
        if not str(s["model"]).isidentifier():
            raise InputError(f"{where}: assume needs model to be a name, not {s['model']!r}")
        sym = sp.Symbol(s["model"], **dict.fromkeys(what, True))
        if out.get(sym.name, sym) != sym:
            raise InputError(
                f"{where}: the model's {sym.name!r} has its own assumptions; drop assume"
            )
        out[sym.name] = sym
    return out


#: What a model expression of the map may call besides the model symbols.
_EXPR_NAMES = {"pi": sp.pi, "sqrt": sp.sqrt, "sin": sp.sin, "cos": sp.cos, "tan": sp.tan}
_NUMBERS = {"Integer": sp.Integer, "Float": sp.Float, "Rational": sp.Rational, "Symbol": sp.Symbol}
_EXPR_CHARS = re.compile(r"[\w\s.+\-*/()]+")
_NUMBER = re.compile(r"(?<![\w.])(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?(?![\w.])")


def _model_expression(text: str, symbols: dict):
    """``text`` (``"pi - alpha"``, ``"J_p + m*l**2"``) as an expression of model symbols.

    Only arithmetic of model symbols, numbers and :data:`_EXPR_NAMES` is read (every name is
    checked before SymPy sees the text, which it evaluates); None for anything else.
    """
    if text.isidentifier() or not _EXPR_CHARS.fullmatch(text):
        return None
    rest = _NUMBER.sub(" ", text)  # what is not a number: names and operators, no dots
    names = re.findall(r"[A-Za-z_]\w*", rest)
    if "." in rest or not all(n in symbols or n in _EXPR_NAMES for n in names):
        return None
    try:
        return sp.parse_expr(text, local_dict={**_EXPR_NAMES, **symbols}, global_dict=_NUMBERS)
    except (SyntaxError, TypeError, ValueError, NameError, sp.SympifyError):
        return None


class _Reader:
    """Parse one entry's members with its symbol table, in model symbols."""

    def __init__(self, name: str, e: dict, table: SymbolTable, symbols: dict | None = None):
        self.name, self.e, self.table = name, e, table
        self.claim = e.get("kind") == "claim"
        self.symbols = SYMBOLS if symbols is None else symbols

    def fail(self, what: str) -> InputError:
        return InputError(f"{self.name}: equation {self.e['id']}: {what}")

    def parse(self, latex: str, *, row_sums: bool = False):
        try:
            p = parse_expr(latex, self.table, row_sums=row_sums)
        except LatexError as exc:
            raise self.fail(
                f"the block does not parse ({exc}) in {latex[:60]!r}; fix the LaTeX or read "
                "another part of it (statement, member)"
            ) from None
        if p.unknown:
            sym = p.unknown[0]
            raise self.fail(
                f"unknown symbol {sym!r}; add it to the symbol map: [[symbol]] latex = "
                f'{sym!r} model = "<model symbol>" reason = "..." (entries = '
                f'["{self.e["id"]}"] if it is particular to this entry)'
            )
        return p.expr

    def symbol(self, name: str):
        """The model symbol ``name``, or the model expression a map entry gives."""
        if name in self.symbols:
            return self.symbols[name]
        val = _model_expression(name, self.symbols)
        if val is not None:
            return val
        raise self.fail(
            f"model symbol {name!r} does not exist (a [[symbol]] maps a paper symbol to it, "
            'or the entry\'s reading left it in); a [[symbol]] with assume = "real" (or '
            '"positive") declares it; known: ' + ", ".join(sorted(self.symbols))
        )

    def model(self, expr):
        """Plain symbols -> the model's symbols (with their assumptions)."""

        def one(v):
            rep = {}
            for s in sp.sympify(v).free_symbols:
                if self.claim and s.name in CLAIM_SYMBOLS:
                    rep[s] = CLAIM_SYMBOLS[s.name]
                else:
                    rep[s] = self.symbol(s.name)
            return v.xreplace(rep)

        if isinstance(expr, sp.MatrixBase):
            return expr.applyfunc(one)
        if isinstance(expr, tuple):
            return tuple(one(r) for r in expr)
        return one(expr)


def _value(reader: _Reader, e: dict, st: Statement):
    """The entry's printed value, by its reading (in the order the keys are documented)."""
    if e["kind"] == "equation":
        if st.ops != ("=",):
            raise reader.fail(f"an equation needs one '=' (the block has {list(st.ops)})")
        lhs, rhs = reader.parse(st.members[0]), reader.parse(st.members[1])
        return sp.Eq(lhs, rhs, evaluate=False)
    val = reader.parse(_member(reader.name, e, st), row_sums=e.get("combine") == "sum")
    val = _where(reader, e, val)
    if "stack" in e:
        rows = []
        for subs in e["stack"]:
            rows.append(val.xreplace({reader.parse(a): reader.parse(b) for a, b in subs.items()}))
        val = sp.Matrix(rows)
    val = _row(reader, e, _column(reader, e, val))
    part = e.get("part")
    if part is not None:
        if part not in ("numerator", "denominator"):
            raise reader.fail(f'part = {part!r}; use "numerator" or "denominator"')
        num, den = sp.fraction(val)
        val = num if part == "numerator" else den
    return val


def _where(reader: _Reader, e: dict, val):
    """Substitute the definitions of the ``where`` blocks (copied from the paper)."""
    for block in e.get("where", []):
        for d in statements(split_number(block)[0]):
            if d.ops != ("=",):
                raise reader.fail(f"a 'where' block must define one symbol: {block[:40]!r}")
            try:
                key = symbol_key(d.lhs)
            except LatexError as exc:
                raise reader.fail(f"'where': {exc}") from None
            target = reader.table.names.get(key)
            if target is None:
                raise reader.fail(f"'where' defines {d.lhs!r}, which the symbol map lacks")
            val = val.xreplace({sp.Symbol(target): reader.parse(d.members[1])})
    return val


def _row(reader: _Reader, e: dict, val):
    """``row`` (and ``combine``): one row of a matrix value, its cells summed or not."""
    combine = e.get("combine")
    if combine not in (None, "sum"):
        raise reader.fail(f'combine = {combine!r}; the only combination is "sum"')
    if "row" not in e:
        if combine is not None:
            raise reader.fail("combine needs row")
        return val
    if not isinstance(val, sp.MatrixBase) or not 1 <= e["row"] <= val.rows:
        raise reader.fail(f"row = {e['row']}: the value is not a matrix with that row")
    val = val[e["row"] - 1, :]  # with combine = "sum" the matrix was read as its row sums
    return val[0] if val.cols == 1 else val


def _column(reader: _Reader, e: dict, val):
    """``column``: one column of a matrix value (before ``row``)."""
    if "column" not in e:
        return val
    if not isinstance(val, sp.MatrixBase) or not 1 <= e["column"] <= val.cols:
        raise reader.fail(f"column = {e['column']}: the value is not a matrix with that column")
    val = val[:, e["column"] - 1]
    return val[0] if val.rows == 1 else val


def _given(reader: _Reader, e: dict) -> dict:
    """``given``: model symbol -> value (a number or an expression of model symbols)."""
    out = {}
    for k, v in (e.get("given") or {}).items():
        if k not in reader.symbols:
            raise reader.fail(f"given: {k!r} is not a model symbol")
        out[reader.symbols[k]] = reader.symbol(str(v)) if isinstance(v, str) else sp.sympify(v)
    return out


def _expression(reader: _Reader, v, key: str = "") -> sp.Expr:
    """A number or an expression of model symbols (``"1/2"``, ``"tau + d_phi1"``)."""
    if isinstance(v, bool) or not isinstance(v, (str, int, float)):
        raise reader.fail(f"{key}{v!r} is not a number or an expression of model symbols")
    if not isinstance(v, str):
        return sp.sympify(v)
    if key and v not in reader.symbols and _model_expression(v, reader.symbols) is None:
        raise reader.fail(f"{key}{v!r} is not a model symbol or an expression of them")
    return reader.symbol(v)


def _known(derived_names, name: str) -> str:
    """The derived names accepted, for the message about ``name`` (one line)."""
    text = getattr(derived_names, "text", None)  # DerivedNames; else a plain collection
    return text(name) if text else ", ".join(derived_names)


def _refs(reader: _Reader, e: dict, derived_names) -> tuple[dict, dict]:
    """``refs``: symbol -> entry id, or ``{ derived = NAME }`` (no printed closed form)."""
    refs, free = {}, {}
    for sym, rid in (e.get("refs") or {}).items():
        if sym not in reader.symbols:
            raise reader.fail(f"refs: {sym!r} is not a model symbol")
        key = reader.symbols[sym]
        if isinstance(rid, dict):
            name = rid.get("derived")
            if set(rid) != {"derived"} or not isinstance(name, str):
                raise reader.fail(f'refs: {sym} = {rid!r}; use {{ derived = "<a quantity>" }}')
            if derived_names is not None and name not in derived_names:
                raise reader.fail(
                    f"refs: {sym}: derived = {name!r} is not a derived quantity; use one of "
                    f"{_known(derived_names, name)}"
                )
            refs[key], free[key] = None, name
        elif isinstance(rid, str) and rid:
            refs[key] = rid
        else:
            raise reader.fail(
                f"refs: {sym} = {rid!r}; give the id of the entry that defines it, or "
                '{ derived = "<a derived quantity>" } where the paper gives no closed form'
            )
    return refs, free


def _follows(reader: _Reader, e: dict) -> dict:
    """``follows``: how the entry follows from its printed ``sources`` (read, not run)."""
    f = e.get("follows")
    if f is None:
        return {}
    from pendgen.paper.derived import FOLLOWS

    if not isinstance(f, dict) or f.get("how") not in FOLLOWS:
        raise reader.fail(f"follows = {f!r}; its how is one of {', '.join(FOLLOWS)}")
    how = f["how"]
    recipe = FOLLOWS[how]
    allowed = {"how", "given", *recipe.args}
    bad, missing = set(f) - allowed, set(recipe.args) - set(f)
    if bad or missing:
        what = f"unknown {', '.join(sorted(bad))}" if bad else ""
        what = what or f"missing {', '.join(sorted(missing))}"
        raise reader.fail(f"follows ({how}): {what}; it takes {', '.join(sorted(allowed))}")
    n = recipe.sources
    srcs = e.get("sources") or []
    if not srcs or (n is not None and len(srcs) != n):
        raise reader.fail(f"follows ({how}) needs {n or 'at least one'} sources, not {srcs!r}")
    out: dict = {"how": how}
    for key, kind in recipe.args.items():
        v = f[key]
        if kind.endswith("s"):
            if not isinstance(v, list) or not v:
                raise reader.fail(f"follows: {key} must be a list")
            out[key] = [_expression(reader, x, f"follows: {key}: ") for x in v]
        else:
            out[key] = _expression(reader, v, f"follows: {key}: ")
        for x in out[key] if kind.endswith("s") else [out[key]]:
            if kind.startswith("symbol") and not isinstance(x, sp.Symbol):
                raise reader.fail(f"follows: {key}: {x} is not a model symbol")
    if "given" in f:
        out["given"] = _given(reader, {"given": f["given"]})
    if "pick" in out and "inputs" in out and out["pick"] not in out["inputs"]:
        raise reader.fail(f"follows: pick = {out['pick']} is not among its inputs")
    return out


def _claim(reader: _Reader, sts: list[Statement]) -> tuple:
    rels = []
    for st in sts:
        if not st.ops:
            raise reader.fail(f"a claim's statement has no relation: {st.lhs[:40]!r}")
        vals = [reader.parse(m) for m in st.members]
        rels += [_OPS[op](a, b) for op, a, b in zip(st.ops, vals, vals[1:], strict=False)]
    return tuple(rels)


def _entry(name: str, e: dict, syms: list[dict], derived_names, symbols) -> PrintedEquation:
    eid = str(e.get("id", "?"))
    missing = [k for k in _REQUIRED if k not in e]
    if missing:
        raise InputError(f"{name}: equation {eid}: missing key(s) {', '.join(missing)}")
    bad = set(e) - ENTRY_KEYS
    if bad:
        raise InputError(
            f"{name}: equation {eid}: unknown key(s) {', '.join(sorted(bad))}; the keys are "
            f"{', '.join(sorted(ENTRY_KEYS))}"
        )
    if e["kind"] not in KINDS:
        raise InputError(f"{name}: equation {eid}: kind = {e['kind']!r}; use one of {KINDS}")
    derived = e.get("derived", eid)
    if derived_names is not None and derived not in derived_names:
        raise InputError(
            f"{name}: equation {eid}: derived = {derived!r} is not a derived quantity; use one "
            f"of {_known(derived_names, str(derived))}"
        )
    reader = _Reader(name, e, _table_for(name, eid, syms), symbols)
    try:
        sts = statements(split_number(e["latex"])[0])
    except LatexError as exc:
        raise reader.fail(f"the block does not parse ({exc}); fix its LaTeX") from None
    if e["kind"] == "claim":
        printed = reader.model(_claim(reader, sts))
    else:
        printed = _value(reader, e, _statement(name, e, sts))
        printed = (
            sp.Eq(reader.model(printed.lhs), reader.model(printed.rhs), evaluate=False)
            if isinstance(printed, sp.Equality)
            else reader.model(printed)
        )
    pivot = e.get("pivot")
    if pivot is not None and pivot not in reader.symbols:
        raise reader.fail(f"pivot = {pivot!r} is not a model symbol")
    if e["kind"] == "equation" and pivot is None:
        raise reader.fail('an equation needs pivot = "<the acceleration of its row>"')
    refs, free = _refs(reader, e, derived_names)
    return PrintedEquation(
        id=eid,
        section=str(e.get("section", "")),
        title=str(e.get("title", "")),
        kind=e["kind"],
        printed=printed,
        quantity=str(e.get("quantity", "")),
        pivot=reader.symbols[pivot] if pivot else None,
        refs=refs,
        sources=tuple(e.get("sources", ())),
        paper_symbols=str(e.get("paper_symbols", "")),
        note=str(e.get("note", "")),
        derived=derived,
        latex=e["latex"],
        reading=str(e.get("reading", "")),
        given=_given(reader, e),
        free=free,
        derived_times=(
            _expression(reader, e["derived_times"], "derived_times: ")
            if "derived_times" in e
            else None
        ),
        follows=_follows(reader, e),
    )


def load(
    path: str | Path | None = None, *, derived_names=None, symbols=None, models=None
) -> Printed:
    """Read a ``printed.toml``: every entry that can be read, and one error per other entry.

    Parameters
    ----------
    path : str or Path, optional
        The file; default the built-in paper's (:data:`BUILTIN`).
    derived_names : collection of str, optional
        The derived quantities an entry may name (``derived``); default the generic names of
        the built-in models (:mod:`pendgen.paper.generic`).
    symbols : dict, optional
        The model symbols the symbol map may point to, by name, with their assumptions;
        default :data:`pendgen.paper.symbols.SYMBOLS` (a project's:
        :func:`pendgen.paper.generic.model_symbols`). A ``[[symbol]]`` with ``assume``
        declares one more.
    models : sequence of str, optional
        A project's paper: compared with these models (of the active project), so the
        derived quantities default to their generic names and the symbols to theirs.

    Returns
    -------
    Printed
        The entries and the errors.

    Raises
    ------
    InputError
        When the file itself cannot be read (missing, not TOML, no entries, a bad symbol
        table); errors of single entries are collected instead.
    """
    if models is not None:
        from pendgen.paper.generic import DerivedNames, model_symbols

        if derived_names is None:
            derived_names = DerivedNames(list(models), concrete=True)
        if symbols is None:
            symbols = model_symbols(models)
    if derived_names is None:
        from pendgen.core.registry import MODELS
        from pendgen.paper.generic import DerivedNames

        derived_names = DerivedNames(list(MODELS))
    name, data = _read(path)
    eqs, syms = _tables(name, data)
    symbols = _declared(name, syms, SYMBOLS if symbols is None else symbols)
    out = Printed(name, title=str(data.get("paper", {}).get("title", "")))
    for e in eqs:
        try:
            entry = _entry(name, e, syms, derived_names, symbols)
        except InputError as exc:
            out.errors.append(exc)
            continue
        if entry.id in out.entries:
            out.errors.append(InputError(f"{name}: equation {entry.id}: the id is repeated"))
            continue
        out.entries[entry.id] = entry
    return out


def load_strict(path: str | Path | None = None, *, models=None) -> dict[str, PrintedEquation]:
    """The entries of ``path`` (default built-in); the first entry's error is raised.

    ``models``: a project's paper, as for :func:`load`.
    """
    p = load(path, models=models)
    if p.errors:
        raise p.errors[0]
    return p.entries


@cache
def builtin() -> dict[str, PrintedEquation]:
    """The built-in paper's entries (parsed once per process)."""
    return load_strict(None)
