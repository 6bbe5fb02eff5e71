"""The engine's mathematics, tested by its properties on every model."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from sympy.physics import mechanics as me

from pendgen.symbolic.mechanics import LagrangianModel
from pendgen.symbolic.models import get_model

ALL = [
    "omni",
    "omni-forces",
    "rotary",
    "spherical",
    "cartpole",
    "cartpole-y",
    "rotary-plant",
    "rotary-plant-forces",
    "spherical-plant",
    "spherical-plant-forces",
]
rng = np.random.default_rng(20261212)


def random_params(model: LagrangianModel, size: int) -> dict:
    """Positive parameters with all inertias distinct (so a swapped inertia shows)."""
    out = {}
    for p in model.params:
        name = str(p)
        lo, hi = (9.0, 10.0) if name == "g" else (0.05, 1.5)
        if name == "n":
            lo, hi = 1.0, 5.0
        out[p] = rng.uniform(lo, hi, size)
    return out


def random_states(model: LagrangianModel, size: int) -> dict:
    # Angles within (-1.3, 1.3): the equations are singular only at +-pi/2 for some models.
    vals = {s: rng.uniform(-1.3, 1.3, size) for s in model.qs}
    vals.update({s: rng.uniform(-3, 3, size) for s in model.qds})
    vals.update({u: rng.uniform(-2, 2, size) for u in model.inputs})
    return vals


def numeric(expr, values: dict):
    syms = sorted(values, key=str)
    f = sp.lambdify(syms, expr, "numpy")
    return f(*[values[s] for s in syms])


def broadcast_matrix(mat: sp.Matrix, values: dict, size: int) -> np.ndarray:
    """Evaluate a matrix expression at ``size`` points: shape (size, rows, cols)."""
    out = np.empty((size, mat.rows, mat.cols))
    for i in range(mat.rows):
        for j in range(mat.cols):
            out[:, i, j] = np.broadcast_to(numeric(mat[i, j], values), (size,))
    return out


@pytest.mark.parametrize("name", ALL)
def test_mass_matrix_symmetric_positive_definite(name):
    model = get_model(name)
    M = model.mass_matrix
    assert (M - M.T).applyfunc(sp.simplify) == sp.zeros(*M.shape)
    N = 1000
    vals = {**random_params(model, N), **random_states(model, N)}
    Mn = broadcast_matrix(M, vals, N)
    eig = np.linalg.eigvalsh(Mn)
    assert eig.min() > 0, f"{name}: M not positive definite at some state (min eig {eig.min()})"


@pytest.mark.parametrize("name", ALL)
def test_energy_balance(name):
    """dE/dt along the derived dynamics equals the power of the generalized forces.

    ``Q`` comes from the force list through partial velocities and ``E`` from the bodies'
    kinetic and potential energy, both independent of the Lagrange engine.
    """
    model = get_model(name)
    N = 200
    vals = {**random_params(model, N), **random_states(model, N)}
    Mn = broadcast_matrix(model.mass_matrix, vals, N)
    Fn = broadcast_matrix(model.forcing, vals, N)[:, :, 0]
    qdd = np.linalg.solve(Mn, Fn[..., None])[..., 0]
    E = model.energy
    dE = np.zeros(N)
    for i, (q, qd) in enumerate(zip(model.qs, model.qds, strict=True)):
        dE += np.broadcast_to(numeric(sp.diff(E, q), vals), (N,)) * vals[qd]
        dE += np.broadcast_to(numeric(sp.diff(E, qd), vals), (N,)) * qdd[:, i]
    power = np.zeros(N)
    for i, qd in enumerate(model.qds):
        power += np.broadcast_to(numeric(model.generalized_forces[i], vals), (N,)) * vals[qd]
    scale = 1 + np.abs(dE) + np.abs(power)
    assert np.max(np.abs(dE - power) / scale) < 1e-9


def test_energy_conserved_without_input():
    """With the input at zero the rotary pendulum conserves energy (no forces at all)."""
    model = get_model("rotary")
    assert model.generalized_forces.subs({u: 0 for u in model.inputs}) == sp.zeros(2, 1)


def _rows(model, order):
    idx = {c: i for i, c in enumerate(model.coordinate_names)}
    return [model.equations[idx[c]] for c in order]


def test_rotary_is_restriction_of_full_plant():
    full = get_model("rotary-plant-forces")
    red = get_model("rotary")
    restricted = full.restricted({"x": 0, "y": 0})  # rows phi, beta
    kept = [c for c in full.coordinate_names if c not in ("x", "y")]
    for c, row in zip(kept, restricted, strict=True):
        target = _rows(red, [c])[0]
        assert sp.simplify(row - target) == 0, c


def test_spherical_is_restriction_of_full_plant():
    full = get_model("spherical-plant-forces")
    red = get_model("spherical")
    restricted = full.restricted({"phi": 0})
    kept = [c for c in full.coordinate_names if c != "phi"]
    for c, row in zip(kept, restricted, strict=True):
        target = _rows(red, [c])[0]
        assert sp.simplify(sp.expand_trig(row - target)) == 0, c


@pytest.mark.parametrize(
    "axis,fixed", [("cartpole", {"y": 0, "beta": 0}), ("cartpole-y", {"x": 0, "alpha": 0})]
)
def test_cartpoles_are_restrictions_of_spherical(axis, fixed):
    sph = get_model("spherical")
    cp = get_model(axis)
    restricted = sph.restricted(fixed)
    kept = [c for c in sph.coordinate_names if c not in fixed]
    assert kept == cp.coordinate_names
    for c, row in zip(kept, restricted, strict=True):
        assert sp.simplify(row - _rows(cp, [c])[0]) == 0, c


def test_restriction_of_spherical_is_invariant():
    """beta = 0 is invariant with Fy = 0: the restriction is a motion of the full model."""
    sph = get_model("spherical")
    subs = {
        sp.Symbol("beta", real=True): 0,
        sp.Symbol("beta_dot", real=True): 0,
        sp.Symbol("Fy", real=True): 0,
        sp.Symbol("y_dot", real=True): 0,
    }
    qdd = sph.accelerations().subs(subs)
    i_beta = sph.coordinate_names.index("beta")
    i_y = sph.coordinate_names.index("y")
    assert sp.simplify(qdd[i_beta]) == 0
    assert sp.simplify(qdd[i_y]) == 0


@pytest.mark.parametrize("plant", ["rotary-plant", "spherical-plant"])
def test_voltage_plant_is_force_plant_driven_by_the_omni_wheels(plant):
    """The voltage-driven plant equals the force-driven one with (Fx, Fy, tau) produced by
    the omni robot's wheel model: the drive is the omni model's, nothing else."""
    volt = get_model(plant)
    forces = get_model(f"{plant}-forces")
    omni = get_model("omni")
    Q_omni = omni.generalized_forces  # [Fx, Fy, tau] as functions of x_dot, y_dot, phi, u
    Fx, Fy, tau = forces.inputs
    driven = forces.equations.subs({Fx: Q_omni[0], Fy: Q_omni[1], tau: Q_omni[2]})
    diff = (volt.equations - driven).applyfunc(lambda e: sp.simplify(sp.expand(e)))
    assert diff == sp.zeros(*diff.shape)


def test_omni_forward_and_inverse_maps_invert_each_other():
    """B_w(phi) from the derived (6) is invertible and the inverse voltage map recovers u."""
    omni = get_model("omni")
    qdd = omni.mass_matrix.inv() * omni.forcing
    Bw = qdd.jacobian(omni.inputs)
    Aw = qdd.jacobian(omni.qds)
    assert sp.simplify(qdd - Aw * sp.Matrix(omni.qds) - Bw * sp.Matrix(omni.inputs)) == sp.zeros(
        3, 1
    )
    Binv = Bw.inv().applyfunc(sp.trigsimp)
    assert (Binv * Bw - sp.eye(3)).applyfunc(sp.simplify) == sp.zeros(3, 3)
    # Desired accelerations -> voltages -> accelerations again.
    ades = sp.Matrix(sp.symbols("ax ay aphi", real=True))
    u = Binv * (ades - Aw * sp.Matrix(omni.qds))
    back = (Aw * sp.Matrix(omni.qds) + Bw * u).applyfunc(sp.trigsimp)
    assert (back - ades).applyfunc(sp.simplify) == sp.zeros(3, 1)


@pytest.mark.parametrize("name", ["rotary", "cartpole", "cartpole-y"])
def test_linearization_matches_jacobian_of_accelerations(name):
    """SymPy's linearizer (what ``linearize`` uses) equals the jacobian of M^-1 F."""
    model = get_model(name)
    A, B = model.linearize()
    n = len(model.q)
    qdd = model.accelerations()
    at = {s: 0 for s in model.states + model.inputs}
    J = qdd.jacobian(model.states).subs(at).applyfunc(sp.simplify)
    assert A[:n, :] == sp.zeros(n, n).row_join(sp.eye(n))
    assert (A[n:, :] - J).applyfunc(sp.simplify) == sp.zeros(n, 2 * n)
    Ju = qdd.jacobian(model.inputs).subs(at)
    assert (B[n:, :] - Ju).applyfunc(sp.simplify) == sp.zeros(n, len(model.inputs))
    assert B[:n, :] == sp.zeros(n, len(model.inputs))


