"""The check of given parameters and gains against the paper's stability conditions.

:func:`evaluate` runs every check (library functions in :mod:`pendgen.design.stability`) and
returns a :class:`CheckGainsReport`; :func:`check` returns its JSON form, :func:`format_table`
its text. ``pendgen check-gains`` (:mod:`pendgen.cli.check_gains`) prints one or the other.

What is checked:

* the sector ``[g1, K2]`` of ``psi = H tan(q_u)`` over the gains' ``[design]`` box, per design
  model (``rotary``; ``cartpole`` and ``cartpole-y`` for the spherical system), ``K2`` a
  rigorous upper bound and ``g1`` from the derived design;
* for the ``stsmc`` and ``smc`` sliding parameters ``k, a, b``: (60), (64) (required), (66)
  (reported), strict positive realness of ``G1`` (59) decided exactly, with a feasible
  ``(k, a, b)`` when something fails;
* (40) for the ``stsmc`` gains ``lambda, W`` with ``delta`` from the gain file (or ``delta=``),
  the smallest ``W``; with ``disturbance=`` / ``uncertainty=`` also an estimate of the
  disturbance and the Levant condition ``|d'| <= C`` (which, unlike (37), a non-vanishing
  disturbance can meet);
* the eigenvalues of every controller's loop linearized at upright.

JSON form (:meth:`CheckGainsReport.as_dict`, ``pendgen check-gains --format json``), one
object:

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

import math
from collections.abc import Mapping
from dataclasses import dataclass

from pendgen.core.errors import InputError
from pendgen.core.gains import load_gains
from pendgen.core.params import load_params
from pendgen.core.registry import get_system
from pendgen.design.gain_rule import gains_for
from pendgen.design.gains_text import fmt_number as _fmt
from pendgen.design.stability import (
    Condition,
    DisturbanceEstimate,
    LevantResult,
    LinearResult,
    SectorBound,
    SlidingParameters,
    SPRResult,
    SupertwistingResult,
    estimate_disturbance,
    feasible_sliding_parameters,
    levant_condition,
    linear_check,
    sector_for,
    sliding_conditions,
    spr_check,
    supertwisting_condition,
)
from pendgen.symbolic.models import get_model

__all__ = [
    "SectorCheck",
    "SlidingCheck",
    "FeasibleChoice",
    "SupertwistingCheck",
    "DisturbanceCheck",
    "CheckGainsReport",
    "evaluate",
    "check",
]

#: The controllers whose gains hold a sliding variable ``k, a, b``.
_SLIDING_CONTROLLERS = ("stsmc", "smc")


def _conditions(conds: list[Condition]) -> list[dict]:
    return [c.as_dict() for c in conds]


def _finite_or_inf(x: float) -> float | str:
    # a bound that no gain meets is reported as "inf"
    return x if math.isfinite(x) else "inf"


@dataclass(frozen=True)
class SectorCheck:
    """The sector of one design model (one axis) and its lower edge.

    Attributes
    ----------
    model : str
        The design model (``rotary``, ``cartpole``, ``cartpole-y``).
    bound : SectorBound
        Rigorous bounds of ``psi / q_u`` over the design box.
    g1 : float
        The lower sector edge, from the derived design.
    conditions : list of Condition
        ``57.lower``: ``inf psi / q_u >= g1`` on the box.
    """

    model: str
    bound: SectorBound
    g1: float
    conditions: list[Condition]

    def as_dict(self) -> dict:
        """Return the check as JSON: ``g1``, the fields of the bound, ``conditions``."""
        return {"g1": self.g1, **self.bound.as_dict(), "conditions": _conditions(self.conditions)}


@dataclass(frozen=True)
class SlidingCheck:
    """The conditions on one controller's ``k, a, b`` for one design model (one axis).

    Attributes
    ----------
    controller, model : str
    k, a, b : float
        The gains' sliding variable.
    K2, g1 : float
        The model's sector.
    conditions : list of Condition
        (60), (64), (66) and ``59.SPR``.
    spr : SPRResult
        The exact strict-positive-realness decision.
    feasible : SlidingParameters or None
        A ``(k, a, b)`` by (66) for this sector; None when (66) admits none.
    """

    controller: str
    model: str
    k: float
    a: float
    b: float
    K2: float
    g1: float
    conditions: list[Condition]
    spr: SPRResult
    feasible: SlidingParameters | None

    def as_dict(self) -> dict:
        """Return the check as JSON: ``k, a, b, K2, g1, conditions, spr, feasible``."""
        return {
            "k": self.k,
            "a": self.a,
            "b": self.b,
            "K2": self.K2,
            "g1": self.g1,
            "conditions": _conditions(self.conditions),
            "spr": self.spr.as_dict(),
            "feasible": self.feasible.as_dict() if self.feasible is not None else None,
        }


@dataclass(frozen=True)
class FeasibleChoice:
    """One ``(k, a, b)`` verified on every design model of a system.

    Attributes
    ----------
    parameters : SlidingParameters
        Chosen by (66) for the largest ``K2``.
    K2, g1 : float
        The sector it was chosen for.
    models : list of str
        The design models it was verified on ((60), (64), SPR).
    """

    parameters: SlidingParameters
    K2: float
    g1: float
    models: list[str]

    def as_dict(self) -> dict:
        """Return the choice as JSON: ``k, a, b, rule, K2, g1, models``."""
        return {
            **self.parameters.as_dict(),
            "K2": self.K2,
            "g1": self.g1,
            "models": list(self.models),
        }


@dataclass(frozen=True)
class SupertwistingCheck:
    """Condition (40) for the gains' ``lambda, W`` and the ``delta`` used.

    Attributes
    ----------
    result : SupertwistingResult
    delta_source : str
        Where ``delta`` came from (the option or the gain file).
    """

    result: SupertwistingResult
    delta_source: str

    def as_dict(self) -> dict:
        """Return the check as JSON (``W_min`` ``"inf"`` when no ``W`` works)."""
        r = self.result
        return {
            "lambda": r.lam,
            "W": r.W,
            "delta": r.delta,
            "delta_source": self.delta_source,
            "lambda_min": r.lambda_min,
            "W_min": _finite_or_inf(r.W_min),
            "holds": r.holds,
            "conditions": _conditions(r.conditions),
        }


@dataclass(frozen=True)
class DisturbanceCheck:
    """The disturbance estimated per design model and the Levant condition for the largest.

    Attributes
    ----------
    estimates : dict
        Design model -> :class:`~pendgen.design.stability.DisturbanceEstimate`.
    levant : LevantResult
        For ``C``, the largest estimated ``|d'|``.
    """

    estimates: dict[str, DisturbanceEstimate]
    levant: LevantResult

    @property
    def C(self) -> float:
        """The largest estimated ``|d'|`` over the design models."""
        return self.levant.C

    def as_dict(self) -> dict:
        """Return the check as JSON: ``per_model``, ``C``, ``levant``."""
        lev = self.levant
        return {
            "per_model": {name: e.as_dict() for name, e in self.estimates.items()},
            "C": self.C,
            "levant": {
                "C": self.C,
                "lambda_min": _finite_or_inf(lev.lambda_min),
                "holds": lev.holds,
                "conditions": _conditions(lev.conditions),
                "recommended": {"lambda": lev.recommended[0], "W": lev.recommended[1]},
            },
        }


