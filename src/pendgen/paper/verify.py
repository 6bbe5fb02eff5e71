"""The comparison behind ``pendgen verify``: the paper's printed equations against the derivation.

For every printed entry (the LaTeX of a ``printed.toml``, read by :mod:`pendgen.paper.printed`;
the built-in paper's by default) the derived counterpart it names comes from the engine
(:mod:`pendgen.paper.derived`), and the verdict from the comparison:

* **expressions** (``quantity = printed``): ``printed - derived`` must vanish. References
  inside the entry (``Delta``, ``H``, ``z_phi_dot``, ``a1`` ...) are replaced by their
  *derived* values, so each entry is judged on its own formula;
* **equations of motion** are equal up to a nonzero factor: both residuals
  ``LHS - RHS`` are divided by their coefficient of the row's own acceleration (the
  ``pivot``), and the quotients compared (symbolically: ``p * c_d - d * c_p = 0``);
* **claims** (inequalities) are checked by a certificate and a counterexample search
  (:mod:`pendgen.paper.claim_checks`).

The decision is symbolic first (:func:`pendgen.paper.compare.is_zero`: the numerator of the
difference, a polynomial in sines and cosines, reduced modulo ``sin^2 + cos^2 = 1``; logarithms
through their derivative), confirmed numerically at random states and parameters (all
inertias distinct), and the largest absolute error is reported. When the symbolic step cannot
decide, the numerical one does, and the note says so.

For a mismatch the differing terms are listed (monomials in the rates and inputs, with the
printed and the derived coefficient) and the correct form is given in the printed notation.
For an entry that the paper derives from other printed equations, the same engine operation
(solving the 2x2 system, solving for the input, ...) is applied to the *printed* sources,
which tells whether the error entered here or was inherited.

The verdicts are :class:`~pendgen.paper.verdict.Result` records; :mod:`pendgen.paper.render`
writes them as a table, JSON, Markdown or LaTeX (its :func:`render` and :func:`to_json`, and
the records, are re-exported here). The command line is :mod:`pendgen.cli.verify`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import sympy as sp

from pendgen.core.errors import InputError
from pendgen.paper import claim_checks as _claims
from pendgen.paper.compare import coefficients, generators, is_zero, max_error, tidy
from pendgen.paper.derived import ENGINE, Engine, from_printed
from pendgen.paper.entry import PrintedEquation
from pendgen.paper.printed import builtin

# the records and the renderers are re-exported: ``from pendgen.paper.verify import render,
# summary, verify`` is the public way in
from pendgen.paper.render import render, to_json
from pendgen.paper.symbols import CLAIM_SYMBOLS, SYMBOLS
from pendgen.paper.verdict import (
    CONTRADICTIONS,
    CONVENTIONS,
    STATUSES,
    Check,
    Result,
    Term,
    summary,
)
from pendgen.symbolic.sliding import SlidingDesign, sliding_of

__all__ = [
    "Term",
    "Check",
    "Result",
    "STATUSES",
    "CONVENTIONS",
    "CONTRADICTIONS",
    "compare",
    "verify",
    "summary",
    "to_json",
    "render",
]

_S = SYMBOLS


# -- resolving references ---------------------------------------------------------------------
def _value(entry: PrintedEquation):
    if entry.kind == "equation":
        return entry.printed.lhs - entry.printed.rhs
    return entry.printed


def _resolve(entry: PrintedEquation, mode: str, entries: dict, engine: Engine, _depth=0):
    """The entry's value with its references replaced: ``mode`` "derived" or "printed"."""
    if _depth > 8:
        raise RecursionError(f"reference cycle at {entry.id}")
    rep = _ref_values(entry, mode, entries, engine, _depth)
    val = _value(entry)
    return val.xreplace(rep) if rep else val


