"""simulate_many: per-run inputs, bit-identity with simulate and across threads, clear errors,
and the zero-order-hold convention of recorded signals (a replay through the generated plant).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import pendgen
from pendgen.core.errors import InputError
from pendgen.core.loop import N_SUB, rk_step
from pendgen.core.params import load_params
from pendgen.core.registry import get_system, model_function
from pendgen.runtime.layout import layout
from pendgen.sim.batch import simulate_many


def _same(a, b) -> bool:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


@pytest.mark.parametrize(
    ("system", "controller", "scenario", "sensors"),
    [
        ("rotary", "stsmc", "disturbance", "ideal"),
        ("spherical", "lqr", "nominal", "encoders"),
        ("rotary", "smc", "large-angle", "ideal"),  # falls
    ],
)
def test_simulate_is_the_one_run_case_bit_for_bit(system, controller, scenario, sensors):
    r = pendgen.simulate(system, controller, scenario, duration=2.0, sensors=sensors)
    b = simulate_many(
        system, controller, {}, scenario=scenario, duration=2.0, sensors=sensors, signals="all"
    )
    m = pendgen.simulate_many(
        system, controller, {}, scenario=scenario, duration=2.0, sensors=sensors
    )
    assert b.n == 1 and b.fell[0] == r.fell == m.fell[0]
    k = int(b.samples[0])
    assert _same(b.t[:k], r.t)
    for name, v in r.signals.items():
        assert _same(b.signals[name][0, :k], v), name
    # every metric: simulate's numbers (None where there is none) are the batch's (NaN)
    def nan(v, pair=False):
        return v if v is not None else [np.nan, np.nan] if pair else np.nan

    for key in ("max_abs", "max_deviation", "chattering", "settling_time", "steady_state_range"):
        assert r.metrics[key].keys() == m.metrics[key].keys() == b.metrics[key].keys()
        for q, v in r.metrics[key].items():
            assert _same(nan(v, key == "steady_state_range"), m.metrics[key][q][0]), (key, q)
            assert _same(m.metrics[key][q][0], b.metrics[key][q][0]), (key, q)
    assert _same(nan(r.metrics["t_fell"]), m.metrics["t_fell"][0])
    assert r.metrics["control_effort"] == m.metrics["control_effort"][0]


def test_per_run_parameters_and_gains_equal_single_runs():
    cases = {
        "beta": [0.03, 0.05, -0.04],
        "m": [0.2, 0.25, 0.3],
        "W": [40.0, 60.0, 80.0],
        "nominal.l": [0.2, 0.22, 0.18],
    }
    b = simulate_many("rotary", "stsmc", cases, scenario="disturbance", duration=2.0)
    for i in range(3):
        r = pendgen.simulate(
            "rotary",
            "stsmc",
            "disturbance",
            duration=2.0,
            x0={"beta": cases["beta"][i]},
            params={"m": cases["m"][i]},
            gains={"stsmc": {"W": cases["W"][i]}},
            nominal_params={"m": cases["m"][i], "l": cases["nominal.l"][i]},
        )
        assert r.metrics["max_abs"]["beta"] == b.metrics["max_abs"]["beta"][i]
        assert r.metrics["control_effort"] == b.metrics["control_effort"][i]
    # every input is resolved and recorded
    assert np.array_equal(b.cases["W"], cases["W"])
    assert np.array_equal(b.cases["nominal.m"], cases["m"])  # nominal defaults to the truth
    assert np.array_equal(b.cases["nominal.l"], cases["nominal.l"])
    assert b.cases["l"][0] == load_params("rotary")["l"]


def test_scenario_constants_per_case():
    b = simulate_many(
        "rotary", "stsmc", {"d_tau": [0.0, 0.1, 0.2]}, scenario="disturbance", duration=2.0
    )
    e = b.metrics["control_effort"]
    assert e[0] < e[1] < e[2]  # a larger disturbance costs more effort
    r = pendgen.simulate("rotary", "stsmc", "nominal", duration=2.0)
    assert r.metrics["control_effort"] == e[0]  # no disturbance: the nominal scenario


def test_lqr_weights_per_case_rederive_the_gain():
    b = simulate_many("rotary", "lqr", {"Q_beta": [10.0, 1000.0]}, duration=2.0)
    Q = list(pendgen.simulate("rotary", "lqr").gains["lqr"]["Q"])
    for i, qb in enumerate((10.0, 1000.0)):
        r = pendgen.simulate("rotary", "lqr", duration=2.0, gains={"lqr": {"Q": [qb, *Q[1:]]}})
        assert r.metrics["max_abs"]["phi"] == b.metrics["max_abs"]["phi"][i]
    assert b.metrics["max_abs"]["phi"][0] != b.metrics["max_abs"]["phi"][1]


def _spread_cases(n: int) -> dict:
    rng = np.random.default_rng(1)
    return {
        "beta": rng.uniform(-0.3, 0.3, n),
        "beta_dot": rng.uniform(-1, 1, n),
        "l": rng.uniform(0.15, 0.25, n),
        "lambda": rng.uniform(5, 20, n),
    }


def _assert_same_runs(one, two) -> None:
    assert np.array_equal(one.fell, two.fell)
    for group in ("max_abs", "max_deviation", "steady_state_range", "settling_time", "chattering"):
        for q, v in one.metrics[group].items():
            assert _same(v, two.metrics[group][q]), (group, q)
    assert _same(one.metrics["control_effort"], two.metrics["control_effort"])
    assert _same(one.t_fall, two.t_fall)


def test_any_thread_count_is_bit_identical():
    """1 thread (CasADi's call, in this thread) and 2, 3 or the default count of worker
    threads (the same compiled _run through ctypes, each taking the next run)."""
    from pendgen.runtime.loader import load
    from pendgen.runtime.native import native

    assert native(load("rotary_stsmc_run")) is not None  # the worker-thread route runs
    n = 70
    cases = _spread_cases(n)
    one = simulate_many("rotary", "stsmc", cases, duration=2.0, threads=1)
    assert 0 < one.fell.sum() < n  # some fall, some balance
    for threads in (2, 3, None):
        _assert_same_runs(one, simulate_many("rotary", "stsmc", cases, duration=2.0,
                                             threads=threads))  # fmt: skip


def test_without_compiled_c_the_two_thread_map_is_bit_identical(monkeypatch):
    """CasADi's virtual machine has no library to call: threads > 1 is the generated
    two-thread batch (its columns refilled as runs end), the same bits as run after run."""
    import warnings

    from pendgen.runtime.loader import load
    from pendgen.runtime.native import native

    monkeypatch.setenv("PENDGEN_NO_COMPILE", "1")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        assert native(load("rotary_stsmc_run")) is None
        n = 70  # more than one batch of 64: a refill, then the drain
        cases = _spread_cases(n)
        one = simulate_many("rotary", "stsmc", cases, duration=1.0, threads=1)
        two = simulate_many("rotary", "stsmc", cases, duration=1.0, threads=2)
    assert 0 < one.fell.sum() < n
    _assert_same_runs(one, two)


@pytest.mark.parametrize("threads", [0, -1, 1.5, True, "2"])
def test_a_bad_thread_count_is_one_clear_error(threads):
    with pytest.raises(InputError, match="a whole number of at least 1"):
        simulate_many("rotary", "lqr", {"beta": [0.1, 0.2]}, duration=1.0, threads=threads)


@pytest.mark.parametrize(
    ("cases", "message"),
    [
        ({"mass": 1.0}, "unknown case name 'mass'"),
        ({"beta": [0.1, 0.2], "m": [0.2, 0.3, 0.4]}, "has 3 values, the others 2"),
        ({"m": [0.2, -0.1]}, r"m \(case 1\) is non-physical"),
        ({"nominal.Ipzz": [1e-4, 1.0]}, r"triangle inequality"),
        ({"W": [1.0, 0.0]}, r"cases\['W'\]\[1\] must be > 0"),
        ({"beta": [0.1, np.nan]}, r"cases\['beta'\]\[1\] is not a finite number"),
        ({"K_tau_beta": 1.0}, "unknown case name"),
    ],
)
def test_bad_cases_are_rejected_before_running(cases, message):
    with pytest.raises(InputError, match=message):
        simulate_many("rotary", "stsmc", cases, duration=1.0)


def test_bad_options_are_rejected():
    with pytest.raises(InputError, match="duration"):
        simulate_many("rotary", "lqr", {}, duration=1e9)
    with pytest.raises(InputError, match="unknown signal"):
        simulate_many("rotary", "lqr", {}, signals=["alpha"])
    with pytest.raises(InputError, match="every"):
        simulate_many("rotary", "lqr", {}, signals=["beta"], every=0)
    with pytest.raises(InputError, match="unknown system"):
        simulate_many("planar", "lqr", {})


def test_signals_every_thins_the_record():
    b = simulate_many(
        "rotary", "lqr", {"beta": [0.02, 0.04]}, duration=1.0, signals=["beta", "u1"], every=10
    )
    assert b.signals["beta"].shape == (2, 101) and b.t[1] == pytest.approx(0.01)


def _rk4(f, x, u, p, h, n):
    for _ in range(n):
        x = rk_step(lambda z: f(z, u, p), x, h)
    return x


@pytest.mark.parametrize(
    ("system", "controller", "scenario", "sensors"),
    [
        ("rotary", "stsmc", "disturbance", "ideal"),
        ("rotary", "smc", "nominal", "encoders"),
        ("spherical", "stsmc", "disturbance", "encoders"),
        ("spherical", "lqr", "nominal", "ideal"),
        ("rotary", "stsmc", "large-angle", "ideal"),  # falls
    ],
)
def test_replay_through_the_generated_plant(system, controller, scenario, sensors):
    """Holding the recorded voltages u[k] over [t_k, t_k+1) from the recorded state x[k]
    reproduces x[k+1]: inputs are aligned with the sample they act on."""
    r = pendgen.simulate(system, controller, scenario, duration=1.0, sensors=sensors)
    lay = layout(system)
    ode = pendgen.load(model_function(get_system(system).plant_model, "ode"))
    p = np.array(r.params.vector(lay.p[:-1]))
    X = np.column_stack([r.signals[q] for q in lay.plant_states])
    U = np.column_stack([r.signals[u] for u in ("u1", "u2", "u3")])
    Ts = 1e-3

    def f(x, u, p):
        return np.asarray(ode(x, u, p)).ravel()

    worst = 0.0
    for k in range(len(r.t) - 1):
        x1 = _rk4(f, X[k], U[k], p, Ts / N_SUB, N_SUB)
        worst = max(worst, float(np.max(np.abs(x1 - X[k + 1]))))
    assert worst < 1e-10
    # the shifted record (the old convention) does not replay: the test can fail
    x1 = _rk4(f, X[0], U[1], p, Ts / N_SUB, N_SUB)
    assert r.fell or np.max(np.abs(x1 - X[1])) > 1e-10 or np.array_equal(U[0], U[1])
    if r.fell:
        assert max(abs(r.signals[q][-1]) for q in lay.pendulum) <= r.metrics["max_abs"]["beta"]
        assert r.t[-1] < 1.0 and math.isfinite(r.signals["u1"][-1])


@pytest.mark.parametrize("system", ["rotary", "spherical"])
def test_sensor_choice_picks_its_own_loop_function(system):
    # The ideal loop measures the exact state; the encoder loop (its own generated function,
    # core.loop.loop_kind) quantizes it. Each recorded measurement says which one ran.
    lay = layout(system)
    runs = {
        s: simulate_many(system, "lqr", {}, duration=1.0, sensors=s, signals="all")
        for s in ("ideal", "encoders")
    }
    q = lay.pendulum[0]
    ideal, enc = runs["ideal"].signals, runs["encoders"].signals
    assert _same(ideal[f"meas_{q}"][:, :-1], ideal[q][:, :-1])
    res = 2 * math.pi / 2000  # the pendulum encoder's count (scenarios.toml: 2000 per rev)
    counts = enc[f"meas_{q}"][0] / res
    assert np.allclose(counts, np.round(counts), atol=1e-6)
    assert not _same(enc[f"meas_{q}"], enc[q])


def test_one_run_resolutions_are_kept_by_content_and_never_shared_writable():
    """simulate's cases are resolved once per distinct content; a change is never missed."""
    from pendgen.sim import cases as cs

    cs._one_run.clear()
    a = simulate_many("rotary", "stsmc", {}, duration=1.0)
    b = simulate_many("rotary", "stsmc", {}, duration=1.0)
    assert len(cs._one_run) == 1  # the second call found the first one's resolution
    assert a.cases["m"] is not b.cases["m"] and a.cases["m"].flags.writeable
    a.cases["m"][0] = 99.0  # the caller's own copy: the kept one is untouched
    ((_nm, kept),) = cs._one_run.values()
    assert not any(M.flags.writeable for M in kept)
    m = pendgen.simulate("rotary", "stsmc", duration=1.0)
    assert m.metrics["max_abs"]["beta"] == b.metrics["max_abs"]["beta"][0]
    # any other number is another resolution: a parameter, a gain, a scenario constant,
    # each with its own inputs (and the runs those inputs give, as the general path does)
    kw = {"scenario": "disturbance", "duration": 1.0}
    changed = {
        "m": simulate_many("rotary", "stsmc", {}, params={"m": 0.3}, **kw),
        "W": simulate_many("rotary", "stsmc", {}, gains={"stsmc": {"W": 30.0}}, **kw),
        "d_tau": simulate_many("rotary", "stsmc", {}, sensors={"d_tau": 0.2}, **kw),
    }
    assert len(cs._one_run) == 4
    for (name, r), value in zip(changed.items(), (0.3, 30.0, 0.2), strict=True):
        assert r.cases[name][0] == value
        general = simulate_many("rotary", "stsmc", {name: [value]}, **kw)
        assert _same(r.metrics["max_abs"]["beta"], general.metrics["max_abs"]["beta"]), name
        assert r.metrics["control_effort"][0] == general.metrics["control_effort"][0], name
