"""Shared fixtures: an isolated compile cache, and a marker for the slow tests."""

from __future__ import annotations

import json
import signal

import pytest


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: takes more than a few seconds (still part of `make test`)"
    )
    # A shell that starts a job in the background without job control (`cmd &` in a
    # script or a subshell) leaves SIGINT ignored, and every child inherits that: a plain
    # Python child then never sees the Ctrl-C the interrupt tests send. A handler of our
    # own is reset to the default at exec, so the children start as from a terminal.
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """An empty ``PENDGEN_CACHE`` and a loader that forgot what it loaded before."""
    from pendgen.runtime import loader

    cache = tmp_path / "cache"
    monkeypatch.setenv("PENDGEN_CACHE", str(cache))
    loader._clear()
    yield cache
    loader._clear()


@pytest.fixture(scope="session")
def session_cache(tmp_path_factory):
    """One compile cache for the whole session (set in the environment while used)."""
    return tmp_path_factory.mktemp("pendgen-cache")


#: The report fixture's fit: a params overlay by factor and by parameter name.
FITTED = {"l_rotary": 0.3, "M": 0.9}
#: A given witness.json (two claims) for the report's column "can it hold?".
WITNESS = {
    "budget": 16,
    "claims": {
        "1": {"verdict": "holds as documented", "best_margin": 0.97, "evaluations": 1},
        "4": {
            "verdict": "not found",
            "best_margin": -0.9,
            "evaluations": 17,
            "bound": {"best_slack": 2.2},
        },
    },
}


@pytest.fixture(scope="session")
def tiny_study(tmp_path_factory):
    """A tiny claims study through the study cache (two factors, one Morris trajectory, 6 s
    runs), in its own cache folder: ``(CachedStudy, factors file, cache folder)``."""
    import os
    import tomllib

    from pendgen.report.claims_study import factors_path
    from pendgen.report.study_cache import StudySettings, cached_study

    root = tmp_path_factory.mktemp("study-cache")
    data = tomllib.loads(factors_path().read_text())
    lines = []
    for name in ("lean_rotary", "l_spherical"):
        lines.append(f"[{name}]")
        for k, v in data[name].items():
            val = f'"{v}"' if isinstance(v, str) else str(v).lower() if isinstance(v, bool) else v
            lines.append(f"{k} = {val}")
    ff = root / "factors.toml"
    ff.write_text("\n".join(lines) + "\n")
    old = os.environ.get("PENDGEN_STUDY_CACHE")
    os.environ["PENDGEN_STUDY_CACHE"] = str(root / "cache")
    try:
        cs = cached_study(StudySettings(samples=1, duration=6.0), factors_file=ff, scheduler="sync")
    finally:
        if old is None:
            os.environ.pop("PENDGEN_STUDY_CACHE")
        else:
            os.environ["PENDGEN_STUDY_CACHE"] = old
    return cs, ff, root / "cache"


@pytest.fixture(scope="session")
def small_report(tmp_path_factory, tiny_study):
    """One small but complete report (shorter runs, coarse ROA, small Monte Carlo, the tiny
    study, a fit overlay), shared by the report tests: ``(folder, ReproduceResult)``."""
    from pendgen.report import reproduce as rp

    out = tmp_path_factory.mktemp("report")
    st = rp.Settings(
        duration=6.0, mc_runs=64, mc_duration=1.0, roa_tol=5.0, basin=(3, 2), erratum=False,
        study_samples=0, witness_budget=0,
    )  # fmt: skip
    study = tiny_study[0].folder / "study.json"
    # the column "can it hold?" from a given witness.json (its search: tests/witness_test.py)
    witness = tmp_path_factory.mktemp("witness") / "witness.json"
    witness.write_text(json.dumps(WITNESS))
    return out, rp.reproduce(
        out, st, log=lambda _m: None, study=study, fitted=FITTED, witness=witness
    )
