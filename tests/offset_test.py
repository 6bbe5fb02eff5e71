"""The off-centre spherical mount (issue 15): properties of the model and its closed loop."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import pendgen
from pendgen.core.params import load_params
from pendgen.core.registry import function_name, get_system, model_function
from pendgen.runtime.loader import load, signature
from pendgen.symbolic.models import get_model

SYSTEM = "spherical-offset"
RNG = np.random.default_rng(15)


def _params(model: str, **over) -> np.ndarray:
    p = load_params(SYSTEM, {k: v for k, v in over.items() if k != "Rc"})
    values = {**p.values, **over}
    return np.array([values[n] for n in signature(model_function(model, "ode"))["inputs"]["p"]])


def _random_states(n: int, names: list[str]) -> np.ndarray:
    """Angles within +-1.4 rad (away from the gimbal's cos = 0), positions and rates +-2."""
    return RNG.uniform(-1.4, 1.4, (n, len(names))) * np.where(
        [s in ("alpha", "beta", "phi") for s in names], 1.0, 1.5
    )


def test_centred_and_yaw_held_is_the_spherical_model_symbolically():
    off = get_model(SYSTEM)
    sph = get_model("spherical")
    rows = off.restricted({"phi": 0}).subs(sp.Symbol("Rc", positive=True), 0)
    kept = [c for c in off.coordinate_names if c != "phi"]
    for c, row in zip(kept, rows, strict=True):
        target = sph.equations[sph.coordinate_names.index(c)]
        assert sp.simplify(sp.expand_trig(row - target)) == 0, c


def test_centred_and_yaw_held_is_the_spherical_ode_numerically():
    """With Rc = 0, phi = phi' = 0 and phi'' held at 0 (the yaw row dropped), the generated
    x, y, alpha, beta accelerations equal ``spherical_ode`` at random states to 1e-12."""
    mass, bias, inp = (load(model_function(SYSTEM, k)) for k in ("mass", "bias", "input_matrix"))
    sph = load(model_function("spherical", "ode"))
    s_sig = signature(model_function("spherical", "ode"))["inputs"]
    o_names = signature(model_function(SYSTEM, "ode"))["inputs"]["x"]
    q = [n for n in o_names if not n.endswith("_dot")]
    keep = [i for i, n in enumerate(q) if n != "phi"]
    p_off = _params(SYSTEM, Rc=0.0)
    p_sph = load_params("spherical").vector(s_sig["p"])
    worst = 0.0
    for xs in _random_states(200, s_sig["x"]):
        named = dict(zip(s_sig["x"], xs, strict=True))
        u = RNG.uniform(-5, 5, 2)
        x_off = np.array([named.get(n, 0.0) for n in o_names])
        M = np.array(mass(x_off, p_off))[np.ix_(keep, keep)]
        rhs = np.array(inp(x_off, p_off)) @ [*u, 0.0] - np.array(bias(x_off, p_off)).ravel()
        qdd = dict(zip([q[i] for i in keep], np.linalg.solve(M, rhs[keep]), strict=True))
        ref = np.array(sph(xs, u, p_sph)).ravel()
        n = len(s_sig["x"]) // 2
        got = np.concatenate([xs[n:], [qdd[c] for c in s_sig["x"][:n]]])
        worst = max(worst, np.abs(got - ref).max() / max(1.0, np.abs(ref).max()))
    assert worst < 1e-12


def test_the_offset_couples_the_yaw_with_beta():
    """A yaw torque at the upright tips the rod backwards (beta'' < 0) only off-centre, in
    proportion to Rc (the pivot accelerates along the body y axis)."""
    f = load(model_function(SYSTEM, "ode"))
    names = signature(model_function(SYSTEM, "ode"))["outputs"]["xdot"]
    i_beta, i_phi = names.index("beta_ddot"), names.index("phi_ddot")
    out = {}
    for rc in (0.0, 0.03, 0.06):
        xdot = np.array(f(np.zeros(10), [0.0, 0.0, 1.0], _params(SYSTEM, Rc=rc))).ravel()
        out[rc] = xdot[i_beta] / xdot[i_phi]
    assert out[0.0] == pytest.approx(0.0, abs=1e-14)
    assert out[0.03] < 0 and out[0.06] == pytest.approx(2 * out[0.03], rel=1e-9)


def test_energy_is_conserved_with_zero_input():
    f = load(model_function(SYSTEM, "ode"))
    energy = load(model_function(SYSTEM, "energy"))
    names = signature(model_function(SYSTEM, "ode"))["inputs"]["x"]
    p = _params(SYSTEM)
    x0 = _random_states(1, names)[0] * 0.5
    sol = solve_ivp(
        lambda t, x: np.array(f(x, np.zeros(3), p)).ravel(),
        (0.0, 2.0),
        x0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        dense_output=False,
        t_eval=np.linspace(0, 2.0, 41),
    )
    assert sol.success
    E = np.array([float(energy(x, p)) for x in sol.y.T])
    # the motion is not trivial: kinetic and potential energy are exchanged
    assert np.ptp(sol.y[names.index("beta")]) > 0.05
    assert np.abs(E - E[0]).max() < 1e-8 * max(1.0, abs(E[0]))


def test_motor_back_emf_only_removes_energy():
    """The plant with the voltages at zero: the wheels' back-EMF brakes, dE/dt <= 0."""
    f = load(model_function("spherical-offset-plant", "ode"))
    energy = load(model_function("spherical-offset-plant", "energy"))
    names = signature(model_function("spherical-offset-plant", "ode"))["inputs"]["x"]
    p = _params("spherical-offset-plant")
    for x in _random_states(50, names):
        xdot = np.array(f(x, np.zeros(3), p)).ravel()
        h = 1e-6
        dE = (float(energy(x + h * xdot, p)) - float(energy(x - h * xdot, p))) / (2 * h)
        assert dE <= 1e-6 * max(1.0, abs(float(energy(x, p))))


def test_voltage_plant_is_the_force_model_driven_by_the_wheels():
    """The inverse map's voltages make the motor plant move as the force model under w."""
    plant = load(model_function("spherical-offset-plant", "ode"))
    forces = load(model_function(SYSTEM, "ode"))
    inverse = load(function_name(SYSTEM, None, "inverse_map"))
    names = signature(model_function(SYSTEM, "ode"))["inputs"]["x"]
    p_plant, p_force = _params("spherical-offset-plant"), _params(SYSTEM)
    for x in _random_states(50, names):
        w = RNG.uniform(-5, 5, 3)
        u = np.array(inverse(x, w, p_plant)).ravel()
        a = np.array(plant(x, u, p_plant)).ravel()
        b = np.array(forces(x, w, p_force)).ravel()
        assert np.abs(a - b).max() < 1e-9 * max(1.0, np.abs(b).max())


def test_mass_matrix_is_spd_at_random_states():
    mass = load(model_function(SYSTEM, "mass"))
    names = signature(model_function(SYSTEM, "mass"))["inputs"]["x"]
    X = _random_states(1000, names)
    rcs = RNG.uniform(0.0, load_params(SYSTEM)["Lc"], 1000)
    P = np.array([_params(SYSTEM, Rc=rc) for rc in rcs])
    Ms = np.array(mass.map(1000)(X.T, P.T)).reshape(5, 1000, 5).transpose(1, 0, 2)
    assert np.abs(Ms - Ms.transpose(0, 2, 1)).max() < 1e-12
    assert np.linalg.eigvalsh(Ms).min() > 0


def test_registry_entry_matches_the_derived_model():
    entry = get_system(SYSTEM)
    design = get_model(entry.design_model)
    assert entry.lqr_weights == (len(design.state_names), len(design.inputs))
    assert design.input_names == ["Fx", "Fy", "tau"]
    assert signature(model_function(SYSTEM, "ode"))["inputs"]["p"] == [
        "g",
        "M",
        "m",
        "l",
        "Rc",
        "Ipxx",
        "Ipyy",
        "Ipzz",
        "Iczz",
    ]


@pytest.mark.slow
def test_nominal_scenario_balances_at_the_default_offset():
    """At least one controller balances (every one is recorded): not fallen, and both
    angles within 1 deg over the steady-state window."""
    balanced = {}
    for controller in get_system(SYSTEM).controllers:
        r = pendgen.simulate(SYSTEM, controller, scenario="nominal")
        ss = r.t >= 5.0
        small = all(np.abs(r.signals[q][ss]).max() < np.radians(1) for q in ("alpha", "beta"))
        balanced[controller] = (not r.fell) and small
    assert any(balanced.values()), balanced


@pytest.mark.slow
def test_offset_study_yaw_grows_with_the_offset():
    """The report's study: the nominal run's peak yaw is (near) zero centred and grows off
    centre (the coupling is the offset's), leans are within the search range, and the
    section has one row per offset and controller."""
    from pendgen.report.offset import RC_CENTRED, offset_md, offset_study

    lc = load_params(SYSTEM)["Lc"]
    s = offset_study(offsets=[RC_CENTRED, lc], controllers=["lqr"], tol=np.radians(5.0))
    yaw = s.yaw_nominal_deg["lqr"]
    assert yaw[1] > 10 * yaw[0]
    assert all(0.0 <= v < 75.0 for v in s.lean_deg["lqr"])
    table = [line for line in offset_md(s) if line.startswith("| ")]
    assert len(table[0].splitlines()) == 2 + 2  # header, rule, two rows
