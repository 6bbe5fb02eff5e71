"""The study of the claims: margins against the strict verdicts, sensitivity of a factor a
claim cannot depend on, reruns of a samples.jsonl line, feasibility bounds, the fast rule."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import pendgen
from pendgen.core.params import load_params
from pendgen.design.gain_rule import rule_gain_tables, rule_gains
from pendgen.report.claims import evaluate_claims
from pendgen.report.claims_study import load_factors, run_claims_study
from pendgen.report.feasibility import planar_force_bound, yaw_torque_bound
from pendgen.report.margins import TIE_RTOL, claim_margins, verdict

_TABLE_OF = {
    "rotary/nominal/ideal": "table1",
    "rotary/disturbance/ideal": "disturbance_rotary",
    "rotary/large-angle/ideal": "large_angle_rotary",
    "rotary/nominal/encoders": "table3",
    "spherical/nominal/ideal": "table2",
    "spherical/disturbance/ideal": "disturbance_spherical",
    "spherical/large-angle/ideal": "large_angle_spherical",
    "spherical/nominal/encoders": "table4",
}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A tiny Morris study: two factors (one of each system), one trajectory, 6 s runs."""
    fs = [f for f in load_factors() if f.name in ("lean_rotary", "l_spherical")]
    out = tmp_path_factory.mktemp("claims")
    res = run_claims_study(
        out=out, samples=1, duration=6.0, scheduler="sync", quiet=True, plots=True, factors=fs
    )
    return res, out


def _tables(line: dict) -> dict:
    T: dict = {}
    for key, run in line["runs"].items():
        system, scenario, c = key.split("/")[:3]
        label = f"{system}/{scenario}/{run['sensors']['model']}"
        t = T.setdefault(_TABLE_OF[label], {"system": system, "rows": {}})
        t["rows"][c] = {
            "fell": run["fell"],
            "t_fell": run["t_fell"],
            "recovered": run["recovered"],
            "max_deviation": run["max_abs"],
            "steady_state_range": run["steady_state_range"],
            "duration": run["duration"],
        }
    return T


def test_margins_flip_where_the_strict_verdicts_flip(study):
    res, _ = study
    fall = 1.309
    seen = set()
    for line in res.lines:
        T = _tables(line)
        strict = {c.id: c.holds for c in evaluate_claims(T)}
        for m in claim_margins(T, fall_limit=fall, band=math.radians(1.0)):
            assert (m.margin > 0) == strict[m.id], (line["index"], m.id, m.conditions)
            seen.add(strict[m.id])
    assert seen == {True, False}  # both sides of the flip occur in the sample


def test_verdict_tolerance_and_ties():
    assert verdict(2 * TIE_RTOL) is True
    assert verdict(0.0) == "tie" and verdict(-TIE_RTOL / 2) == "tie"
    assert verdict(-2 * TIE_RTOL) is False
    # equal maximum deviations (all at the start value) are a tie, not a failure
    row = {"fell": False, "max_deviation": {"beta": 0.0349, "phi": 0.1, "x": 0.01, "y": 0.01},
           "steady_state_range": {}, "duration": 6.0}  # fmt: skip
    rows = {c: row for c in ("lqr", "smc", "stsmc")}
    T = {"table1": {"system": "rotary", "rows": rows}}
    (m2,) = [m for m in claim_margins(T, fall_limit=1.309, band=0.01) if m.id == 2]
    assert m2.verdict == "tie"


def test_a_spherical_factor_has_no_influence_on_rotary_claims(study):
    res, _ = study
    for cid in ("1", "2", "3", "4"):
        assert res.study["claims"][cid]["indices"]["l_spherical"] == pytest.approx(0, abs=1e-12)
    # while the rotary lean moves the margin of the rotary maximum-deviation claim
    assert res.study["claims"]["2"]["indices"]["lean_rotary"] > 1e-6


def test_study_files_follow_the_contract(study):
    res, out = study
    s = json.loads((out / "study.json").read_text())
    assert set(s) >= {"factors", "method", "samples", "claims"}
    assert set(s["claims"]) == {str(i) for i in range(1, 10)}
    for c in s["claims"].values():
        assert set(c) >= {"statement", "hold_fraction", "margin", "indices",
                          "deciding_factors", "feasibility"}  # fmt: skip
        assert 0 <= c["hold_fraction"] <= 1
    assert s["claims"]["4"]["feasibility"]["unit"] == "N m"
    lines = (out / "samples.jsonl").read_text().splitlines()
    assert len(lines) == s["samples"] == 3  # one Morris trajectory of 2 factors
    line = json.loads(lines[0])
    assert set(line) >= {"index", "factors", "params", "gains", "runs", "claims"}
    assert (out / "sensitivity.png").stat().st_size > 0
    assert (out / "hold_maps.png").stat().st_size > 0