def _ref_values(entry, mode, entries, engine, _depth=0) -> dict:
    rep = {}
    for sym, rid in entry.refs.items():
        if rid is None:  # no printed closed form: the derived quantity on both sides,
            val = engine.counterpart(entry.free[sym])  # under the entry's own assumptions
            rep[sym] = _pick(sym, val.xreplace(entry.given) if entry.given else val)
        elif mode == "derived" or rid not in entries:
            rep[sym] = _pick(sym, _derived(_referenced(rid, entries), engine))
        else:
            rep[sym] = _pick(sym, _resolve(entries[rid], "printed", entries, engine, _depth + 1))
    return rep


def _referenced(rid: str, entries: dict) -> PrintedEquation:
    """The entry ``rid`` a reference names."""
    e = entries.get(rid)
    if e is None:
        raise InputError(f"a reference names entry {rid!r}, which is not in the printed file")
    return e


def _pick(sym: sp.Symbol, val):
    """A reference's value: a vector's entry numbered by the symbol's last digit."""
    return val[int(sym.name[-1]) - 1] if isinstance(val, sp.MatrixBase) else val


def _derived(entry: PrintedEquation, engine: Engine):
    """The derived counterpart of ``entry``, with its ``derived_times`` and its ``given``."""
    d = engine.counterpart(entry.derived or entry.id)
    if entry.derived_times is not None:
        d = d * entry.derived_times
    if entry.given:
        d = d.xreplace(entry.given)
        d = d.applyfunc(sp.expand) if isinstance(d, sp.MatrixBase) else sp.expand(d)
    return d


# -- comparing values -------------------------------------------------------------------------
def _tol(scale: float) -> float:
    return 1e-9 * (1.0 + scale)


def _elements(v):
    if isinstance(v, sp.MatrixBase):
        rows, cols = v.shape
        for i in range(rows):
            for j in range(cols):
                where = f"row {i + 1}" if cols == 1 else f"({i + 1},{j + 1})"
                yield where, v[i, j]
    else:
        yield "", v


def _compare(
    entry: PrintedEquation,
    pu,
    p,
    d,
    rep: dict,
    seed: str,
    *,
    terms: bool = True,
    symbolic: bool = True,
) -> Check:
    """Compare printed ``p`` (``pu`` before resolving ``rep``) with counterpart ``d``."""
    if isinstance(p, sp.MatrixBase) != isinstance(d, sp.MatrixBase) or (
        isinstance(p, sp.MatrixBase) and p.shape != d.shape
    ):
        return Check("mismatch", None, False, remark="shapes differ")
    pus = [e for _, e in _elements(pu)]
    ps, ds = list(_elements(p)), [e for _, e in _elements(d)]
    err_all, sym_all, out_terms, corrects, commons, remarks = 0.0, True, [], [], set(), []
    worst_scale = 0.0
    for (where, pe), pue, de in zip(ps, pus, ds, strict=True):
        pe, de = sp.sympify(pe), sp.sympify(de)
        if entry.kind == "equation":
            piv = entry.pivot
            cp, cd = sp.diff(pe, piv), sp.diff(de, piv)
            if cp == 0 or cd == 0 or cp.has(piv):
                err_all, sym_all = float("inf"), False
                remarks.append(f"the printed row is not linear in {piv} with a nonzero coefficient")
                continue
            err, scale = max_error(pe / cp, de / cd, seed=seed)
            sym = is_zero(sp.expand(pe * cd - de * cp)) if symbolic else None
            kappa = 1 if is_zero(cp - cd) else tidy(cp / cd)
            de_disp = sp.expand(de * kappa)
        else:
            err, scale = max_error(pe, de, seed=seed)
            sym = is_zero(pe - de) if symbolic else None
            de_disp = de
        worst_scale = max(worst_scale, scale)
        err_all = max(err_all, err)
        if sym is False:
            sym_all = False
        elif sym is None and sym_all is True:
            sym_all = None
        differs = (sym is False) or (sym is None and err > _tol(scale)) or not np.isfinite(err)
        if terms and differs:
            t, corr, common = _term_diff(entry, where, pue, pe, de_disp, rep, seed)
            out_terms += t
            corrects.append(corr)
            if common is not None:
                commons.add(common)
        else:
            corrects.append(pue)
    numeric_ok = np.isfinite(err_all) and err_all <= _tol(worst_scale)
    if sym_all is True and numeric_ok:
        status, how = "match", "symbolic (confirmed numerically)"
    elif sym_all is True:
        status, how = "not-comparable", "symbolically zero but numerically not: sampling hit "
        "a singularity"
    elif sym_all is False and not numeric_ok:
        status, how = "mismatch", "symbolic (confirmed numerically)"
    elif sym_all is False:
        status, how = "mismatch", "symbolically nonzero, numerically below tolerance"
    else:
        status = "match" if numeric_ok else "mismatch"
        how = "numerical only (the symbolic step did not decide)"
    correct = None
    if status == "mismatch" and terms and len(corrects) == len(ps):
        if isinstance(p, sp.MatrixBase):
            correct = sp.Matrix(p.shape[0], p.shape[1], corrects)
        else:
            correct = corrects[0]
    remark = "; ".join([how] + remarks)
    return Check(
        status,
        err_all,
        sym_all,
        out_terms,
        correct,
        next(iter(commons)) if len(commons) == 1 else None,
        remark,
    )