@dataclass(frozen=True)
class CheckGainsReport:
    """Every check of one system's parameters and gains.

    Attributes
    ----------
    system, params_source, gains_source : str
    sector : dict
        Design model -> :class:`SectorCheck`.
    sliding : dict
        Controller (``stsmc``, ``smc``) -> design model -> :class:`SlidingCheck`.
    feasible_all : FeasibleChoice or None
    supertwisting : SupertwistingCheck or None
        None for a system without a super-twisting design.
    disturbance : DisturbanceCheck or None
        Only when a disturbance or an uncertainty was given.
    linear : list of LinearResult
    failures : list of str
        One line per failed required condition, in the order checked.
    notes : list of str
    """

    system: str
    params_source: str
    gains_source: str
    sector: dict[str, SectorCheck]
    sliding: dict[str, dict[str, SlidingCheck]]
    feasible_all: FeasibleChoice | None
    supertwisting: SupertwistingCheck | None
    disturbance: DisturbanceCheck | None
    linear: list[LinearResult]
    failures: list[str]
    notes: list[str]

    @property
    def verdict(self) -> str:
        """``"pass"`` when every required condition holds, else ``"fail"``."""
        return "fail" if self.failures else "pass"

    def as_dict(self) -> dict:
        """Return the JSON form described in the module docstring."""
        return {
            "system": self.system,
            "params_source": self.params_source,
            "gains_source": self.gains_source,
            "verdict": self.verdict,
            "failures": list(self.failures),
            "sector": {name: s.as_dict() for name, s in self.sector.items()},
            "sliding": {
                ctrl: {name: e.as_dict() for name, e in per.items()}
                for ctrl, per in self.sliding.items()
            },
            "feasible_all": self.feasible_all.as_dict() if self.feasible_all else None,
            "supertwisting": self.supertwisting.as_dict() if self.supertwisting else None,
            "disturbance": self.disturbance.as_dict() if self.disturbance else None,
            "linear": [r.as_dict() for r in self.linear],
            "notes": list(self.notes),
        }