@pytest.mark.parametrize(
    "key",
    ["rotary/large-angle/stsmc", "rotary/nominal/lqr/encoders", "spherical/large-angle/smc"],
)
def test_a_line_reruns_with_simulate(study, key):
    res, _ = study
    line = res.lines[-1]
    system, _, c = key.split("/")[:3]
    run = line["runs"][key]
    r = pendgen.simulate(
        system, c, scenario=run["scenario"], x0=run["x0"], sensors=run["sensors"],
        params=line["params"][system], gains=line["gains"][system][c], duration=run["duration"],
    )  # fmt: skip
    ss = r.metrics["steady_state_range"]
    recovered = (not r.fell) and all(
        ss[q] is not None and max(map(abs, ss[q])) <= math.radians(1.0)
        for q in (["beta"] if system == "rotary" else ["alpha", "beta"])
    )
    assert r.fell == run["fell"] and recovered == run["recovered"]
    for q, v in run["max_abs"].items():
        assert r.metrics["max_abs"][q] == v


def test_run_keys_name_real_scenarios_and_the_contract_recipe_reruns_them():
    """CONTRACT.md's recipe, to the letter (no duration: the scenario's 10 s)."""
    from pendgen.core.declarations import SCENARIOS
    from pendgen.report.claims_study import claims_task

    (line,) = claims_task(
        {"first": 0, "values": [{}], "duration": None, "cases": ["table1", "table3"]}, None
    )["lines"]
    assert sorted(line["runs"]) == sorted(
        f"rotary/nominal/{c}/{s}" for c in ("lqr", "smc", "stsmc") for s in ("ideal", "encoders")
    )
    for key, run in line["runs"].items():
        system, scenario, controller = key.split("/")[:3]
        assert scenario in SCENARIOS and run["scenario"] == scenario
        assert key.split("/")[3] == run["sensors"]["model"]
        r = pendgen.simulate(
            system, controller, scenario=scenario, x0=run["x0"], sensors=run["sensors"],
            params=line["params"][system], gains=line["gains"][system][controller],
        )  # fmt: skip
        ss = r.metrics["steady_state_range"]
        recovered = (not r.fell) and all(
            ss[q] is not None and max(map(abs, ss[q])) <= math.radians(1.0) for q in ["beta"]
        )
        assert (r.fell, recovered) == (run["fell"], run["recovered"]), key


