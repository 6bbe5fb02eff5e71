"""The pieces of ``pendgen study witness``: a claim's factor box, its runs, its constraints.

* :func:`claim_box`: the factors that can change a claim's runs (a factor is kept when
  moving it from one end of its range to the other changes the parameters, gains, start or
  scenario constants of one of the claim's runs; the sensor settings count only for the runs
  with encoders, the ideal sensors never read them);
* :class:`Evaluator`: the ``samples.jsonl`` lines of unit-cube points, every batch one
  :func:`pendgen.sim.study.run_study` call of :func:`~pendgen.report.claims_study.claims_task`
  tasks (so ``--resume`` reuses the stored batches, and ``--scheduler`` spreads them);
* :func:`gain_conditions`: the paper's required stability conditions on a point's gains, as
  ``pendgen check-gains`` states them -- the sector's lower edge (57), (60), (64), strict
  positive realness of G1 and (40) -- with a signed margin (> 0: all hold);
* :func:`bound_slack`: ``ln(available / required)`` of claim 4's and 8's feasibility bounds
  (:mod:`pendgen.report.feasibility`) at a point;
* :func:`rerun_point`: a witness's runs again through :func:`pendgen.simulate`, and the claim
  margins decided from them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from pendgen.core.gains import load_gains
from pendgen.core.params import load_params
from pendgen.core.registry import get_system
from pendgen.core.scenarios import load_scenario
from pendgen.report.claims import CLAIMS
from pendgen.report.claims_study import (
    CASES,
    RECOVERY_BAND,
    Factor,
    claims_task,
    factor_dicts,
    sample_setup,
)
from pendgen.report.margins import claim_margins
from pendgen.sim.study import run_study

__all__ = [
    "claim_cases",
    "claim_box",
    "Evaluator",
    "gain_conditions",
    "bound_slack",
    "BOUND_CLAIMS",
    "tables_from_runs",
    "rerun_point",
]

#: Claims whose recovery physics bounds (:mod:`pendgen.report.feasibility`): claim -> system.
BOUND_CLAIMS = {4: "rotary", 8: "spherical"}
_SENSOR_CONSTANTS = ("pend_counts", "motor_counts", "f_cut")
_PER_TASK = 8


def claim_cases(cid: int) -> list[str]:
    """The table keys of :data:`~pendgen.report.claims_study.CASES` claim ``cid`` is decided on."""
    for c, _text, needs, _fn in CLAIMS:
        if c == cid:
            return list(needs)
    raise ValueError(f"no claim {cid}")


def _run_inputs(setup: Mapping, case: tuple) -> dict:
    _key, system, scenario, sensors = case
    s = setup[system]
    consts = dict(s["constants"][scenario])
    if sensors == "ideal":
        consts = {k: v for k, v in consts.items() if k not in _SENSOR_CONSTANTS}
    return {"p": s["params"], "g": s["gains"], "x0": s["x0"][scenario], "c": consts}


def claim_box(cids: Sequence[int], factors: Sequence[Factor]) -> list[Factor]:
    """The factors (in ``factors``' order) that change a run of one of the claims ``cids``."""
    keys = {k for cid in cids for k in claim_cases(cid)}
    cases = [c for c in CASES if c[0] in keys]
    out = []
    for f in factors:
        lo, hi = (
            sample_setup({f.name: f.value(0.0)}, factors),
            sample_setup({f.name: f.value(1.0)}, factors),
        )
        if any(_run_inputs(lo, c) != _run_inputs(hi, c) for c in cases):
            out.append(f)
    return out


class Evaluator:
    """The lines of unit-cube points of a box, run in stored batches.

    Parameters
    ----------
    box : sequence of Factor
        The searched factors (the coordinates of a point, in order).
    factors : sequence of Factor
        The whole box of the study (what the tasks carry to the workers).
    cases : sequence of str
        Table keys to run.
    out : Path
        Folder of the batches (``NNNNNN/`` each, a :func:`run_study` store).
    duration : float or None
        Seconds per run (None: the scenarios').
    scheduler : str
        Where the batches run.
    resume : bool
        Reuse stored batches.
    """

    def __init__(self, box, factors, cases, *, out: Path, duration, scheduler, resume):
        self.box, self.cases, self.out = list(box), list(cases), Path(out)
        self.dicts = factor_dicts(factors)
        self.duration, self.scheduler, self.resume = duration, scheduler, resume
        self.batches = 0

    def values(self, u) -> dict[str, float]:
        """The factor values of a unit-cube point."""
        return {
            f.name: f.value(float(min(max(x, 0.0), 1.0))) for f, x in zip(self.box, u, strict=True)
        }

    def lines(self, values: Sequence[Mapping[str, float]]) -> list[dict]:
        """The ``samples.jsonl`` lines of these factor values (one stored batch)."""
        vals = [dict(v) for v in values]
        tasks = [
            {"first": a, "values": vals[a : a + _PER_TASK], "duration": self.duration,
             "factors": self.dicts, "cases": self.cases}
            for a in range(0, len(vals), _PER_TASK)
        ]  # fmt: skip
        res = run_study(
            claims_task, tasks, out=self.out / f"{self.batches:06d}", seed=0,
            scheduler=self.scheduler, resume=self.resume, quiet=True, label="study witness",
            sizes=[len(t["values"]) * 3 * len(self.cases) for t in tasks],
        )  # fmt: skip
        self.batches += 1
        return [ln for r in res.results for ln in r["lines"]]


# -- the paper's conditions on the gains --------------------------------------------------------
def _violation(lhs: float, rhs: float) -> float:
    return abs(lhs - rhs) / max(abs(lhs) + abs(rhs), 1e-300)


def gain_conditions(system: str, params: Mapping, gains: Mapping) -> tuple[float, list[str]]:
    """The required stability conditions of ``check-gains`` on one system's gains.

    Parameters
    ----------
    system : str
    params : mapping
        Every parameter (a line's ``params[system]``).
    gains : mapping
        Controller -> its tables (a line's ``gains[system]``).

    Returns
    -------
    (float, list of str)
        The margin (1.0 when every required condition holds, else minus the largest relative
        violation ``|lhs - rhs| / (|lhs| + |rhs|)``) and the failed conditions, one line each.
    """
    from pendgen.design.stability import (
        sector_for,
        sliding_conditions,
        spr_check,
        supertwisting_condition,
    )

    tables = {t: v for tabs in gains.values() for t, v in tabs.items()}
    G = load_gains(system, tables)
    p = load_params(system, params).values
    # a looser branch and bound is still a rigorous upper bound K2 (conservative), 10x faster
    sectors = sector_for(system, p, G["design"], rtol=1e-3)
    worst, failed = 0.0, []
    for name, (sb, g1) in sectors.items():
        if sb.inf_bound < g1 * (1 - 1e-9):
            worst = max(worst, _violation(sb.inf_bound, g1))
            failed.append(f"sector/{name}: (57) psi/q_u >= g1 fails")
        for ctrl in ("stsmc", "smc"):
            k, a, b = (float(G[ctrl][x]) for x in ("k", "a", "b"))
            for c in sliding_conditions(k, a, b, sb.K2, g1):
                if c.required and not c.holds:
                    worst = max(worst, _violation(c.lhs, c.rhs))
                    failed.append(f"{ctrl}/{name}: ({c.id}) {c.text} fails")
            spr = spr_check(k, a, b, sb.K2, g1, model=name)
            if not spr.spr:
                worst = max(worst, 1e-3)
                failed.append(f"{ctrl}/{name}: G1 is not strictly positive real")
    st = G["stsmc"]
    for c in supertwisting_condition(
        float(st["lambda"]), float(st["W"]), float(st["delta"])
    ).conditions:
        if c.required and not c.holds:
            worst = max(worst, _violation(c.lhs, c.rhs))
            failed.append(f"stsmc: ({c.id}) {c.text} fails")
    return (1.0 if not failed else -max(worst, 1e-6)), failed


# -- the physics bounds of claims 4 and 8 -------------------------------------------------------
def bound_slack(cid: int, values: Mapping[str, float], factors: Sequence[Factor]) -> float:
    """``ln(available / required)`` of claim ``cid``'s feasibility bound at factor ``values``.

    Claim 4: the yaw torque that holds the rotary rod at its large-angle start; claim 8: the
    planar force that holds the spherical rod (:mod:`pendgen.report.feasibility`). > 0: the
    motors can hold the start.
    """
    from pendgen.report.feasibility import planar_force_bound, yaw_torque_bound

    system = BOUND_CLAIMS[cid]
    s = sample_setup(values, factors, gains=False)[system]
    P = load_params(system, s["params"])
    x0 = s["x0"]["large-angle"]
    if cid == 4:
        b = yaw_torque_bound(P, x0["beta"])
    else:
        b = planar_force_bound(P, x0.get("alpha", 0.0), x0["beta"])
    return math.log(max(b.available, 1e-300) / max(b.required, 1e-300))


# -- reruns -------------------------------------------------------------------------------------
def tables_from_runs(runs: Mapping[str, Mapping]) -> dict:
    """The tables :func:`~pendgen.report.margins.claim_margins` takes, from a line's ``runs``."""
    T: dict = {}
    for key, run in runs.items():
        system, scenario, controller = key.split("/")[:3]
        model = run["sensors"]["model"] if isinstance(run["sensors"], Mapping) else run["sensors"]
        (table,) = [k for k, sy, sc, sn in CASES if (sy, sc, sn) == (system, scenario, model)]
        t = T.setdefault(table, {"system": system, "rows": {}})
        t["rows"][controller] = {
            "fell": run["fell"],
            "t_fell": run["t_fell"],
            "recovered": run["recovered"],
            "max_deviation": run["max_abs"],
            "steady_state_range": run["steady_state_range"],
            "duration": run["duration"],
        }
    return T


def rerun_point(point: Mapping) -> dict:
    """Rerun every run of a witness ``point`` with :func:`pendgen.simulate`.

    Returns ``{"same": bool (every run's fell and recovered as stored), "margins": {claim:
    margin decided from the reruns}}``.
    """
    from pendgen.sim.simulation import simulate

    runs, same = {}, True
    for key, run in point["runs"].items():
        system, scenario, c = key.split("/")[:3]
        r = simulate(
            system, c, scenario=scenario, x0=run["x0"], sensors=run["sensors"],
            params=point["params"][system], gains=point["gains"][system][c],
            duration=run["duration"],
        )  # fmt: skip
        pend = list(get_system(system).pendulum)  # the declared pendulum angles
        ss = {q: (None if v is None or any(np.isnan(v)) else [float(v[0]), float(v[1])])
              for q, v in r.metrics["steady_state_range"].items()}  # fmt: skip
        rec = (not r.fell) and all(
            (w := ss[q]) is not None and max(abs(w[0]), abs(w[1])) <= RECOVERY_BAND for q in pend
        )
        same = same and bool(r.fell) == run["fell"] and rec == run["recovered"]
        runs[key] = {
            **run, "fell": bool(r.fell), "recovered": rec,
            "t_fell": float(r.metrics.get("t_fell") or r.t[-1]) if r.fell else None,
            "max_abs": {q: float(v) for q, v in r.metrics["max_abs"].items()},
            "steady_state_range": ss,
        }  # fmt: skip
    fall = float(load_scenario("rotary", "nominal")["c"]["fall_limit"])
    ms = claim_margins(tables_from_runs(runs), fall_limit=fall, band=RECOVERY_BAND)
    return {"same": same, "margins": {str(m.id): m.margin for m in ms}}
