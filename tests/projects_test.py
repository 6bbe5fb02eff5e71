"""Projects: a user's own system through the whole pipeline, from a folder of its own.

The worked example (``examples/furuta``) is copied to a temporary folder (nothing is written
into the checkout or the package), regenerated, and checked:

* its ``furuta_ode`` against an independent closed form of the Furuta equations (typed here,
  from the Lagrangian written out by hand) and against the built-in rotary pendulum, which
  is the same mechanism (the robot's yaw as the arm);
* simulate, simulate_many and the CLI agree bit for bit; every controller balances;
* a copy of a built-in system (``pendgen new --from rotary``) simulates bit for bit as the
  built-in one; the template (``pendgen new``) runs as it is;
* every kind of broken project gets one line and exit 2.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pendgen
from pendgen.cli.app import main
from pendgen.core.errors import InputError
from pendgen.core.project import load_project, using

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "furuta"


def _cli(*argv: str) -> int:
    return main(list(argv))


@pytest.fixture(scope="module")
def furuta(tmp_path_factory, session_cache):
    """The example project, copied and regenerated once (its own generated/ and gains)."""
    import os

    os.environ["PENDGEN_CACHE"] = str(session_cache)
    d = tmp_path_factory.mktemp("proj") / "furuta"
    shutil.copytree(EXAMPLE, d, ignore=shutil.ignore_patterns("generated", "out"))
    (d / "data" / "gains.toml").unlink(missing_ok=True)
    assert _cli("regenerate", "--project", str(d)) == 0
    yield d
    os.environ.pop("PENDGEN_CACHE", None)


def _closed_form(x, u, p):
    """``[q', q'']`` of the Furuta pendulum from its Lagrangian, written out by hand.

    T = 1/2 J_arm th'^2 + 1/2 m (th'^2 (r^2 + l^2 sin^2 a) + 2 r l cos a th' a' + l^2 a'^2)
        + 1/2 (J_p a'^2 + (J_p sin^2 a + J_a cos^2 a) th'^2),   V = m g l cos a.
    """
    th, a, thd, ad = x
    g, m, l, r, J_arm, J_p, J_a = (p[k] for k in ("g", "m", "l", "r", "J_arm", "J_p", "J_a"))
    s, c = np.sin(a), np.cos(a)
    E = m * l**2 + J_p - J_a
    M = np.array(
        [[J_arm + m * r**2 + (m * l**2 + J_p) * s**2 + J_a * c**2, m * r * l * c],
         [m * r * l * c, m * l**2 + J_p]]
    )  # fmt: skip
    h = np.array(
        [2 * E * s * c * ad * thd - m * r * l * s * ad**2, -E * s * c * thd**2 - m * g * l * s]
    )
    qdd = np.linalg.solve(M, np.array([u[0], 0.0]) - h)
    return np.array([thd, ad, *qdd])


def _params(names, values):
    return [values[k] for k in names]


def test_furuta_ode_is_the_closed_form(furuta):
    sig = pendgen.signature("furuta_ode", project=furuta)
    assert sig["inputs"]["x"] == ["theta", "alpha", "theta_dot", "alpha_dot"]
    assert sig["inputs"]["u"] == ["tau"]
    assert sorted(sig["inputs"]["p"]) == sorted(["g", "m", "l", "r", "J_arm", "J_p", "J_a"])
    f = pendgen.load("furuta_ode", project=furuta)
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(50):
        p = dict(
            zip(["g", "m", "l", "r", "J_arm", "J_p", "J_a"], rng.uniform(0.01, 2, 7), strict=True)
        )
        p["J_a"] = rng.choice([0.0, p["J_a"]])  # a thin rod too
        x = rng.uniform(-3, 3, 4)
        u = rng.uniform(-1, 1, 1)
        got = np.array(f(x, u, _params(sig["inputs"]["p"], p))).ravel()
        want = _closed_form(x, u, p)
        worst = max(worst, float(np.max(np.abs(got - want) / (1 + np.abs(want)))))
    assert worst < 1e-12


def test_furuta_is_the_rotary_pendulum_with_the_arm_as_robot(furuta):
    # the same mechanism: the robot's yaw phi is the arm's theta, beta is alpha, Rc is r
    fu = pendgen.load("furuta_ode", project=furuta)
    rot = pendgen.load("rotary_ode")
    pf = pendgen.signature("furuta_ode", project=furuta)["inputs"]["p"]
    pr = pendgen.signature("rotary_ode")["inputs"]["p"]
    rng = np.random.default_rng(3)
    for _ in range(20):
        v = dict(
            zip(["g", "m", "l", "r", "J_arm", "J_p", "J_a"], rng.uniform(0.05, 2, 7), strict=True)
        )
        rv = {"g": v["g"], "m": v["m"], "l": v["l"], "Rc": v["r"], "Iczz": v["J_arm"],
              "Ipxx": v["J_p"], "Ipyy": v["J_p"], "Ipzz": v["J_a"]}  # fmt: skip
        th, a, thd, ad = rng.uniform(-2, 2, 4)
        tau = rng.uniform(-1, 1)
        xf = np.array(fu([th, a, thd, ad], [tau], _params(pf, v))).ravel()
        xr = np.array(rot([a, th, ad, thd], [tau], _params(pr, rv))).ravel()
        np.testing.assert_allclose(xf, xr[[1, 0, 3, 2]], rtol=1e-12, atol=1e-12)


def test_the_project_folder_holds_its_own_functions_only(furuta):
    manifest = json.loads((furuta / "generated" / "manifest.json").read_text())
    names = set(manifest["functions"])
    assert "furuta_ode" in names and "furuta_stsmc_chunk" in names
    assert not any(n.startswith(("rotary", "spherical", "omni")) for n in names)
    # the search path: the project's functions first, the package's after
    listed = pendgen.list_functions(project=furuta)
    assert "furuta_lqr_step" in listed and "rotary_ode" in listed
    assert "furuta_ode" not in pendgen.list_functions()


def test_the_committed_example_is_what_regenerate_writes(furuta):
    """examples/furuta/generated/ and its gains are committed: the folder a fresh regeneration
    of a copy writes (`make regenerate` rewrites them)."""
    from pendgen.build import artifacts

    drift = artifacts.generated_drift(furuta / "generated", EXAMPLE / "generated")
    hint = "examples/furuta/generated/ is out of date: run `make regenerate`"
    assert not drift.functions, f"{hint} (stale: {', '.join(drift.functions)})"
    gains = (furuta / "data" / "gains.toml").read_text()
    assert gains == (EXAMPLE / "data" / "gains.toml").read_text(), hint
    if drift.skipped:
        pytest.skip(drift.skipped)
    assert not drift.files, f"{hint} ({len(drift.files)} files differ: {drift.files[:10]})"


def test_a_project_without_generated_code_says_how_to_make_it(tmp_path):
    d = _broken(tmp_path, lambda d: shutil.rmtree(d / "generated", ignore_errors=True))
    with pytest.raises(InputError, match="regenerate --project"):
        pendgen.load("furuta_ode", project=d)


def test_a_second_regeneration_is_byte_identical(furuta, tmp_path):
    """The second run, partial (``--system``) over a copy of the folder, is the first."""
    from pendgen.build.regenerate import compare

    out = tmp_path / "again"
    shutil.copytree(furuta / "generated", out)
    for f in out.glob("furuta_lqr_*"):  # a partial run rebuilds its system's files
        f.unlink()
    argv = ("regenerate", "--project", str(furuta), "--system", "furuta", "--out", str(out))
    assert _cli(*argv) == 0
    assert compare(out, furuta / "generated") == []


def _second_system(d: Path, name: str) -> None:
    """Declare ``name`` in project ``d``: the same pendulum, LQR only, its own data tables."""
    decl = (d / "pendgen.toml").read_text()
    own = decl[decl.index("[systems.furuta]") :].replace("systems.furuta", f"systems.{name}")
    own = own.replace('controllers = ["lqr", "smc", "stsmc"]', 'controllers = ["lqr"]')
    (d / "pendgen.toml").write_text(decl + "\n" + own)
    params = (d / "data" / "params.toml").read_text()
    (d / "data" / "params.toml").write_text(
        params + "\n" + params[params.index("[furuta]") :].replace("[furuta]", f"[{name}]")
    )
    scen = (d / "data" / "scenarios.toml").read_text()
    for s in ("nominal", "disturbance", "large-angle"):
        block = scen[scen.index(f"[{s}.furuta]") :].split("\n\n")[0]
        scen += "\n\n" + block.replace(f"[{s}.furuta]", f"[{s}.{name}]")
    (d / "data" / "scenarios.toml").write_text(scen + "\n")


def test_regenerate_one_system_keeps_the_others_as_they_are(furuta, tmp_path):
    from pendgen.build.regenerate import stale_functions

    d = tmp_path / "two"
    shutil.copytree(furuta, d)
    _second_system(d, "pole")
    before = {f.name: f.read_bytes() for f in (furuta / "generated").iterdir()}
    assert _cli("regenerate", "--project", str(d), "--system", "pole") == 0
    after = {f.name: f.read_bytes() for f in (d / "generated").iterdir()}
    manifest = json.loads(after["manifest.json"])
    new = sorted(set(after) - set(before))
    assert new and all(n.startswith("pole_") for n in new)
    assert all(after[n] == before[n] for n in before if n not in ("manifest.json", "README.md"))
    furuta_fns = json.loads(before["manifest.json"])["functions"]
    assert {n: manifest["functions"][n] for n in furuta_fns} == furuta_fns
    assert "pole_lqr_run" in manifest["functions"] and "pole_smc_run" not in manifest["functions"]
    assert stale_functions(d / "generated") == []
    r = pendgen.simulate("pole", "lqr", duration=1.0, project=d)
    ref = pendgen.simulate("furuta", "lqr", duration=1.0, project=furuta)
    assert np.array_equal(r.signals["alpha"], ref.signals["alpha"])
    assert _cli("regenerate", "--project", str(d), "--system", "nope") == 2
    assert _cli("regenerate", "--project", str(d), "--system", "pole", "--check") == 0
    assert _cli("check-gains", "--project", str(d), "--system", "pole") == 0  # LQR alone


@pytest.mark.parametrize("controller", ["lqr", "smc", "stsmc"])
def test_every_controller_balances_the_furuta_pendulum(furuta, controller):
    for scenario in ("nominal", "disturbance"):
        r = pendgen.simulate("furuta", controller, scenario=scenario, project=furuta)
        assert not r.fell, (controller, scenario)
        assert abs(r.signals["alpha"][-1]) < 0.01
        assert np.all(np.abs(r.signals["V_tau"]) <= 10.0)  # the declared V_max
    enc = pendgen.simulate("furuta", controller, sensors="encoders", project=furuta)
    assert not enc.fell


def test_simulate_many_equals_simulate_bit_for_bit(furuta):
    leans = [0.02, 0.05, -0.04]
    b = pendgen.simulate_many(
        "furuta", "stsmc", {"alpha": leans}, duration=2.0, project=furuta, threads=2
    )
    for i, a in enumerate(leans):
        r = pendgen.simulate("furuta", "stsmc", duration=2.0, x0={"alpha": a}, project=furuta)
        assert b.metrics["max_abs"]["alpha"][i] == r.metrics["max_abs"]["alpha"]
        assert b.metrics["control_effort"][i] == r.metrics["control_effort"]


def test_the_cli_gives_the_numbers_of_the_api(furuta, tmp_path):
    out = tmp_path / "run"
    status = _cli(
        "simulate", "--project", str(furuta), "--system", "furuta", "--controller", "lqr",
        "--scenario", "disturbance", "--out", str(out), "--no-figures",
    )  # fmt: skip
    assert status == 0
    cli = json.loads((out / "metrics.json").read_text())["metrics"]
    api = pendgen.simulate("furuta", "lqr", scenario="disturbance", project=furuta).metrics
    assert cli["max_abs"] == api["max_abs"] and cli["control_effort"] == api["control_effort"]


def test_check_gains_reports_the_conditions_of_the_structure(furuta, capsys):
    assert _cli("check-gains", "--project", str(furuta), "--system", "furuta",
                "--format", "json") == 0  # fmt: skip
    rep = json.loads(capsys.readouterr().out)
    assert rep["verdict"] == "pass"
    assert {r["controller"] for r in rep["linear"]} == {"lqr", "smc", "stsmc"}
    assert "furuta" in rep["sector"]


def test_as_nlsys_of_a_project_model(furuta):
    sys_ = pendgen.as_nlsys("furuta", project=furuta)
    assert list(sys_.state_labels) == ["theta", "alpha", "theta_dot", "alpha_dot"]


def test_the_dsp_export_of_a_project_system_builds(furuta, tmp_path):
    if shutil.which("make") is None or shutil.which("cc") is None:
        pytest.skip("no make or C compiler")
    out = tmp_path / "dsp"
    assert _cli("export-c", "--project", str(furuta), "--target", "dsp", "--system", "furuta",
                "--controller", "stsmc", "--out", str(out)) == 0  # fmt: skip
    subprocess.run(["make", "-C", str(out)], check=True, capture_output=True)


def test_new_from_rotary_is_bit_identical_to_the_built_in(tmp_path, session_cache, monkeypatch):
    monkeypatch.setenv("PENDGEN_CACHE", str(session_cache))
    d = tmp_path / "mine"
    assert _cli("new", str(d), "--from", "rotary") == 0
    assert _cli("regenerate", "--project", str(d)) == 0
    for c in ("stsmc", "lqr"):
        mine = pendgen.simulate("rotary", c, scenario="disturbance", duration=3.0, project=d)
        ref = pendgen.simulate("rotary", c, scenario="disturbance", duration=3.0)
        for k in ref.signals:
            assert np.array_equal(mine.signals[k], ref.signals[k]), (c, k)
        assert mine.metrics == ref.metrics


def test_a_copy_with_its_own_parameter_names_runs_as_the_built_in(tmp_path, session_cache,
                                                                  monkeypatch, capsys):  # fmt: skip
    """The parameters are the derivation's own: the rotary copied with its arm offset called
    ``r_arm`` instead of ``Rc`` runs as the built-in (nothing below the printed law reads a
    parameter by name: the omni base takes the robot's mass and yaw inertia, ``m Rc^2``
    included, off the plant's mass matrix). Not bit for bit: SymPy orders the terms of a sum
    by their symbols' names, so a rename reorders the floating-point operations."""
    import re

    monkeypatch.setenv("PENDGEN_CACHE", str(session_cache))
    d = tmp_path / "renamed"
    assert _cli("new", str(d), "--from", "rotary") == 0
    touched = 0
    for f in [*d.rglob("*.py"), *d.rglob("*.toml")]:
        text = f.read_text()
        new = re.sub(r"\bRc\b", "r_arm", text)
        if new != text:
            f.write_text(new)
            touched += 1
    assert touched >= 4  # both derivations, the declaration, the parameters
    # the paper's printed law is written in the paper's names: kept, it is refused in one line
    assert _cli("regenerate", "--project", str(d)) == 2
    assert "stsmc-printed reads Rc" in capsys.readouterr().err
    decl = d / "pendgen.toml"
    decl.write_text(decl.read_text().replace(', "stsmc-printed"]', "]"))
    assert _cli("regenerate", "--project", str(d)) == 0
    assert "Rc" not in pendgen.signature("rotary_ode", project=d)["inputs"]["p"]
    for c in ("stsmc", "lqr"):
        mine = pendgen.simulate("rotary", c, scenario="disturbance", duration=3.0, project=d)
        ref = pendgen.simulate("rotary", c, scenario="disturbance", duration=3.0)
        for k in ref.signals:
            np.testing.assert_allclose(mine.signals[k], ref.signals[k], rtol=1e-9, atol=1e-12)
        assert mine.metrics["max_abs"] == pytest.approx(ref.metrics["max_abs"], rel=1e-9)


def test_the_template_runs_as_it_is(tmp_path, session_cache, monkeypatch):
    monkeypatch.setenv("PENDGEN_CACHE", str(session_cache))
    d = tmp_path / "lab"
    assert _cli("new", str(d)) == 0
    assert _cli("regenerate", "--project", str(d)) == 0
    r = pendgen.simulate("cartpole", "lqr", project=d)
    assert not r.fell and r.metrics["units"]["x"] == "m"
    assert _cli("new", str(d)) == 2  # not over an existing project


def test_the_project_is_found_from_the_working_directory(furuta, monkeypatch, capsys):
    monkeypatch.chdir(furuta / "data")
    monkeypatch.delenv("PENDGEN_PROJECT", raising=False)
    assert _cli("show", "furuta") == 0
    assert "Model furuta: q = ['theta', 'alpha']" in capsys.readouterr().out


def test_gain_rule_help_does_not_rewrite_the_gains():
    from pendgen.core.gains import default_gains_path

    before = default_gains_path().stat().st_mtime_ns
    proc = subprocess.run(
        [sys.executable, "-m", "pendgen.design.gain_rule", "--help"], capture_output=True
    )
    assert proc.returncode == 0 and b"--out" in proc.stdout
    assert default_gains_path().stat().st_mtime_ns == before


# -- broken projects: one line, exit 2 -----------------------------------------------------


def _broken(tmp_path: Path, edit) -> Path:
    d = tmp_path / "broken"
    shutil.copytree(EXAMPLE, d, ignore=shutil.ignore_patterns("generated", "out"))
    edit(d)
    return d


def _replace(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


BROKEN = {
    "malformed toml": (lambda d: (d / "pendgen.toml").write_text("[project\n"), "pendgen.toml"),
    "no name": (
        lambda d: _replace(d / "pendgen.toml", 'name = "furuta"', ""),
        "[project] name is missing",
    ),
    "unknown key": (
        lambda d: _replace(d / "pendgen.toml", 'base = "fixed"', 'bas = "fixed"'),
        "[systems.furuta] bas: unknown key",
    ),
    "a key of the omni base on a fixed one": (
        lambda d: _replace(
            d / "pendgen.toml", 'base = "fixed"', 'base = "fixed"\nprinted_mirror = { x = "y" }'
        ),
        "[systems.furuta] printed_mirror: a key of the omni base",
    ),
    "two systems of one name": (
        lambda d: _replace(d / "pendgen.toml", "[systems.furuta.limits]", "[systems.furuta]\n"),
        "pendgen.toml",
    ),
    "a derivation that raises": (
        lambda d: _replace(
            d / "derivations" / "furuta.py",
            '    tau = sp.Symbol("tau", real=True)',
            '    raise RuntimeError("oops")',
        ),  # fmt: skip
        "model() raised RuntimeError: oops",
    ),
    "a derivation of the wrong shape": (
        lambda d: _replace(d / "derivations" / "furuta.py", '        "bodies": [arm, rod],', ""),
        "model() lacks bodies",
    ),
    "a parameter missing": (
        lambda d: _replace(d / "data" / "params.toml", "r = 0.085", ""),
        "does not list (or the data file lacks)",
    ),
    "a non-physical parameter": (
        lambda d: _replace(d / "data" / "params.toml", "m = 0.024 ", "m = -0.024 "),
        "m = -0.024 is non-physical",
    ),
    "a mass matrix not positive definite": (
        lambda d: _replace(
            d / "derivations" / "furuta.py", '"bodies": [arm, rod]', '"bodies": [arm]'
        ),
        "not positive definite at the upright",
    ),
    "a controller without its structure": (
        # a torque on the rod as well: no coordinate is left unactuated, no regular form
        lambda d: _replace(
            d / "derivations" / "furuta.py",
            '"forcelist": [(A, tau * N.z)]',
            '"forcelist": [(A, tau * N.z), (R, tau * A.x)]',
        ),
        "unactuated",
    ),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_a_broken_project_gets_one_line_and_exit_2(case, tmp_path):
    edit, expected = BROKEN[case]
    d = _broken(tmp_path, edit)
    proc = subprocess.run(
        [sys.executable, "-m", "pendgen", "regenerate", "--project", str(d)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert expected in lines[0], lines[0]
    assert not (d / "generated").exists()  # nothing half-written


def test_load_project_names_the_file_table_and_key(tmp_path):
    d = _broken(
        tmp_path, lambda d: _replace(d / "pendgen.toml", 'kind = "dc-motor"', 'kind = "servo"')
    )
    with pytest.raises(InputError, match=r"pendgen.toml: \[systems.furuta.actuators.tau\] kind"):
        load_project(d)


def _copy(tmp_path: Path, system: str) -> Path:
    """``pendgen new --from SYSTEM``: the package's declaration of the system, as text."""
    d = tmp_path / system
    assert _cli("new", str(d), "--from", system) == 0
    return d


def test_an_outer_loop_motion_follows_its_command_unless_declared(tmp_path):
    from pendgen.core.registry import get_system

    rotary, offset = _copy(tmp_path, "rotary"), _copy(tmp_path, "spherical-offset")
    for d in (rotary, offset):  # the paper's loops declare it: drop it, the default stays
        text = (d / "pendgen.toml").read_text()
        assert ", motion = " in text
        (d / "pendgen.toml").write_text(re.sub(r', motion = "\w+"', "", text))
    with using(load_project(rotary)):
        assert [pd.motion for pd in get_system("rotary").outer_loop] == ["translation"] * 2
    with using(load_project(offset)):
        (pd,) = get_system("spherical-offset").outer_loop
        assert (pd.command, pd.motion, pd.inertia) == ("tau", "rotation", "ICzz")
    declared = 'position_gain = "Kphi2", motion = "translation"'
    _replace(offset / "pendgen.toml", 'position_gain = "Kphi2"', declared)
    with using(load_project(offset)):  # declared: the declaration's, whatever the command
        assert get_system("spherical-offset").outer_loop[0].inertia == "Mt"
    # built in Python, a PD loop has the loader's default too
    from pendgen.core.declarations import PD

    assert PD("tau", "phi", "K1", "K2").motion == "rotation"
    assert PD("Fx", "x", "K1", "K2").motion == "translation"
    assert PD("tau", "phi", "K1", "K2", motion="translation").inertia == "Mt"


def test_an_outer_loop_motion_of_neither_kind_gets_one_line(tmp_path):
    d = _copy(tmp_path, "spherical-offset")
    _replace(d / "pendgen.toml", 'motion = "rotation"', 'motion = "spin"')
    expected = (
        r"pendgen.toml: \[systems.spherical-offset.outer_loop\[0\]\] motion = 'spin'; "
        "expected one of translation, rotation"
    )
    with pytest.raises(InputError, match=expected):
        load_project(d)
    proc = subprocess.run(
        [sys.executable, "-m", "pendgen", "regenerate", "--project", str(d)],
        capture_output=True,
        text=True,
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "Traceback" not in proc.stderr
    assert "outer_loop[0]] motion = 'spin'" in lines[0], lines[0]


@pytest.mark.slow
def test_the_checks_quote_the_declared_labels_only(tmp_path, session_cache, monkeypatch):
    """A PD loop without ``printed``: its reasons and checks name no equation; the sliding
    laws are quoted by the models' ``printed_law`` (the paper's labels are declared, never
    chosen by the loop's inertia)."""
    monkeypatch.setenv("PENDGEN_CACHE", str(session_cache))
    from pendgen.core.params import load_params
    from pendgen.design.gain_rule import PD_BANDWIDTH, rule_gains
    from pendgen.design.stability.linear import pd_linear_check, sliding_linear_check

    d = _copy(tmp_path, "spherical-offset")
    _replace(d / "pendgen.toml", ', printed = "(105)"', "")
    _replace(d / "pendgen.toml", '"cart-pole laws (98)-(104)"', '"axis laws (7)-(9)"')
    with using(load_project(d)):
        P = load_params("spherical-offset")
        rule = rule_gains("spherical-offset", P)
        why = f"critically damped at {PD_BANDWIDTH} rad/s on ICzz"
        assert rule["pd"]["Kphi1"][1:] == ("N m s/rad", why)
        assert rule["pd"]["Kphi2"][1:] == ("N m/rad", why)
        pd = {k: v[0] for k, v in rule["pd"].items()}
        (r,) = pd_linear_check("spherical-offset", P.values, pd)
        assert r.what == (
            "tau = -Kphi1 phi_dot - Kphi2 phi on ICzz phi'' = tau (rotation decoupled at upright)"
        )
        st = {k: rule["stsmc"][k][0] for k in "kab"}
        *_, coupled = sliding_linear_check(
            "spherical-offset", P.values, st["k"], st["a"], st["b"], 0.0, "stsmc", pd=pd
        )
    assert coupled.what == (
        "coupled spherical-offset model linearized at upright, Fx and Fy from the per-axis "
        "axis laws (7)-(9) with v = 0, tau from the PD loop"
    )


def test_a_project_system_shadows_a_built_in_inside_that_project_only(furuta):
    proj = load_project(furuta)
    with using(proj):
        from pendgen.core.registry import get_system

        assert get_system("furuta").base == "fixed"
        assert get_system("rotary").base == "omni"  # built-ins stay visible
    with pytest.raises(InputError, match="unknown system 'furuta'"):
        from pendgen.core.registry import get_system

        get_system("furuta")


def test_the_region_of_attraction_of_a_project_system(furuta, tmp_path, capsys):
    out = tmp_path / "roa"
    assert _cli("roa", "--project", str(furuta), "--system", "furuta", "--controller", "lqr",
                "--out", str(out), "--basin", "0", "0", "--format", "json") == 0  # fmt: skip
    res = json.loads((out / "roa.json").read_text())
    assert res["direction"] == "alpha"  # the system's own pendulum angle
    assert 5.0 < res["controllers"]["lqr"]["boundary_deg"] < 57.3  # inside the fall limit


def test_an_edited_project_is_read_again_in_the_same_process(tmp_path, monkeypatch):
    from pendgen.core import project as P

    monkeypatch.setattr(P, "_RECHECK", 0.0)  # no grace period between two calls
    d = _broken(tmp_path, lambda d: None)
    first = P.resolve(d)
    assert P.resolve(d) is first  # unchanged files: the same object, the same caches
    params = d / "data" / "params.toml"
    params.write_text(params.read_text().replace("r = 0.085", "r = 0.09 "))
    again = P.resolve(d)
    assert again is not first and again.key != first.key


def _two_motors(d: Path) -> None:
    """The template's cart-pole with a second DC motor at the pivot, each with its constants."""
    deriv = d / "derivations" / "cartpole.py"
    text = deriv.read_text()
    text = text.replace('F = sp.Symbol("F", real=True)', 'F, T = sp.symbols("F T", real=True)')
    forces = '"forcelist": [(C, F * N.x), (R, T * N.y)],'
    text = text.replace('"forcelist": [(C, F * N.x)],', forces)
    text = text.replace('"inputs": [F],', '"inputs": [F, T],')
    deriv.write_text(text)
    decl = (d / "pendgen.toml").read_text()
    decl = decl.replace('controllers = ["lqr", "smc", "stsmc"]', 'controllers = ["lqr"]')
    decl = decl.replace(
        'F = { kind = "dc-motor", joint = "x" }',
        'F = { kind = "dc-motor", joint = "x", motor = "cart" }\n'
        'T = { kind = "dc-motor", joint = "alpha", motor = "pivot" }',
    )
    decl = decl.replace("F = 10.0         # N", "F = 10.0\nT = 0.5")
    (d / "pendgen.toml").write_text(decl)
    params = (d / "data" / "params.toml").read_text()
    motor = params[params.index("Kt = ") :]
    params = params[: params.index("Kt = ")]
    for name, scale in (("cart", 1.0), ("pivot", 0.05)):
        for line in motor.strip().splitlines():
            key, rest = line.split("=", 1)
            value = float(rest.split("#")[0]) * (scale if key.strip() == "Kt" else 1.0)
            params += f"{key.strip()}_{name} = {value!r}\n"
    (d / "data" / "params.toml").write_text(params)
    scen = (d / "data" / "scenarios.toml").read_text()
    (d / "data" / "scenarios.toml").write_text(scen.replace("d_F = 0.5", "d_F = 0.5\nd_T = 0.0"))


def test_two_dc_motors_each_with_its_own_constants(tmp_path, session_cache, monkeypatch):
    monkeypatch.setenv("PENDGEN_CACHE", str(session_cache))
    d = tmp_path / "two-motors"
    assert _cli("new", str(d)) == 0
    _two_motors(d)
    assert _cli("regenerate", "--project", str(d)) == 0
    plant = pendgen.load("cartpole_plant_ode", project=d)
    ode = pendgen.load("cartpole_ode", project=d)
    sig_p = pendgen.signature("cartpole_plant_ode", project=d)
    sig = pendgen.signature("cartpole_ode", project=d)
    assert sig_p["inputs"]["u"] == ["V_F", "V_T"]
    names = sig_p["inputs"]["p"]
    assert {"Kt_cart", "Ra_cart", "n_cart", "Kt_pivot", "Ra_pivot", "n_pivot"} <= set(names)
    rng = np.random.default_rng(3)
    values = {n: v for n, v in zip(names, rng.uniform(0.5, 2.0, len(names)), strict=True)}
    for _ in range(10):
        x, V = rng.normal(size=4), rng.normal(size=2)
        rates = dict(zip(sig["inputs"]["x"][2:], x[2:], strict=True))
        tau = [
            values[f"n_{m}"] * values[f"Kt_{m}"]
            * (v - values[f"n_{m}"] * values[f"Kt_{m}"] * rates[q]) / values[f"Ra_{m}"]
            for m, v, q in (("cart", V[0], "x_dot"), ("pivot", V[1], "alpha_dot"))
        ]  # fmt: skip
        p = [values[n] for n in sig["inputs"]["p"]]
        want = np.asarray(ode(x, tau, p)).ravel()
        got = np.asarray(plant(x, V, [values[n] for n in names])).ravel()
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    r = pendgen.simulate("cartpole", "lqr", scenario="disturbance", duration=2.0, project=d)
    assert not r.fell and "V_T" in r.signals
