"""``pendgen verify``: the paper's printed equations against the derivation, as an erratum.

For every transcribed entry (:mod:`pendgen.paper.equations`) the derived counterpart comes
from the engine (:mod:`pendgen.paper.derived`), and the verdict from the comparison:

* **expressions** (``quantity = printed``): ``printed - derived`` must vanish. References
  inside the entry (``Delta``, ``H``, ``z_phi_dot``, ``a1`` ...) are replaced by their
  *derived* values, so each entry is judged on its own formula;
* **equations of motion** are equal up to a nonzero factor: both residuals
  ``LHS - RHS`` are divided by their coefficient of the row's own acceleration (the
  ``pivot``), and the quotients compared (symbolically: ``p * c_d - d * c_p = 0``);
* **claims** (inequalities) are checked by a certificate and a counterexample search
  (:mod:`pendgen.paper.claims`).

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
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, field, replace

import numpy as np
import sympy as sp

from pendgen.core.errors import InputError
from pendgen.paper import claims as _claims
from pendgen.paper.compare import coefficients, generators, is_zero, max_error, tidy
from pendgen.paper.derived import ENGINE, Engine, from_printed
from pendgen.paper.equations import CLAIM_SYMBOLS, EQUATIONS, LATEX_NAMES, SYMBOLS, PrintedEquation

__all__ = [
    "Term",
    "Check",
    "Result",
    "CONVENTIONS",
    "CONTRADICTIONS",
    "compare",
    "verify",
    "to_json",
    "render",
    "configure",
    "run",
]

_S = SYMBOLS
STATUSES = ("match", "mismatch", "not-comparable")

#: Conventions under which the comparison holds (from the derivations' docstrings).
CONVENTIONS: list[str] = [
    "Rotary (derivations/rotary.py): phi is the robot's yaw about Z_W, counter-clockwise seen "
    "from above positive; the pivot sits at Rc on the body axis x'; beta is the rod's angle "
    "from the upward vertical, positive when the rod leans the way the pivot moves for "
    "positive phi (the pendulum frame is the body frame turned by -beta about x'). This is "
    "the sign under which (11)'s +m l Rc cos(beta) phi'' holds.",
    "Rotary inertias: Ipxx about x' (the swing axis), Ipyy about y', Ipzz along the rod, the "
    "rod's central principal inertias; Iczz is the robot's own yaw inertia (I_czz of (12) and "
    "the I_Czz of (24), (25), Delta, (31), (41), which must be the same quantity: the "
    "pendulum's inertia is already in the other terms).",
    "Spherical (derivations/spherical.py): the rod frame is the world frame turned by alpha "
    "about Y_W, then by -beta about the once-turned X axis; the rod's direction is "
    "(sin(alpha) cos(beta), sin(beta), cos(alpha) cos(beta)): alpha > 0 leans towards +X, "
    "beta > 0 towards +Y. Ipyy is the alpha-swing inertia (y_p), Ipxx the beta-swing inertia "
    "(x_p), Ipzz along the rod. M is the robot without the pendulum; Fx, Fy world-frame forces.",
    "Cart-poles (derivations/cartpole.py): axis X is q = [x, alpha] with swing inertia Ipyy "
    "((85), (86)); axis Y is q = [y, beta] with Ipxx ((87), (88)).",
    "Omni robot (derivations/omni.py): wheel i pushes along d_1 = X_M, d_2 = (-1/2, sqrt(3)/2), "
    "d_3 = (-1/2, -sqrt(3)/2) (body frame), the columns of (1)'s force matrix; rolling without "
    "slip along d_i gives (2); the motor drives its wheel through a gear n: "
    "f_i = n Kt/(Rw Ra) u_i - n^2 Kt^2/(Rw Ra) omega_i (5). The body is one rigid body of "
    "mass Mt and yaw inertia ICzz (the robot with what it carries): I_y of (1), I_czz of (6), "
    "I_Czz of (21)-(23).",
    "Disturbances are matched: d_phi1 enters with the torque (tau -> tau + d_phi1 in (24), "
    "(25)), d_x1 with the force (Fx -> Fx + d_x1 in (89), (90)).",
    "A symbol that names another printed quantity (Delta, H, v_s, z_dot, a1, a2, b1, b2, the "
    "wheel speeds omega_i) is replaced by its derived value when an entry is compared with "
    "the derivation, and by its printed value when an entry is compared with its printed "
    "sources; the coefficients of (6) are read off the derived Jacobians as A_w = diag(a1, "
    "a1, a2), B_w[1,1] = 2 b1 cos(phi), B_w[3,1] = b2.",
    "Equations of motion are compared as residuals LHS - RHS divided by their coefficient of "
    "the row's own acceleration: two rows match when they are the same equation up to a "
    "nonzero factor; nothing else (adding other rows) is allowed.",
    "Numerical confirmation: 32 random points per entry, parameters uniform in [0.5, 2] "
    "(drawn independently, so all inertias are distinct and a swapped inertia shows), angles "
    "in [-1.2, 1.2] rad (the upper half plane, away from beta = +-pi/2), rates, inputs and "
    "gains in [-2, 2]; tolerance 1e-9 relative.",
    "The section 3.2 gains k_x, a_x, b_x are the engine's generic k, a, b; lambda of (38)-(40) "
    "is written lam.",
]

#: Places where the paper's words contradict its equations (or each other).
CONTRADICTIONS: list[str] = [
    "Section 2.3 says alpha is the displacement 'around the X_M-axis' and beta 'around the "
    "Y_M-axis', but (15)-(18) couple alpha with x, put Ipyy with alpha'' and Ipxx with "
    "beta'': alpha is a rotation about Y and beta about X. The comparison follows the "
    "equations.",
    "I_czz (Sections 2.1, 2.2: the robot's inertia) and I_Czz (Section 2.4: the robot *with* "
    "the pendulum) are used interchangeably: (12) has I_czz where (24), (25), Delta and (31) "
    "have I_Czz, and (41) uses both in one formula.",
    "(1) uses I_y, never defined, for the robot's yaw inertia, and multiplies the force map by "
    "the mass matrix where Newton's law needs its inverse.",
    "(4) f = tau_m / R_w has no gear ratio, but (5), 'combining (3) and (4)', carries n and "
    "n^2; (6)'s a1, a2, b1, b2 then drop n again.",
    "(23) is printed as a 3x3 matrix equal to the vector u_c; it only makes sense read as row "
    "sums, and its rows 2 and 3 are printed identical.",
    "(34) prints s_dot = k(z_dot + a z_dot) + beta_dot + b beta_dot where the derivative of "
    "(33) is k(z'' + a z_dot) + beta'' + b beta_dot (its second line is right).",
]


# -- results ------------------------------------------------------------------------------------
@dataclass
class Term:
    """One monomial whose coefficient differs between two expressions."""

    where: str
    monomial: sp.Expr
    printed: sp.Expr
    derived: sp.Expr
    difference: sp.Expr


@dataclass
class Check:
    """The outcome of comparing a printed value with a counterpart."""

    status: str
    max_abs_error: float | None
    symbolic: bool | None = None
    terms: list[Term] = field(default_factory=list)
    correct: object = None
    common: object = None
    remark: str = ""


@dataclass
class Result:
    """The verdict on one entry, with everything the report shows."""

    entry: PrintedEquation
    status: str
    max_abs_error: float | None
    derived_expr: object
    check: Check | None = None
    consistency: Check | None = None
    consistency_against: str = ""
    diagnostics: list[str] = field(default_factory=list)
    claim: _claims.ClaimCheck | None = None
    goals: list = field(default_factory=list)
    note: str = ""
    short: str = ""

    @property
    def id(self) -> str:
        return self.entry.id

    def difference_text(self) -> str:
        """The differing terms as one line of text (empty on a match)."""
        if self.claim is not None:
            c = self.claim
            if c.counterexample is None:
                return ""
            vals = ", ".join(f"{k}={v:.4g}" for k, v in c.counterexample.items())
            return f"counterexample to '{c.failed_goal}': {vals}"
        if self.check is None or self.status == "match":
            return ""
        return _terms_text(self.check)

    def to_json(self) -> dict:
        """The contract's JSON object for this entry."""
        err = self.max_abs_error
        if err is not None and not np.isfinite(err):
            err = None
        return {
            "id": self.entry.id,
            "section": self.entry.section,
            "status": self.status,
            "max_abs_error": err,
            "printed": _printed_str(self.entry),
            "derived": self.derived_text(),
            "difference": self.difference_text(),
            "note": self.note,
        }

    def derived_text(self) -> str:
        if self.claim is not None:
            return "; ".join(f"{g.label}" for g in self.goals)
        if self.check is not None and self.check.correct is not None:
            return _str(self.check.correct)
        return _str(self.derived_expr)


