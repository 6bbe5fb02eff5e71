"""The paper's stability conditions, checked for given parameters and gains.

Everything here is computed from the derived design (``regular_form`` and ``sliding_design``,
through :func:`~pendgen.design.stability.derived.design`), never from the printed equations.
One module per topic; this package re-exports their public names:

* :mod:`~pendgen.design.stability.condition` -- :class:`Condition`, one named inequality;
  :func:`exact`, the exact rational of a float.
* :mod:`~pendgen.design.stability.derived` -- :func:`design` (the derived design of a model,
  cached) and :func:`substitute` (parameter values into its expressions).
* :mod:`~pendgen.design.stability.supertwisting` -- **(40)**: :func:`supertwisting_condition`,
  ``lambda > 2 delta`` and ``W >`` :func:`smallest_W`; the premise (37) ``|d| <= delta
  |s|^(1/2)`` asks the disturbance to vanish on the surface, so :func:`levant_condition` checks
  the standard condition for ``|d'| <= C`` as well.
* :mod:`~pendgen.design.stability.disturbance` -- :func:`estimate_disturbance`: ``|d|`` and
  ``C`` from a disturbance amplitude and a parameter uncertainty (sampled).
* :mod:`~pendgen.design.stability.sector` -- **sector bound**: :func:`sector_bound_K2`, a
  rigorous upper bound ``K2`` of ``psi / q_u = H tan(q_u) / q_u`` over the design box (and a
  rigorous lower bound of its infimum, for the lower sector edge ``g1``) by interval
  arithmetic; :func:`sector_for` per design model.
* :mod:`~pendgen.design.stability.surface` -- **(60), (64)-(66)**: :func:`sliding_conditions`
  and the recipe :func:`feasible_sliding_parameters`.
* :mod:`~pendgen.design.stability.spr` -- **strict positive realness** of ``G1`` (59):
  :func:`spr_check`, Routh test of the denominator (:func:`routh_hurwitz`) and ``Re G1(j w) >
  0`` decided exactly by real-root isolation of the numerator (63) in ``w^2``, plus the
  numerical margin.
* :mod:`~pendgen.design.stability.linear` -- **linear check**: :func:`linear_check`,
  eigenvalues of every controller's loop linearized at the upright equilibrium.
"""

from __future__ import annotations

from pendgen.design.stability.condition import Condition, exact
from pendgen.design.stability.derived import design, substitute
from pendgen.design.stability.disturbance import DisturbanceEstimate, estimate_disturbance
from pendgen.design.stability.linear import (
    LinearResult,
    linear_check,
    lqr_linear_check,
    pd_linear_check,
    sliding_linear_check,
)
from pendgen.design.stability.sector import SectorBound, sector_bound_K2, sector_for
from pendgen.design.stability.spr import RouthResult, SPRResult, routh_hurwitz, spr_check
from pendgen.design.stability.supertwisting import (
    LevantResult,
    SupertwistingResult,
    levant_condition,
    smallest_W,
    supertwisting_condition,
)
from pendgen.design.stability.surface import (
    SlidingParameters,
    feasible_sliding_parameters,
    sliding_conditions,
)

__all__ = [
    "Condition",
    "SupertwistingResult",
    "LevantResult",
    "DisturbanceEstimate",
    "SectorBound",
    "RouthResult",
    "SPRResult",
    "SlidingParameters",
    "LinearResult",
    "design",
    "substitute",
    "smallest_W",
    "supertwisting_condition",
    "levant_condition",
    "estimate_disturbance",
    "sector_bound_K2",
    "sector_for",
    "routh_hurwitz",
    "spr_check",
    "sliding_conditions",
    "feasible_sliding_parameters",
    "linear_check",
    "sliding_linear_check",
    "lqr_linear_check",
    "pd_linear_check",
    "exact",
]
