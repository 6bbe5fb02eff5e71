"""The matched tuning: under it the dominant closed-loop bandwidths of the three controllers
agree, under the documented rule they do not -- measured on the generated linearization and
the gains the loops run with, not on the design layer's own numbers."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

from pendgen.core.errors import InputError
from pendgen.core.gains import load_gains
from pendgen.core.params import load_params
from pendgen.core.registry import get_system, model_function
from pendgen.design.matched import tuned_gain_tables
from pendgen.report.tunings import tuning_gains
from pendgen.runtime.gains import gain_names, gain_vector, lqr_gain
from pendgen.runtime.loader import load, signature
from pendgen.symbolic.models import get_model
from pendgen.symbolic.regular_form import regular_form
from pendgen.symbolic.sliding import sliding_design

#: Stated tolerance: under the matched tuning the largest dominant bandwidth is within 5 % of
#: the smallest. The surface's poles are a triple root, which a relative change e of the gains
#: moves by about e^(1/3): the 6 digits of gains.toml alone move it by about 1-2 %.
TOL = 0.05
SYSTEMS = ("rotary", "spherical")


def _measured(system: str, gains: dict) -> dict[str, float]:
    """Dominant decay rates [1/s] from the loops' own inputs: the LQR's ``K`` as the runtime
    builds it (python-control on the *generated* linearization), closed around that
    linearization; the sliding controllers' ``k, a, b, q`` as the generated controllers read
    them (their gain vectors), in the zero dynamics with ``g1`` evaluated by SymPy."""
    P = load_params(system)
    e = get_system(system)
    name = model_function(e.design_model, "linearize")
    ports = signature(name)["inputs"]
    A, B = load(name)(np.zeros(len(ports["x0"])), np.zeros(len(ports["u0"])),
                      P.vector(ports["p"]))  # fmt: skip
    A, B = np.array(A), np.array(B)
    K = lqr_gain(system, P, gains["lqr"]["Q"], gains["lqr"]["R"])
    out = {"lqr": float(np.min(-np.linalg.eigvals(A - B @ K).real))}
    d = sliding_design(regular_form(get_model(e.sliding_models[0])))
    g1 = float(d.g1.subs({s: P[str(s)] for s in d.g1.free_symbols}))
    for c in ("smc", "stsmc"):
        vec = dict(zip(gain_names(system, c), gain_vector(system, c, gains, P), strict=True))
        k, a, b = vec["k"], vec["a"], vec["b"]
        s = sp.Symbol("s")
        roots = [complex(r) for r in sp.Poly(s**2 * (s + b) + g1 * k * (s + a), s).nroots()]
        rate = min(-r.real for r in roots)
        out[c] = min(rate, vec["q"]) if c == "smc" else rate
    return out


def _spread(bw: dict[str, float]) -> float:
    return max(bw.values()) / min(bw.values())


@pytest.mark.parametrize("system", SYSTEMS)
def test_matched_bandwidths_agree_and_the_default_ones_do_not(system):
    P = {system: load_params(system)}
    # the report's route: gains.toml with the surface moved to the generated LQR's pole
    matched = tuning_gains("matched", P, base={system: load_gains(system)})[system]
    bw_m = _measured(system, matched)
    bw_d = _measured(system, load_gains(system))
    assert _spread(bw_m) <= 1 + TOL, bw_m
    assert _spread(bw_d) > 2.0, bw_d
    # the LQR is left as documented; the sliding gains moved
    for w in ("Q", "R"):  # gains.toml keeps 6 digits
        assert matched["lqr"][w] == pytest.approx(load_gains(system)["lqr"][w], rel=1e-5)
    assert matched["stsmc"]["k"] != load_gains(system)["stsmc"]["k"]


@pytest.mark.parametrize("system", SYSTEMS)
def test_the_three_routes_give_the_same_matched_gains(system):
    """SymPy's linearization and the rule's bandwidth factor; the generated linearization and
    the same; the report's route (gains.toml, the surface moved by match_sliding)."""
    from pendgen.runtime.gains import generated_linearization

    P = load_params(system)
    lin = generated_linearization(system)
    a = tuned_gain_tables(system, P, tuning="matched")
    b = tuned_gain_tables(system, P, tuning="matched", linearization=lin)
    c = tuning_gains("matched", {system: P}, base={system: load_gains(system)})[system]
    for t, key in [("stsmc", k) for k in ("k", "a", "b", "lambda", "W")] + [("smc", "q")]:
        assert a[t][key] == pytest.approx(b[t][key], rel=1e-9)
        assert a[t][key] == pytest.approx(c[t][key], rel=1e-5)  # gains.toml: 6 digits


def test_default_tuning_is_the_documented_rule():
    P = load_params("rotary")
    d = tuned_gain_tables("rotary", P, tuning="default")
    for key in ("k", "a", "b"):
        assert d["stsmc"][key] == pytest.approx(load_gains("rotary")["stsmc"][key], rel=1e-5)
    with pytest.raises(InputError, match="--tuning"):
        tuned_gain_tables("rotary", P, tuning="fast")


def test_matched_loops_balance_the_nominal_runs():
    import pendgen

    G = tuning_gains("matched", {"rotary": load_params("rotary")})["rotary"]
    for c in ("lqr", "smc", "stsmc"):
        r = pendgen.simulate("rotary", c, gains=G, duration=3.0)
        assert not r.fell


@pytest.mark.parametrize("case", ["tuning+gains", "fit-name", "fit-file", "study-file"])
def test_cli_bad_tuning_fit_or_study_exits_2(tmp_path, case):
    g = tmp_path / "g.toml"
    g.write_text("[rotary.stsmc]\nk = 1.0\n")
    fit = tmp_path / "fit.json"
    fit.write_text('{"parameters": {"no_such_factor": {"value": 1.0}}}')
    argv = {
        "tuning+gains": ["--tuning", "matched", "--gains", str(g)],
        "fit-name": ["--fit", str(fit)],
        "fit-file": ["--fit", str(tmp_path / "missing.json")],
        "study-file": ["--study", str(g)],
    }[case]
    r = subprocess.run(
        [sys.executable, "-m", "pendgen", "reproduce", *argv, "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert not (tmp_path / "out" / "index.md").exists()