def _str(e) -> str:
    if isinstance(e, sp.MatrixBase):
        return str(e.tolist())
    return str(e)


def _printed_str(entry: PrintedEquation) -> str:
    if entry.kind == "claim":
        return " and ".join(str(r) for r in entry.printed)
    return _str(entry.printed)


def _terms_text(check: Check, limit: int = 12) -> str:
    parts = []
    for t in check.terms[:limit]:
        where = f"{t.where}: " if t.where else ""
        parts.append(f"{where}[{t.monomial}] printed {t.printed}, derived {t.derived}")
    if len(check.terms) > limit:
        parts.append(f"... {len(check.terms) - limit} more")
    if check.common is not None and parts:
        parts.insert(0, f"(numerators over {check.common})")
    return "; ".join(parts)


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
        if mode == "derived" or rid is None or rid not in entries:
            rep[sym] = engine.ref(sym, rid)
        else:
            val = _resolve(entries[rid], "printed", entries, engine, _depth + 1)
            rep[sym] = val[int(sym.name[-1]) - 1] if isinstance(val, sp.MatrixBase) else val
    return rep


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


def _compare(entry: PrintedEquation, pu, p, d, rep: dict, seed: str, terms: bool = True,
             symbolic: bool = True) -> Check:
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
                remarks.append(f"the printed row is not linear in {piv} with a nonzero "
                               "coefficient")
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
    return Check(status, err_all, sym_all, out_terms, correct,
                 next(iter(commons)) if len(commons) == 1 else None, remark)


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
    ("the mass matrix inverted (Mt -> 1/Mt, ICzz -> 1/ICzz)",
     {_S["Mt"]: 1 / _S["Mt"], _S["ICzz"]: 1 / _S["ICzz"]}, "printed"),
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


