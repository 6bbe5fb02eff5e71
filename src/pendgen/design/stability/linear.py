"""Every controller's loop linearized at the upright equilibrium, and its eigenvalues.

:func:`linear_check` runs :func:`sliding_linear_check` (super-twisting and conventional SMC,
on each design model and, for a system with two sliding axes, on the coupled model),
:func:`lqr_linear_check` and :func:`pd_linear_check` (the decoupled outer PD loops).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from pendgen.core.errors import InputError
from pendgen.core.registry import get_model_entry, get_system
from pendgen.design.stability.derived import design, substitute
from pendgen.symbolic.models import get_model
from pendgen.symbolic.sliding import a as a_sym
from pendgen.symbolic.sliding import b as b_sym
from pendgen.symbolic.sliding import k as k_sym
from pendgen.symbolic.sliding import v as v_sym

__all__ = [
    "LinearResult",
    "linear_check",
    "sliding_linear_check",
    "lqr_linear_check",
    "pd_linear_check",
]


@dataclass(frozen=True)
class LinearResult:
    """Eigenvalues of one controller's loop linearized at the upright equilibrium.

    Attributes
    ----------
    controller : str
        ``stsmc``, ``smc``, ``lqr``, ``pd``.
    model : str
        The model the loop is linearized on.
    eigenvalues : list of complex
        Of the full linearized loop.
    decisive : list of complex
        The eigenvalues that decide local stability (for the super-twisting loop, without
        the marginal one along ``s``, which the finite-time reaching handles).
    stable : bool
        ``max Re(decisive) < 0``.
    predicted : list of complex
        For the sliding loops: roots of ``s^2 (s + b) + g1 k (s + a)`` (the reduced-order
        sliding dynamics) plus the surface pole; empty otherwise.
    what : str
        Precisely what is linearized.
    gain : list of list of float
        The linear state feedback ``u = -K x`` (LQR) or the control law's Jacobian
        ``u ~ J x`` (sliding).
    """

    controller: str
    model: str
    eigenvalues: list
    decisive: list
    stable: bool
    predicted: list
    what: str
    gain: list

    def as_dict(self) -> dict:
        """Return the result as JSON, complex numbers as ``[re, im]``."""

        def cx(z):
            return [float(np.real(z)), float(np.imag(z))]

        return {
            "controller": self.controller,
            "model": self.model,
            "eigenvalues": [cx(z) for z in self.eigenvalues],
            "decisive": [cx(z) for z in self.decisive],
            "predicted": [cx(z) for z in self.predicted],
            "max_real": float(max(np.real(self.decisive))) if self.decisive else None,
            "stable": self.stable,
            "what": self.what,
            "gain": self.gain,
        }


def _jacobian_at_zero(fun: Callable, n: int) -> np.ndarray:
    """Jacobian at 0 by complex step (exact to rounding for analytic ``fun``)."""
    h = 1e-30
    J = np.zeros(n)
    for j in range(n):
        x = np.zeros(n, dtype=complex)
        x[j] = 1j * h
        val = complex(fun(x))
        if not np.isfinite(val):  # pragma: no cover - fall back to central differences
            e = np.zeros(n)
            e[j] = 1e-7
            J[j] = (float(fun(e)) - float(fun(-e))) / 2e-7
        else:
            J[j] = val.imag / h
    return J


def _linearized(model, params: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Return ``A, B`` of ``model`` linearized at the upright, at the parameter values."""
    A, B = model.linearize()
    return (
        np.array(substitute(A, params).evalf(), dtype=float),
        np.array(substitute(B, params).evalf(), dtype=float),
    )


def _sorted(eigs) -> list:
    return sorted((complex(z) for z in eigs), key=lambda z: (z.real, z.imag))


def _sliding_feedback(
    model_name: str, params: Mapping[str, float], k: float, a: float, b: float, c: float
) -> np.ndarray:
    """Jacobian at 0 of the control law with ``v = -c s``, on the model's state order."""
    model, _, sd = design(model_name)
    gv = {k_sym: k, a_sym: a, b_sym: b}
    law = substitute(sd.control.subs(v_sym, -c * sd.s).subs(gv), params)
    fun = sp.lambdify([model.states], law, "numpy")
    return _jacobian_at_zero(lambda x: fun(list(x)), len(model.states))


