"""The sliding-surface conditions (60), (64)-(66) on ``k, a, b``, and a choice that meets them.

:func:`sliding_conditions` evaluates (60) and (64) (required) and the recipe (66) (reported) for
the sector ``[g1, K2]``; :func:`feasible_sliding_parameters` picks a ``(k, a, b)`` by (66).
"""

from __future__ import annotations

from dataclasses import dataclass

from pendgen.design.stability.condition import Condition

__all__ = ["SlidingParameters", "sliding_conditions", "feasible_sliding_parameters"]


def sliding_conditions(
    k: float, a: float, b: float, K2: float, g1: float, *, k_rtol: float = 1e-3
) -> list[Condition]:
    """Evaluate the paper's conditions on ``k, a, b`` for the sector ``[g1, K2]``.

    (60) (``k > 0``, ``b > a > 0``: ``D`` Hurwitz) and (64) (``b^2 > k (K2 + g1)``, ``K2 g1 k^2 >
    b k a (K2 + g1)``: every coefficient of (63) positive) are required; (66) -- one way to meet
    (64), with ``k = K2 + g1`` -- is reported with ``required = False`` (``k`` equal to
    ``K2 + g1`` within the relative tolerance ``k_rtol``).

    Parameters
    ----------
    k, a, b : float
        The sliding variable's parameters (33)/(98).
    K2, g1 : float
        The sector.
    k_rtol : float
        Tolerance of the equality in (66).

    Returns
    -------
    list of Condition
        Ids ``60.1``, ``60.2``, ``64.1``, ``64.2``, ``66.1`` ... ``66.4``, and ``sector`` (``K2 >
        g1 > 0``, required, without which (66) cannot be met).
    """
    s = K2 + g1
    return [
        Condition("sector", "K2 > g1 > 0", K2 > g1 > 0, K2, g1),
        Condition("60.1", "k > 0", k > 0, k, 0.0),
        Condition("60.2", "b > a > 0", b > a > 0, b, a),
        Condition("64.1", "b^2 > k (K2 + g1)", b * b > k * s, b * b, k * s),
        Condition(
            "64.2",
            "K2 g1 k^2 > b k a (K2 + g1)",
            K2 * g1 * k * k > b * k * a * s,
            K2 * g1 * k * k,
            b * k * a * s,
        ),
        Condition("66.1", "b > a > 0", b > a > 0, b, a, required=False),
        Condition("66.2", "k = K2 + g1", abs(k - s) <= k_rtol * s, k, s, required=False),
        Condition("66.3", "b > K2 + g1", b > s, b, s, required=False),
        Condition("66.4", "a b < K2 g1", a * b < K2 * g1, a * b, K2 * g1, required=False),
    ]


@dataclass(frozen=True)
class SlidingParameters:
    """A choice of ``(k, a, b)`` and the rule it came from.

    Attributes
    ----------
    k, a, b : float
        The sliding variable's parameters (33)/(98).
    rule : str
        How they were chosen, in words.
    """

    k: float
    a: float
    b: float
    rule: str

    def as_dict(self) -> dict:
        """Return the choice as JSON: ``k, a, b, rule``."""
        return {"k": self.k, "a": self.a, "b": self.b, "rule": self.rule}


def feasible_sliding_parameters(
    K2: float, g1: float, *, margin: float = 1.1, a_fraction: float = 0.5
) -> SlidingParameters:
    """Choose ``(k, a, b)`` meeting (66), hence (60) and (64), for the sector ``[g1, K2]``.

    ``k = K2 + g1``, ``b = margin (K2 + g1)``, ``a = a_fraction K2 g1 / b``. Then ``b > K2 + g1``
    (``margin > 1``), ``a b = a_fraction K2 g1 < K2 g1`` (``a_fraction < 1``), and ``b > a``
    because ``b^2 = margin^2 (K2 + g1)^2 >= 4 margin^2 K2 g1 > a_fraction K2 g1 = a b``.

    Parameters
    ----------
    K2, g1 : float
        Upper and lower sector slopes, ``K2 >= g1 > 0``.
    margin : float
        ``b / (K2 + g1)``, > 1.
    a_fraction : float
        ``a b / (K2 g1)``, in (0, 1).

    Returns
    -------
    SlidingParameters

    Raises
    ------
    ValueError
        For ``g1 <= 0``, ``K2 < g1``, ``margin <= 1`` or ``a_fraction`` outside (0, 1).

    Examples
    --------
    >>> p = feasible_sliding_parameters(200.0, 100.0)
    >>> p.k, round(p.b, 6), round(p.a, 6)
    (300.0, 330.0, 30.30303)
    """
    if not (g1 > 0 and K2 >= g1):
        raise ValueError(f"need K2 >= g1 > 0 (got K2 = {K2}, g1 = {g1})")
    if not margin > 1:
        raise ValueError(f"margin must be > 1 (got {margin})")
    if not 0 < a_fraction < 1:
        raise ValueError(f"a_fraction must be in (0, 1) (got {a_fraction})")
    k = K2 + g1
    b = margin * (K2 + g1)
    a = a_fraction * K2 * g1 / b
    conds = sliding_conditions(k, a, b, K2, g1)
    failed = [c.id for c in conds if not c.holds]
    if failed:  # pragma: no cover - excluded by the argument above, up to rounding
        raise ValueError(f"rounding broke {failed} for K2 = {K2}, g1 = {g1}")
    rule = f"(66): k = K2 + g1, b = {margin:g} (K2 + g1), a = {a_fraction:g} K2 g1 / b"
    return SlidingParameters(k=float(k), a=float(a), b=float(b), rule=rule)