def _term_diff(entry, where, pu, p, d, rep, seed):
    """Monomials whose coefficients differ, and the correct form in the printed notation."""
    num_u, den_u = sp.fraction(sp.together(pu))
    if den_u.is_Number:
        num_u, den_u = pu, sp.Integer(1)
    if den_u != 1:
        D = den_u.xreplace(rep)
        pN, dN = num_u.xreplace(rep), d * D
        common = den_u
    else:
        pN, dN, common = p, d, None
    # one fraction each (sin, cos as generators): numerator polynomial over a small factor
    pN, dN = sp.cancel(sp.together(pN)), sp.cancel(sp.together(dN))
    gens = generators(pN, dN)
    cP, cD = coefficients(pN, gens), coefficients(dN, gens)
    terms, diffs = [], []
    for mono in sorted(set(cP) | set(cD), key=sp.default_sort_key):
        a, b = cP.get(mono, sp.Integer(0)), cD.get(mono, sp.Integer(0))
        same = is_zero(a - b)
        if same is None:
            err, scale = max_error(a, b, seed=seed + str(mono))
            same = err <= _tol(scale)
        if same:
            continue
        diff = tidy(a - b)
        diffs.append((mono, diff))
        terms.append(Term(where, mono, _shorten(tidy(a)), _shorten(tidy(b)), diff))
    refsyms = set(entry.refs)
    parts = sp.Add.make_args(num_u)
    keep = [t for t in parts if t.free_symbols & refsyms]
    plain = sp.Add(*[t for t in parts if not (t.free_symbols & refsyms)])
    plain = sp.expand(plain) - sp.Add(*[sp.expand(c * m) for m, c in diffs])
    cplain = coefficients(plain, gens)
    plain = sp.Add(*[tidy(c) * m for m, c in cplain.items() if c != 0])
    corr_num = sp.Add(*keep) + plain
    if den_u == 1:
        correct = corr_num
    elif den_u.free_symbols & refsyms:
        correct = sp.Mul(sp.Pow(den_u, -1), corr_num, evaluate=False)
    else:
        correct = corr_num / den_u
        if not refsyms:
            correct = tidy(correct)
    # the correct form must be the derived value: check it, else fall back to the derived
    ok = is_zero((correct.xreplace(rep) if rep else correct) - d)
    if ok is None:
        err, scale = max_error(correct.xreplace(rep) if rep else correct, d, seed=seed + "c")
        ok = err <= 1e-7 * (1 + scale)
    plain_d = tidy(d)
    if not ok or sp.count_ops(plain_d) < sp.count_ops(correct):
        correct = plain_d  # shorter written out than in the printed notation
    if entry.kind == "equation":
        correct = _as_equation(correct)
    return terms, correct, common