def sliding_linear_check(
    system: str,
    params: Mapping[str, float],
    k: float,
    a: float,
    b: float,
    c: float,
    controller: str,
    *,
    pd: Mapping[str, float] | None = None,
) -> list[LinearResult]:
    """Linearize the sliding-mode loop at upright, per design model and on the coupled model.

    The control law is the derived one
    (:attr:`~pendgen.symbolic.sliding.SlidingDesign.control`) with
    ``v = -c s``: the equivalent control (``s' = 0``) plus a linear reaching term. On the
    design model ``s' = -c s`` exactly, so the linear loop's eigenvalues are ``-c`` (the surface
    pole) and the three of the sliding dynamics, the roots of ``s^2 (s + b) + g1 k (s + a)`` =
    ``1 + g1 G0`` (the Lur'e system (55)-(57) with ``psi`` replaced by its slope ``g1`` at 0).
    ``c = 0`` is the super-twisting case: the term ``-lambda |s|^(1/2) sgn s + v1`` is not
    differentiable at ``s = 0``, so only the equivalent control is linearized; the eigenvalue 0
    along ``s`` is left to the finite-time reaching and only the sliding dynamics decide.

    Parameters
    ----------
    system : str
        A declared system (a built-in one or the active project's).
    params : mapping
    k, a, b : float
    c : float
        Linear reaching gain (``q`` of the conventional SMC; 0 for the super-twisting).
    controller : str
        Label.
    pd : mapping, optional
        The PD gains (``[<system>.pd]``): on a coupled model with more inputs than sliding
        laws (the off-centre mount's yaw torque) the PD loop closes the remaining inputs.

    Returns
    -------
    list of LinearResult
        One per design model; for a system with two sliding axes also the loop on the
        coupled design model with both axes' laws (and the PD loop on any other input).
    """
    entry = get_system(system)
    out = []
    gains_by_model = {}
    for name in entry.sliding_models:
        model, _, sd = design(name)
        An, Bn = _linearized(model, params)
        J = _sliding_feedback(name, params, k, a, b, c)
        gains_by_model[name] = J
        eig = _sorted(np.linalg.eigvals(An + Bn @ J[None, :]))
        g1 = float(substitute(sd.g1, params))
        red = _sorted(np.roots([1.0, b, g1 * k, g1 * k * a]))
        predicted = _sorted([*red, -c])
        if c > 0:
            decisive = eig
        else:
            # drop the eigenvalue closest to 0 (the s direction)
            i0 = int(np.argmin(np.abs(eig)))
            decisive = [z for i, z in enumerate(eig) if i != i0]
        stable = bool(max(z.real for z in decisive) < 0)
        what = (
            f"{name} model, u = derived control law with v = -{c:g} s (equivalent control + "
            "linear reaching); eigenvalues = {-c} + roots of s^2 (s+b) + g1 k (s+a)"
            if c > 0
            else f"{name} model, u = equivalent control (v = 0; the super-twisting term is not "
            "differentiable at s = 0): eigenvalue 0 along s (finite-time reaching), the others "
            "= roots of s^2 (s+b) + g1 k (s+a), the linear sliding dynamics"
        )
        out.append(
            LinearResult(controller, name, eig, decisive, stable, predicted, what, [J.tolist()])
        )
    if len(entry.sliding_models) > 1:  # the axes' laws together on the coupled model
        model = get_model(entry.design_model)
        An, Bn = _linearized(model, params)
        Kc = np.zeros((len(model.inputs), len(model.states)))
        names, inputs = model.state_names, model.input_names
        for name in entry.sliding_models:  # each law in the row of the input it commands
            dm = design(name)[0]
            (command,) = dm.input_names
            for j, nm in enumerate(dm.state_names):
                Kc[inputs.index(command), names.index(nm)] = gains_by_model[name][j]
        for axis in entry.outer_loop:  # the PD loop closes any other input of the model
            if axis.command in inputs and pd is not None:
                row = inputs.index(axis.command)
                Kc[row, names.index(axis.coordinate)] = -pd[axis.position_gain]
                Kc[row, names.index(f"{axis.coordinate}_dot")] = -pd[axis.rate_gain]
        eig = _sorted(np.linalg.eigvals(An + Bn @ Kc))
        if c > 0:
            decisive = eig
        else:
            # drop one eigenvalue closest to 0 per axis (the s directions)
            idx = np.argsort(np.abs(eig))[: len(entry.sliding_models)]
            decisive = [z for i, z in enumerate(eig) if i not in set(idx.tolist())]
        stable = bool(max(z.real for z in decisive) < 0)
        pred = sorted((z for r in out for z in r.predicted), key=lambda z: (z.real, z.imag))
        printed = get_model_entry(entry.design_model).printed_as
        sliding = " and ".join(design(n)[0].input_names[0] for n in entry.sliding_models)
        # the paper's words for the laws and the PD loop, as the declaration gives them
        laws = dict.fromkeys(get_model_entry(n).printed_law for n in entry.sliding_models)
        law = " and ".join(x for x in laws if x) or "sliding laws"
        closing = [a for a in entry.outer_loop if a.command in inputs]
        closed = [a.command for a in closing]
        eqs = " and ".join(dict.fromkeys(a.printed for a in closing if a.printed))
        out.append(
            LinearResult(
                controller,
                entry.design_model,
                eig,
                decisive,
                stable,
                pred,
                f"coupled {entry.design_model} model{' ' + printed if printed else ''} linearized "
                f"at upright, {sliding} from the per-axis {law}"
                + (" with v = 0" if c == 0 else f" with v = -{c:g} s")
                + (
                    f", {' and '.join(closed)} from the PD loop{' ' + eqs if eqs else ''}"
                    if closed and pd
                    else ""
                ),
                Kc.tolist(),
            )
        )
    return out