def _source(gains_source) -> str:
    if gains_source is not None and not isinstance(gains_source, Mapping):
        return str(gains_source)
    return "<defaults with overrides>" if gains_source else "<defaults>"


def _record(failures: list[str], prefix: str, conds: list[Condition]) -> None:
    """Append one line per failed required condition of ``conds`` to ``failures``."""
    for c in conds:
        if c.required and not c.holds:
            failures.append(f"{prefix}: ({c.id}) {c.text} fails: {_fmt(c.lhs)} vs {_fmt(c.rhs)}")


def _sectors(
    sectors: Mapping[str, tuple[SectorBound, float]], failures: list[str]
) -> dict[str, SectorCheck]:
    out = {}
    for name, (sb, g1) in sectors.items():
        conds = [
            Condition(
                "57.lower",
                "psi/q_u >= g1 on the design box",
                sb.inf_bound >= g1 * (1 - 1e-9),
                sb.inf_bound,
                g1,
            )
        ]
        _record(failures, f"sector/{name}", conds)
        out[name] = SectorCheck(name, sb, g1, conds)
    return out


def _sliding(
    ctrl: str,
    gains: Mapping,
    sectors: Mapping[str, tuple[SectorBound, float]],
    failures: list[str],
    notes: list[str],
) -> dict[str, SlidingCheck]:
    """(60), (64), (66) and SPR of one controller's ``k, a, b``, per design model."""
    k, a, b = (float(gains[ctrl][x]) for x in ("k", "a", "b"))
    out = {}
    for name, (sb, g1) in sectors.items():
        conds = sliding_conditions(k, a, b, sb.K2, g1)
        spr = spr_check(k, a, b, sb.K2, g1, model=name)
        conds.append(
            Condition("59.SPR", "G1(s) strictly positive real (exact)", spr.spr, spr.min_re, 0.0)
        )
        _record(failures, f"{ctrl}/{name}", conds)
        try:
            feasible = feasible_sliding_parameters(sb.K2, g1)
        except ValueError as exc:
            feasible = None
            notes.append(f"{ctrl}/{name}: no feasible (k, a, b) from (66): {exc}")
        out[name] = SlidingCheck(ctrl, name, k, a, b, sb.K2, g1, conds, spr, feasible)
    per_axis = [c for e in out.values() for c in e.conditions]
    if all(c.holds for c in per_axis if c.id == "59.SPR") and any(
        not c.holds for c in per_axis if c.id.startswith("64")
    ):
        notes.append(
            f"{ctrl}: G1 is SPR (exact) although (64) fails: (64) is the paper's "
            "sufficient condition, stricter than SPR; the verdict follows the paper"
        )
    return out


