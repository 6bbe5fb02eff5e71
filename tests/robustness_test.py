"""Monte Carlo robustness: valid parameter draws, paired runs, honest summaries."""

from __future__ import annotations

import numpy as np
import pytest

from pendgen.core.errors import InputError
from pendgen.core.params import load_params
from pendgen.runtime.layout import layout
from pendgen.sim.robustness import (
    PERTURBED,
    monte_carlo,
    perturb_parameters,
    summarize,
    wilson_interval,
)
from pendgen.sim.simulation import simulate

INERTIAS = ("Ipxx", "Ipyy", "Ipzz")


@pytest.mark.parametrize("system", ["rotary", "spherical"])
def test_draws_are_physical_and_within_the_spread(system):
    spread = 0.2
    p, info = perturb_parameters(system, 2000, spread=spread, seed=7)
    names = layout(system).p
    base = np.array(load_params(system).vector(names))
    assert p.shape == (2000, len(names))
    assert np.all(p > 0)
    ratio = p / base
    for i, k in enumerate(names):
        if k in PERTURBED and k not in INERTIAS:
            assert np.all(np.abs(ratio[:, i] - 1) <= spread), k
            assert np.std(ratio[:, i]) > 0.05, k  # really perturbed
        elif k not in PERTURBED:
            assert np.all(ratio[:, i] == 1), k  # g, n, V_max stay nominal
    I = p[:, [names.index(k) for k in INERTIAS]]
    # every set is a realisable rigid body: the triangle inequality of principal inertias
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        assert np.all(I[:, a] + I[:, b] >= I[:, c] * (1 - 1e-12))
    # the inertias move within the spread too (a sum of scaled positive moments)
    base_I = base[[names.index(k) for k in INERTIAS]]
    assert np.all(np.abs(I / base_I - 1) <= spread + 1e-12)
    assert np.std(I[:, 0] / base_I[0]) > 0.05
    assert set(info["perturbed"]) == {k for k in PERTURBED if k in names}


def test_draws_are_seeded_and_spread_zero_is_nominal():
    a, _ = perturb_parameters("rotary", 50, spread=0.2, seed=3)
    b, _ = perturb_parameters("rotary", 50, spread=0.2, seed=3)
    c, _ = perturb_parameters("rotary", 50, spread=0.2, seed=4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    z, _ = perturb_parameters("rotary", 5, spread=0.0)
    base = np.array(load_params("rotary").vector(layout("rotary").p))
    assert np.allclose(z, base, rtol=1e-12, atol=0)  # inertias rebuilt: rounding only


@pytest.mark.parametrize("kw", [{"n": 0}, {"spread": 1.0}, {"spread": -0.1}, {"n": 2.5}])
def test_bad_draw_arguments(kw):
    args = {"n": 4, "spread": 0.2} | kw
    with pytest.raises(InputError):
        perturb_parameters("rotary", args["n"], spread=args["spread"])


def test_unknown_names_rejected():
    with pytest.raises(InputError, match="unknown system"):
        monte_carlo("planar", n=2)
    with pytest.raises(InputError, match="unknown controller"):
        monte_carlo("rotary", ["pid"], n=2)


def test_zero_spread_reproduces_the_nominal_run():
    """With no perturbation every Monte Carlo run is the nominal closed loop."""
    mc = monte_carlo("rotary", ["stsmc", "lqr"], n=3, spread=0.0, duration=2.0)
    for c in ("stsmc", "lqr"):
        ref = simulate("rotary", c, scenario="nominal", duration=2.0)
        r = mc["controllers"][c]
        assert r["balanced"].tolist() == [not ref.fell] * 3
        for q in layout("rotary").tracked:
            assert np.allclose(r["max_abs"][q], ref.metrics["max_abs"][q], rtol=1e-9, atol=1e-12), (
                c,
                q,
            )


def test_perturbation_changes_the_runs_and_summary_counts():
    mc = monte_carlo("spherical", ["smc"], n=64, spread=0.3, seed=1, duration=2.0)
    r = mc["controllers"]["smc"]
    assert np.ptp(r["max_abs"]["beta"]) > 0  # different plants, different responses
    s = summarize(mc)["smc"]
    k = int(r["balanced"].sum())
    assert s["balanced"] == k and s["n"] == 64 and s["fraction"] == k / 64
    lo, hi = s["ci95"]
    assert lo <= k / 64 <= hi
    if k:
        assert (
            s["max_abs"]["beta"]["median"]
            <= s["max_abs"]["beta"]["p95"]
            <= s["max_abs"]["beta"]["max"]
        )


def test_wilson_interval():
    assert wilson_interval(0, 100)[0] == 0.0
    assert wilson_interval(100, 100)[1] == pytest.approx(1.0, abs=1e-12)
    lo, hi = wilson_interval(50, 100)
    assert lo < 0.5 < hi and abs((lo + hi) / 2 - 0.5) < 1e-12
    # more runs, narrower interval
    assert np.diff(wilson_interval(500, 1000)) < np.diff(wilson_interval(50, 100))
