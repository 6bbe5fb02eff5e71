"""The documented rule that picks the default gains, and the writer of ``gains.toml``.

No gain is tuned by hand. Given the nominal parameters of a system:

1. **Sliding variable (k, a, b)** -- (33)/(98). The paper's simple choice (66) fixes
   ``k = K2 + g1``; with the sector bound of our design region that asks for torques the
   12 V motors cannot give (the run saturates and falls within 0.7 s; see the issue notes), so
   (66) is *not feasible on this actuator*. We keep the paper's actual sufficient condition
   for Lemma 1, the strict positive realness of G1 (64), and place the three poles of the
   zero dynamics' linear part ``s^2 (s + b) + g1 k (s + a)`` at ``-omega_s`` (triple):
   ``b = 3 omega_s``, ``k = 3 omega_s^2 / g1``, ``a = omega_s / 3``. This satisfies (60)
   always and (64) whenever ``g1 / 2 < K2 < 2 g1``; ``pendgen check-gains`` checks it.
   ``omega_s = SLIDING_BANDWIDTH_FACTOR x`` the unstable open-loop pole of the design model.
2. **Super-twisting (lambda, W)** -- (38)-(40), for the stated disturbance bound
   ``delta = DELTA``: ``W = W_MARGIN x smallest_W(lambda, delta)`` (so (40) holds), with
   ``lambda`` the value for which ``W = lambda^2 / 2``, Levant's ratio (W ~ 1.1 C,
   lambda ~ 1.5 sqrt(C)) -- large ``W / lambda^2`` ratios give slowly damped, limit-cycling
   convergence on the full plant.
3. **Conventional SMC** -- the same (k, a, b); reaching rate ``q = omega_s``; switching gain
   ``eta = ETA_FACTOR x`` the disturbance scenario's amplitude mapped into ``s_dot`` at the
   upright.
4. **LQR** -- Bryson's rule: ``Q_ii = 1 / x_i,max^2``, ``R_jj = 1 / u_j,max^2`` with the
   maximum deviations in :data:`BRYSON` and the wheels' stall force/torque as ``u_max``.
5. **PD loops** (42), (105) -- critically damped at ``PD_BANDWIDTH`` rad/s on the robot's
   mass ``Mt`` (translation) or yaw inertia ``ICzz`` (rotation).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import sympy as sp

from pendgen.core.params import Parameters, load_params
from pendgen.core.registry import SYSTEMS, get_system
from pendgen.design.stability.supertwisting import smallest_W
from pendgen.symbolic.models import get_model
from pendgen.symbolic.regular_form import regular_form
from pendgen.symbolic.sliding import sliding_design

__all__ = ["rule_gains", "render_gains_toml", "write_default_gains", "DELTA", "BRYSON"]

SLIDING_BANDWIDTH_FACTOR = 2.0  # omega_s / unstable pole
DELTA = 2.0  # 1/s^(3/2), the design bound of (37)
W_MARGIN = 1.2
LEVANT_RATIO = 0.5  # W / lambda^2
ETA_FACTOR = 3.0
PD_BANDWIDTH = 5.0  # rad/s
#: Bryson's maximum deviations, per state name (every system's LQR design state is a subset).
BRYSON = {
    "x": 0.1,
    "y": 0.1,
    "phi": math.radians(90),
    "alpha": math.radians(5),
    "beta": math.radians(5),
    "x_dot": 0.5,
    "y_dot": 0.5,
    "phi_dot": 3.0,
    "alpha_dot": 1.0,
    "beta_dot": 1.0,
}
#: The design region's bounds other than the angle (that one is the large-angle scenario's).
RATE_BOUNDS = {
    "rate_max": (3.0, "rad/s", "bound on the pendulum angle rates in the design region"),
    "phi_rate_max": (3.0, "rad/s", "bound on |phi_dot| in the design region"),
}


def _design_bounds(system: str) -> dict:
    """``[<system>.design]``: the largest lean of the system's large-angle scenario, rates."""
    from pendgen.core.scenarios import load_scenario

    entry = get_system(system)
    x0 = load_scenario(system, "large-angle")["x0"]
    angle = max(abs(float(x0.get(q, 0.0))) for q in entry.pendulum)
    out = {}
    for key in entry.design_limits:
        if key == "angle_max":
            why = f"{math.degrees(angle):.0f} deg, the start of the large-angle scenario"
            out[key] = (angle, "rad", why)
        else:
            out[key] = RATE_BOUNDS[key]
    return out


def _unstable_pole(model_name: str, params: Parameters) -> float:
    A, _ = get_model(model_name).linearize()
    An = np.array(A.subs({s: params[str(s)] for s in A.free_symbols}), dtype=float)
    return float(np.max(np.linalg.eigvals(An).real))


def _stall(params: Parameters) -> tuple[float, float]:
    """Planar force and yaw torque the three wheels give at stall (V_max on all)."""
    f = params["n"] * params["Kt"] * params["V_max"] / (params["Rw"] * params["Ra"])
    return 2 * f, 3 * params["Lc"] * f  # two wheels push along an axis, roughly


