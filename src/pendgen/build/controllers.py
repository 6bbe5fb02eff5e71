"""The balance controllers, derived from the models and emitted as CasADi functions.

Every controller of a system is one function with the same signature

    <system>_<controller>_controller(y, xc, p, gains) -> (w, xc_next, s)

* ``y``: the measured full-plant state (``rotary-plant`` / ``spherical-plant`` order);
* ``xc``: the controller's internal state (the super-twisting integrators ``v1``; unused
  entries are passed through by controllers without memory);
* ``p``: the *nominal* physical parameters the controller was designed with;
* ``gains``: the gain vector (names from :func:`gain_names`), including the sample time Ts;
* ``w = [Fx, Fy, tau]``: planar force (world frame) and yaw torque asked of the robot;
* ``s``: the sliding variable(s) (zeros for LQR).

Controllers
-----------
``stsmc``
    Second-order sliding mode: the coupled sliding variable (33)/(98) on the derived regular
    form, the super-twisting law (38)-(39) (``v1`` integrated by forward Euler at Ts), and the
    input that makes ``s_dot = v`` on the design model -- the *correct* counterpart of (41) and
    (104), derived in :mod:`pendgen.symbolic.sliding`.
``smc``
    Conventional first-order sliding mode on the same sliding variable with the reaching law
    ``v = -q s - eta sgn(s)`` (``sgn`` replaced by ``sat(s / boundary_layer)`` when
    ``boundary_layer > 0``; default 0, pure sign). The authors' earlier work is not
    available to us; this exponential reaching law (Gao and Hung, 1993) is our documented
    choice of "conventional" law.
``lqr``
    ``u = -K x`` on the linearized design model (rotary: ``[beta, phi, beta_dot, phi_dot]``,
    ``tau``; spherical: ``[x, alpha, y, beta, rates]``, ``[Fx, Fy]``), ``K`` from
    python-control's ``lqr`` with the gain file's diagonal Q and R, computed in Python from
    the nominal parameters and passed in ``gains``.
``stsmc-printed``
    The super-twisting controller with the paper's *printed* torque (41) (and the printed
    H (30) it uses) for the rotary system, the printed (104) and (95) for the spherical one;
    the expressions are the paper's LaTeX (``printed.toml``, read by :mod:`pendgen.paper.printed`).

Loops around the balance controller: the robot's translation PD (42) in the rotary
system, its rotation PD (105) in the spherical one.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

from pendgen.build.translate import Translator
from pendgen.core.bases import COMMANDS
from pendgen.core.errors import InputError
from pendgen.core.project import per_project
from pendgen.core.registry import check_names, function_name, get_system
from pendgen.symbolic.models import get_model
from pendgen.symbolic.sliding import a as a_sym
from pendgen.symbolic.sliding import b as b_sym
from pendgen.symbolic.sliding import k as k_sym
from pendgen.symbolic.sliding import sliding_of
from pendgen.symbolic.sliding import v as v_sym

__all__ = [
    "controller_function",
    "controller_info",
    "gain_names",
    "ControllerInfo",
]

_SLIDING = ["k", "a", "b"]
_LAW = {
    "stsmc": ["lambda", "W"],
    "stsmc-printed": ["lambda", "W"],
    "smc": ["q", "eta", "boundary_layer"],
}


def gain_names(system: str, controller: str) -> list[str]:
    """Ordered names of the entries of the ``gains`` vector.

    The runtime reads the same names from the manifest
    (:func:`pendgen.runtime.gains.gain_names`); a test checks the two agree.
    """
    entry = check_names(system, [controller])
    if controller == "lqr":
        m = get_model(entry.design_model)
        core = [f"K_{u}_{x}" for u in m.input_names for x in m.state_names]
    else:
        core = _SLIDING + _LAW[controller]
    return core + list(entry.outer_gains) + ["Ts"]


# --------------------------------------------------------------------------------------
# symbolic pieces


def _resolve_refs(entry, z_rate, equations) -> sp.Expr:
    """The printed expression of ``entry`` with every reference expanded.

    Each reference is replaced by its printed definition (recursively); references without a printed
    closed form (the rate of the regular-form coordinate) by ``z_rate``.
    """
    expr = entry.printed
    for sym, ref in entry.refs.items():
        value = z_rate if ref is None else _resolve_refs(equations.get(ref), z_rate, equations)
        expr = expr.subs(sym, value)
    return expr


@per_project
def _printed_laws(system: str) -> list[tuple[sp.Expr, sp.Expr]]:
    """``[(control law, sliding variable)]`` per axis from the paper's *printed* equations.

    The system's ``printed`` names the entries (of the active project's printed file, else
    the built-in paper's). The built-in rotary, for example: the torque (41) with the printed
    H (30), Delta and varphi (27); the sliding variable (33) with ``z = phi - varphi(beta)``
    from the printed (27). A second sliding axis is the first one under ``printed_mirror``
    (the spherical's Y axis "in the same way", Section 3.2: x -> y, alpha -> beta, Ipyy ->
    Ipxx).
    """
    E = _printed_entries()  # the printed entries by id (.get, .printed, .refs)

    def sym(name: str) -> sp.Symbol:
        return sp.Symbol(name, real=True)

    entry = get_system(system)
    law_id, varphi_id, qa, qu = entry.printed
    varphi = E.get(varphi_id).printed
    z = sym(qa) - varphi
    z_rate = sym(f"{qa}_dot") - sp.diff(varphi, sym(qu)) * sym(f"{qu}_dot")
    law = _resolve_refs(E.get(law_id), z_rate, E)
    s = k_sym * (z_rate + a_sym * z) + sym(f"{qu}_dot") + b_sym * sym(qu)
    laws = [(law, s)]
    if len(entry.sliding_models) == 2:  # the second axis is the mirror of the first
        mirror = entry.printed_mirror
        if not mirror:
            raise InputError(
                f"system {system}: two sliding axes and no printed_mirror to read the "
                "printed law of the second from the first"
            )
        swap = {
            v: sp.Symbol(mirror[v.name], **v.assumptions0)
            for v in law.free_symbols | s.free_symbols
            if isinstance(v, sp.Symbol) and v.name in mirror
        }
        laws.append((law.xreplace(swap), s.xreplace(swap)))
    # a reference of the file left in the law: an entry that uses it without naming it
    refs = {sym for e in E.values() for sym in e.refs}
    for law_i, _ in laws:
        left = sorted(str(v) for v in law_i.free_symbols & refs)
        if left:
            raise InputError(
                f"system {system}: the printed law {law_id} still has the references "
                f"{', '.join(left)}; name their entries in its refs"
            )
    return laws


def _printed_entries() -> dict:
    """The printed equations of the active project (its paper's), else the built-in paper's."""
    from pendgen.core.project import active
    from pendgen.paper.printed import builtin, load_strict

    proj = active()
    if proj is not None and proj.printed is not None:
        return load_strict(proj.printed, models=list(proj.models))
    return builtin()


def _reaching(controller: str, s, G: dict, xc_i):
    """``(v, xc_next)`` of the reaching law for one sliding variable."""
    if controller in ("stsmc", "stsmc-printed"):
        v = -G["lambda"] * ca.sqrt(ca.fabs(s)) * ca.sign(s) + xc_i
        return v, xc_i - G["Ts"] * G["W"] * ca.sign(s)
    phi = G["boundary_layer"]
    sw = ca.if_else(phi > 0, ca.fmin(1, ca.fmax(-1, s / ca.fmax(phi, 1e-300))), ca.sign(s))
    return -G["q"] * s - G["eta"] * sw, xc_i


@per_project
def controller_function(system: str, controller: str) -> ca.Function:
    """The CasADi function of one controller (see the module docstring).

    Returns
    -------
    casadi.Function
        ``<system>_<controller>_controller(y, xc, p, gains) -> (w, xc_next, s)``.
    """
    entry = check_names(system, [controller])
    plant = get_model(entry.plant_model)
    name = function_name(system, controller, "controller")
    ny = len(plant.states)
    y = ca.SX.sym("y", ny)
    nxc = entry.xc_size
    xc = ca.SX.sym("xc", nxc)
    p = ca.SX.sym("p", len(plant.params))
    gnames = gain_names(system, controller)
    gains = ca.SX.sym("gains", len(gnames))
    G = {n: gains[i] for i, n in enumerate(gnames)}
    table = {s: y[i] for i, s in enumerate(plant.states)}
    table.update({s: p[i] for i, s in enumerate(plant.params)})
    Y = {str(s): y[i] for i, s in enumerate(plant.states)}

    # The PD loop around the balance controller: (42) rotary, (105) spherical.
    cmd = {
        pd.command: -G[pd.rate_gain] * Y[f"{pd.coordinate}_dot"]
        - G[pd.position_gain] * Y[pd.coordinate]
        for pd in entry.outer_loop
    }
    if controller == "lqr":
        design = get_model(entry.design_model)
        xd = ca.vertcat(*[Y[s] for s in design.state_names])
        nu = len(design.inputs)
        nx = xd.shape[0]
        K = ca.reshape(gains[: nu * nx], nx, nu).T  # K stored row-major
        ud = -K @ xd
        s_out = ca.SX.zeros(nxc)
        xc_next = xc
        cmd.update({n: ud[i] for i, n in enumerate(design.input_names)})
    else:
        ss, xcs = [], []
        for i, model_name in enumerate(entry.sliding_models):
            if controller == "stsmc-printed":
                law, s_expr = _printed_laws(system)[i]
                # the paper's printed law is in the names of the paper's symbol map
                missing = sorted(
                    str(v) for v in law.free_symbols - {v_sym, k_sym, a_sym, b_sym}
                    if v not in table
                )
                if missing:
                    raise InputError(
                        f"system {system}: the printed law of stsmc-printed reads "
                        f"{', '.join(missing)}, which its model does not have (the printed "
                        "equations' symbol map names the model's symbols; drop stsmc-printed "
                        "from its controllers or map the symbols)"
                    )
            else:
                d = sliding_of(model_name)
                law, s_expr = d.control, d.s
            sym = dict(table)
            sym.update({k_sym: G["k"], a_sym: G["a"], b_sym: G["b"]})
            tr = Translator(sym)
            s_val = tr(s_expr)
            v, xn = _reaching(controller, s_val, G, xc[i])
            (command,) = get_model(model_name).input_names
            cmd[command] = Translator({**sym, v_sym: v})(law)
            ss.append(s_val)
            xcs.append(xn)
        s_out = ca.vertcat(*ss)
        xc_next = ca.vertcat(*xcs)
    w = ca.vertcat(*[cmd[n] for n in entry.commands])
    return ca.Function(
        name,
        [y, xc, p, gains],
        [w, xc_next, s_out],
        ["y", "xc", "p", "gains"],
        ["w", "xc_next", "s"],
    )


@dataclass(frozen=True)
class ControllerInfo:
    """Names of a controller function's entries, for the manifest and the simulator."""

    system: str
    controller: str
    y: list[str]
    xc: list[str]
    p: list[str]
    gains: list[str]
    w: tuple[str, ...] = COMMANDS


def controller_info(system: str, controller: str) -> ControllerInfo:
    """Entry names of ``controller_function(system, controller)``."""
    entry = check_names(system, [controller])
    plant = get_model(entry.plant_model)
    return ControllerInfo(
        system=system,
        controller=controller,
        y=plant.state_names,
        xc=[f"v1_{i}" for i in range(entry.xc_size)],
        p=plant.param_names,
        gains=gain_names(system, controller),
        w=entry.commands,
    )
