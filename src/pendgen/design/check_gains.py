"""``pendgen check-gains``: the paper's stability conditions for given parameters and gains.

Usage::

    pendgen check-gains --system S [--params FILE] [--gains FILE] [--format table|json]
                        [--delta D] [--disturbance A] [--disturbance-frequency W]
                        [--uncertainty REL] [--samples N]

What is checked (library functions in :mod:`pendgen.design.stability`):

* the sector ``[g1, K2]`` of ``psi = H tan(q_u)`` over the gains' ``[design]`` box, per design
  model (``rotary``; ``cartpole`` and ``cartpole-y`` for the spherical system), ``K2`` a
  rigorous upper bound and ``g1`` from the derived design;
* for the ``stsmc`` and ``smc`` sliding parameters ``k, a, b``: (60), (64) (required), (66)
  (reported), strict positive realness of ``G1`` (59) decided exactly, with a feasible
  ``(k, a, b)`` when something fails;
* (40) for the ``stsmc`` gains ``lambda, W`` with ``delta`` from the gain file (or ``--delta``),
  the smallest ``W``; with ``--disturbance`` / ``--uncertainty`` also an estimate of the
  disturbance and the Levant condition ``|d'| <= C`` (which, unlike (37), a non-vanishing
  disturbance can meet);
* the eigenvalues of every controller's loop linearized at upright.

Exit codes: 0 all required conditions hold; 1 one fails (each failure named on stdout and
summarised on stderr); 2 bad input.

JSON output (``--format json``), one object:

``system``, ``params_source``, ``gains_source`` : str
``verdict`` : ``"pass"`` or ``"fail"``
``failures`` : list of str, one line per failed required condition (``"<controller>/<model>:
(<id>) <text>"``)
``sector`` : object, design model -> ``{"g1", "K2", "K2_sampled", "inf_bound", "inf_sampled",
"angle_max", "rate_bounds", "even_in_angle", "multiaffine", "monotone", "vertices",
"argument", "conditions"}``; ``conditions`` lists ``{"id", "text", "holds", "lhs", "rhs",
"required"}`` (here ``57.lower``: ``psi/q_u >= g1`` on the box)
``sliding`` : object, controller (``stsmc``, ``smc``) -> design model -> ``{"k", "a", "b",
"conditions": [...], "spr": {"spr", "denominator_hurwitz", "routh_first_column",
"re_positive", "re_numerator_in_w2", "bad_frequencies", "min_re_G1", "w_at_min"},
"feasible": {"k", "a", "b", "rule"}}``
``feasible_all`` : null or ``{"k", "a", "b", "rule", "K2", "g1", "models"}``: one ``(k, a, b)``
from :func:`~pendgen.design.stability.feasible_sliding_parameters` for the largest ``K2``, verified
((60), (64), SPR) on every design model of the system
``supertwisting`` : ``{"lambda", "W", "delta", "delta_source", "lambda_min", "W_min", "holds",
"conditions"}``
``disturbance`` : null, or ``{"per_model": {model: {"d_max", "d_on_surface", "C",
"C_on_surface", "gain_ratio", "assumptions"}}, "C", "levant": {"C", "lambda_min", "holds",
"conditions", "recommended": {"lambda", "W"}}}``
``linear`` : list of ``{"controller", "model", "eigenvalues", "decisive", "predicted",
"max_real", "stable", "what", "gain"}``, complex numbers as ``[re, im]``
``notes`` : list of str

Non-finite numbers are written as the strings ``"inf"`` / ``"nan"``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping

from pendgen.core.errors import InputError
from pendgen.core.gains import load_gains
from pendgen.core.params import load_params
from pendgen.design.stability import (
    DESIGN_MODELS,
    Condition,
    feasible_sliding_parameters,
    levant_condition,
    linear_check,
    sector_for,
    sliding_conditions,
    spr_check,
    supertwisting_condition,
)

__all__ = ["configure", "run", "check"]

_SLIDING_CONTROLLERS = ("stsmc", "smc")


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``check-gains`` options to ``parser``."""
    parser.add_argument("--system", required=True, help="rotary or spherical")
    parser.add_argument("--params", default=None, metavar="FILE",
                        help="parameter TOML file (default: the packaged parameters)")
    parser.add_argument("--gains", default=None, metavar="FILE",
                        help="gain TOML file (default: the packaged gains)")
    parser.add_argument("--format", default="table", choices=("table", "json"),
                        help="output format (default: table)")
    parser.add_argument("--delta", type=float, default=None,
                        help="disturbance bound delta of (37) (default: the gain file's)")
    parser.add_argument("--disturbance", type=float, default=None, metavar="A",
                        help="estimate the disturbance for an input disturbance of amplitude A "
                             "(N m rotary, N spherical) and check the Levant condition")
    parser.add_argument("--disturbance-frequency", type=float, default=1.0, metavar="W",
                        help="angular frequency bound of that disturbance, rad/s (default 1)")
    parser.add_argument("--uncertainty", type=float, default=None, metavar="REL",
                        help="relative parameter uncertainty for the estimate (0.1 = 10%%)")
    parser.add_argument("--samples", type=int, default=2000,
                        help="random states for the disturbance estimate (default 2000)")


