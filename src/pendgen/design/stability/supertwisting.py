"""Conditions on the super-twisting gains ``lambda, W``: the paper's (40) and Levant's.

(40) -- :func:`supertwisting_condition`: ``lambda > 2 delta`` and ``W > smallest_W(lambda,
delta)``. Its premise (37), ``|d| <= delta |s|^(1/2)``, asks the disturbance to vanish on the
surface, which a persistent disturbance or a parameter error does not; :func:`levant_condition`
checks the standard condition for a bounded-rate disturbance ``|d'| <= C`` instead (``C`` from
:func:`~pendgen.design.stability.disturbance.estimate_disturbance`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pendgen.core.errors import InputError
from pendgen.design.stability.condition import Condition

__all__ = [
    "SupertwistingResult",
    "LevantResult",
    "smallest_W",
    "supertwisting_condition",
    "levant_condition",
]


@dataclass(frozen=True)
class SupertwistingResult:
    """Condition (40) for ``lambda``, ``W`` and the bound ``delta`` of (37).

    Attributes
    ----------
    lam, W, delta : float
    lambda_min : float
        ``2 delta``; (40) asks ``lambda > lambda_min``.
    W_min : float
        ``lambda (5 delta lambda + 4 delta^2) / (2 (lambda - 2 delta))`` (``inf`` when
        ``lambda <= 2 delta``); (40) asks ``W > W_min``.
    conditions : list of Condition
        ``40.1`` (lambda) and ``40.2`` (W).
    """

    lam: float
    W: float
    delta: float
    lambda_min: float
    W_min: float
    conditions: list[Condition]

    @property
    def holds(self) -> bool:
        """Whether every condition holds."""
        return all(c.holds for c in self.conditions)


def smallest_W(lam: float, delta: float) -> float:
    """Return the bound of (40): ``lambda (5 delta lambda + 4 delta^2) / (2 (lambda - 2 delta))``.

    Parameters
    ----------
    lam, delta : float
        ``lambda`` and the disturbance bound of (37), both > 0.

    Returns
    -------
    float
        The infimum of the ``W`` that (40) admits; ``inf`` when ``lambda <= 2 delta`` (then
        no ``W`` works).
    """
    if lam <= 2 * delta:
        return math.inf
    return lam * (5 * delta * lam + 4 * delta**2) / (2 * (lam - 2 * delta))


def supertwisting_condition(lam: float, W: float, delta: float) -> SupertwistingResult:
    """Check (40): ``lambda > 2 delta`` and ``W > smallest_W(lambda, delta)``.

    Parameters
    ----------
    lam, W : float
        The super-twisting gains of (38)-(39).
    delta : float
        The bound of (37), ``|d| <= delta |s|^(1/2)``.

    Returns
    -------
    SupertwistingResult

    Examples
    --------
    >>> r = supertwisting_condition(3.0, 30.0, 1.0)
    >>> r.holds, round(r.W_min, 3)
    (True, 28.5)
    """
    if min(lam, W, delta) <= 0:
        raise InputError(f"lambda, W, delta must be > 0 (got {lam}, {W}, {delta})")
    lmin = 2 * delta
    wmin = smallest_W(lam, delta)
    conds = [
        Condition("40.1", "lambda > 2 delta", lam > lmin, lam, lmin),
        Condition(
            "40.2",
            "W > lambda (5 delta lambda + 4 delta^2) / (2 (lambda - 2 delta))",
            W > wmin,
            W,
            wmin,
        ),
    ]
    return SupertwistingResult(lam, W, delta, lmin, wmin, conds)


@dataclass(frozen=True)
class LevantResult:
    """The standard super-twisting condition for a disturbance with ``|d'| <= C``.

    With ``s' = v + d``, ``v = -lambda |s|^(1/2) sgn s + v1``, ``v1' = -W sgn s``, the sufficient
    condition of Levant (1993, 1998) is ``W > C`` and ``lambda^2 >= 4 C (W + C) / (W - C)``;
    his recommended tuning ``lambda = 1.5 sqrt(C)``, ``W = 1.1 C`` is reported beside it (it works
    in practice but is not covered by that sufficient condition).

    Attributes
    ----------
    lam, W, C : float
    lambda_min : float
        ``sqrt(4 C (W + C) / (W - C))`` for the given ``W`` (``inf`` if ``W <= C``).
    recommended : tuple of float
        ``(1.5 sqrt(C), 1.1 C)``.
    conditions : list of Condition
    """

    lam: float
    W: float
    C: float
    lambda_min: float
    recommended: tuple[float, float]
    conditions: list[Condition]

    @property
    def holds(self) -> bool:
        """Whether every condition holds."""
        return all(c.holds for c in self.conditions)


def levant_condition(lam: float, W: float, C: float) -> LevantResult:
    """Check ``W > C`` and ``lambda^2 >= 4 C (W + C) / (W - C)`` (see :class:`LevantResult`).

    Parameters
    ----------
    lam, W : float
        Super-twisting gains.
    C : float
        Bound on the disturbance's rate, ``|d'| <= C`` (>= 0).

    Returns
    -------
    LevantResult
    """
    if C < 0:
        raise InputError(f"C must be >= 0 (got {C})")
    lam_min = math.sqrt(4 * C * (W + C) / (W - C)) if W > C else math.inf
    conds = [
        Condition("Levant.1", "W > C", W > C, W, C),
        Condition(
            "Levant.2",
            "lambda^2 >= 4 C (W + C) / (W - C)",
            lam >= lam_min,
            lam**2,
            lam_min**2,
        ),
    ]
    return LevantResult(lam, W, C, lam_min, (1.5 * math.sqrt(C), 1.1 * C), conds)