def _hurwitz_goals(engine: Engine) -> list[_claims.Goal]:
    G1 = _to_claim_symbols(engine.rot_design.G1)
    den = sp.fraction(sp.cancel(G1))[1]
    s = sp.Symbol("s")
    coeffs = sp.Poly(sp.expand(den), s).all_coeffs()
    if coeffs[0].could_extract_minus_sign():
        coeffs = [-c for c in coeffs]
    col = _claims.routh_first_column(coeffs)
    return [_claims.Goal(f"Routh entry {i + 1} of the derived G1 denominator "
                         f"({sp.expand(den)}): {c} > 0", c)
            for i, c in enumerate(col)]


def _re_goal(engine: Engine) -> _claims.Goal:
    num = _to_claim_symbols(engine.rot_design.re_G1_numerator.as_expr())
    return _claims.Goal(f"derived numerator of Re G1(j omega): {num} > 0 for all omega", num)


def _sta_goals() -> list[_claims.Goal]:
    """Moreno-Osorio: V = zeta^T P zeta, zeta = (|s|^(1/2) sgn s, v1); with the perturbation
    d = r |s|^(1/2) sgn(s), |r| <= delta, zeta' = A(r) zeta / |zeta_1| and
    V' = zeta^T (A(r)^T P + P A(r)) zeta / |zeta_1|; Q(r) is affine in r, so it is negative
    definite on [-delta, delta] iff it is at both ends."""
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
    """The W above which det(-Q(delta)) > 0 (it is affine in W): the exact requirement of the
    Lyapunov function, to compare with the printed (40)."""
    W = CLAIM_SYMBOLS["W"]
    det = next(g.expr for g in _sta_goals() if g.label == "det(-Q(r=+delta)) > 0")
    c1, c0 = sp.diff(det, W), det.subs(W, 0)
    return sp.factor(-c0 / c1)