def _fmt(x) -> str:
    if isinstance(x, str) or (isinstance(x, float) and not math.isfinite(x)):
        return str(x)
    return f"{x:.6g}"


def _cond_dict(c: Condition) -> dict:
    return c.as_dict()


def check(system: str, params_source=None, gains_source=None, delta: float | None = None,
          disturbance: float | None = None, disturbance_frequency: float = 1.0,
          uncertainty: float | None = None, samples: int = 2000) -> dict:
    """Run every check; the JSON-ready report described in the module docstring.

    Parameters
    ----------
    system : {"rotary", "spherical"}
    params_source, gains_source : path, mapping or None
        As for :func:`~pendgen.core.params.load_params` and :func:`~pendgen.core.gains.load_gains`.
    delta : float, optional
        Overrides the gain file's ``delta``.
    disturbance, disturbance_frequency, uncertainty : float, optional
        When ``disturbance`` or ``uncertainty`` is given, the disturbance is estimated
        (:func:`~pendgen.design.stability.estimate_disturbance`) and the Levant condition checked.
    samples : int

    Returns
    -------
    dict

    Raises
    ------
    InputError
        Unknown system, invalid files or options.
    """
    if system not in DESIGN_MODELS:
        raise InputError(f"unknown system {system!r}; known systems: {', '.join(DESIGN_MODELS)}")
    params = load_params(system, params_source)
    gains = load_gains(system, gains_source)
    p = params.values
    failures: list[str] = []
    notes: list[str] = []

    def record(prefix: str, conds: list[Condition]) -> None:
        for c in conds:
            if c.required and not c.holds:
                failures.append(f"{prefix}: ({c.id}) {c.text} fails: {_fmt(c.lhs)} vs "
                                f"{_fmt(c.rhs)}")

    # sector
    sectors = sector_for(system, p, gains["design"])
    sector_out = {}
    for name, (sb, g1) in sectors.items():
        conds = [Condition("57.lower", "psi/q_u >= g1 on the design box",
                           sb.inf_bound >= g1 * (1 - 1e-9), sb.inf_bound, g1)]
        record(f"sector/{name}", conds)
        sector_out[name] = {"g1": g1, **sb.as_dict(),
                            "conditions": [_cond_dict(c) for c in conds]}

    # sliding parameters
    sliding_out: dict[str, dict] = {}
    for ctrl in _SLIDING_CONTROLLERS:
        k, a, b = (float(gains[ctrl][x]) for x in ("k", "a", "b"))
        sliding_out[ctrl] = {}
        for name, (sb, g1) in sectors.items():
            conds = sliding_conditions(k, a, b, sb.K2, g1)
            spr = spr_check(k, a, b, sb.K2, g1)
            conds.append(Condition("59.SPR", "G1(s) strictly positive real (exact)", spr.spr,
                                   spr.min_re, 0.0))
            record(f"{ctrl}/{name}", conds)
            entry = {"k": k, "a": a, "b": b, "K2": sb.K2, "g1": g1,
                     "conditions": [_cond_dict(c) for c in conds], "spr": spr.as_dict()}
            try:
                entry["feasible"] = feasible_sliding_parameters(sb.K2, g1).as_dict()
            except ValueError as exc:
                entry["feasible"] = None
                notes.append(f"{ctrl}/{name}: no feasible (k, a, b) from (66): {exc}")
            sliding_out[ctrl][name] = entry
        if all(c["holds"] for e in sliding_out[ctrl].values() for c in e["conditions"]
               if c["id"] == "59.SPR") and any(
                   not c["holds"] for e in sliding_out[ctrl].values() for c in e["conditions"]
                   if c["id"].startswith("64")):
            notes.append(f"{ctrl}: G1 is SPR (exact) although (64) fails: (64) is the paper's "
                         "sufficient condition, stricter than SPR; the verdict follows the paper")

    # one (k, a, b) for every design model of the system (the spherical axes share gains)
    feasible_all = None
    K2max, g1max = max(((sb.K2, g1) for sb, g1 in sectors.values()), key=lambda t: t[0])
    try:
        fp = feasible_sliding_parameters(K2max, g1max)
    except ValueError:
        fp = None
    if fp is not None and all(
        all(c.holds for c in sliding_conditions(fp.k, fp.a, fp.b, sb.K2, g1) if c.required)
        and spr_check(fp.k, fp.a, fp.b, sb.K2, g1).spr
        for sb, g1 in sectors.values()
    ):
        feasible_all = {**fp.as_dict(), "K2": K2max, "g1": g1max,
                        "models": list(sectors)}

    # super-twisting (40)
    st = gains["stsmc"]
    d_src = "--delta" if delta is not None else "gain file [stsmc] delta"
    dval = float(delta) if delta is not None else float(st["delta"])
    if not (math.isfinite(dval) and dval > 0):
        raise InputError(f"--delta = {delta!r} must be a finite number > 0")
    stc = supertwisting_condition(float(st["lambda"]), float(st["W"]), dval)
    record("stsmc", stc.conditions)
    st_out = {"lambda": stc.lam, "W": stc.W, "delta": stc.delta, "delta_source": d_src,
              "lambda_min": stc.lambda_min, "W_min": stc.W_min if math.isfinite(stc.W_min)
              else "inf", "holds": stc.holds,
              "conditions": [_cond_dict(c) for c in stc.conditions]}
    notes.append("(37) |d| <= delta |s|^(1/2) requires the disturbance to vanish on s = 0; a "
                 "persistent disturbance or parameter error does not, so (40) is checked for "
                 "the stated delta as the paper does; use --disturbance/--uncertainty for the "
                 "Levant condition |d'| <= C, which such a disturbance can meet")

    # disturbance estimate and Levant
    dist_out = None
    if disturbance is not None or uncertainty is not None:
        from pendgen.design.stability import estimate_disturbance

        amp = float(disturbance or 0.0)
        rel = float(uncertainty or 0.0)
        if not (math.isfinite(amp) and math.isfinite(disturbance_frequency)
                and math.isfinite(rel)):
            raise InputError("--disturbance, --disturbance-frequency and --uncertainty must "
                             "be finite")
        if samples < 10:
            raise InputError(f"--samples = {samples} must be >= 10")
        per_model = {}
        for name in DESIGN_MODELS[system]:
            est = estimate_disturbance(name, p, st, gains["design"], amplitude=amp,
                                       frequency=float(disturbance_frequency),
                                       rel_uncertainty=rel, samples=samples)
            per_model[name] = est.as_dict()
        C = max(e["C"] for e in per_model.values())
        lev = levant_condition(stc.lam, stc.W, C)
        record("stsmc", lev.conditions)
        dist_out = {
            "per_model": per_model,
            "C": C,
            "levant": {"C": C, "lambda_min": lev.lambda_min if math.isfinite(lev.lambda_min)
                       else "inf", "holds": lev.holds,
                       "conditions": [_cond_dict(c) for c in lev.conditions],
                       "recommended": {"lambda": lev.recommended[0],
                                       "W": lev.recommended[1]}},
        }

    # linear check
    lin = linear_check(system, p, gains)
    for r in lin:
        if not r.stable:
            mx = max(z.real for z in r.decisive)
            failures.append(f"{r.controller}/{r.model}: linearized loop at upright unstable "
                            f"(max Re eigenvalue {mx:.6g})")
    if system == "rotary":
        notes.append("rotary: the robot's translation PD (42) is decoupled in the design "
                     "model (robot centre fixed); its loops Mt s^2 + Kx1 s + Kx2 are listed")
    else:
        notes.append("spherical: k, a, b are designed per axis on the decoupled cart-poles "
                     "(85)-(88) (cartpole: x/alpha with Ipyy; cartpole-y: y/beta with Ipxx); "
                     "the same gains serve both axes; the coupled spherical model is "
                     "linearized with both laws as a cross-check")
    return {
        "system": system,
        "params_source": params.source,
        "gains_source": str(gains_source) if gains_source is not None and not isinstance(
            gains_source, Mapping) else ("<defaults with overrides>" if gains_source else
                                         "<defaults>"),
        "verdict": "fail" if failures else "pass",
        "failures": failures,
        "sector": sector_out,
        "sliding": sliding_out,
        "feasible_all": feasible_all,
        "supertwisting": st_out,
        "disturbance": dist_out,
        "linear": [r.as_dict() for r in lin],
        "notes": notes,
    }


