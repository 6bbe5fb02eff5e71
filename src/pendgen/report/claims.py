"""The paper's nine Section 5 claims, decided from the tables of our runs.

Each claim is a function of the tables built by :func:`pendgen.report.section5.build_tables`
(numbers in rad and m) that returns ``holds`` and the evidence it used. Nothing here knows
what the paper expects: a claim holds or not by the numbers.

Definitions
-----------
* *maximum deviation*: the signed value of a signal at its largest ``|.|`` over the run;
* *steady-state range*: ``[min, max]`` over ``t >= t_ss`` to the end; its *width*
  ``max - min`` is the oscillation the claims compare;
* *balances*: the pendulum never passed the fall limit during the run;
* *recovers* (large-angle runs): balances **and** every pendulum angle stays within the
  recovery band over the steady-state window (``recovered`` in the table rows);
* "smallest" / "largest" / "less": strict comparison of the unrounded values (of ``|.|``
  for maximum deviations).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from pendgen.runtime.layout import layout

__all__ = ["CLAIMS", "ClaimResult", "evaluate_claims", "width"]


@dataclass(frozen=True)
class ClaimResult:
    """One claim decided from the tables.

    Attributes
    ----------
    id : int
        The claim's number (1-9, the order of Section 5).
    statement : str
        What the paper claims, in words.
    tables : tuple of str
        The table keys it is decided from.
    holds : bool or None
        The verdict; None when its tables were not computed.
    evidence : dict
        The numbers it used (rad, m), nested by signal or sub-claim.
    """

    id: int
    statement: str
    tables: tuple[str, ...]
    holds: bool | None
    evidence: dict

    def as_dict(self) -> dict:
        """The claim as stored in ``claims.json``."""
        return {
            "id": self.id,
            "claim": self.statement,
            "tables": list(self.tables),
            "holds": self.holds,
            "evidence": self.evidence,
        }


def width(row: Mapping, q: str) -> float | None:
    """Width ``max - min`` of the steady-state range of ``q`` in a table row (None: no data)."""
    v = row["steady_state_range"].get(q)
    return None if v is None else v[1] - v[0]


def _absdev(row: dict, q: str) -> float:
    return abs(row["max_deviation"][q])


def _all_balance(t: dict) -> tuple[bool, dict]:
    ev = {c: {"fell": r["fell"], "t_fell": r["t_fell"]} for c, r in t["rows"].items()}
    return all(not r["fell"] for r in t["rows"].values()), ev


def _smallest(
    t: dict, signals: Sequence[str], best: str, measure: Callable, largest: bool = False
) -> tuple[bool, dict]:
    """Whether ``best`` is strictly the smallest (or largest) of the rows in each signal."""
    key = "width" if measure is width else "values"  # what the evidence numbers are
    ev, ok = {}, True
    for q in signals:
        vals = {c: measure(r, q) for c, r in t["rows"].items()}
        if any(v is None for v in vals.values()):
            ev[q] = {key: vals, "holds": False, "note": "no steady-state data"}
            ok = False
            continue
        others = [v for c, v in vals.items() if c != best]
        h = all(vals[best] > o for o in others) if largest else all(vals[best] < o for o in others)
        ev[q] = {key: vals, "holds": h}
        ok = ok and h
    return ok, ev


def _less_than(
    t: dict, signals: Sequence[str], better: Sequence[str], than: str
) -> tuple[bool, dict]:
    ev, ok = {}, True
    for q in signals:
        vals = {c: width(r, q) for c, r in t["rows"].items()}
        if any(v is None for v in vals.values()):
            ev[q] = {"width": vals, "holds": False, "note": "no steady-state data"}
            ok = False
            continue
        h = all(vals[b] < vals[than] for b in better)  # type: ignore[operator]  # no None here
        ev[q] = {"width": vals, "holds": h}
        ok = ok and h
    return ok, ev


def _only_recovers(t: dict, who: str) -> tuple[bool, dict]:
    ev = {
        c: {
            "fell": r["fell"],
            "t_fell": r["t_fell"],
            "recovered": r["recovered"],
            "steady_state_range": {
                q: r["steady_state_range"][q] for q in layout(t["system"]).pendulum
            },
        }
        for c, r in t["rows"].items()
    }
    ok = all(r["recovered"] == (c == who) for c, r in t["rows"].items())
    return ok, ev


def _c1(T):
    return _all_balance(T["table1"])


def _c2(T):
    return _smallest(T["table1"], ["beta", "phi", "x", "y"], "stsmc", _absdev)


def _c3(T):
    t = T["disturbance_rotary"]
    bal, ev_b = _all_balance(t)
    less, ev_l = _less_than(t, ["beta", "phi"], ["smc", "stsmc"], "lqr")
    return bal and less, {"balance": ev_b, "steady_statewidth": ev_l}


def _c4(T):
    return _only_recovers(T["large_angle_rotary"], "stsmc")


def _c5(T):
    return _all_balance(T["table2"])


def _c6(T):
    a, ev_a = _smallest(T["table2"], ["alpha", "beta", "phi"], "stsmc", _absdev)
    b, ev_b = _smallest(T["table2"], ["x", "y"], "lqr", _absdev, largest=True)
    return a and b, {"stsmc_smallest": ev_a, "lqr_largest_position": ev_b}


def _c7(T):
    t = T["disturbance_spherical"]
    bal, ev_b = _all_balance(t)
    less, ev_l = _less_than(t, ["alpha", "beta", "x", "y"], ["smc", "stsmc"], "lqr")
    return bal and less, {"balance": ev_b, "steady_statewidth": ev_l}


def _c8(T):
    return _only_recovers(T["large_angle_spherical"], "stsmc")


def _c9(T):
    a, ev_a = _smallest(T["table3"], ["beta", "phi"], "stsmc", width)
    b, ev_b = _smallest(T["table4"], ["alpha", "beta", "phi"], "stsmc", width)
    return a and b, {"table3": ev_a, "table4": ev_b}


#: (id, statement, the tables it needs, evaluator)
CLAIMS: list[tuple[int, str, tuple[str, ...], Callable]] = [
    (1, "rotary, nominal: all three controllers balance", ("table1",), _c1),
    (
        2,
        "rotary, nominal: the second-order SMC has the smallest maximum deviation of beta, "
        "phi, x and y",
        ("table1",),
        _c2,
    ),
    (
        3,
        "rotary, 10 rad/s disturbance: all balance, and both SMCs oscillate less in beta and "
        "phi at steady state than LQR",
        ("disturbance_rotary",),
        _c3,
    ),
    (4, "rotary: from 40 degrees only the second-order SMC recovers", ("large_angle_rotary",), _c4),
    (5, "spherical, nominal: all three controllers balance", ("table2",), _c5),
    (
        6,
        "spherical, nominal: the second-order SMC has the smallest maximum deviation of alpha, "
        "beta and phi, and LQR the largest position deviation (x and y)",
        ("table2",),
        _c6,
    ),
    (
        7,
        "spherical, disturbance: all balance, and both SMCs oscillate less than LQR in the "
        "angles (alpha, beta) and the robot position (x, y) at steady state",
        ("disturbance_spherical",),
        _c7,
    ),
    (
        8,
        "spherical: from 30 degrees only the second-order SMC recovers",
        ("large_angle_spherical",),
        _c8,
    ),
    (
        9,
        "with sensor effects (encoders), the second-order SMC has the smallest steady-state "
        "oscillation ranges of Tables 3 and 4 (rotary beta, phi; spherical alpha, beta, phi)",
        ("table3", "table4"),
        _c9,
    ),
]


def evaluate_claims(tables: Mapping) -> list[ClaimResult]:
    """Each claim of :data:`CLAIMS` with its verdict and evidence, from ``tables``.

    Parameters
    ----------
    tables : mapping
        As built by :func:`pendgen.report.section5.build_tables` (or read back from
        ``tables.json``).

    Returns
    -------
    list of ClaimResult
        In the order of :data:`CLAIMS`; a claim whose tables are missing has ``holds = None``.
    """
    out = []
    for cid, text, needs, fn in CLAIMS:
        if not all(k in tables for k in needs):
            out.append(ClaimResult(cid, text, needs, None, {"note": "tables not computed"}))
            continue
        holds, ev = fn(tables)
        out.append(ClaimResult(cid, text, needs, bool(holds), ev))
    return out