def _claim_goals(eid: str, engine: Engine, entries: dict) -> tuple[list, list, list]:
    """(goals, standing assumptions, reverse implications) of claim ``eid``."""
    K2, g1 = CLAIM_SYMBOLS["K2"], CLAIM_SYMBOLS["g1"]
    standing = [K2 - g1]
    if eid == "40":
        return _sta_goals(), [], []
    if eid == "60":
        return _hurwitz_goals(engine), standing, []
    if eid == "64":
        return [_re_goal(engine)], standing, []
    if eid == "65":
        return [_rel_goal(r) for r in entries["64"].printed] + [_re_goal(engine)], standing, []
    if eid == "66":
        goals = _hurwitz_goals(engine) + [_re_goal(engine)]
        goals += [_rel_goal(r) for src in ("60", "65") for r in entries[src].printed]
        reverse = [(tuple(entries["60"].printed) + tuple(entries["65"].printed),
                    [_rel_goal(r) for r in entries["66"].printed])]
        return goals, standing, reverse
    raise KeyError(f"no check for claim {eid!r}")


_CLAIM_TEXT = {
    "40": "with the Moreno-Osorio Lyapunov function V = zeta^T P zeta, "
          "P = [[4W + lam^2, -lam], [-lam, 2]], the derivative matrix is negative definite for "
          "every perturbation |r| <= delta",
    "60": "the Routh array of the derived G1 denominator has a positive first column",
    "64": "the derived numerator of Re G1(j omega) is positive for all omega",
    "65": "(64) holds and the derived numerator of Re G1(j omega) is positive",
    "66": "G1 Hurwitz and Re G1(j omega) > 0 (SPR), and (66) <=> (60) and (65)",
}


def _check_claim(entry: PrintedEquation, engine: Engine, entries: dict) -> Result:
    goals, standing, reverse = _claim_goals(entry.id, engine, entries)
    chk = _claims.check_claim(entry.id, tuple(entry.printed), goals, standing)
    parts = [f"implies: {_CLAIM_TEXT.get(entry.id, 'its goals')}"]
    status = chk.status
    for hyps, rgoals in reverse:
        rchk = _claims.check_claim(entry.id + "-reverse", hyps, rgoals, standing)
        parts.append(f"converse (60)+(65) => (66): {rchk.status}"
                     + ("" if rchk.status != "mismatch"
                        else f" (counterexample to {rchk.failed_goal})"))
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
        parts.append(f"proved (positivity certificate for every goal), no counterexample in "
                     f"{chk.samples} samples")
    else:
        parts.append(f"no counterexample in {chk.samples} samples; certificate for "
                     f"{len(chk.certified)} of {len(chk.certified) + len(chk.uncertified)} goals")
    if entry.id == "40" and status == "match":
        parts.append(f"for comparison, negative definiteness at r = +delta needs only "
                     f"W > {_sta_exact_bound()} (for lam > 2 delta)")
    note = "; ".join(parts)
    return Result(entry=entry, status=status, max_abs_error=float(chk.violation),
                  derived_expr=None, claim=chk, goals=goals, note=note,
                  short=_short(status, parts[-1] if status != "match" else parts[0]))


# -- one entry ----------------------------------------------------------------------------------
def _short(status, text, width: int = 88) -> str:
    return text if len(text) <= width else text[: width - 3] + "..."