def _shorten(e, ops: int = 80):
    return e if sp.count_ops(e) <= ops else sp.Symbol("<long>")


def _as_equation(res) -> sp.Eq:
    """A residual as ``LHS = RHS`` with the input terms on the right."""
    inputs = {_S[n] for n in ("tau", "Fx", "Fy")}
    lhs, rhs = [], []
    for t in sp.Add.make_args(res):
        (rhs.append(-t) if t.free_symbols & inputs else lhs.append(t))
    return sp.Eq(sp.Add(*lhs), sp.Add(*rhs), evaluate=False)


# -- diagnostics --------------------------------------------------------------------------------
_DIAGNOSES = [
    ("n = 1 (no gear ratio)", {_S["n"]: 1}, "both"),
    (
        "the mass matrix inverted (Mt -> 1/Mt, ICzz -> 1/ICzz)",
        {_S["Mt"]: 1 / _S["Mt"], _S["ICzz"]: 1 / _S["ICzz"]},
        "printed",
    ),
    ("Ipxx and Ipyy swapped", {_S["Ipxx"]: _S["Ipyy"], _S["Ipyy"]: _S["Ipxx"]}, "printed"),
]


def _diagnose(entry, p, d, seed) -> list[str]:
    out = []
    syms = set()
    for _, e in list(_elements(p)) + list(_elements(d)):
        syms |= sp.sympify(e).free_symbols
    for label, subs, which in _DIAGNOSES:
        if not set(subs) & syms:
            continue
        p2 = p.xreplace(subs)
        d2 = d.xreplace(subs) if which == "both" else d
        chk = _compare(entry, p2, p2, d2, {}, seed + label, terms=False, symbolic=False)
        if chk.status == "match":
            out.append(f"matches when {label} (numerically)")
    return out


# -- claims -------------------------------------------------------------------------------------
def _to_claim_symbols(e):
    e = sp.sympify(e)
    rep = {s: CLAIM_SYMBOLS[s.name] for s in e.free_symbols if s.name in CLAIM_SYMBOLS}
    return e.xreplace(rep)


def _rel_goal(rel) -> _claims.Goal:
    if isinstance(rel, sp.Equality):
        return _claims.Goal(f"{rel.lhs} = {rel.rhs}", rel.lhs - rel.rhs, equality=True)
    if isinstance(rel, (sp.StrictLessThan, sp.LessThan)):
        return _claims.Goal(f"{rel.lhs} < {rel.rhs}", rel.rhs - rel.lhs)
    return _claims.Goal(f"{rel.lhs} > {rel.rhs}", rel.lhs - rel.rhs)


def _hurwitz_goals(sd: SlidingDesign) -> list[_claims.Goal]:
    G1 = _to_claim_symbols(sd.G1)
    den = sp.fraction(sp.cancel(G1))[1]
    s = sp.Symbol("s")
    coeffs = sp.Poly(sp.expand(den), s).all_coeffs()
    if coeffs[0].could_extract_minus_sign():
        coeffs = [-c for c in coeffs]
    col = _claims.routh_first_column(coeffs)
    return [
        _claims.Goal(
            f"Routh entry {i + 1} of the derived G1 denominator ({sp.expand(den)}): {c} > 0", c
        )
        for i, c in enumerate(col)
    ]


def _re_goal(sd: SlidingDesign) -> _claims.Goal:
    num = _to_claim_symbols(sd.re_G1_numerator.as_expr())
    return _claims.Goal(f"derived numerator of Re G1(j omega): {num} > 0 for all omega", num)


