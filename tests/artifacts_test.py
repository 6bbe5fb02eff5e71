"""Everything committed that is derived is up to date (``make artifacts`` rebuilds it)."""

from __future__ import annotations

import pytest

from pendgen.build import artifacts, regenerate


def test_generated_is_up_to_date(tmp_path):
    """Regenerate into a temporary folder and compare with the committed ``generated/``."""
    fresh = tmp_path / "generated"
    regenerate.regenerate(fresh)
    drift = artifacts.generated_drift(fresh, regenerate.default_target())
    hint = "generated/ is out of date with the derivation sources: run `make artifacts`"
    assert not drift.functions, f"{hint} (stale: {', '.join(drift.functions)})"
    if drift.skipped:
        pytest.skip(drift.skipped)
    assert not drift.files, f"{hint} ({len(drift.files)} files differ: {drift.files[:10]})"


def test_drift_is_detected(tmp_path):
    """The comparison can fail: one edited C file in a copy of generated/ is found."""
    import shutil

    copy = tmp_path / "committed"
    shutil.copytree(regenerate.default_target(), copy)
    (copy / "rotary_ode.c").write_text("/* edited */\n")
    drift = artifacts.generated_drift(regenerate.default_target(), copy)
    assert drift.skipped or drift.files == ["rotary_ode.c"]


@pytest.mark.parametrize("name", [a.name for a in artifacts.text_artifacts()])
def test_text_artifact_is_up_to_date(name):
    (a,) = [a for a in artifacts.text_artifacts() if a.name == name]
    assert not a.is_stale(), f"{a.path} is stale: run `make artifacts`"
