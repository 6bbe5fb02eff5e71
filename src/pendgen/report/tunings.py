"""The claims under other assumptions: the other tuning, and fitted parameters.

``pendgen reproduce`` decides the claims from its Section 5 runs under one tuning
(``--tuning``, :data:`pendgen.design.matched.TUNINGS`). This module runs the claims' scenarios
again under the other tuning (:func:`claims_under_tuning`: the same Section 5 runs, tables,
verdicts and margins of :mod:`pendgen.report.section5`, :mod:`pendgen.report.claims` and
:mod:`pendgen.report.margins`) and, when a fit is given, under the fitted parameters with the
gains re-derived by the documented rule (:func:`claims_under_fit`: one sample of the claims
study's runs, :func:`pendgen.report.claims_study.claims_task`, so that a fitted initial lean
or reading of "30 deg" is applied as the study applies it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from pendgen.core.errors import InputError
from pendgen.core.params import Parameters
from pendgen.core.scenarios import load_scenario
from pendgen.design.matched import TUNINGS, lqr_bandwidth, match_sliding, tuned_gain_tables
from pendgen.report.claims import ClaimResult, evaluate_claims
from pendgen.report.margins import ClaimMargin, claim_margins
from pendgen.report.section5 import RECOVERY_BAND, build_tables, run_section5
from pendgen.runtime.gains import generated_linearization

__all__ = [
    "ClaimsUnder",
    "tuning_gains",
    "report_margins",
    "claims_under_tuning",
    "fit_values",
    "claims_under_fit",
]


@dataclass(frozen=True)
class ClaimsUnder:
    """The claims decided under one set of assumptions.

    Attributes
    ----------
    label : str
        ``"default"``, ``"matched"`` or ``"fitted"``.
    verdicts : dict
        Claim id (str) -> ``True``, ``False`` or ``"tie"`` (the margin's verdict).
    margins : dict
        Claim id (str) -> signed margin (:mod:`pendgen.report.margins`).
    holds : dict
        Claim id (str) -> the strict verdict of :mod:`pendgen.report.claims` (None: not
        computed).
    bandwidths : dict
        Per system, the dominant closed-loop bandwidth of each controller [1/s].
    values : dict
        What was changed (the fitted values; empty for a tuning).
    """

    label: str
    verdicts: dict[str, bool | str]
    margins: dict[str, float]
    holds: dict[str, bool | None] = field(default_factory=dict)
    bandwidths: dict[str, dict[str, float]] = field(default_factory=dict)
    values: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict:
        """The content of ``claims.json``'s entry for this assumption."""
        return {
            "label": self.label,
            "verdicts": self.verdicts,
            "margins": self.margins,
            "holds": self.holds,
            "bandwidths": self.bandwidths,
            "values": self.values,
        }


def tuning_gains(
    tuning: str, params: Mapping[str, Parameters], *, base: Mapping[str, Mapping] | None = None
) -> dict[str, dict]:
    """Per system the gain tables of ``tuning`` for ``params``.

    Parameters
    ----------
    tuning : {"default", "matched"}
    params : mapping
        Per system, the nominal parameters.
    base : mapping, optional
        Per system, the documented rule's tables for ``params`` (e.g. ``gains.toml`` for the
        defaults). Given, the matched tables are those with the surface moved to the LQR's
        dominant pole on the generated linearization
        (:func:`pendgen.design.matched.match_sliding`, no SymPy); None:
        :func:`pendgen.design.matched.tuned_gain_tables`.
    """
    if tuning not in TUNINGS:
        raise InputError(f"--tuning {tuning!r}: choose one of {', '.join(TUNINGS)}")
    if base is None:
        return {
            s: tuned_gain_tables(
                s, params[s], tuning=tuning, linearization=generated_linearization(s)
            )
            for s in params
        }
    if tuning == "default":
        return {s: dict(base[s]) for s in params}
    return {
        s: match_sliding(
            base[s],
            lqr_bandwidth(s, params[s], base[s], linearization=generated_linearization(s)),
        )
        for s in params
    }


def bandwidths_of(params: Mapping[str, Parameters], gains: Mapping[str, Mapping]) -> dict:
    """Per system, the dominant bandwidth of each controller [1/s].

    The LQR's: its slowest pole on the generated linearization. The sliding controllers':
    the surface's ``omega_s = b / 3``, the triple root of their zero dynamics by the rule
    (for the SMC also its reaching rate ``q``).
    :func:`pendgen.design.matched.dominant_bandwidths` measures the roots themselves
    (with SymPy's ``g1``; the tests compare).
    """
    out = {}
    for s in params:
        if s not in gains:
            continue
        G = gains[s]
        lqr = lqr_bandwidth(s, params[s], G, linearization=generated_linearization(s))
        out[s] = {
            "lqr": lqr,
            "smc": min(G["smc"]["b"] / 3, G["smc"]["q"]),
            "stsmc": G["stsmc"]["b"] / 3,
        }
    return out


def _starts() -> dict[str, dict[str, float]]:
    return {
        "table1": dict(load_scenario("rotary", "nominal")["x0"]),
        "table2": dict(load_scenario("spherical", "nominal")["x0"]),
    }


def report_margins(tables: Mapping, *, duration: float | None = None) -> list[ClaimMargin]:
    """The margins of the claims of Section 5 tables (the scenarios' fall limit and starts).

    A fallen run's balance margin is the share of the *scheduled* run it did not last
    (:mod:`pendgen.report.margins`); a Section 5 row's ``duration`` is how long it ran (up
    to the fall), so the rows get the scheduled length -- ``duration``, else the scenario's
    -- as the claims study's rows have it.
    """
    fall = float(load_scenario("rotary", "nominal")["c"]["fall_limit"])
    T = {}
    for key, t in tables.items():
        if not isinstance(t, Mapping) or "rows" not in t or "scenario" not in t:
            T[key] = t
            continue
        planned = float(duration or load_scenario(t["system"], t["scenario"])["duration"])
        T[key] = {**t, "rows": {c: {**r, "duration": planned} for c, r in t["rows"].items()}}
    return claim_margins(T, fall_limit=fall, band=RECOVERY_BAND, starts=_starts())


def summarize(
    label: str,
    claims: list[ClaimResult],
    margins: list[ClaimMargin],
    *,
    bandwidths: dict | None = None,
    values: Mapping[str, float] | None = None,
) -> ClaimsUnder:
    """A :class:`ClaimsUnder` from decided claims and their margins."""
    return ClaimsUnder(
        label=label,
        verdicts={str(m.id): m.verdict for m in margins},
        margins={str(m.id): m.margin for m in margins},
        holds={str(c.id): c.holds for c in claims},
        bandwidths=bandwidths or {},
        values=dict(values or {}),
    )


def claims_under_tuning(
    tuning: str,
    *,
    params: Mapping[str, Parameters],
    duration: float | None = None,
    base: Mapping[str, Mapping] | None = None,
) -> ClaimsUnder:
    """Run the claims' Section 5 scenarios with the gains of ``tuning`` and decide them.

    Parameters
    ----------
    tuning : {"default", "matched"}
    params : mapping
        Per system, the parameters of the report.
    duration : float, optional
        Seconds per run (the report's Section 5 duration).
    base : mapping, optional
        As for :func:`tuning_gains`.
    """
    G = tuning_gains(tuning, params, base=base)
    runs = run_section5(gains=G, params=dict(params), duration=duration, printed=False)
    tables = build_tables(runs)
    return summarize(
        tuning,
        evaluate_claims(tables),
        report_margins(tables, duration=duration),
        bandwidths=bandwidths_of(params, G),
    )


def fit_values(fitted: Mapping[str, float], factors) -> dict[str, float]:
    """The factor values of a params overlay.

    A key is a factor of ``factors.toml`` (``l_rotary``, ``lean_spherical``, ...) or a plant
    parameter that factors set (``M``, ``l``: every factor with that target, e.g. the rotary
    and the spherical ``l``). Anything else is an :class:`InputError` naming it.
    """
    by_name = {f.name: f for f in factors}
    out: dict[str, float] = {}
    for key, v in fitted.items():
        try:
            value = float(v)
        except (TypeError, ValueError):
            raise InputError(f"fitted value {key!r} = {v!r} is not a number") from None
        if key in by_name:
            out[key] = value
            continue
        hits = [f.name for f in factors if f.kind == "param" and f.target == key]
        if not hits:
            raise InputError(
                f"fitted parameter {key!r} is neither a factor of factors.toml nor a plant "
                "parameter a factor sets"
            )
        for h in hits:
            out.setdefault(h, value)
    return out


def claims_under_fit(fitted: Mapping[str, float], *, duration: float | None = None) -> ClaimsUnder:
    """The claims under the fitted values (gains re-derived by the documented rule).

    Parameters
    ----------
    fitted : mapping
        Values by factor or parameter name (:func:`fit_values`), e.g. the ``value`` entries
        of ``fit.json``.
    duration : float, optional
        Seconds per run (> 5 s; the scenarios' when None).
    """
    from pendgen.report.claims_study import claims_task, load_factors

    values = fit_values(fitted, load_factors())
    task = {"first": 0, "values": [values], "duration": duration}
    # claims_task is deterministic: the seed a study task gets is unused
    line = claims_task(task, np.random.SeedSequence(0))["lines"][0]
    holds: dict[str, bool | None] = {k: m > 0 for k, m in line["margins"].items()}
    return ClaimsUnder(
        label="fitted",
        verdicts=dict(line["claims"]),
        margins=dict(line["margins"]),
        holds=holds,
        values=values,
    )