def _sta_goals() -> list[_claims.Goal]:
    """The Moreno-Osorio conditions: V = zeta^T P zeta, zeta = (|s|^(1/2) sgn s, v1).

    With the perturbation d = r |s|^(1/2) sgn(s), |r| <= delta, zeta' = A(r) zeta / |zeta_1| and V'
    = zeta^T (A(r)^T P + P A(r)) zeta / |zeta_1|; Q(r) is affine in r, so it is negative definite on
    [-delta, delta] iff it is at both ends.
    """
    lam, W, delta = CLAIM_SYMBOLS["lam"], CLAIM_SYMBOLS["W"], CLAIM_SYMBOLS["delta"]
    r = sp.Symbol("r", real=True)
    P = sp.Matrix([[4 * W + lam**2, -lam], [-lam, 2]])
    A = sp.Matrix([[-(lam - r) / 2, sp.Rational(1, 2)], [-W, 0]])
    Q = (A.T * P + P * A).applyfunc(sp.expand)
    goals = [
        _claims.Goal("P[1,1] > 0 (P = [[4W + lam^2, -lam], [-lam, 2]])", P[0, 0]),
        _claims.Goal("det P > 0", sp.expand(P.det())),
    ]
    for rv, name in ((delta, "+delta"), (-delta, "-delta")):
        Qr = (-Q).subs(r, rv)
        goals.append(_claims.Goal(f"-Q(r={name})[1,1] > 0", sp.expand(Qr[0, 0])))
        goals.append(_claims.Goal(f"det(-Q(r={name})) > 0", sp.expand(Qr.det())))
    return goals


def _sta_exact_bound() -> sp.Expr:
    """The W above which det(-Q(delta)) > 0 (it is affine in W).

    The exact requirement of the Lyapunov function, to compare with the printed (40).
    """
    W = CLAIM_SYMBOLS["W"]
    det = next(g.expr for g in _sta_goals() if g.label == "det(-Q(r=+delta)) > 0")
    c1, c0 = sp.diff(det, W), det.subs(W, 0)
    return sp.factor(-c0 / c1)


def _sources(entry: PrintedEquation, entries: dict) -> list[PrintedEquation]:
    missing = [s for s in entry.sources if s not in entries]
    if missing:
        raise InputError(
            f"claim {entry.id}: its sources {', '.join(missing)} are not in the printed file"
        )
    return [entries[s] for s in entry.sources]


def _check_of(entry: PrintedEquation) -> tuple[str | None, str]:
    """``(model, check)`` of a claim's ``derived`` (``rotary.claim.routh-hurwitz``)."""
    model, sep, check = entry.derived.rpartition(".claim.")
    return (model, check) if sep else (None, entry.derived.removeprefix("claim."))


def _claim_goals(entry: PrintedEquation, engine: Engine, entries: dict):  # noqa: ARG001
    """(goals, standing assumptions, reverse implications) of a claim, by its check's name."""
    K2, g1 = CLAIM_SYMBOLS["K2"], CLAIM_SYMBOLS["g1"]
    standing = [K2 - g1]
    model, check = _check_of(entry)
    if model is None:
        if check == "super-twisting":
            return _sta_goals(), [], []
        raise InputError(f"claim {entry.id}: no check named {entry.derived!r}")
    sd = sliding_of(model)
    if check == "routh-hurwitz":
        return _hurwitz_goals(sd), standing, []
    if check == "re-G1-positive":
        return [_re_goal(sd)], standing, []
    srcs = _sources(entry, entries)
    if check == "gain-choice":
        return [_rel_goal(r) for e in srcs for r in e.printed] + [_re_goal(sd)], standing, []
    if check == "strictly-positive-real":
        goals = _hurwitz_goals(sd) + [_re_goal(sd)]
        goals += [_rel_goal(r) for e in srcs for r in e.printed]
        hyps = tuple(r for e in srcs for r in e.printed)
        return goals, standing, [(hyps, [_rel_goal(r) for r in entry.printed])]
    raise InputError(f"claim {entry.id}: no check named {check!r}")