def _feasible_all(sectors: Mapping[str, tuple[SectorBound, float]]) -> FeasibleChoice | None:
    """One ``(k, a, b)`` for every design model (the spherical axes share gains), or None."""
    K2max, g1max = max(((sb.K2, g1) for sb, g1 in sectors.values()), key=lambda t: t[0])
    try:
        fp = feasible_sliding_parameters(K2max, g1max)
    except ValueError:
        return None
    if all(
        all(c.holds for c in sliding_conditions(fp.k, fp.a, fp.b, sb.K2, g1) if c.required)
        and spr_check(fp.k, fp.a, fp.b, sb.K2, g1, model=name).spr
        for name, (sb, g1) in sectors.items()
    ):
        return FeasibleChoice(fp, K2max, g1max, list(sectors))
    return None


def _linear(
    system: str, params: Mapping[str, float], gains: Mapping, failures: list[str], notes: list[str]
) -> list[LinearResult]:
    lin = linear_check(system, params, gains)
    for r in lin:
        if not r.stable:
            mx = max(z.real for z in r.decisive)
            failures.append(
                f"{r.controller}/{r.model}: linearized loop at upright unstable "
                f"(max Re eigenvalue {mx:.6g})"
            )
    entry = get_system(system)
    if entry.base == "fixed":
        notes.append(
            f"{system}: a fixed base; the conditions that apply to its structure are checked "
            f"({', '.join(entry.controllers)})"
        )
    design_q = get_model(entry.design_model).coordinate_names
    outer = [pd for pd in entry.outer_loop if pd.coordinate not in design_q]
    if outer:
        notes.append(
            f"{system}: the outer PD loops of {', '.join(pd.coordinate for pd in outer)} are "
            "decoupled in the design model; their loops (inertia) s^2 + K1 s + K2 are listed"
        )
    if len(entry.sliding_models) > 1:
        notes.append(
            f"{system}: k, a, b are designed per axis on {', '.join(entry.sliding_models)}; "
            f"the same gains serve every axis; the coupled {entry.design_model} is linearized "
            "with all the laws as a cross-check"
        )
    return lin


