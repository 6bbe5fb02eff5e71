"""Tests of ``pendgen check-gains`` and :mod:`pendgen.design.stability`."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from pendgen.cli import main
from pendgen.core.errors import InputError
from pendgen.core.gains import load_gains
from pendgen.core.params import load_params
from pendgen.design import stability as st
from pendgen.design.check_gains import check

# -- helpers ---------------------------------------------------------------------------


def _toml_value(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"
    return repr(float(v))


def write_gains(path, system: str, gains: dict) -> str:
    """A complete gain file for ``system`` from a ``{table: {key: value}}`` dict."""
    lines = []
    for table, keys in gains.items():
        lines.append(f"[{system}.{table}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in keys.items()]
        lines.append("")
    path.write_text("\n".join(lines))
    return str(path)


@pytest.fixture(scope="module")
def rotary_sector():
    p = load_params("rotary").values
    g = load_gains("rotary")
    sb, g1 = st.sector_for("rotary", p, g["design"])["rotary"]
    return p, g, sb, g1


def good_gains(system: str, K2: float, g1: float) -> dict:
    """Gains built to satisfy every condition: (66) for k, a, b; (40) for lambda, W."""
    g = load_gains(system)
    fp = st.feasible_sliding_parameters(K2, g1)
    lam, delta = 3.0, 1.0
    W = 1.2 * st.smallest_W(lam, delta)
    for ctrl in ("stsmc", "smc"):
        g[ctrl].update(k=fp.k, a=fp.a, b=fp.b)
    g["stsmc"].update(delta=delta, W=W, **{"lambda": lam})
    return g


# -- (40) ------------------------------------------------------------------------------


@pytest.mark.parametrize("lam,delta", [(3.0, 1.0), (2.5, 1.2), (50.0, 0.3)])
def test_smallest_W_is_the_boundary(lam, delta):
    wmin = st.smallest_W(lam, delta)
    assert wmin == pytest.approx(lam * (5 * delta * lam + 4 * delta**2) / (2 * (lam - 2 * delta)))
    assert st.supertwisting_condition(lam, wmin * (1 + 1e-9), delta).holds
    below = st.supertwisting_condition(lam, wmin * (1 - 1e-9), delta)
    assert not below.holds
    assert [c.id for c in below.conditions if not c.holds] == ["40.2"]


def test_lambda_below_two_delta_admits_no_W():
    r = st.supertwisting_condition(1.9, 1e9, 1.0)
    assert math.isinf(r.W_min)
    assert {c.id for c in r.conditions if not c.holds} == {"40.1", "40.2"}


def test_levant_condition_boundary():
    C, W = 10.0, 30.0
    lam_min = math.sqrt(4 * C * (W + C) / (W - C))
    assert st.levant_condition(lam_min * (1 + 1e-9), W, C).holds
    assert not st.levant_condition(lam_min * (1 - 1e-9), W, C).holds
    assert not st.levant_condition(100.0, C, C).holds  # W > C fails
    assert st.levant_condition(1.0, 1.0, 0.0).recommended == (0.0, 0.0)


# -- sector bound K2 -------------------------------------------------------------------


def _sample_ratio(model_name, params, design, n, seed):
    """psi/q_u sampled at random points of the box, from z'' (independently of H)."""
    model, rf, sd = st.design(model_name)
    zdd = rf.z_ddot
    rates = sorted((s for s in zdd.free_symbols if str(s).endswith("_dot")), key=str)
    f = sp.lambdify([sd.qu, *rates], st.substitute(zdd, params) / sd.qu, "numpy")
    rng = np.random.default_rng(seed)
    q = rng.uniform(-design["angle_max"], design["angle_max"], n)
    cols = []
    for r in rates:
        base = str(r)[:-4]
        key = "rate_max" if base == rf.unactuated else f"{base}_rate_max"
        R = design[key]
        # half the points uniform, half pushed to the faces where the sup lies
        u = rng.uniform(-R, R, n)
        u[: n // 2] = np.sign(u[: n // 2]) * R * (1 - rng.uniform(0, 1e-3, n // 2))
        cols.append(u)
    q[: n // 4] = np.sign(q[: n // 4]) * design["angle_max"] * (1 - rng.uniform(0, 1e-4, n // 4))
    return np.asarray(f(q, *cols), dtype=float)


@pytest.mark.parametrize("system", ["rotary", "spherical"])
def test_K2_is_an_upper_bound_of_sampled_nonlinearity(system):
    p = load_params(system).values
    d = load_gains(system)["design"]
    for name, (sb, g1) in st.sector_for(system, p, d).items():
        vals = _sample_ratio(name, p, d, 200_000, seed=1)
        assert vals.max() <= sb.K2
        assert vals.min() >= sb.inf_bound
        assert sb.inf_bound >= g1 * (1 - 1e-12)
        # and it is tight: the bound is not a loose over-estimate
        assert sb.K2 - sb.K2_sampled <= 1e-6 * sb.K2
        assert vals.max() >= sb.K2 * (1 - 1e-3)
        assert all(sb.monotone.values()) and sb.multiaffine and sb.even_in_angle


def test_K2_when_a_rate_coefficient_is_negative():
    # A disk-like rod with a short arm: Ipyy + m l^2 < Ipzz, so H decreases with phi_dot^2
    # and the monotonicity claim must be found false (two vertices are searched).
    p = load_params("rotary", {"l": 0.01, "Ipxx": 0.001, "Ipyy": 0.001, "Ipzz": 0.0019}).values
    d = {"angle_max": 1.2, "rate_max": 2.0, "phi_rate_max": 5.0}
    sb, g1 = st.sector_for("rotary", p, d)["rotary"]
    assert sb.monotone == {"beta_dot": True, "phi_dot": False}
    assert sb.vertices == 2
    vals = _sample_ratio("rotary", p, d, 100_000, seed=2)
    assert vals.max() <= sb.K2
    assert vals.min() >= sb.inf_bound
    assert vals.min() < g1  # the lower sector edge g1 fails here ...
    rep = check("rotary", {"l": 0.01, "Ipxx": 0.001, "Ipyy": 0.001, "Ipzz": 0.0019}, {"design": d})
    assert any("(57.lower)" in f for f in rep["failures"])  # ... and the check says so


def test_K2_fallback_for_non_multiaffine_H():
    q, r = sp.symbols("q r", real=True)
    H = 3 + r * sp.cos(q) + r**4 / 10  # odd in the rate: no vertex argument
    sb = st.sector_bound_K2(H, q, 1.0, {r: 2.0}, {})
    assert not sb.multiaffine
    f = sp.lambdify([q, r], H * sp.tan(q) / q, "numpy")
    rng = np.random.default_rng(3)
    Q, R = rng.uniform(-1, 1, 100_000), rng.uniform(-2, 2, 100_000)
    assert f(Q, R).max() <= sb.K2
    assert f(Q, R).min() >= sb.inf_bound


def test_sector_rejects_angle_beyond_singularity():
    p = load_params("rotary").values
    with pytest.raises(InputError):
        st.sector_for("rotary", p, {"angle_max": 1.6, "rate_max": 1.0, "phi_rate_max": 1.0})


def test_g1_comes_from_the_design(rotary_sector):
    p, _, _, g1 = rotary_sector
    assert g1 == pytest.approx(p["g"] / p["Rc"])
    sph = st.sector_for(
        "spherical", load_params("spherical").values, load_gains("spherical")["design"]
    )
    assert [g for _, g in sph.values()] == pytest.approx([9.81, 9.81])


# -- (60), (64)-(66) ---------------------------------------------------------------------


def test_feasible_parameters_satisfy_66_and_spr(rotary_sector):
    _, _, sb, g1 = rotary_sector
    fp = st.feasible_sliding_parameters(sb.K2, g1)
    conds = st.sliding_conditions(fp.k, fp.a, fp.b, sb.K2, g1)
    assert all(c.holds for c in conds), [c.id for c in conds if not c.holds]
    assert fp.b > fp.a > 0 and fp.k == pytest.approx(sb.K2 + g1)
    assert st.spr_check(fp.k, fp.a, fp.b, sb.K2, g1, model="rotary").spr
    with pytest.raises(ValueError):
        st.feasible_sliding_parameters(1.0, 2.0)


def test_b_below_K2_plus_g1_fails_64(rotary_sector):
    _, _, sb, g1 = rotary_sector
    fp = st.feasible_sliding_parameters(sb.K2, g1)
    b = 0.9 * (sb.K2 + g1)
    failed = [
        c.id for c in st.sliding_conditions(fp.k, fp.a, b, sb.K2, g1) if c.required and not c.holds
    ]
    assert failed == ["64.1"]
    g = good_gains("rotary", sb.K2, g1)
    g["stsmc"]["b"] = b
    rep = check("rotary", None, {t: dict(v) for t, v in g.items()})
    assert rep["verdict"] == "fail"
    assert any(f.startswith("stsmc/rotary: (64.1) b^2 > k (K2 + g1)") for f in rep["failures"])
    assert not any(f.startswith("smc/") for f in rep["failures"])


# -- SPR ---------------------------------------------------------------------------------


def test_G1_is_the_same_for_every_design_model():
    ref = st.design("cartpole")[2].G1
    for name in ("rotary", "cartpole-y"):
        assert sp.simplify(st.design(name)[2].G1 - ref) == 0


def test_a_project_system_gets_the_G1_of_its_own_design():
    # The Furuta example's sliding model is its own derivation: its G1 is taken from its own
    # design (not a built-in one by name), and is the rotary's as a rational function.
    from pendgen.core.project import load_project, using
    from pendgen.design.stability.spr import _G1_polys

    furuta = Path(__file__).resolve().parents[1] / "examples" / "furuta"
    builtin = _G1_polys("rotary")
    with using(load_project(furuta)):
        from pendgen.core.registry import get_system

        (model,) = get_system("furuta").sliding_models
        own = _G1_polys(model)
        K2, g1 = 3.0 * 9.81, 9.81
        fp = st.feasible_sliding_parameters(K2, g1)
        r = st.spr_check(fp.k, fp.a, fp.b, K2, g1, model=model)
    assert own is not builtin  # derived within the project, not the built-in cache entry
    (N, D, R), (N0, D0, R0) = (tuple(f.as_expr() for f in polys) for polys in (own, builtin))
    assert sp.cancel(N / D - N0 / D0) == 0  # the same rational function of s, k, a, b, K2, g1
    assert sp.expand(R - R0) == 0  # and the same numerator (63) of Re G1(j w)
    assert r.spr and r == st.spr_check(fp.k, fp.a, fp.b, K2, g1, model="rotary")


def _sweep_spr(k, a, b, K2, g1):
    """SPR by numbers: numpy roots for Hurwitz and a dense frequency sweep of Re G1."""
    N = [1.0, b, K2 * k, K2 * k * a]
    D = [1.0, b, g1 * k, g1 * k * a]
    hurwitz = bool(np.all(np.roots(D).real < 0))
    scale = max(b, math.sqrt(k * K2), a, 1.0)
    w = np.concatenate([[0.0], np.logspace(-5, 5, 400_001) * scale])
    s = 1j * w
    re = np.real(np.polyval(N, s) / np.polyval(D, s))
    return hurwitz and bool(re.min() > 0), float(re.min()), hurwitz


def test_spr_decision_agrees_with_dense_sweep():
    rng = np.random.default_rng(7)
    outcomes = []
    checked = 0
    while checked < 100:
        g1 = float(rng.uniform(1, 100))
        K2 = g1 * float(rng.uniform(1.01, 6))
        if rng.uniform() < 0.4:  # feasible by (66)
            fp = st.feasible_sliding_parameters(
                K2,
                g1,
                margin=float(rng.uniform(1.01, 2)),
                a_fraction=float(rng.uniform(0.05, 0.95)),
            )
            k, a, b = fp.k, fp.a, fp.b
        else:
            k = (K2 + g1) * float(10 ** rng.uniform(-1.5, 1))
            b = (K2 + g1) * float(10 ** rng.uniform(-1.5, 0.5))
            a = b * float(10 ** rng.uniform(-2.5, 0.3))
        exact_ = st.spr_check(k, a, b, K2, g1, model="cartpole")
        sweep, re_min, hurwitz = _sweep_spr(k, a, b, K2, g1)
        assert exact_.routh.hurwitz == hurwitz
        if abs(re_min) < 1e-7:  # too close to call for a float sweep
            continue
        checked += 1
        assert exact_.spr == sweep, (k, a, b, K2, g1, re_min)
        if exact_.routh.hurwitz:
            assert exact_.min_re == pytest.approx(re_min, rel=1e-3, abs=1e-6)
        outcomes.append(exact_.spr)
    assert 20 <= sum(outcomes) <= 80  # both outcomes well represented


def test_spr_fails_in_a_band_although_the_denominator_is_hurwitz():
    # D = s^3 + 0.5 s^2 + s + 0.1 is Hurwitz, but with K2 >> g1 and a small b the numerator
    # (63) x^3 - 100.75 x^2 + 94.95 x + 1 has two positive roots: Re G1 < 0 in a band.
    r = st.spr_check(k=1.0, a=0.1, b=0.5, K2=100.0, g1=1.0, model="rotary")
    assert r.routh.hurwitz and not r.re_positive and not r.spr
    assert [float(c) for c in r.re_numerator] == pytest.approx([1, -100.75, 94.95, 1])
    assert len(r.bad_frequencies) == 2 and r.min_re < 0
    lo, hi = r.bad_frequencies[0][0], r.bad_frequencies[1][1]
    assert lo <= r.w_at_min <= hi
    failed = [c.id for c in st.sliding_conditions(1.0, 0.1, 0.5, 100.0, 1.0) if not c.holds]
    assert "64.1" in failed


def test_routh_agrees_with_roots():
    rng = np.random.default_rng(11)
    for _ in range(200):
        n = int(rng.integers(1, 6))
        c = list(rng.normal(size=n + 1))
        c[0] = abs(c[0]) + 0.1
        expect = bool(np.all(np.roots(c).real < 0))
        assert st.routh_hurwitz(c).hurwitz == expect, c
    assert not st.routh_hurwitz([1, 0, 1]).hurwitz  # s^2 + 1: roots on the axis
    assert st.routh_hurwitz([1, 1, 1, 5]).sign_changes == 2


# -- linear check ------------------------------------------------------------------------


def test_linear_sliding_loop_matches_the_characteristic_polynomial(rotary_sector):
    p, _, sb, g1 = rotary_sector
    fp = st.feasible_sliding_parameters(sb.K2, g1)
    (res,) = st.sliding_linear_check("rotary", p, fp.k, fp.a, fp.b, 5.0, "smc")
    assert res.stable
    np.testing.assert_allclose(
        np.sort_complex(np.array(res.eigenvalues)),
        np.sort_complex(np.array(res.predicted)),
        rtol=1e-6,
        atol=1e-6,
    )
    # An unstable surface (b < a breaks (60)) shows up in the linear check.
    (bad,) = st.sliding_linear_check("rotary", p, fp.k, 50.0, 1.0, 0.0, "stsmc")
    assert not bad.stable


def test_linear_check_spherical_coupled_equals_axes():
    p = load_params("spherical").values
    res = st.sliding_linear_check("spherical", p, 20.0, 2.0, 25.0, 3.0, "smc")
    assert [r.model for r in res] == ["cartpole", "cartpole-y", "spherical"]
    axes = np.sort_complex(np.array(res[0].eigenvalues + res[1].eigenvalues))
    np.testing.assert_allclose(
        np.sort_complex(np.array(res[2].eigenvalues)), axes, rtol=1e-6, atol=1e-6
    )


def test_lqr_linear_check_is_stable():
    p = load_params("rotary").values
    r = st.lqr_linear_check("rotary", p, [10.0, 1.0, 1.0, 1.0], [1.0])
    assert r.stable and len(r.eigenvalues) == 4


# -- disturbance estimate ----------------------------------------------------------------


def test_disturbance_estimate_is_zero_without_disturbance_and_grows_with_it():
    p = load_params("spherical").values
    d = load_gains("spherical")["design"]
    sl = {"k": 23.7, "a": 2.6, "b": 26.0}
    zero = st.estimate_disturbance("cartpole", p, sl, d, samples=300)
    assert zero.d_max < 1e-8 and zero.C < 1e-3
    est = st.estimate_disturbance("cartpole", p, sl, d, amplitude=1.0, frequency=2.0, samples=300)
    assert est.d_on_surface > 0.1 and est.C > 1.0
    assert any("(37)" in a for a in est.assumptions)


# -- CLI ---------------------------------------------------------------------------------


def test_cli_exit_0_for_gains_that_satisfy_everything(tmp_path, capsys, rotary_sector):
    _, _, sb, g1 = rotary_sector
    path = write_gains(tmp_path / "good.toml", "rotary", good_gains("rotary", sb.K2, g1))
    assert main(["check-gains", "--system", "rotary", "--gains", path]) == 0
    out = capsys.readouterr().out
    assert "PASS" in out and "K2 =" in out
    assert main(["check-gains", "--system", "rotary", "--gains", path, "--format", "json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["verdict"] == "pass" and rep["failures"] == []
    assert rep["sector"]["rotary"]["K2"] == pytest.approx(sb.K2)
    assert rep["sliding"]["stsmc"]["rotary"]["spr"]["spr"] is True


def test_cli_exit_1_names_the_failed_condition(tmp_path, capsys, rotary_sector):
    _, _, sb, g1 = rotary_sector
    g = good_gains("rotary", sb.K2, g1)
    g["smc"]["b"] = 0.5 * (sb.K2 + g1)
    g["stsmc"]["W"] = 0.99 * st.smallest_W(g["stsmc"]["lambda"], g["stsmc"]["delta"])
    path = write_gains(tmp_path / "bad.toml", "rotary", g)
    assert main(["check-gains", "--system", "rotary", "--gains", path]) == 1
    cap = capsys.readouterr()
    assert "smc/rotary: (64.1)" in cap.out and "(40.2)" in cap.out
    assert "feasible: k =" in cap.out
    assert "condition(s) fail" in cap.err


def test_cli_json_with_disturbance_estimate(tmp_path, capsys, rotary_sector):
    _, _, sb, g1 = rotary_sector
    path = write_gains(tmp_path / "good.toml", "rotary", good_gains("rotary", sb.K2, g1))
    argv = [
        "check-gains",
        "--system",
        "rotary",
        "--format",
        "json",
        "--uncertainty",
        "0.05",
        "--disturbance",
        "0.01",
        "--samples",
        "50",
        "--gains",
        path,
    ]
    assert main(argv) in (0, 1)
    rep = json.loads(capsys.readouterr().out)
    lev = rep["disturbance"]["levant"]
    C = rep["disturbance"]["C"]
    assert C > 0 and lev["recommended"]["W"] == pytest.approx(1.1 * C)
    assert lev["recommended"]["lambda"] == pytest.approx(1.5 * math.sqrt(C))
    assert {c["id"] for c in lev["conditions"]} == {"Levant.1", "Levant.2"}
    assert rep["supertwisting"]["W_min"] == pytest.approx(28.5)  # lambda 3, delta 1
    assert any("(37)" in a for a in rep["disturbance"]["per_model"]["rotary"]["assumptions"])


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--system", "bogus"], "unknown system"),
        (["--system", "rotary", "--params", "/nonexistent/params.toml"], "cannot read"),
        (["--system", "rotary", "--gains", "/nonexistent/gains.toml"], "cannot read"),
    ],
)
def test_cli_exit_2_on_bad_input(argv, needle, capsys):
    assert main(["check-gains", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_cli_exit_2_on_invalid_gain_file(tmp_path, capsys, rotary_sector):
    _, _, sb, g1 = rotary_sector
    g = good_gains("rotary", sb.K2, g1)
    g["stsmc"]["k"] = -1.0
    path = write_gains(tmp_path / "neg.toml", "rotary", g)
    assert main(["check-gains", "--system", "rotary", "--gains", path]) == 2
    err = capsys.readouterr().err
    assert "k" in err and "Traceback" not in err
