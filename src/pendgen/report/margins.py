"""The nine claims as signed margins: how far each is from flipping, with a stated tolerance.

:mod:`pendgen.report.claims` decides each claim strictly (``holds``). Here the same
comparisons are measured: every claim is a conjunction of conditions, each condition has a
signed margin, positive where it holds, and the claim's margin is the smallest of them:

* *balances* (one run): ``1 - max|angle| / fall_limit`` when it did not fall (in (0, 1]),
  ``-(remaining time) / duration`` when it fell (< 0);
* *recovers*: the smaller of the balance margin and ``log(band / max|ss angle|)`` over
  the pendulum angles (steady-state window inside the recovery band);
* *A is smaller than B* (maximum deviations, steady-state widths): ``log(B / A)``, a
  relative distance (0.1 = 10 %); "smallest" is the smallest such margin over the others.

The verdict is ``True`` when the margin exceeds :data:`TIE_RTOL`, ``"tie"`` when
``|margin| <= TIE_RTOL`` (e.g. maximum deviations that are all the start value: no
controller can go below the start), ``False`` below ``-TIE_RTOL``. The margin is > 0
exactly where the strict verdict of :mod:`pendgen.report.claims` holds (a test).

Maximum-deviation claims (2 and 6) are also given on the *overshoot* beyond the start,
``max|q| - |q(0)|``, which separates controllers whose maximum is the start itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

__all__ = ["TIE_RTOL", "ClaimMargin", "claim_margins", "verdict"]

#: Relative tolerance of a comparison: within 0.1 % (about the printed precision of the
#: paper's tables) two values are a tie.
TIE_RTOL = 1e-3
_FLOOR = 1e-12  # below this a deviation or width is zero (log of a ratio stays finite)


@dataclass(frozen=True)
class ClaimMargin:
    """One claim as a margin.

    Attributes
    ----------
    id : int
    margin : float
        Signed: > 0 where the claim holds strictly, the relative distance to flipping.
    verdict : bool or "tie"
    conditions : dict
        Condition name -> its margin (the claim's margin is the smallest).
    overshoot : dict or None
        For maximum-deviation claims: ``{"margin", "verdict", "conditions"}`` of the same
        comparison on the overshoot beyond the start.
    """

    id: int
    margin: float
    verdict: bool | str
    conditions: dict = field(default_factory=dict)
    overshoot: dict | None = None

    def as_dict(self) -> dict:
        """The fields as a JSON-ready dict, with the tie tolerance."""
        return {
            "id": self.id,
            "margin": self.margin,
            "verdict": self.verdict,
            "tolerance": TIE_RTOL,
            "conditions": self.conditions,
            "overshoot": self.overshoot,
        }


def verdict(margin: float, tol: float = TIE_RTOL) -> bool | str:
    """``True`` above ``tol``, ``"tie"`` within ``+-tol``, ``False`` below."""
    if margin > tol:
        return True
    if margin >= -tol:
        return "tie"
    return False


def _log_ratio(big: float, small: float) -> float:
    return math.log(max(big, _FLOOR) / max(small, _FLOOR))


def _balance(row: Mapping, angles: Sequence[str], fall_limit: float) -> float:
    if row["fell"]:
        dur = float(row.get("duration") or 1.0)
        t = row.get("t_fell")
        rest = (dur - float(t)) / dur if t is not None else 1.0
        return -max(rest, _FLOOR)
    top = max(abs(row["max_deviation"][q]) for q in angles)
    return max(1.0 - top / fall_limit, _FLOOR)


def _recovery(row: Mapping, angles: Sequence[str], fall_limit: float, band: float) -> float:
    b = _balance(row, angles, fall_limit)
    if b < 0:
        return b
    ss = [row["steady_state_range"].get(q) for q in angles]
    if any(v is None for v in ss):
        return -_FLOOR
    amp = max(max(abs(v[0]), abs(v[1])) for v in ss)
    return min(b, _log_ratio(band, amp))


def _width(row: Mapping, q: str) -> float | None:
    v = row["steady_state_range"].get(q)
    return None if v is None else v[1] - v[0]


def _absdev(row: Mapping, q: str) -> float:
    return abs(row["max_deviation"][q])


def _no_data(rows) -> float:
    """The margin of a comparison that lacks a steady state: how early the worst run fell.

    A run that fell has no steady-state window; the comparison does not hold, and its margin
    is that run's balance margin (``-(remaining time) / duration``), so that a search sees a
    fall as far from holding rather than as a tie; ``-_FLOOR`` when no run fell.
    """
    return min([_balance(r, [], 0.0) for r in rows if r["fell"]] + [-_FLOOR])


def _compare(
    t: Mapping, signals: Sequence[str], best: str, measure: Callable, *, largest: bool = False
) -> dict[str, float]:
    """Margin per signal of "``best`` strictly the smallest (largest) of the rows"."""
    out = {}
    for q in signals:
        vals = {c: measure(r, q) for c, r in t["rows"].items()}
        if any(v is None for v in vals.values()):  # does not hold (as in claims.py)
            out[q] = _no_data(t["rows"].values())
            continue
        others = [v for c, v in vals.items() if c != best]
        b = vals[best]
        out[q] = min(_log_ratio(b, o) if largest else _log_ratio(o, b) for o in others)
    return out


def _less(t: Mapping, signals: Sequence[str], better: Sequence[str], than: str) -> dict:
    out = {}
    for q in signals:
        vals = {c: _width(r, q) for c, r in t["rows"].items()}
        if any(v is None for v in vals.values()):
            out[q] = _no_data(t["rows"].values())
            continue
        out[q] = min(_log_ratio(vals[than], vals[b]) for b in better)  # type: ignore[arg-type]
    return out


def _pendulum(t: Mapping) -> list[str]:
    """The table's system's pendulum angles, as declared."""
    from pendgen.core.registry import get_system

    return list(get_system(t["system"]).pendulum)


def _all_balance(t: Mapping, fall_limit: float) -> dict:
    return {f"{c} balances": _balance(r, _pendulum(t), fall_limit) for c, r in t["rows"].items()}


def _only_recovers(t: Mapping, who: str, fall_limit: float, band: float) -> dict:
    out = {}
    for c, r in t["rows"].items():
        m = _recovery(r, _pendulum(t), fall_limit, band)
        out[f"{c} recovers" if c == who else f"{c} does not recover"] = m if c == who else -m
    return out


def _overshoot_rows(t: Mapping, x0: Mapping[str, float]) -> Mapping:
    rows = {}
    for c, r in t["rows"].items():
        dev = {q: abs(v) - abs(x0.get(q, 0.0)) for q, v in r["max_deviation"].items()}
        rows[c] = {**r, "max_deviation": dev}
    return {**t, "rows": rows}


def _prefixed(prefix: str, d: Mapping) -> dict:
    return {f"{prefix}{k}": v for k, v in d.items()}


def _conditions(cid: int, T: Mapping, fall_limit: float, band: float) -> dict:
    if cid == 1:
        return _all_balance(T["table1"], fall_limit)
    if cid == 2:
        return _prefixed(
            "stsmc smallest |max| ",
            _compare(T["table1"], ["beta", "phi", "x", "y"], "stsmc", _absdev),
        )
    if cid == 3:
        t = T["disturbance_rotary"]
        return {
            **_all_balance(t, fall_limit),
            **_prefixed(
                "SMCs narrower than lqr ", _less(t, ["beta", "phi"], ["smc", "stsmc"], "lqr")
            ),
        }
    if cid == 4:
        return _only_recovers(T["large_angle_rotary"], "stsmc", fall_limit, band)
    if cid == 5:
        return _all_balance(T["table2"], fall_limit)
    if cid == 6:
        return {
            **_prefixed(
                "stsmc smallest |max| ",
                _compare(T["table2"], ["alpha", "beta", "phi"], "stsmc", _absdev),
            ),
            **_prefixed(
                "lqr largest |max| ",
                _compare(T["table2"], ["x", "y"], "lqr", _absdev, largest=True),
            ),
        }
    if cid == 7:
        t = T["disturbance_spherical"]
        return {
            **_all_balance(t, fall_limit),
            **_prefixed(
                "SMCs narrower than lqr ",
                _less(t, ["alpha", "beta", "x", "y"], ["smc", "stsmc"], "lqr"),
            ),
        }
    if cid == 8:
        return _only_recovers(T["large_angle_spherical"], "stsmc", fall_limit, band)
    if cid == 9:
        return {
            **_prefixed(
                "table3 stsmc narrowest ", _compare(T["table3"], ["beta", "phi"], "stsmc", _width)
            ),
            **_prefixed(
                "table4 stsmc narrowest ",
                _compare(T["table4"], ["alpha", "beta", "phi"], "stsmc", _width),
            ),
        }
    raise ValueError(f"no claim {cid}")


_NEEDS = {
    1: ("table1",),
    2: ("table1",),
    3: ("disturbance_rotary",),
    4: ("large_angle_rotary",),
    5: ("table2",),
    6: ("table2",),
    7: ("disturbance_spherical",),
    8: ("large_angle_spherical",),
    9: ("table3", "table4"),
}


def claim_margins(
    tables: Mapping,
    *,
    fall_limit: float,
    band: float,
    starts: Mapping[str, Mapping[str, float]] | None = None,
) -> list[ClaimMargin]:
    """Every claim whose tables are present, as a :class:`ClaimMargin`.

    Parameters
    ----------
    tables : mapping
        As :func:`pendgen.report.reproduce.build_tables` returns (rows per controller).
    fall_limit, band : float
        The fall limit and the recovery band [rad].
    starts : mapping, optional
        ``{"table1": {signal: initial value}, "table2": ...}`` for the overshoot of claims
        2 and 6 (missing: the overshoot is not computed).
    """
    out = []
    for cid, needs in _NEEDS.items():
        if not all(k in tables for k in needs):
            continue
        cond = _conditions(cid, tables, fall_limit, band)
        m = min(cond.values())
        over = None
        key = {2: "table1", 6: "table2"}.get(cid)
        if key is not None and starts is not None and key in starts:
            T2 = {**tables, key: _overshoot_rows(tables[key], starts[key])}
            oc = _conditions(cid, T2, fall_limit, band)
            om = min(oc.values())
            over = {"margin": om, "verdict": verdict(om), "conditions": oc}
        out.append(
            ClaimMargin(id=cid, margin=m, verdict=verdict(m), conditions=cond, overshoot=over)
        )
    return out