def test_unknown_model_is_input_error():
    from pendgen.core.errors import InputError

    with pytest.raises(InputError, match="unknown model"):
        get_model("double-pendulum")


def furuta_model() -> LagrangianModel:
    """A Furuta pendulum written only here: arm angle theta (actuated), rod angle alpha."""
    theta, alpha = me.dynamicsymbols("theta alpha")
    J, L, mp, lp, Jp, g = sp.symbols("J L mp lp Jp g", positive=True)
    tau = sp.Symbol("tau", real=True)
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", (theta, N.z))
    A.set_ang_vel(N, theta.diff() * N.z)
    O = me.Point("O")
    O.set_vel(N, 0)
    arm = me.RigidBody("arm", O, A, sp.Integer(1), (me.inertia(A, 0, 0, J), O))
    tip = O.locatenew("tip", L * A.x)
    tip.v2pt_theory(O, N, A)
    P = A.orientnew("P", "Axis", (alpha, A.x))
    G = tip.locatenew("G", lp * P.z)
    G.v2pt_theory(tip, N, P)
    rod = me.RigidBody("rod", G, P, mp, (me.inertia(P, Jp, Jp, 0), G))
    return LagrangianModel.from_dict(
        {
            "name": "furuta",
            "frame": N,
            "q": [alpha, theta],
            "bodies": [arm, rod],
            "potential": mp * g * G.pos_from(O).dot(N.z),
            "forcelist": [(A, tau * N.z)],
            "inputs": [tau],
            "params": [J, L, mp, lp, Jp, g],
        }
    )


def test_engine_on_a_model_written_in_the_test():
    model = furuta_model()
    M = model.mass_matrix
    assert (M - M.T).applyfunc(sp.simplify) == sp.zeros(2, 2)
    assert model.unactuated == [0]
    # Energy balance symbolically: dE/dt = tau * theta_dot.
    qdd = model.accelerations()
    E = model.energy
    dE = sum(sp.diff(E, q) * qd for q, qd in zip(model.qs, model.qds, strict=True))
    dE += sum(sp.diff(E, qd) * qdd[i] for i, qd in enumerate(model.qds))
    power = (model.generalized_forces.T * sp.Matrix(model.qds))[0]
    vals = {
        s: v
        for s, v in zip(
            sorted(dE.free_symbols | power.free_symbols, key=str),
            rng.uniform(0.2, 1.1, 20),
            strict=False,
        )
    }
    assert abs(float((dE - power).subs(vals))) < 1e-9