def _claim_text(entry: PrintedEquation) -> str:
    srcs = " and ".join(f"({s})" for s in entry.sources)
    return {
        "super-twisting": "with the Moreno-Osorio Lyapunov function V = zeta^T P zeta, "
        "P = [[4W + lam^2, -lam], [-lam, 2]], the derivative matrix is negative definite for "
        "every perturbation |r| <= delta",
        "routh-hurwitz": "the Routh array of the derived G1 denominator has a positive "
        "first column",
        "re-G1-positive": "the derived numerator of Re G1(j omega) is positive for all omega",
        "gain-choice": f"{srcs} holds and the derived numerator of Re G1(j omega) is positive",
        "strictly-positive-real": "G1 Hurwitz and Re G1(j omega) > 0 (SPR), and "
        f"({entry.id}) <=> {srcs}",
    }.get(_check_of(entry)[1], "its goals")


def _check_claim(entry: PrintedEquation, engine: Engine, entries: dict) -> Result:
    goals, standing, reverse = _claim_goals(entry, engine, entries)
    chk = _claims.check_claim(entry.id, tuple(entry.printed), goals, standing=standing)
    parts = [f"implies: {_claim_text(entry)}"]
    status = chk.status
    for hyps, rgoals in reverse:
        rchk = _claims.check_claim(entry.id + "-reverse", hyps, rgoals, standing=standing)
        parts.append(
            f"converse {'+'.join(f'({s})' for s in entry.sources)} => ({entry.id}): "
            f"{rchk.status}"
            + ("" if rchk.status != "mismatch" else f" (counterexample to {rchk.failed_goal})")
        )
        if rchk.status == "mismatch":
            status = "mismatch"
            if chk.counterexample is None:
                chk.counterexample, chk.failed_goal = rchk.counterexample, rchk.failed_goal
                chk.violation = rchk.violation
        elif rchk.status == "not-comparable" and status == "match":
            status = "not-comparable"
        chk.certified += [f"converse: {g}" for g in rchk.certified]
        chk.uncertified += [f"converse: {g}" for g in rchk.uncertified]
    if chk.samples == 0:
        parts.append("no point satisfies the hypotheses (vacuous)")
    elif status == "mismatch":
        parts.append(f"fails: '{chk.failed_goal}' at a point satisfying the hypotheses")
    elif not chk.uncertified:
        parts.append(
            f"proved (positivity certificate for every goal), no counterexample in "
            f"{chk.samples} samples"
        )
    else:
        parts.append(
            f"no counterexample in {chk.samples} samples; certificate for "
            f"{len(chk.certified)} of {len(chk.certified) + len(chk.uncertified)} goals"
        )
    if entry.derived == "claim.super-twisting" and status == "match":
        parts.append(
            f"for comparison, negative definiteness at r = +delta needs only "
            f"W > {_sta_exact_bound()} (for lam > 2 delta)"
        )
    note = "; ".join(parts)
    return Result(
        entry=entry,
        status=status,
        max_abs_error=float(chk.violation),
        derived_expr=None,
        claim=chk,
        goals=goals,
        note=note,
        short=_short(parts[-1] if status != "match" else parts[0]),
    )


# -- one entry ----------------------------------------------------------------------------------
def _short(text: str, width: int = 88) -> str:
    return text if len(text) <= width else text[: width - 3] + "..."