def compare(entry: PrintedEquation, entries: dict | None = None, engine: Engine | None = None,
            consistency: bool = True, diagnose: bool = True, details: bool = True) -> Result:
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
    """
    entries = EQUATIONS if entries is None else entries
    engine = ENGINE if engine is None else engine
    if entry.kind == "claim":
        return _check_claim(entry, engine, entries)
    seed = entry.id
    rep = _ref_values(entry, "derived", entries, engine)
    pu = _value(entry)
    p = pu.xreplace(rep) if rep else pu
    d = engine.counterpart(entry.id)
    if not details:
        consistency = diagnose = False
    chk = _compare(entry, pu, p, d, rep, seed, terms=details)
    res = Result(entry=entry, status=chk.status, max_abs_error=chk.max_abs_error,
                 derived_expr=sp.Eq(d, 0, evaluate=False) if entry.kind == "equation" else d,
                 check=chk)
    notes = [f"decided {chk.remark}"]
    if chk.status == "mismatch" and diagnose:
        res.diagnostics = _diagnose(entry, p, d, seed)
        notes += res.diagnostics
    if chk.status == "mismatch" and chk.terms:
        notes.append(f"{len(chk.terms)} differing term(s)")
    if consistency and entry.sources:
        prep = _ref_values(entry, "printed", entries, engine)
        pp = pu.xreplace(prep) if prep else pu

        def printed(eid):
            return _resolve(entries[eid], "printed", entries, engine)

        fp = from_printed(entry.id, printed)
        if fp is not None:
            cc = _compare(entry, pu, pp, fp, prep, seed + "printed")
            res.consistency = cc
            res.consistency_against = " + ".join(f"({s})" for s in entry.sources)
            word = "consistent" if cc.status == "match" else "inconsistent"
            notes.append(f"{word} with the printed {res.consistency_against}")
    if entry.note:
        notes.append(entry.note)
    res.note = "; ".join(notes)
    res.short = _short(chk.status, _short_note(res))
    return res


def _short_note(res: Result) -> str:
    bits = []
    if res.status == "mismatch":
        monos = sorted({str(t.monomial) for t in res.check.terms})
        if monos:
            bits.append("terms " + ", ".join(monos[:4]) + (" ..." if len(monos) > 4 else ""))
    bits += [d.replace(" (numerically)", "") for d in res.diagnostics]
    if res.consistency is not None:
        bits.append(("consistent with " if res.consistency.status == "match"
                     else "inconsistent with ") + res.consistency_against)
    if not bits:
        bits.append(res.entry.title)
    return "; ".join(bits)


def verify(ids: list[str] | None = None) -> list[Result]:
    """Compare the entries ``ids`` (all when ``None``).

    Raises
    ------
    InputError
        For an id that is not transcribed.
    """
    ids = list(EQUATIONS) if not ids else ids
    unknown = [i for i in ids if i not in EQUATIONS]
    if unknown:
        raise InputError(
            f"unknown equation {', '.join(map(repr, unknown))}; known: {', '.join(EQUATIONS)}"
        )
    return [compare(EQUATIONS[i]) for i in dict.fromkeys(ids)]


# -- output -------------------------------------------------------------------------------------
def summary(results: list[Result]) -> dict[str, int]:
    """Counts per status."""
    out = {s: 0 for s in STATUSES}
    for r in results:
        out[r.status] += 1
    return out


def all_conventions() -> list[str]:
    """The conventions, then the contradictions (prefixed), one line each."""
    return CONVENTIONS + [f"Paper contradicts itself: {c}" for c in CONTRADICTIONS]


def to_json(results: list[Result]) -> dict:
    """The contract's JSON document."""
    return {
        "equations": [r.to_json() for r in results],
        "conventions": all_conventions(),
        "summary": summary(results),
    }


def _fmt_err(e) -> str:
    if e is None:
        return "-"
    if not np.isfinite(e):
        return "inf"
    return f"{e:.1e}"


def _table(results: list[Result]) -> str:
    rows = [("id", "sec", "status", "max err", "note")]
    for r in results:
        rows.append((r.id, r.entry.section, r.status, _fmt_err(r.max_abs_error), r.short))
    w = [max(len(row[i]) for row in rows) for i in range(4)]
    lines = []
    for k, row in enumerate(rows):
        lines.append("  ".join(c.ljust(w[i]) for i, c in enumerate(row[:4])) + "  " + row[4])
        if k == 0:
            lines.append("  ".join("-" * x for x in w) + "  " + "-" * 4)
    s = summary(results)
    lines.append("")
    lines.append(f"{s['match']} match, {s['mismatch']} mismatch, "
                 f"{s['not-comparable']} not-comparable")
    return "\n".join(lines) + "\n"


def _tex(e) -> str:
    if isinstance(e, tuple):
        return r",\quad ".join(_tex(x) for x in e)
    return sp.latex(e, symbol_names=LATEX_NAMES)


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|")


