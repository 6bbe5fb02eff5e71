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
   maximum deviations in :data:`BRYSON` and the wheels' stall force/torque as ``u_max``
   (the paper's systems); a project's system gives every ``x_max`` and ``u_max`` in its
   declaration (``[systems.NAME.limits]``).
5. **PD loops** (42), (105) -- critically damped at ``PD_BANDWIDTH`` rad/s on the robot's
   mass ``Mt`` (translation) or yaw inertia ``ICzz`` (rotation).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sympy as sp

from pendgen.core.bases import TORQUES
from pendgen.core.errors import InputError
from pendgen.core.params import Parameters, load_params
from pendgen.core.project import per_project
from pendgen.core.registry import SYSTEMS, get_system
from pendgen.design.stability.supertwisting import smallest_W
from pendgen.symbolic.models import get_model
from pendgen.symbolic.regular_form import regular_form
from pendgen.symbolic.sliding import sliding_design
from pendgen.symbolic.stored import stored

__all__ = [
    "RuleOptions",
    "rule_gains",
    "rule_gain_tables",
    "gains_for",
    "render_gains_toml",
    "write_default_gains",
    "DELTA",
    "BRYSON",
]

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


@dataclass(frozen=True)
class RuleOptions:
    """The rule's own constants, as the study of the claims varies them.

    Attributes
    ----------
    bandwidth_factor : float
        ``omega_s`` / the unstable open-loop pole (:data:`SLIDING_BANDWIDTH_FACTOR`).
    w_margin : float
        ``W`` / the smallest ``W`` of (40) (:data:`W_MARGIN`).
    levant_ratio : float
        ``W / lambda^2`` (:data:`LEVANT_RATIO`).
    lqr_r_scale : float
        Multiplies Bryson's ``R`` (> 1: a cheaper, gentler LQR).
    disturbance : float or None
        The disturbance amplitude ``eta`` is sized for (N m or N); None: the scenario's.
    """

    bandwidth_factor: float = SLIDING_BANDWIDTH_FACTOR
    w_margin: float = W_MARGIN
    levant_ratio: float = LEVANT_RATIO
    lqr_r_scale: float = 1.0
    disturbance: float | None = None


@stored
def _design_expressions(axis: str) -> tuple:
    """``(g1, A, s_dot_gain)`` of the rule on design model ``axis`` at the upright (SymPy).

    Derived once per machine and source version (:func:`pendgen.symbolic.stored.stored`).
    """
    d = sliding_design(regular_form(get_model(axis)))
    A, _ = get_model(axis).linearize()
    gain0 = d.s_dot_gain.subs({s: 0 for s in d.s_dot_gain.free_symbols if not s.is_positive})
    return d.g1, A, gain0


@per_project
def _design_functions(axis: str):
    """The symbolic parts of the rule on design model ``axis``, lambdified once.

    ``g1(P)``, ``A(P)``, ``s_dot_gain(P)`` at the upright (each a function of the parameters, by
    name).
    """

    def fn(expr):
        syms = sorted(expr.free_symbols, key=str)
        f = sp.lambdify(syms, expr, "numpy")
        names = [str(s) for s in syms]
        return lambda P: f(*(P[k] for k in names))

    return tuple(fn(e) for e in _design_expressions(axis))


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
        elif entry.limits:  # a project's system: the rates of its declared limits
            q = entry.pendulum[0] if key == "rate_max" else key.removesuffix("_rate_max")
            rate = entry.limits.get(f"{q}_dot")
            if rate is None:
                raise InputError(
                    f"{entry.project}: [systems.{system}.limits] lacks {q}_dot (the sliding "
                    "design's box needs it)"
                )
            out[key] = (rate, "rad/s", f"bound on |{q}_dot|: the declared limit")
        else:
            out[key] = RATE_BOUNDS[key]
    return out


def _unstable_pole(axis: str, params) -> float:
    A = np.array(_design_functions(axis)[1](params), dtype=float)
    return float(np.max(np.linalg.eigvals(A).real))


def _stall(params: Parameters) -> tuple[float, float]:
    """Planar force and yaw torque the three wheels give at stall (V_max on all)."""
    f = params["n"] * params["Kt"] * params["V_max"] / (params["Rw"] * params["Ra"])
    return 2 * f, 3 * params["Lc"] * f  # two wheels push along an axis, roughly


def _bryson(system: str, params, model) -> tuple[dict, dict, str]:
    """Bryson's largest deviations of the design model's states and inputs, and their source.

    A system that declares its limits (a project's) uses those; the paper's systems use
    :data:`BRYSON` and the wheels' stall force and torque.
    """
    entry = get_system(system)
    if entry.limits:
        names = [*model.state_names, *model.input_names]
        missing = [k for k in names if k not in entry.limits]
        if missing:
            raise InputError(
                f"{entry.project}: [systems.{system}.limits] lacks {', '.join(missing)} "
                "(Bryson's rule needs the largest deviation of every state and input)"
            )
        lim = entry.limits
        return (
            {s: lim[s] for s in model.state_names},
            {u: lim[u] for u in model.input_names},
            "declared limits",
        )
    F_max, tau_max = _stall(params)
    u_max = {u: tau_max if u in TORQUES else F_max for u in model.input_names}
    return dict(BRYSON), u_max, "wheel stall"


def _levant_lambda(w_margin: float, ratio: float) -> float:
    """``lambda`` with ``w_margin * smallest_W(lambda) = ratio * lambda^2`` (largest root).

    With ``lambda = delta r``: ``w_margin (5 r + 4) = 2 ratio r (r - 2)``, a quadratic in r.
    """
    a, b, c = 2 * ratio, -(4 * ratio + 5 * w_margin), -4 * w_margin
    return DELTA * (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)


def rule_gain_tables(system: str, params=None, options: RuleOptions | None = None) -> dict:
    """The gains of the rule as plain tables ``{table: {key: value}}``.

    The layout of :func:`pendgen.core.gains.load_gains`; fast enough to call per sample of a study.

    Parameters
    ----------
    system : str
    params : Parameters or mapping, optional
        The nominal parameters (with the derived ``Mt``, ``ICzz``); the defaults when None.
    options : RuleOptions, optional
        The rule's constants (the documented ones when None).
    """
    return {
        t: {k: v[0] for k, v in tab.items()}
        for t, tab in rule_gains(system, params, options).items()
    }


def gains_for(system: str, params, gains=None):
    """The gains a run with ``params`` uses.

    ``gains`` when given, else -- when ``params`` is given -- re-derived by the rule from those
    parameters (never the defaults' gains, which were derived for other parameters), else None (the
    packaged defaults).
    """
    if gains is not None or params is None:
        return gains
    P = params if hasattr(params, "values") and hasattr(params, "source") else None
    if P is None:
        P = load_params(system, params)
    return rule_gain_tables(system, P)


def rule_gains(
    system: str, params: Parameters | None = None, options: RuleOptions | None = None
) -> dict:
    """The default gains of ``system`` by the rule of this module.

    Parameters
    ----------
    system : str
        A registered system.
    params : Parameters, optional
        The nominal parameters; the defaults when None.
    options : RuleOptions, optional
        The rule's constants (the documented ones when None).

    Returns
    -------
    dict
        ``{table: {key: (value, unit, why)}}`` for every key of the gain schema.
    """
    P = params if params is not None else load_params(system)
    o = options or RuleOptions()
    entry = get_system(system)
    out: dict[str, dict] = {"design": _design_bounds(system)}
    if entry.sliding_models:  # a system with the sliding structure (docs/projects.md)
        out.update(_sliding_tables(system, P, o))
    model = get_model(entry.design_model)
    x_max, u_max, source = _bryson(system, P, model)
    Q = [1 / x_max[s] ** 2 for s in model.state_names]
    R = [o.lqr_r_scale / u_max[u] ** 2 for u in model.input_names]
    w = PD_BANDWIDTH
    out["lqr"] = {
        "Q": (
            Q,
            "per state " + str(model.state_names),
            "Bryson: 1/x_max^2 with x_max = "
            + ", ".join(f"{x_max[s]:.4g}" for s in model.state_names),
        ),
        "R": (R, "per input " + str(model.input_names), f"Bryson: 1/u_max^2, {source}"),
    }
    # the tables of the system's own controllers (a design table where it has design limits)
    keep = {"design", "pd", *entry.controllers}
    out = {t: tab for t, tab in out.items() if t in keep and (t != "design" or tab)}
    out["pd"] = {}
    for pd in entry.outer_loop:
        # A force loop acts on the robot with the pendulum, a torque loop on its yaw inertia
        # (the declaration's motion); the paper's equation of the loop, where it has one.
        inertia = pd.inertia
        units = ("N m s/rad", "N m/rad") if pd.rotation else ("N s/m", "N/m")
        label = f"{pd.printed} " if pd.printed else ""
        J, why = P[inertia], f"{label}critically damped at {w} rad/s on {inertia}"
        out["pd"][pd.rate_gain] = (2 * J * w, units[0], why)
        out["pd"][pd.position_gain] = (J * w**2, units[1], why)
    return out


def _sliding_tables(system: str, P, o: RuleOptions) -> dict[str, dict]:
    """The ``stsmc`` and ``smc`` tables of :func:`rule_gains` (a system with sliding models)."""
    entry = get_system(system)
    # The sliding gains are designed on the first sliding model (the others mirror it).
    axis = entry.sliding_models[0]
    g1_f, _, gain0_f = _design_functions(axis)
    g1 = float(g1_f(P))
    pole = _unstable_pole(axis, P)
    ws = o.bandwidth_factor * pole
    k, a, b = 3 * ws**2 / g1, ws / 3, 3 * ws
    lam = _levant_lambda(o.w_margin, o.levant_ratio)
    W = o.w_margin * smallest_W(lam, DELTA)
    gain0 = abs(float(gain0_f(P)))
    if o.disturbance is None:
        from pendgen.core.scenarios import load_scenario

        dist = load_scenario(system, "disturbance")["c"]
        sliding_inputs = [u for n in entry.sliding_models for u in get_model(n).input_names]
        amp = max(dist[f"d_{u}"] for u in sliding_inputs)
    else:
        amp = o.disturbance
    eta = ETA_FACTOR * gain0 * amp
    sl = "(k, a, b): triple pole of the zero dynamics at -omega_s"
    return {
        "stsmc": {
            "k": (k, "1", f"{sl}: 3 omega_s^2 / g1, omega_s = {ws:.4g} rad/s"),
            "a": (a, "1/s", f"{sl}: omega_s / 3"),
            "b": (b, "1/s", f"{sl}: 3 omega_s"),
            "delta": (DELTA, "1/s^(3/2)", "stated disturbance bound of (37)"),
            "lambda": (lam, "1/s^(1/2)", "(40) with W = lambda^2/2 (Levant's ratio)"),
            "W": (W, "1/s^2", f"{o.w_margin} x the smallest W of (40)"),
        },
        "smc": {
            "k": (k, "1", "same sliding variable as stsmc"),
            "a": (a, "1/s", "same sliding variable as stsmc"),
            "b": (b, "1/s", "same sliding variable as stsmc"),
            "q": (ws, "1/s", "reaching rate = omega_s"),
            "eta": (eta, "1/s^2", f"{ETA_FACTOR} x the disturbance scenario's amplitude in s_dot"),
            "boundary_layer": (0.0, "1/s", "0 = pure sign (the conventional law)"),
        },
    }


def _fmt(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return repr(float(f"{v:.6g}"))


def render_gains_toml(systems: Iterable[str] | None = None) -> str:
    """The text of a ``gains.toml`` from :func:`rule_gains` (default: the packaged one's).

    Parameters
    ----------
    systems : iterable of str, optional
        The systems it holds (the built-in ones when omitted; a project's gain file holds its
        own systems).
    """
    head = [
        "# pendgen default controller gains -- WRITTEN BY pendgen.design.gain_rule, do not edit by",
        "# hand: `python -m pendgen.design.gain_rule` rewrites it; a test fails on drift.",
        "#",
        "# Format of each line:   key = value   # unit | how the value was chosen",
        "# The paper prints no gains; the rule is in src/pendgen/design/gain_rule.py's docstring.",
    ]
    lines = list(head)
    for system in SYSTEMS if systems is None else systems:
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


def write_project_gains(project, *, systems: list[str] | None = None) -> list[Path]:
    """Write each gain file of a project's systems by the rule; return the files written.

    The systems that share a file share it; a file already holding exactly the rule's text
    is left as it is (a second regeneration writes nothing). With ``systems``, only the
    files that hold one of them are written.
    """
    from pendgen.core.project import using

    by_file: dict[str, list[str]] = {}
    for name, entry in project.systems.items():
        by_file.setdefault(entry.files["gains"], []).append(name)
    if systems is not None:
        by_file = {f: names for f, names in by_file.items() if set(names) & set(systems)}
    written = []
    with using(project):
        for file, names in sorted(by_file.items()):
            text = render_gains_toml(names)
            target = Path(file)
            if target.is_file() and target.read_text() == text:
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            tmp = target.with_suffix(".tmp")
            tmp.write_text(text)
            tmp.replace(target)
            written.append(target)
    return written


def _main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m pendgen.design.gain_rule",
        description="Rewrite a gains.toml by the rule (default: the packaged one).",
    )
    parser.add_argument("--out", type=Path, help="write here instead of the packaged file")
    args = parser.parse_args(argv)
    print(write_default_gains(args.out))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(_main())