def _mark(ok: bool) -> str:
    return "ok  " if ok else "FAIL"


def _cx(z: list) -> str:
    re_, im = z
    if abs(im) < 1e-12 * max(1.0, abs(re_)):
        return f"{re_:.4g}"
    return f"{re_:.4g}{'+' if im >= 0 else '-'}{abs(im):.4g}j"


def format_table(rep: dict) -> str:
    """The report as text for a terminal."""
    L: list[str] = []
    L.append(f"pendgen check-gains --system {rep['system']}")
    L.append(f"  parameters: {rep['params_source']}")
    L.append(f"  gains:      {rep['gains_source']}")
    L.append("")
    L.append("Sector of psi = H tan(q_u) over the design box (from the derived H)")
    for name, s in rep["sector"].items():
        rates = ", ".join(f"|{k}| <= {_fmt(v)}" for k, v in s["rate_bounds"].items())
        L.append(f"  {name}: |q_u| <= {_fmt(s['angle_max'])} rad, {rates}")
        L.append(f"    g1 = {_fmt(s['g1'])}  (sliding_design.g1 at the parameters)")
        L.append(f"    K2 = {s['K2']:.10g}  (rigorous upper bound; sampled max "
                 f"{s['K2_sampled']:.10g})")
        L.append(f"    inf psi/q_u >= {s['inf_bound']:.10g}  (sampled min "
                 f"{s['inf_sampled']:.10g})")
        L.append(f"    argument: {s['argument']}")
        for c in s["conditions"]:
            L.append(f"    [{_mark(c['holds'])}] ({c['id']}) {c['text']}")
    L.append("")
    for ctrl, per in rep["sliding"].items():
        L.append(f"Sliding surface of {ctrl}")
        for name, e in per.items():
            L.append(f"  {name}: k = {_fmt(e['k'])}, a = {_fmt(e['a'])}, b = {_fmt(e['b'])}; "
                     f"sector [{_fmt(e['g1'])}, {_fmt(e['K2'])}]")
            for c in e["conditions"]:
                tag = "" if c["required"] else "  (recipe, not required)"
                L.append(f"    [{_mark(c['holds'])}] ({c['id']}) {c['text']}: "
                         f"{_fmt(c['lhs'])} vs {_fmt(c['rhs'])}{tag}")
            spr = e["spr"]
            L.append(f"    SPR: denominator Hurwitz (Routh) {spr['denominator_hurwitz']}; "
                     f"Re G1(jw) > 0 for all w (exact, real-root isolation) "
                     f"{spr['re_positive']}; min Re G1(jw) = {_fmt(spr['min_re_G1'])} at w = "
                     f"{_fmt(spr['w_at_min'])}")
            if spr["bad_frequencies"]:
                bands = ", ".join(f"[{lo:.4g}, {hi:.4g}]" for lo, hi in spr["bad_frequencies"])
                L.append(f"    Re G1(jw) = 0 at w in {bands} (isolating intervals)")
            f = e["feasible"]
            if f and not all(c["holds"] for c in e["conditions"] if c["required"]):
                L.append(f"    feasible: k = {f['k']:.6g}, a = {f['a']:.6g}, b = {f['b']:.6g}"
                         f"  [{f['rule']}]")
        L.append("")
    fa = rep["feasible_all"]
    if fa:
        L.append(f"Feasible (k, a, b) for {', '.join(fa['models'])}: k = {fa['k']:.6g}, "
                 f"a = {fa['a']:.6g}, b = {fa['b']:.6g}  [{fa['rule']}, K2 = {fa['K2']:.6g}, "
                 f"g1 = {fa['g1']:.6g}; verified on each]")
        L.append("")
    s = rep["supertwisting"]
    L.append(f"Super-twisting (40): lambda = {_fmt(s['lambda'])}, W = {_fmt(s['W'])}, delta = "
             f"{_fmt(s['delta'])} ({s['delta_source']})")
    for c in s["conditions"]:
        L.append(f"  [{_mark(c['holds'])}] ({c['id']}) {c['text']}: {_fmt(c['lhs'])} vs "
                 f"{_fmt(c['rhs'])}")
    wmin = s["W_min"]
    wtxt = wmin if isinstance(wmin, str) else f"{wmin:.6g}"
    L.append(f"  smallest W for this lambda and delta: {wtxt} (W must exceed it); lambda must "
             f"exceed {_fmt(s['lambda_min'])}")
    d = rep["disturbance"]
    if d is not None:
        L.append("")
        L.append("Disturbance estimate (sampled, not a proof)")
        for name, e in d["per_model"].items():
            L.append(f"  {name}: max|d| = {e['d_max']:.4g}, on s = 0: {e['d_on_surface']:.4g}, "
                     f"max|d'| = C = {e['C']:.4g} (on s = 0: {e['C_on_surface']:.4g}), input "
                     f"gain ratio in [{e['gain_ratio'][0]:.4g}, {e['gain_ratio'][1]:.4g}]")
        first = next(iter(d["per_model"].values()))
        for a in first["assumptions"]:
            L.append(f"    assumes: {a}")
        lev = d["levant"]
        L.append(f"  Levant condition for |d'| <= C = {lev['C']:.6g}:")
        for c in lev["conditions"]:
            L.append(f"    [{_mark(c['holds'])}] ({c['id']}) {c['text']}: {_fmt(c['lhs'])} vs "
                     f"{_fmt(c['rhs'])}")
        L.append(f"    recommended tuning (Levant): lambda = 1.5 sqrt(C) = "
                 f"{lev['recommended']['lambda']:.6g}, W = 1.1 C = "
                 f"{lev['recommended']['W']:.6g}")
    L.append("")
    L.append("Linearized loops at upright")
    for r in rep["linear"]:
        eig = ", ".join(_cx(z) for z in r["eigenvalues"])
        L.append(f"  [{_mark(r['stable'])}] {r['controller']:5s} {r['model']:14s} eig: {eig}")
        L.append(f"        {r['what']}")
        if r["predicted"]:
            L.append(f"        predicted: {', '.join(_cx(z) for z in r['predicted'])}")
    L.append("")
    for n in rep["notes"]:
        L.append(f"note: {n}")
    L.append("")
    if rep["failures"]:
        L.append(f"FAIL: {len(rep['failures'])} condition(s) violated")
        for f in rep["failures"]:
            L.append(f"  {f}")
    else:
        L.append("PASS: every required condition holds")
    return "\n".join(L)


def run(args: argparse.Namespace) -> int:
    """Run ``check-gains``; 0 when every required condition holds, 1 otherwise."""
    rep = check(args.system, args.params, args.gains, delta=args.delta,
                disturbance=args.disturbance, disturbance_frequency=args.disturbance_frequency,
                uncertainty=args.uncertainty, samples=args.samples)
    if args.format == "json":
        sys.stdout.write(json.dumps(rep, indent=2, allow_nan=False) + "\n")
    else:
        sys.stdout.write(format_table(rep) + "\n")
    if rep["failures"]:
        sys.stderr.write(f"pendgen: check-gains: {len(rep['failures'])} condition(s) fail; "
                         f"first: {rep['failures'][0]}\n")
        return 1
    return 0