def compare(
    entry: PrintedEquation,
    *,
    entries: dict[str, PrintedEquation] | None = None,
    engine: Engine | None = None,
    consistency: bool = True,
    diagnose: bool = True,
    details: bool = True,
) -> Result:
    """The verdict on ``entry``: its printed form against the engine's counterpart.

    Parameters
    ----------
    entry : PrintedEquation
        The transcription (possibly modified, e.g. by a test).
    entries : dict, optional
        The printed entries references and sources are looked up in (default: all).
    engine : Engine, optional
        The derived side (default: the process-wide cache).
    consistency : bool
        Also compare with what the printed sources give.
    diagnose : bool
        For a mismatch, try simple repairs (n = 1, an inverted mass matrix, swapped
        inertias) and report those that make it match.
    details : bool
        Compute the differing terms and the correct form of a mismatch; ``False`` gives
        only the verdict (and implies no consistency and no diagnosis).

    Returns
    -------
    Result
        The verdict, the comparison and the note.
    """
    entries = builtin() if entries is None else entries
    engine = ENGINE if engine is None else engine
    if entry.kind == "claim":
        return _check_claim(entry, engine, entries)
    seed = entry.id
    rep = _ref_values(entry, "derived", entries, engine)
    pu = _value(entry)
    p = pu.xreplace(rep) if rep else pu
    d = _derived(entry, engine)
    if not details:
        consistency = diagnose = False
    chk = _compare(entry, pu, p, d, rep, seed, terms=details)
    notes = [f"decided {chk.remark}"]
    diagnostics = []
    if chk.status == "mismatch" and diagnose:
        diagnostics = _diagnose(entry, p, d, seed)
        notes += diagnostics
    if chk.status == "mismatch" and chk.terms:
        notes.append(f"{len(chk.terms)} differing term(s)")
    cc, against = None, ""
    if consistency and entry.sources:
        prep = _ref_values(entry, "printed", entries, engine)
        pp = pu.xreplace(prep) if prep else pu

        def printed(eid):
            return _resolve(entries[eid], "printed", entries, engine)

        try:
            fp = from_printed(entry, printed, entries)
        except InputError as exc:
            raise InputError(f"follows: {exc}") from None
        if fp is not None:
            cc = _compare(entry, pu, pp, fp, prep, seed + "printed")
            against = " + ".join(f"({s})" for s in entry.sources)
            word = "consistent" if cc.status == "match" else "inconsistent"
            notes.append(f"{word} with the printed {against}")
    if entry.note:
        notes.append(entry.note)
    res = Result(
        entry=entry,
        status=chk.status,
        max_abs_error=chk.max_abs_error,
        derived_expr=sp.Eq(d, 0, evaluate=False) if entry.kind == "equation" else d,
        check=chk,
        consistency=cc,
        consistency_against=against,
        diagnostics=diagnostics,
        note="; ".join(notes),
    )
    return replace(res, short=_short(_short_note(res)))


def _short_note(res: Result) -> str:
    bits = []
    if res.status == "mismatch":
        monos = sorted({str(t.monomial) for t in res.check.terms})
        if monos:
            bits.append("terms " + ", ".join(monos[:4]) + (" ..." if len(monos) > 4 else ""))
    bits += [d.replace(" (numerically)", "") for d in res.diagnostics]
    if res.consistency is not None:
        bits.append(
            ("consistent with " if res.consistency.status == "match" else "inconsistent with ")
            + res.consistency_against
        )
    if not bits:
        bits.append(res.entry.title)
    return "; ".join(bits)


def verify(
    ids: list[str] | None = None,
    entries: dict[str, PrintedEquation] | None = None,
    errors: list[InputError] | None = None,
) -> list[Result]:
    """Compare the printed entries ``ids`` with the derivation.

    Parameters
    ----------
    ids : list of str, optional
        The paper's equation numbers (``"12"``, ``"Delta"``, ``"23.u2"``); every entry, in
        the file's order, when ``None`` or empty. A repeated id is compared once.
    entries : dict, optional
        ``id -> PrintedEquation`` (:func:`pendgen.paper.printed.load`); default the built-in
        paper's.
    errors : list, optional
        When given, an entry that cannot be compared (its claim's sources or a reference
        missing from ``entries``) appends its :class:`InputError` here and is left out, so the
        other entries are still reported; otherwise the error is raised.

    Returns
    -------
    list of Result
        One verdict per id, in the order given.

    Raises
    ------
    InputError
        For an id that is not among the entries.
    """
    entries = builtin() if entries is None else entries
    ids = list(entries) if not ids else ids
    unknown = [i for i in ids if i not in entries]
    if unknown:
        raise InputError(
            f"unknown equation {', '.join(map(repr, unknown))}; known: {', '.join(entries)}"
        )
    out = []
    for i in dict.fromkeys(ids):
        try:
            out.append(compare(entries[i], entries=entries))
        except InputError as exc:
            if errors is None:
                raise
            errors.append(InputError(f"equation {i}: {exc}"))
    return out
