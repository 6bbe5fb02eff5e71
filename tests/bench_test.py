"""The benchmark script runs end to end on a tiny size (no timing is asserted)."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _run_module():
    spec = importlib.util.spec_from_file_location("bench_run", BENCH / "run.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_bench_quick_runs_and_agrees(tmp_path):
    out = tmp_path / "results.json"
    r = subprocess.run(
        [sys.executable, str(BENCH / "run.py"), "--quick", "--out", str(out), "--no-readme"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(out.read_text())
    assert res["meta"]["quick"] is True
    assert res["agreement"]["passed"] is True
    names = [c["name"] for c in res["single_run"]["contenders"]]
    assert names[0] == "pendgen compiled loop, DM calls" and len(names) == 6
    assert any("python-control" in n for n in names) and any("SciPy" in n for n in names)
    assert res["single_run"]["negative_control"]["detected"] is True
    for c in res["single_run"]["contenders"]:
        assert c["agrees"] and c["time_s"] > 0
    assert res["batch"]["initial_states"] == 128
    assert {f["name"] for f in res["per_call"]["functions"]} >= {
        "rotary_plant_ode",
        "rotary_stsmc_controller",
    }
    assert res["regeneration"]["derive_s"] > 0
    md = out.with_suffix(".md").read_text()
    assert "| pendgen compiled loop, DM calls |" in md and "QUICK" in md
    # JAX is an optional extra: its rows are there and agree, or skipped with the reason.
    if importlib.util.find_spec("jax") is None:
        assert "skipped" in res["jax"] and "JAX rows skipped" in r.stderr
    else:
        assert res["jax"]["agreement_passed"] is True
        assert {row["kind"] for row in res["jax"]["rows"]} == {"single", "batch"}
        assert "**6. JAX" in md


def test_readme_section_is_replaced_between_markers(tmp_path):
    mod = _run_module()
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\nbefore\n\n{mod.START}\nold table\n{mod.END}\n\nafter\n")
    mod.update_readme("| new | table |\n", readme)
    mod.update_readme("| newer | table |\n", readme)
    text = readme.read_text()
    assert "old table" not in text and "| new |" not in text and "| newer | table |" in text
    assert text.startswith("# x\n\nbefore") and text.rstrip().endswith("after")
    assert text.count(mod.START) == 1 and text.count(mod.END) == 1


def test_jax_contender_agrees_on_a_short_run():
    """With JAX installed (the ``bench`` extra): one 1 s run of the JAX loop, printed from the
    same SymPy expressions, follows pendgen's compiled loop to 1e-9 (states and voltages)."""
    pytest.importorskip("jax")
    sys.path.insert(0, str(BENCH))
    try:
        import jax_loop
        import peers
    finally:
        sys.path.remove(str(BENCH))
    r = jax_loop.measure_single(1.0, 1)
    loop = peers.make_loop("rotary", "stsmc", "disturbance", duration=1.0)
    ref = peers.pendgen_chunk(loop)()
    traj = peers.Trajectory(x=np.array(r["x"]), u=np.array(r["u"]))
    err = peers.compare(ref, traj)
    assert err["state"] <= 1e-9 and err["voltage"] <= 1e-9, err
    # The check can fail: the same trajectory with the disturbance one sample late differs.
    late = peers.make_loop("rotary", "stsmc", "disturbance", duration=1.0)
    late.S0 = late.S0.copy()
    late.S0[late.lay.s_index("t")] = late.Ts
    shifted = peers.compare(peers.pendgen_chunk(late)(), traj)
    assert shifted["state"] > 1e-9 or shifted["voltage"] > 1e-9
    assert r["ops"]["jaxpr_equations"] > 0 and r["compile_s"] > 0