def _markdown(results: list[Result]) -> str:
    s = summary(results)
    out = [
        "# Erratum: printed equations against the derivation",
        "",
        "<!-- generated by `pendgen verify --format markdown` (scripts/erratum.py); "
        "do not edit by hand -->",
        "",
        "Paper: *Balance Control of a Configurable Inverted Pendulum on an "
        "Omni-Directional Wheeled Mobile Robot*, Sections 2 and 3.",
        "",
        f"**{s['match']}** entries match, **{s['mismatch']}** do not, "
        f"**{s['not-comparable']}** could not be compared. Every verdict comes from "
        "comparing a transcription of the printed equation with the equation derived by "
        "pendgen's engine (symbolically, confirmed at random states and parameters).",
        "",
        "## Conventions",
        "",
    ]
    out += [f"- {c}" for c in CONVENTIONS]
    out += ["", "## Where the paper contradicts itself", ""]
    out += [f"- {c}" for c in CONTRADICTIONS]
    out += ["", "## All entries", "",
            "| id | section | what | status | max abs error | note |",
            "| --- | --- | --- | --- | --- | --- |"]
    for r in results:
        out.append(f"| ({r.id}) | {r.entry.section} | {_md_escape(r.entry.title)} | "
                   f"{r.status} | {_fmt_err(r.max_abs_error)} | {_md_escape(r.short)} |")
    out += ["", "## Corrections", ""]
    for r in results:
        if r.status != "mismatch" or r.claim is not None:
            continue
        out += _md_entry(r)
    out += ["## Claims", ""]
    for r in results:
        if r.claim is None:
            continue
        out += [f"### ({r.id}) {r.entry.title}: {r.status}", "",
                f"$${_tex(tuple(r.entry.printed))}$$", "", _md_escape(r.note), ""]
        if r.claim.counterexample:
            out += [f"Counterexample: {r.difference_text()}", ""]
    out += ["## Entries that match", ""]
    for r in results:
        if r.status == "match" and r.claim is None:
            out.append(f"- ({r.id}) {r.entry.title}: {_md_escape(r.note)}")
    out.append("")
    return "\n".join(out)


def _md_entry(r: Result) -> list[str]:
    e = r.entry
    q = f"{e.quantity} = " if e.kind == "expression" and e.quantity else ""
    out = [f"### ({e.id}) {e.title} (Section {e.section})", "",
           "Printed:", "", f"$${q}{_tex(e.printed)}$$", ""]
    if r.check.correct is not None:
        out += ["Correct:", "", f"$${q}{_tex(r.check.correct)}$$", ""]
    if r.check.terms:
        common = r.check.common
        head = ("Differing terms" + (f" (numerators over ${_tex(common)}$)" if common is not None
                                     else "") + ":")
        out += [head, "", "| where | term | printed coefficient | correct coefficient | "
                "printed - correct |", "| --- | --- | --- | --- | --- |"]
        for t in r.check.terms:
            out.append(f"| {t.where or '-'} | ${_tex(t.monomial)}$ | ${_tex(t.printed)}$ | "
                       f"${_tex(t.derived)}$ | ${_tex(t.difference)}$ |")
        out.append("")
    if r.diagnostics:
        out += ["Diagnosis: " + "; ".join(r.diagnostics) + ".", ""]
    if r.consistency is not None:
        word = "consistent" if r.consistency.status == "match" else "**inconsistent**"
        line = f"Against its printed sources {r.consistency_against}: {word}"
        if r.consistency.status != "match" and r.consistency.terms:
            monos = ", ".join(sorted({f"${_tex(t.monomial)}$" for t in r.consistency.terms}))
            line += f" (differs in {monos}): the error entered here"
        elif r.consistency.status == "match":
            line += ": the error is inherited from them"
        out += [line + ".", ""]
    if e.note:
        out += [f"Reading: {_md_escape(e.note)}", ""]
    out += [f"Largest absolute error at random points: {_fmt_err(r.max_abs_error)}.", ""]
    return out