def evaluate(
    system: str,
    params_source=None,
    gains_source=None,
    *,
    delta: float | None = None,
    disturbance: float | None = None,
    disturbance_frequency: float = 1.0,
    uncertainty: float | None = None,
    samples: int = 2000,
) -> CheckGainsReport:
    """Run every check of ``system``'s parameters and gains.

    Parameters
    ----------
    system : str
        A declared system (a built-in one or the active project's).
    params_source, gains_source : path, mapping or None
        As for :func:`~pendgen.core.params.load_params` and
        :func:`~pendgen.core.gains.load_gains`.
    delta : float, optional
        Overrides the gain file's ``delta``.
    disturbance, disturbance_frequency, uncertainty : float, optional
        When ``disturbance`` or ``uncertainty`` is given, the disturbance is estimated
        (:func:`~pendgen.design.stability.estimate_disturbance`) and the Levant condition
        checked.
    samples : int
        Random states for the disturbance estimate (>= 10).

    Returns
    -------
    CheckGainsReport

    Raises
    ------
    InputError
        Unknown system, invalid files or options.
    """
    entry = get_system(system)
    models = entry.sliding_models
    params = load_params(system, params_source)
    # the gains simulate uses: given ones, else the rule's for the parameters given
    chosen = gains_for(system, params if params_source is not None else None, gains_source)
    gains = load_gains(system, chosen)
    if "stsmc" not in gains or not models:
        return _structure_only(system, entry, params, gains, gains_source)
    st = gains["stsmc"]
    d_src = "--delta" if delta is not None else "gain file [stsmc] delta"
    dval = float(delta) if delta is not None else float(st["delta"])
    if not (math.isfinite(dval) and dval > 0):
        raise InputError(f"--delta = {delta!r} must be a finite number > 0")
    estimate = disturbance is not None or uncertainty is not None
    amp, rel = float(disturbance or 0.0), float(uncertainty or 0.0)
    if estimate and not (
        math.isfinite(amp) and math.isfinite(disturbance_frequency) and math.isfinite(rel)
    ):
        raise InputError("--disturbance, --disturbance-frequency and --uncertainty must be finite")
    if estimate and samples < 10:
        raise InputError(f"--samples = {samples} must be >= 10")
    p = params.values
    failures: list[str] = []
    notes: list[str] = []

    sectors = sector_for(system, p, gains["design"])
    sector_out = _sectors(sectors, failures)
    sliding_out = {
        ctrl: _sliding(ctrl, gains, sectors, failures, notes)
        for ctrl in _SLIDING_CONTROLLERS
        if ctrl in gains
    }
    feasible_all = _feasible_all(sectors)

    stc = supertwisting_condition(float(st["lambda"]), float(st["W"]), dval)
    _record(failures, "stsmc", stc.conditions)
    notes.append(
        "(37) |d| <= delta |s|^(1/2) requires the disturbance to vanish on s = 0; a "
        "persistent disturbance or parameter error does not, so (40) is checked for "
        "the stated delta as the paper does; use --disturbance/--uncertainty for the "
        "Levant condition |d'| <= C, which such a disturbance can meet"
    )
    dist_out = None
    if estimate:
        per_model = {
            name: estimate_disturbance(
                name,
                p,
                st,
                gains["design"],
                amplitude=amp,
                frequency=float(disturbance_frequency),
                rel_uncertainty=rel,
                samples=samples,
            )
            for name in models
        }
        lev = levant_condition(stc.lam, stc.W, max(e.C for e in per_model.values()))
        _record(failures, "stsmc", lev.conditions)
        dist_out = DisturbanceCheck(per_model, lev)

    lin = _linear(system, p, gains, failures, notes)
    return CheckGainsReport(
        system=system,
        params_source=params.source,
        gains_source=_source(gains_source),
        sector=sector_out,
        sliding=sliding_out,
        feasible_all=feasible_all,
        supertwisting=SupertwistingCheck(stc, d_src),
        disturbance=dist_out,
        linear=lin,
        failures=failures,
        notes=notes,
    )


def _structure_only(system: str, entry, params, gains, gains_source) -> CheckGainsReport:
    """The report of a system without a super-twisting design: its linearized loops only."""
    failures: list[str] = []
    notes = [
        f"{system}: no super-twisting controller declared ({', '.join(entry.controllers)}); "
        "the sector, sliding and (40) conditions do not apply, the linearized loops do"
    ]
    lin = _linear(system, params.values, gains, failures, notes)
    return CheckGainsReport(
        system=system,
        params_source=params.source,
        gains_source=_source(gains_source),
        sector={},
        sliding={},
        feasible_all=None,
        supertwisting=None,
        disturbance=None,
        linear=lin,
        failures=failures,
        notes=notes,
    )


def check(
    system: str,
    params_source=None,
    gains_source=None,
    *,
    delta: float | None = None,
    disturbance: float | None = None,
    disturbance_frequency: float = 1.0,
    uncertainty: float | None = None,
    samples: int = 2000,
) -> dict:
    """Run every check; the JSON-ready report described in the module docstring.

    The same as ``evaluate(...).as_dict()`` (see :func:`evaluate` for the parameters).

    Returns
    -------
    dict

    Raises
    ------
    InputError
        Unknown system, invalid files or options.
    """
    return evaluate(
        system,
        params_source,
        gains_source,
        delta=delta,
        disturbance=disturbance,
        disturbance_frequency=disturbance_frequency,
        uncertainty=uncertainty,
        samples=samples,
    ).as_dict()