@pytest.mark.parametrize(
    "text, words",
    [
        ("[x]\nlow = 1\n", "malformed"),
        (
            "[x]\nlow=2\nhigh=1\nunit='m'\nsystem='rotary'\nkind='param'\ntarget='l'\nreason=''\n",
            "low < high",
        ),
        (
            "[x]\nlow=1\nhigh=2\nunit='m'\nsystem='rotary'\nkind='param'\ntarget='zz'\nreason=''\n",
            "not a parameter",
        ),
        (
            "[x]\nlow=1\nhigh=2\nunit='m'\nsystem='moon'\nkind='param'\ntarget='l'\nreason=''\n",
            "system",
        ),
        (
            "[x]\nlow=0.5\nhigh=2\nunit='1'\nsystem='both'\nkind='rule'\ntarget='w_margin'\n"
            "reason=''\n",
            "(40)",
        ),
        ("not toml [", "cannot read"),
        ("", "no factors"),
    ],
)
def test_a_bad_factors_file_is_one_line_and_exit_2(tmp_path, capsys, text, words):
    from pendgen.cli.app import main

    f = tmp_path / "box.toml"
    f.write_text(text)
    for cmd in (["study", "claims"], ["study", "fit"], ["study", "witness"]):
        out = tmp_path / "out"
        assert main([*cmd, "--factors", str(f), "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and str(f) in err[0] and words in err[0], err
        assert not out.exists()


def test_a_factors_file_sets_the_box(tmp_path):
    from pendgen.report.claims_study import factors_path

    text = factors_path().read_text().replace("low = 0.15\nhigh = 0.8", "low = 0.3\nhigh = 0.31", 1)
    f = tmp_path / "box.toml"
    f.write_text(text)
    fs = load_factors(f)
    assert (fs[0].name, fs[0].low, fs[0].high) == ("l_rotary", 0.3, 0.31)
    res = run_claims_study(
        out=tmp_path / "s", samples=1, duration=6.0, scheduler="sync", quiet=True, plots=False,
        factors=[x for x in fs if x.name == "l_rotary"],
    )  # fmt: skip
    assert all(0.3 <= ln["params"]["rotary"]["l"] <= 0.31 for ln in res.lines)
    assert res.study["factors"]["l_rotary"]["high"] == 0.31


def test_feasibility_bounds_follow_the_geometry():
    P = load_params("rotary")
    b = yaw_torque_bound(P, math.radians(40))
    assert b.required > b.available  # the 2.75 N m against 2.64 N m
    # a pivot farther out needs less yaw torque; more voltage gives more
    assert yaw_torque_bound(load_params("rotary", {"Rc": 0.11}), math.radians(40)).required < (
        b.required
    )
    assert yaw_torque_bound(load_params("rotary", {"V_max": 24.0}), 0.7).available == (
        pytest.approx(2 * b.available)
    )
    # small angle: tau ~ g (...) beta / Rc -> zero at zero
    assert yaw_torque_bound(P, 1e-6).required < 1e-3
    S = load_params("spherical")
    both = planar_force_bound(S, math.radians(30), math.radians(30))
    beta = planar_force_bound(S, 0.0, math.radians(30))
    assert both.required > beta.required
    assert beta.required == pytest.approx((S["M"] + S["m"]) * S["g"] * math.tan(math.radians(30)))


def test_feasibility_bounds_evaluate_as_their_sympy_expressions():
    """The lambdified bounds and ``expr.subs`` on the derived expressions: one computation."""
    from pendgen.report.feasibility import bound_expressions

    e = bound_expressions()
    rng = np.random.default_rng(3)
    for _ in range(5):
        scale = {k: float(rng.uniform(0.7, 1.4)) for k in ("l", "Rc", "m", "M", "Kt", "Ra")}
        a0, b0 = rng.uniform(-0.8, 0.8, size=2)
        for system, angles in (("rotary", {"beta": b0}), ("spherical", {"alpha": a0, "beta": b0})):
            P = load_params(system)
            P = load_params(system, {k: v * P[k] for k, v in scale.items() if k in P.values})
            vals = {**P.values, **angles}

            def at(expr, vals=vals):
                return float(expr.subs({s: vals[str(s)] for s in expr.free_symbols}))

            if system == "rotary":
                b = yaw_torque_bound(P, b0)
                assert b.required == pytest.approx(abs(at(e["tau"])), rel=1e-12)
                assert b.available == pytest.approx(at(e["tau_max"]), rel=1e-12)
            else:
                b = planar_force_bound(P, a0, b0)
                F = math.hypot(at(e["F"][0]), at(e["F"][1]))
                assert b.required == pytest.approx(F, rel=1e-12)


def test_fast_rule_equals_the_documented_rule_at_other_parameters():
    P = load_params("rotary", {"l": 0.35, "Rc": 0.05})
    slow = rule_gains("rotary", P)
    fast = rule_gain_tables("rotary", P)
    for table, entries in slow.items():
        for k, (v, _, _) in entries.items():
            assert np.allclose(fast[table][k], v)
    assert fast["stsmc"]["k"] != rule_gain_tables("rotary")["stsmc"]["k"]


def test_params_without_gains_rederive_the_gains_by_the_rule():
    from pendgen.core.gains import load_gains
    from pendgen.design.gain_rule import gains_for

    assert gains_for("rotary", None) is None  # the packaged defaults
    assert gains_for("rotary", {"l": 0.2}, "given.toml") == "given.toml"
    g = gains_for("rotary", {"l": 0.4})
    assert (
        g["stsmc"]["k"]
        == rule_gain_tables("rotary", load_params("rotary", {"l": 0.4}))["stsmc"]["k"]
    )
    assert g["stsmc"]["k"] != load_gains("rotary")["stsmc"]["k"]


def test_the_decides_section_states_the_numbers():
    from pendgen.report.decides import decides_section

    feas = {"required": 2.75, "available": 2.64, "unit": "N m", "definition": "",
            "feasible": False, "feasible_fraction": 0.25}  # fmt: skip
    claims = {
        str(i): {
            "hold_fraction": i / 10,
            "margin": {"min": -1, "median": 0, "max": 1},
            "deciding_factors": ["l_rotary", "Rc_rotary"],
            "indices": {},
            "feasibility": feas if i == 4 else None,
        }  # fmt: skip
        for i in range(1, 10)
    }
    study = {"method": "morris", "samples": 24, "index": "mu*", "claims": claims}
    sec = decides_section(study, [{"id": i, "holds": i == 1} for i in range(1, 10)])
    md = sec.to_markdown()
    assert len(sec.rows) == 9 and "What decides each claim" in md
    assert "holds in 40 %" in md and "2.75 N m against 2.64 N m" in md
    assert "Claim 1 holds under the documented defaults" in md
    assert md.count("No fit was run") >= 9 and "The matched tuning was not run" in md

    # with the matched tuning and a fit: verdicts and margins per claim, sentences from them
    def under(label, sign):
        return {
            "label": label,
            "verdicts": {str(i): (sign * (i - 5) > 0) for i in range(1, 10)},
            "margins": {str(i): sign * (i - 5) / 10 for i in range(1, 10)},
            "values": {"l_rotary": 0.5} if label == "fitted" else {},
        }

    sec = decides_section(study, under("default", 1), matched=under("matched", -1),
                          fitted=under("fitted", 1))  # fmt: skip
    md = sec.to_markdown()
    assert "No fit was run" not in md and "Fitted parameters: l_rotary = 0.5" in md
    assert "Claim 9 holds under the documented defaults (margin +0.4)" in md
    assert "Under the matched tuning it does not hold (margin -0.4, -0.8 from the defaults)" in md
    assert "The tuning decides this verdict" in md
    assert sec.rows[8][1:4] == ["holds (+0.4)", "does not hold (-0.4)", "holds (+0.4)"]


def test_one_morris_trajectory_analyses_without_numpy_warnings():
    """The quick study's single trajectory: SALib's sigma is undefined, mu_star is not."""
    import warnings

    from pendgen.report import claims_study as cs

    fs = cs.load_factors()
    X = cs._sample(fs, "morris", 1, 0)
    Y = np.random.default_rng(0).normal(size=X.shape[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        idx = cs._morris(fs, X, Y)
    assert set(idx) == {f.name for f in fs} and max(idx.values()) > 0


def test_sobol_reports_bootstrap_intervals_and_doubles_to_a_target_width(tmp_path):
    fs = [f for f in load_factors() if f.name in ("lean_rotary", "l_spherical")]
    res = run_claims_study(
        out=tmp_path / "s", method="sobol", samples=2, duration=6.0, scheduler="sync",
        quiet=True, plots=False, factors=fs, target_width=1e-9, max_samples=4,
    )  # fmt: skip
    conv = res.study["convergence"]
    assert [r["base_samples"] for r in conv["rounds"]] == [2, 4] and not conv["reached"]
    assert res.study["samples"] == 4 * (2 + 2) and res.reused == 1  # the first round's task
    c2 = res.study["claims"]["2"]
    assert set(c2["sobol"]) == {"S1", "S1_conf", "ST", "ST_conf"}
    assert c2["top_factor"] == "lean_rotary"
    assert c2["top_interval_width"] == 2 * c2["sobol"]["ST_conf"]["lean_rotary"] >= 0
    assert res.study["claims"]["1"]["sobol"]["ST"]["l_spherical"] == 0  # rotary: no influence
    assert set(conv["rounds"][-1]["widths"]) == set(res.study["claims"])
    assert conv["rounds"][0]["computed_points"] == 8 and conv["rounds"][1]["computed_points"] == 8
    # every claim with a non-zero interval is wider than 1e-9, and gets its projection
    wide = {k for k, w in conv["rounds"][-1]["widths"].items() if w > 0}
    assert wide and set(conv["unreached"]) == wide
    assert 0 <= c2["margin_tail_share"] <= 1
    with pytest.raises(Exception, match="sobol"):
        run_claims_study(out=tmp_path / "m", samples=1, target_width=0.1, quiet=True)


def test_the_command_says_which_claims_miss_the_target_width_and_what_they_need(
    tmp_path, capsys
):
    import re

    from pendgen.cli.app import main
    from pendgen.report.claims_study import factors_path

    # the box of two factors, cut from the shipped file's own tables
    tables = re.split(r"(?m)^(?=\[)", factors_path().read_text())
    keep = [t for t in tables if t.startswith(("[lean_rotary]", "[l_spherical]"))]
    assert len(keep) == 2
    box = tmp_path / "box.toml"
    box.write_text("".join(keep))
    out = tmp_path / "s"
    args = ["study", "claims", "--method", "sobol", "--samples", "2", "--target-width", "1e-9",
            "--max-samples", "4", "--duration", "6", "--scheduler", "sync", "--quiet",
            "--factors", str(box), "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    text = capsys.readouterr().out
    study = json.loads((out / "study.json").read_text())
    unreached = study["convergence"]["unreached"]
    assert "target 1e-09 NOT reached" in text and unreached
    for cid, u in unreached.items():
        assert f"claim {cid}: interval {u['width']:.3f}; at the N^-0.5 rate it needs" in text
        assert f"{u['base_samples_needed']} base samples ({u['points_needed']} points" in text


def test_the_sobol_projection_recovers_the_sample_a_known_rate_needs():
    from pendgen.report.claims_study import _projection

    # widths that fall exactly as N^-0.5 (claim "1") and as N^-0.25 (claim "2"); "3" converged
    rounds = [
        {"base_samples": 64, "points": 64 * 5, "computed_points": 64 * 5, "seconds": 10.0,
         "widths": {"1": 0.4, "2": 0.4, "3": 0.05}},
        {"base_samples": 256, "points": 256 * 5, "computed_points": 192 * 5, "seconds": 40.0,
         "widths": {"1": 0.2, "2": 0.4 / 2**0.5, "3": 0.02}},
    ]  # fmt: skip
    p = _projection(rounds, 0.1, k=3)
    assert set(p) == {"1", "2"}
    assert p["1"]["base_samples_needed"] == 1024 and p["1"]["points_needed"] == 1024 * 5
    assert p["1"]["observed_rate"] == pytest.approx(0.5)
    assert p["2"]["observed_rate"] == pytest.approx(0.25)
    assert p["2"]["base_samples_needed"] == 2048  # 256 * 2.83^2 = 2048 exactly, a power of two
    # the 256 x 5 points held are not computed again: (1024 - 256) x 5 more at 40 s / 256 x 5
    assert p["1"]["hours_here"] == pytest.approx((1024 - 256) * 5 * 40.0 / (256 * 5) / 3600)
    assert _projection(rounds[:1], 0.1, k=3)["1"]["observed_rate"] is None


def test_the_tail_share_tells_a_rare_event_margin_from_a_spread_one():
    from pendgen.report.claims_study import _tail_share

    rng = np.random.default_rng(1)
    spread = rng.normal(size=100_000)
    rare = np.full(100_000, -0.95) + 0.01 * rng.normal(size=100_000)
    rare[:20] = 0.5  # 20 points of 100,000 where the claim holds
    assert 0.005 < _tail_share(spread) < 0.03
    assert _tail_share(rare) > 0.5
    assert _tail_share(np.zeros(10)) == 0.0


def test_the_decides_section_says_whether_each_claim_can_hold():
    from pendgen.report.decides import decides_section

    def claim(verdict, margin, **kw):
        return {"verdict": verdict, "best_margin": margin, "evaluations": 513, **kw}

    witness = {
        "budget": 512,
        "claims": {
            "1": claim("holds as documented", 0.97),
            "4": claim("impossible in the box", -0.9, bound={"best_slack": -0.2}),
            "8": claim(
                "witness",
                0.6,
                point={"factors": {"l_spherical": 0.5}},
                plausibility={"at_end_of_range": ["M"]},
            ),  # fmt: skip
            "9": claim("not found", -0.53),
        },
    }
    sec = decides_section(None, [{"id": i, "holds": i == 1} for i in range(1, 10)],
                          witness=witness, witness_note="read from `w.json`")  # fmt: skip
    assert sec.header[-1] == "can it hold?"
    col = {r[0]: r[-1] for r in sec.rows}
    assert col["1"] == "holds as documented"
    assert col["4"] == "impossible in the box (bound slack -0.2)"
    assert col["8"] == "witness found (margin +0.6; at the end of the range: M)"
    assert col["9"] == "not found within 513 points (best -0.53)"
    assert col["2"] == "not searched"
    md = sec.to_markdown()
    assert "found a point where it holds (margin +0.6 after 513 points): l_spherical = 0.5" in md
    assert "no robot in the box can hold the start" in md and "read from `w.json`" in md
