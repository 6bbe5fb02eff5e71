"""Shared fixtures: an isolated compile cache, and a marker for the slow tests."""

from __future__ import annotations

import pytest


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: takes more than a few seconds (still part of `make test`)"
    )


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


@pytest.fixture(scope="session")
def small_report(tmp_path_factory):
    """One small but complete report (shorter runs, coarse ROA, small Monte Carlo), shared by
    the report tests: ``(folder, ReproduceResult)``."""
    from pendgen.report import reproduce as rp

    out = tmp_path_factory.mktemp("report")
    st = rp.Settings(
        duration=6.0, mc_runs=64, mc_duration=1.0, roa_tol=5.0, basin=(3, 2), erratum=False
    )
    return out, rp.reproduce(out, st, log=lambda _m: None)
