"""The ``gains`` vector of a generated controller, from a validated gain table (no SymPy).

The LQR gain is python-control's ``lqr`` on the generated linearization of the system's
design model (``<design>_linearize`` at the upright), with the nominal parameters.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from pendgen.core.errors import InputError
from pendgen.core.gains import load_gains
from pendgen.core.params import Parameters, load_params
from pendgen.core.registry import check_names, function_name, model_function
from pendgen.runtime.loader import load, signature

__all__ = ["gain_names", "generated_linearization", "lqr_gain", "gain_vector"]


def gain_names(system: str, controller: str) -> list[str]:
    """Ordered names of the entries of the controller's ``gains`` input (from the manifest).

    Examples
    --------
    >>> gain_names("rotary", "stsmc")[:5]
    ['k', 'a', 'b', 'lambda', 'W']
    """
    check_names(system, [controller])
    return signature(function_name(system, controller, "controller"))["inputs"]["gains"]


def generated_linearization(system: str):
    """``(params) -> (A, B)``: the generated ``<design>_linearize`` of ``system`` at the upright.

    Parameters
    ----------
    system : str
        A registered system.

    Returns
    -------
    callable
        ``lin(params: Parameters) -> (A, B)``, ndarrays of shape (n_states, n_states) and
        (n_states, n_inputs).
    """
    name = model_function(check_names(system).design_model, "linearize")
    ports = signature(name)["inputs"]
    nx, nu = len(ports["x0"]), len(ports["u0"])
    fn = load(name)

    def lin(params: Parameters) -> tuple[np.ndarray, np.ndarray]:
        A, B = fn(np.zeros(nx), np.zeros(nu), params.vector(ports["p"]))
        return np.array(A), np.array(B)

    return lin


def lqr_gain(
    system: str, params: Parameters, Q: list[float] | np.ndarray, R: list[float] | np.ndarray
) -> np.ndarray:
    """LQR gain of the linearized design model at the upright, via python-control.

    Parameters
    ----------
    system : str
        A registered system.
    params : Parameters
        Nominal parameters.
    Q, R : sequence of float
        Diagonals of the state and input weights.

    Returns
    -------
    ndarray, shape (n_inputs, n_states)
    """
    import control

    check_names(system, ["lqr"])
    A, B = generated_linearization(system)(params)
    nx, nu = B.shape
    if len(Q) != nx or len(R) != nu:
        raise InputError(
            f"LQR weights of {system}: Q needs {nx} entries and R {nu}, got {len(Q)} and {len(R)}"
        )
    K, _, _ = control.lqr(A, B, np.diag(Q), np.diag(R))
    return np.asarray(K)


def gain_vector(
    system: str,
    controller: str,
    gains: Mapping | None = None,
    params: Parameters | None = None,
    *,
    Ts: float = 1e-3,
) -> np.ndarray:
    """The ``gains`` input of a controller function from a validated gain table.

    Parameters
    ----------
    system, controller : str
        Registered names.
    gains : dict, optional
        As returned by :func:`pendgen.core.gains.load_gains`; the defaults when omitted.
    params : Parameters, optional
        Nominal parameters (the LQR gain depends on them); the defaults when omitted.
    Ts : float
        Sample time [s] (the paper's 1 kHz).

    Returns
    -------
    ndarray
        In the order of :func:`gain_names`.
    """
    names = gain_names(system, controller)
    gains = gains if gains is not None else load_gains(system)
    values = {**gains["pd"], "Ts": Ts}
    if controller == "lqr":
        params = params if params is not None else load_params(system)
        K = lqr_gain(system, params, gains["lqr"]["Q"], gains["lqr"]["R"])
        # K_<input>_<state>, row-major, as the controller function reads them
        values.update(zip([n for n in names if n.startswith("K_")], K.ravel(), strict=True))
    else:
        values.update(gains["smc"] if controller == "smc" else gains["stsmc"])
    return np.array([values[n] for n in names], dtype=float)
