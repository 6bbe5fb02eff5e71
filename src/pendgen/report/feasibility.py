"""Feasibility bounds of the large-angle claims, derived from the models in SymPy.

A controller can only recover from a large initial lean if the actuator can at least stop
the rod from falling further. For the two large-angle claims:

* **claim 4** (rotary, 40 deg): the yaw torque ``tau`` that gives ``beta'' = 0`` at the start
  angle with all rates zero, on the reduced rotary model (robot centre fixed), against the
  largest yaw torque the three motors give at ``V_max`` at rest (the omni model's input
  matrix: the back-EMF vanishes at rest, every wheel at ``+V_max``);
* **claim 8** (spherical, 30 deg): the planar force ``(Fx, Fy)`` that gives
  ``alpha'' = beta'' = 0`` at the start angles with all rates zero, on the spherical model,
  against the largest force the motors give at rest in that direction (the omni's force
  polytope ``B u``, ``|u_i| <= V_max``, at ``phi = 0``).

Both are necessary conditions, not sufficient ones: a controller that cannot even hold the
rod at the start cannot bring it back (beyond what the rod's own rates allow).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product

import numpy as np
import sympy as sp

from pendgen.symbolic.models import get_model
from pendgen.symbolic.stored import stored

__all__ = ["FeasibilityBound", "yaw_torque_bound", "planar_force_bound", "bound_expressions"]


@dataclass(frozen=True)
class FeasibilityBound:
    """Required against available actuation at the start of a large-angle run.

    Attributes
    ----------
    required, available : float
        The magnitude needed to hold the start, and what the motors give at ``V_max``.
    unit : str
    definition : str
        What ``required`` and ``available`` are, in one sentence.
    expression : str
        ``required`` as a function of the parameters and the start angle (SymPy).
    """

    required: float
    available: float
    unit: str
    definition: str
    expression: str

    @property
    def feasible(self) -> bool:
        """Whether the motors give what holding the start needs (``required <= available``)."""
        return self.required <= self.available

    def as_dict(self) -> dict:
        """The fields as a JSON-ready dict, with ``feasible``."""
        return {
            "required": self.required,
            "available": self.available,
            "unit": self.unit,
            "definition": self.definition,
            "expression": self.expression,
            "feasible": self.feasible,
        }


def _at_rest(model) -> dict:
    return {qd: 0 for qd in model.qds}


@stored
def bound_expressions() -> dict:
    """The symbolic bounds of claim 4.

    ``{"tau": expr in beta and the rotary parameters, "F": (Fx, Fy) exprs in alpha, beta and the
    spherical parameters, "tau_max", "B_xy"}``; derived once per machine and source version
    (:func:`pendgen.symbolic.stored.stored`).
    """
    rot = get_model("rotary")
    tau = sp.Symbol("tau", real=True)
    acc = rot.mass_matrix.LUsolve(rot.forcing.subs(_at_rest(rot)))
    beta_acc = sp.together(acc[rot.coordinate_names.index("beta")])
    tau_req = sp.simplify(sp.solve(sp.numer(beta_acc), tau)[0])

    sph = get_model("spherical")
    Fx, Fy = sp.symbols("Fx Fy", real=True)
    acc = sph.mass_matrix.LUsolve(sph.forcing.subs(_at_rest(sph)))
    eqs = [sp.numer(sp.together(acc[sph.coordinate_names.index(q)])) for q in ("alpha", "beta")]
    sol = sp.solve(eqs, [Fx, Fy], dict=True)[0]
    F_req = (sp.simplify(sol[Fx]), sp.simplify(sol[Fy]))

    omni = get_model("omni")
    B = omni.input_matrix.subs({sp.Symbol("phi", real=True): 0, **_at_rest(omni)})
    B = B.subs({s: 0 for s in B.free_symbols if str(s) == "phi"})
    V = sp.Symbol("V_max", positive=True)
    tau_max = sp.simplify(sum(abs(c) for c in B[2, :]) * V)
    return {"tau": tau_req, "F": F_req, "tau_max": tau_max, "B_xy": B[:2, :], "V_max": V}


class _Compiled:
    """The bounds of one :func:`bound_expressions` result as NumPy functions, and their texts.

    A study evaluates the bounds at every sample (102,400 points at a Sobol' base sample of
    4096): with ``expr.subs`` and ``sstr`` a sample's check took 6.3 ms, with these 0.26 ms
    (most of it reading the sample's parameters).
    """

    def __init__(self, e: dict) -> None:
        self.source = e  # kept alive: the cache below is keyed by its id
        self.tau = self._fn(e["tau"])
        self.tau_max = self._fn(e["tau_max"])
        self.F = [self._fn(f) for f in e["F"]]
        self.B_xy = self._fn(e["B_xy"])
        self.tau_text = f"|tau| = {sp.sstr(e['tau'])}"
        self.F_text = f"(Fx, Fy) = ({sp.sstr(e['F'][0])}, {sp.sstr(e['F'][1])})"

    @staticmethod
    def _fn(expr):
        syms = sorted(expr.free_symbols, key=str)
        f = sp.lambdify(syms, expr, "numpy")
        names = [str(x) for x in syms]
        return lambda values: f(*(values[n] for n in names))


_COMPILED: dict[int, _Compiled] = {}


def _compiled() -> _Compiled:
    e = bound_expressions()
    c = _COMPILED.get(id(e))
    if c is None or c.source is not e:
        c = _COMPILED[id(e)] = _Compiled(e)
    return c


def yaw_torque_bound(params, beta0: float) -> FeasibilityBound:
    """Claim 4's bound for the rotary parameters at a start angle.

    ``params`` holds ``Lc, Rw, Kt, Ra, n, V_max``; ``beta0`` is the start angle [rad].
    """
    c = _compiled()
    vals = dict(getattr(params, "values", params))
    vals["beta"] = beta0
    return FeasibilityBound(
        required=abs(float(c.tau(vals))),
        available=float(c.tau_max(vals)),
        unit="N m",
        definition=(
            f"yaw torque for beta'' = 0 at beta = {math.degrees(beta0):.0f} deg, all rates zero "
            "(reduced rotary model, robot centre fixed) vs the largest yaw torque of the three "
            "motors at V_max at rest"
        ),
        expression=c.tau_text,
    )


def _force_capacity(B: np.ndarray, direction: np.ndarray, vmax: float) -> float:
    """Largest ``t`` with ``t d = B u`` for some ``|u_i| <= vmax`` (unit ``d``)."""
    # The forces reachable form the convex hull of B v over the cube's vertices v in
    # {-1, 1}^3; the ray t d leaves it at the nearest facet.
    pts = np.array([B @ np.array(v) for v in product((-1.0, 1.0), repeat=3)]) * vmax
    from scipy.spatial import ConvexHull

    hull = ConvexHull(pts)
    d = direction / np.linalg.norm(direction)
    # facets: n . x + c <= 0; along t d: t (n . d) + c <= 0
    nd = hull.equations[:, :2] @ d
    c = hull.equations[:, 2]
    return float(np.min(-c[nd > 0] / nd[nd > 0]))


def planar_force_bound(params, alpha0: float, beta0: float) -> FeasibilityBound:
    """Claim 8's bound for the spherical parameters ``params`` and the start angles [rad]."""
    c = _compiled()
    vals = dict(getattr(params, "values", params))
    vals.update(alpha=alpha0, beta=beta0)
    F = np.array([float(f(vals)) for f in c.F])
    B = np.array(c.B_xy(vals), dtype=float)
    req = float(np.linalg.norm(F))
    avail = _force_capacity(B, F if req > 0 else np.array([1.0, 0.0]), float(vals["V_max"]))
    return FeasibilityBound(
        required=req,
        available=avail,
        unit="N",
        definition=(
            f"planar force for alpha'' = beta'' = 0 at alpha = {math.degrees(alpha0):.0f} deg, "
            f"beta = {math.degrees(beta0):.0f} deg, all rates zero (spherical model) vs the "
            "largest force of the three motors at V_max at rest in that direction"
        ),
        expression=c.F_text,
    )