def _latex(results: list[Result]) -> str:
    s = summary(results)
    out = [
        "% generated by `pendgen verify --format latex`",
        r"\section*{Erratum}",
        f"{s['match']} printed entries agree with the derivation, {s['mismatch']} do not"
        f" and {s['not-comparable']} could not be compared.",
        r"\subsection*{Conventions}",
        r"\begin{itemize}",
    ]
    out += [rf"\item {_latex_text(c)}" for c in CONVENTIONS]
    out += [r"\end{itemize}", r"\subsection*{Contradictions in the text}", r"\begin{itemize}"]
    out += [rf"\item {_latex_text(c)}" for c in CONTRADICTIONS]
    out += [r"\end{itemize}", r"\subsection*{All entries}", r"\begin{tabular}{llll}",
            r"\hline", r"equation & section & status & max.\ abs.\ error \\", r"\hline"]
    for r in results:
        out.append(f"({r.id}) & {r.entry.section} & {r.status} & "
                   f"{_fmt_err(r.max_abs_error)} \\\\")
    out += [r"\hline", r"\end{tabular}", r"\subsection*{Corrections}"]
    for r in results:
        if r.status != "mismatch" or r.claim is not None:
            continue
        e = r.entry
        q = f"{e.quantity} = " if e.kind == "expression" and e.quantity else ""
        out += [rf"\paragraph{{({e.id}) {_latex_text(e.title)}.}} Printed:",
                r"\begin{equation*}", f"{q}{_tex(e.printed)}", r"\end{equation*}"]
        if r.check.correct is not None:
            out += ["Correct:", r"\begin{equation*}", f"{q}{_tex(r.check.correct)}",
                    r"\end{equation*}"]
        if r.check.terms:
            out += ["Differing terms (printed $\\to$ correct coefficient):", r"\begin{itemize}"]
            for t in r.check.terms:
                where = f"{t.where}: " if t.where else ""
                out.append(rf"\item {where}${_tex(t.monomial)}$: ${_tex(t.printed)}$ $\to$ "
                           rf"${_tex(t.derived)}$ (difference ${_tex(t.difference)}$)")
            out.append(r"\end{itemize}")
        extra = list(r.diagnostics)
        if r.consistency is not None:
            extra.append(("consistent" if r.consistency.status == "match" else "inconsistent")
                         + f" with the printed {r.consistency_against}")
        if extra:
            out.append(_latex_text("; ".join(extra) + "."))
    out += [r"\subsection*{Claims}", r"\begin{itemize}"]
    for r in results:
        if r.claim is not None:
            out.append(rf"\item ({r.id}) ${_tex(tuple(r.entry.printed))}$: {r.status}. "
                       + _latex_text(r.note))
    out += [r"\end{itemize}", ""]
    return "\n".join(out)


def _latex_text(t: str) -> str:
    for a, b in (("\\", r"\textbackslash{}"), ("_", r"\_"), ("^", r"\^{}"), ("&", r"\&"),
                 ("%", r"\%"), ("#", r"\#"), ("<=", r"$\le$"), (">=", r"$\ge$")):
        t = t.replace(a, b)
    return t


def render(results: list[Result], fmt: str = "table") -> str:
    """The results as ``table``, ``json``, ``markdown`` or ``latex`` text."""
    if fmt == "json":
        return json.dumps(to_json(results), indent=2) + "\n"
    if fmt == "markdown":
        return _markdown(results)
    if fmt == "latex":
        return _latex(results)
    return _table(results)


# -- CLI ----------------------------------------------------------------------------------------
def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``pendgen verify``."""
    parser.add_argument("--equation", action="extend", nargs="+", metavar="ID", default=None,
                        help="only these entries (the paper's numbers: 12, 24, Delta, 23.u2 "
                        "...); repeatable")
    parser.add_argument("--format", choices=["table", "json", "markdown", "latex"],
                        default="table", help="output format (default: table)")
    parser.add_argument("--strict", action="store_true",
                        help="exit 1 when any entry is a mismatch")


def run(args: argparse.Namespace) -> int:
    """Run ``pendgen verify``; 1 with ``--strict`` and a mismatch, else 0."""
    t0 = time.perf_counter()
    results = verify(args.equation)
    sys.stdout.write(render(results, args.format))
    if args.format == "table":
        sys.stderr.write(f"pendgen verify: {len(results)} entries in "
                         f"{time.perf_counter() - t0:.1f} s\n")
    if args.strict and any(r.status == "mismatch" for r in results):
        return 1
    return 0


def _replace(entry: PrintedEquation, **kw) -> PrintedEquation:
    """``dataclasses.replace`` for entries (used by the tests' mutations)."""
    return replace(entry, **kw)
