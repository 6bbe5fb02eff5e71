"""Controllers and the compiled closed loop (issue 5)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

import pendgen
from pendgen.build import closed_loop as cl
from pendgen.build.controllers import gain_names
from pendgen.cli import main
from pendgen.core.errors import InputError
from pendgen.core.gains import load_gains
from pendgen.core.loop import CHUNK, SCENARIO_ENTRIES
from pendgen.core.params import load_params
from pendgen.core.registry import CONTROLLERS, get_system
from pendgen.core.scenarios import load_scenario
from pendgen.runtime.gains import gain_vector
from pendgen.sim.batch import simulate_many
from pendgen.sim.simulation import initial_state, simulate
from pendgen.symbolic.models import get_model

rng = np.random.default_rng(5)


def _design_ode(model: str) -> ca.Function:
    # The serialized (VM) form: compiled externals carry no derivatives, and AD is the point.
    return pendgen.load(f"{model.replace('-', '_')}_ode", compiled=False)


@pytest.mark.parametrize(
    "system,controller",
    [("rotary", "stsmc"), ("rotary", "smc"), ("spherical", "stsmc"), ("spherical", "smc")],
)
def test_sliding_identity_on_design_model(system, controller):
    """At random states the generated controller makes ds/dt = v exactly on the design model.

    ds/dt comes from automatic differentiation of the controller's s output, times the
    generated design-model dynamics driven by the controller's own output.
    """
    ctrl = pendgen.load(f"{system}_{controller}_controller", compiled=False)
    plant = get_model(get_system(system).plant_model)
    P = load_params(system)
    p = np.array(P.vector(plant.param_names))
    G = load_gains(system)
    g = gain_vector(system, controller, G, P)
    names = gain_names(system, controller)
    gd = dict(zip(names, g, strict=True))
    y = ca.MX.sym("y", len(plant.states))
    xc = ca.MX.sym("xc", ctrl.size1_in(1))
    w, _, s = ctrl(y, xc, p, g)
    ny = {n: i for i, n in enumerate(plant.state_names)}
    # (design model, index of its input in w = [Fx, Fy, tau])
    axes = [("rotary", 2)] if system == "rotary" else [("cartpole", 0), ("cartpole-y", 1)]
    for axis_i, (model, w_i) in enumerate(axes):
        design = get_model(model)
        # The Y cart-pole is the X one with (y, beta, Ipxx) for (x, alpha, Ipyy).
        ode = _design_ode("cartpole" if model == "cartpole-y" else model)
        xd = ca.vertcat(*[y[ny[n]] for n in design.state_names])
        pd = np.array(P.vector(design.param_names))
        xdot = ode(xd, w[w_i], pd)
        # dy/dt restricted to the design model's coordinates (others held at rest).
        ydot = ca.MX.zeros(len(plant.states))
        for i, n in enumerate(design.state_names):
            ydot[ny[n]] = xdot[i]
        si = s[axis_i]
        sdot = ca.jtimes(si, y, ydot)
        f = ca.Function("f", [y, xc], [si, sdot])
        for _ in range(50):
            yv = np.zeros(len(plant.states))
            for n in design.state_names:
                yv[ny[n]] = rng.uniform(-0.4, 0.4) if not n.endswith("_dot") else rng.uniform(-1, 1)
            xcv = rng.uniform(-1, 1, ctrl.size1_in(1))
            sv, sdv = (float(v) for v in f(yv, xcv))
            if controller == "stsmc":
                v = -gd["lambda"] * math.sqrt(abs(sv)) * np.sign(sv) + xcv[axis_i]
            else:
                v = -gd["q"] * sv - gd["eta"] * np.sign(sv)
            assert abs(sdv - v) <= 1e-9 * (1 + abs(v)), (model, sv, sdv, v)


@pytest.mark.parametrize("system", ["rotary", "spherical"])
def test_compiled_loop_equals_python_loop(system):
    """The compiled chunk equals a plain Python loop over the generated step function."""
    chunk = pendgen.load(f"{system}_stsmc_chunk")
    step = pendgen.load(f"{system}_stsmc_step")
    sc = load_scenario(system, "disturbance")
    c = np.array([sc["c"][k] for k in SCENARIO_ENTRIES])
    P = load_params(system)
    p = np.array(P.vector(cl.layout(system).p))
    g = gain_vector(system, "stsmc")
    S0 = initial_state(system, sc["x0"], sc["c"])
    S_end, Y, Y_next = chunk(S0, p, p, g, c)
    S = S0
    rows = []
    for _ in range(CHUNK):
        S, y = step(S, p, p, g, c)
        rows.append(np.array(y).ravel())
    Yp = np.array(rows).T
    assert np.max(np.abs(np.array(Y) - Yp)) < 1e-9
    # S holds +-inf in the steady-state accumulators before the window opens.
    np.testing.assert_allclose(np.array(S_end).ravel(), np.array(S).ravel(), rtol=0, atol=1e-9)
    # Y_next: the step's outputs from the chunk's own final state, the same machine code
    _, y_after = step(S_end, p, p, g, c)
    assert np.array_equal(np.array(Y_next), np.array(y_after))


@pytest.mark.parametrize("system", ["rotary", "spherical"])
@pytest.mark.parametrize("controller", ["stsmc", "smc", "lqr"])
def test_all_controllers_balance_nominal(system, controller):
    r = simulate(system, controller, "nominal", duration=5.0)
    assert not r.fell
    for q in cl.layout(system).pendulum:
        assert abs(r.signals[q][-1]) < math.radians(0.5), (q, r.signals[q][-1])
    assert np.all(np.isfinite(np.vstack(list(r.signals.values()))))


def test_start_beyond_fall_limit_reports_a_fall():
    r = simulate("rotary", "lqr", "nominal", duration=2.0, x0={"beta": 1.4})
    assert r.fell and r.metrics["t_fell"] is not None
    assert r.t[-1] < 0.01  # the run ends at the first sample
    assert np.all(np.isfinite(r.signals["beta"]))


def test_batch_equals_single_runs():
    """The threaded batch gives the same final loop state as single compiled runs."""
    betas = np.array([0.02, -0.05, 0.1])
    b = simulate_many("rotary", "smc", {"beta": betas}, duration=1.0, x0={})
    for i, beta in enumerate(betas):
        r = simulate("rotary", "smc", "nominal", duration=1.0, x0={"beta": float(beta)})
        assert b.fell[i] == r.fell
        assert abs(b.metrics["max_abs"]["beta"][i] - max(abs(r.signals["beta"]))) < 1e-12


def test_simulate_cli_writes_outputs(tmp_path):
    out = tmp_path / "run"
    rc = main(
        [
            "simulate",
            "--system",
            "rotary",
            "--controller",
            "smc",
            "--duration",
            "1",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["fell"] is False and "max_deviation" in m["metrics"]
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert "beta [rad]" in header and "u1 [V]" in header
    for f in ("angles.png", "position.png", "trajectory.png", "trajectory.npz"):
        assert (out / f).stat().st_size > 0
    assert not list(out.glob(".*tmp*"))


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--system", "double", "--controller", "smc"], "unknown system"),
        (["--system", "rotary", "--controller", "pid"], "unknown controller"),
        (["--system", "rotary", "--controller", "smc", "--scenario", "windy"], "unknown scenario"),
        (["--system", "rotary", "--controller", "smc", "--x0", "gamma=1"], "unknown initial state"),
    ],
)
def test_simulate_bad_input(argv, needle):
    r = subprocess.run(
        [sys.executable, "-m", "pendgen", "simulate", *argv], capture_output=True, text=True
    )
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr and "Traceback" not in r.stderr


def test_gain_file_missing_key(tmp_path):
    from pendgen.core.gains import default_gains_path

    text = default_gains_path().read_text().replace("lambda = ", "lambda_ = ")
    bad = tmp_path / "g.toml"
    bad.write_text(text)
    with pytest.raises(InputError, match="lambda"):
        simulate("rotary", "stsmc", gains=bad, duration=1.0)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pendgen",
            "simulate",
            "--system",
            "rotary",
            "--controller",
            "stsmc",
            "--gains",
            str(bad),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and str(bad) in r.stderr and "Traceback" not in r.stderr


def test_destabilizing_gains_fall_with_exit_1(tmp_path):
    """A sliding surface with the wrong balance (b tiny, k huge) loses the pendulum."""
    r = simulate("rotary", "smc", gains={"smc": {"k": 500.0, "b": 0.01}}, duration=3.0)
    assert r.fell
    rc = main(
        [
            "simulate",
            "--system",
            "rotary",
            "--controller",
            "smc",
            "--duration",
            "3",
            "--x0",
            "beta=1.35",
        ]
    )
    assert rc == 1


def test_every_combination_is_registered():
    names = set(pendgen.list_functions())
    for system in ("rotary", "spherical"):
        for c in CONTROLLERS:
            base = f"{system}_{c.replace('-', '_')}"
            for kind in ("controller", "step", "chunk", "run", "batch"):
                assert f"{base}_{kind}" in names