def rule_gains(system: str, params: Parameters | None = None) -> dict:
    """The default gains of ``system`` by the rule of this module.

    Returns
    -------
    dict
        ``{table: {key: (value, unit, why)}}`` for every key of the gain schema.
    """
    P = params or load_params(system)
    entry = get_system(system)
    # The sliding gains are designed on the first sliding model (the others mirror it).
    axis = entry.sliding_models[0]
    d = sliding_design(regular_form(get_model(axis)))
    g1 = float(d.g1.subs({s: P[str(s)] for s in d.g1.free_symbols}))
    pole = _unstable_pole(axis, P)
    ws = SLIDING_BANDWIDTH_FACTOR * pole
    k, a, b = 3 * ws**2 / g1, ws / 3, 3 * ws
    # lambda with W_MARGIN * smallest_W(lambda) = LEVANT_RATIO * lambda^2 (largest root).
    r = sp.Symbol("r", positive=True)
    roots = sp.solve(sp.Eq(W_MARGIN * (5 * r + 4), LEVANT_RATIO * 2 * r * (r - 2)), r)
    lam = DELTA * float(max(roots))
    W = W_MARGIN * smallest_W(lam, DELTA)
    gain0 = d.s_dot_gain.subs({s: 0 for s in d.s_dot_gain.free_symbols if not s.is_positive})
    gain0 = abs(float(gain0.subs({s: P[str(s)] for s in gain0.free_symbols})))
    from pendgen.core.scenarios import load_scenario

    dist = load_scenario(system, "disturbance")["c"]
    sliding_inputs = [u for name in entry.sliding_models for u in get_model(name).input_names]
    amp = max(dist[f"d_{u}"] for u in sliding_inputs)
    eta = ETA_FACTOR * gain0 * amp
    F_max, tau_max = _stall(P)
    model = get_model(entry.design_model)
    Q = [1 / BRYSON[s] ** 2 for s in model.state_names]
    R = [1 / (tau_max if u == "tau" else F_max) ** 2 for u in model.input_names]
    w = PD_BANDWIDTH
    sl = "(k, a, b): triple pole of the zero dynamics at -omega_s"
    out = {
        "design": _design_bounds(system),
        "stsmc": {
            "k": (k, "1", f"{sl}: 3 omega_s^2 / g1, omega_s = {ws:.4g} rad/s"),
            "a": (a, "1/s", f"{sl}: omega_s / 3"),
            "b": (b, "1/s", f"{sl}: 3 omega_s"),
            "delta": (DELTA, "1/s^(3/2)", "stated disturbance bound of (37)"),
            "lambda": (lam, "1/s^(1/2)", "(40) with W = lambda^2/2 (Levant's ratio)"),
            "W": (W, "1/s^2", f"{W_MARGIN} x the smallest W of (40)"),
        },
        "smc": {
            "k": (k, "1", "same sliding variable as stsmc"),
            "a": (a, "1/s", "same sliding variable as stsmc"),
            "b": (b, "1/s", "same sliding variable as stsmc"),
            "q": (ws, "1/s", "reaching rate = omega_s"),
            "eta": (eta, "1/s^2", f"{ETA_FACTOR} x the disturbance scenario's amplitude in s_dot"),
            "boundary_layer": (0.0, "1/s", "0 = pure sign (the conventional law)"),
        },
        "lqr": {
            "Q": (
                Q,
                "per state " + str(model.state_names),
                "Bryson: 1/x_max^2 with x_max = "
                + ", ".join(f"{BRYSON[s]:.4g}" for s in model.state_names),
            ),
            "R": (R, "per input " + str(model.input_names), "Bryson: 1/u_max^2, wheel stall"),
        },
    }
    out["pd"] = {}
    for pd in entry.outer_loop:
        # A force loop acts on the robot with the pendulum, a torque loop on its yaw inertia.
        inertia, label, units = (
            ("ICzz", "(105)", ("N m s/rad", "N m/rad"))
            if pd.command == "tau"
            else ("Mt", "(42)", ("N s/m", "N/m"))
        )
        J, why = P[inertia], f"{label} critically damped at {w} rad/s on {inertia}"
        out["pd"][pd.rate_gain] = (2 * J * w, units[0], why)
        out["pd"][pd.position_gain] = (J * w**2, units[1], why)
    return out


def _fmt(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return repr(float(f"{v:.6g}"))


def render_gains_toml() -> str:
    """The text of the default ``gains.toml``, from :func:`rule_gains`."""
    head = [
        "# pendgen default controller gains -- WRITTEN BY pendgen.design.gain_rule, do not edit by",
        "# hand: `python -m pendgen.design.gain_rule` rewrites it; a test fails on drift.",
        "#",
        "# Format of each line:   key = value   # unit | how the value was chosen",
        "# The paper prints no gains; the rule is in src/pendgen/design/gain_rule.py's docstring.",
    ]
    lines = list(head)
    for system in SYSTEMS:
        for table, entries in rule_gains(system).items():
            lines += ["", f"[{system}.{table}]"]
            for key, (value, unit, why) in entries.items():
                lines.append(f"{key} = {_fmt(value)}   # {unit} | {why}")
    return "\n".join(lines) + "\n"


def write_default_gains(path: Path | None = None) -> Path:
    """Write :func:`render_gains_toml` to the packaged default (or ``path``)."""
    from pendgen.core.gains import default_gains_path

    target = Path(path) if path else default_gains_path()
    tmp = target.with_suffix(".tmp")
    tmp.write_text(render_gains_toml())
    tmp.replace(target)
    return target


if __name__ == "__main__":  # pragma: no cover
    print(write_default_gains())