def lqr_linear_check(
    system: str, params: Mapping[str, float], Q: Sequence[float], R: Sequence[float]
) -> LinearResult:
    """Check the LQR on the linearized design model, ``K = control.lqr(A, B, diag(Q), diag(R))``.

    The model is the system's design model: ``rotary`` (x = [beta, phi, beta_dot, phi_dot]) or
    ``spherical`` (x = [x, alpha, y, beta, x_dot, alpha_dot, y_dot, beta_dot]); the loop
    ``A - B K``.

    Parameters
    ----------
    system : str
        A declared system (a built-in one or the active project's).
    params : mapping
        Parameter values.
    Q, R : sequence of float
        Diagonals of the weights, one per state and per input.

    Returns
    -------
    LinearResult

    Raises
    ------
    InputError
        ``Q`` or ``R`` of the wrong length.
    """
    import control  # python-control only for this check: keeps the import light

    model = get_model(get_system(system).design_model)
    An, Bn = _linearized(model, params)
    if len(Q) != An.shape[0] or len(R) != Bn.shape[1]:
        raise InputError(f"lqr: Q needs {An.shape[0]} and R {Bn.shape[1]} entries")
    K, _, _ = control.lqr(An, Bn, np.diag(Q), np.diag(R))
    K = np.asarray(K, dtype=float)
    eig = _sorted(np.linalg.eigvals(An - Bn @ K))
    return LinearResult(
        "lqr",
        system,
        eig,
        eig,
        bool(max(z.real for z in eig) < 0),
        [],
        f"{system} model linearized at upright, u = -K x, K = control.lqr(A, B, diag(Q), "
        f"diag(R)), x = {model.state_names}",
        K.tolist(),
    )


def pd_linear_check(
    system: str, params: Mapping[str, float], pd: Mapping[str, float]
) -> list[LinearResult]:
    """Check the decoupled PD loops around the balance controller.

    Per axis of the declared outer loop, by its ``motion``: a translation (``Mt s^2 + K1 s +
    K2``, the robot with the pendulum as one mass) or a rotation (``ICzz s^2 + K1 s + K2``,
    the robot's yaw inertia); the text quotes the paper's equation where the declaration
    gives one (``printed``).

    Parameters
    ----------
    system : str
        A declared system (a built-in one or the active project's).
    params : mapping
        Parameter values (``Mt`` or ``ICzz`` among them).
    pd : mapping
        The gains' ``pd`` table.

    Returns
    -------
    list of LinearResult
        One per decoupled loop.
    """
    out = []
    for axis in get_system(system).outer_loop:
        K1, K2_ = float(pd[axis.rate_gain]), float(pd[axis.position_gain])
        q = axis.coordinate
        eig = _sorted(np.roots([float(params[axis.inertia]), K1, K2_]))
        eq = f"{axis.printed} " if axis.printed else ""  # the paper's equation, if declared
        law = f"{axis.command} = -{axis.rate_gain} {q}_dot - {axis.position_gain} {q}"
        if axis.rotation:  # a torque loop on the yaw inertia
            label = f"rotation-{q}"
            what = (
                f"{eq}{law} on {axis.inertia} {q}'' = {axis.command} "
                "(rotation decoupled at upright)"
            )
        else:  # a force loop on the robot with the pendulum as one mass
            label = f"translation-{q}"
            what = (
                f"{eq}{law} on {axis.inertia} {q}'' = {axis.command}; decoupled from the pendulum "
                "in the design model (robot centre fixed)"
            )
        ok = bool(max(z.real for z in eig) < 0)
        out.append(LinearResult("pd", label, eig, eig, ok, [], what, [[K1, K2_]]))
    return out


def linear_check(
    system: str, params: Mapping[str, float], gains: Mapping[str, Mapping]
) -> list[LinearResult]:
    """Linearize every controller's loop at upright (see the ``*_linear_check`` functions).

    Parameters
    ----------
    system : str
        A declared system (a built-in one or the active project's).
    params : mapping
        Parameter values.
    gains : mapping
        As returned by :func:`~pendgen.core.gains.load_gains`.

    Returns
    -------
    list of LinearResult
        ``stsmc`` (v = 0), ``smc`` (v = -q s), ``lqr`` and ``pd``.
    """
    entry = get_system(system)  # InputError naming the known systems
    out = []
    if "stsmc" in gains and entry.sliding_models:
        st = gains["stsmc"]
        out += sliding_linear_check(
            system, params, st["k"], st["a"], st["b"], 0.0, "stsmc", pd=gains["pd"]
        )
    if "smc" in gains and entry.sliding_models:
        sm = gains["smc"]
        out += sliding_linear_check(
            system, params, sm["k"], sm["a"], sm["b"], float(sm["q"]), "smc", pd=gains["pd"]
        )
    if "lqr" in gains:
        out.append(lqr_linear_check(system, params, gains["lqr"]["Q"], gains["lqr"]["R"]))
    out += pd_linear_check(system, params, gains["pd"])
    return out
