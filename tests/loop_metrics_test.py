"""The metrics the loop keeps in ``S`` equal their definitions on the recorded trajectory.

The signed maximum deviation and the settling time used to be computed from the recorded
signals after the run; the loop now keeps them (``maxdev_<q>``, ``settle_<q>``), so that
:func:`pendgen.simulate_many` has them for every run and :func:`pendgen.simulate` does not
pass over its trajectory again. Here the definitions are evaluated on the trajectory with
NumPy and must agree bit for bit, on runs that settle, that fall, that end outside the band
and that never leave it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import pendgen
from pendgen.core.loop import SETTLING_BAND
from pendgen.runtime.layout import layout


def _from_signals(system: str, t: np.ndarray, sig: dict) -> tuple[dict, dict]:
    """The definitions: the signed value at the first largest |q|; the sample after the last
    one outside the band (0 if none; None if the last sample is outside, or the run fell)."""
    lay = layout(system)
    maxdev = {q: float(sig[q][int(np.argmax(np.abs(sig[q])))]) for q in lay.tracked}
    settle: dict[str, float | None] = {}
    for q in lay.pendulum:
        outside = np.nonzero(np.abs(sig[q]) > SETTLING_BAND)[0]
        if sig["fell"][-1] > 0.5:
            settle[q] = None
        elif outside.size == 0:
            settle[q] = 0.0
        else:
            last = outside[-1]
            settle[q] = float(t[last + 1]) if last + 1 < t.size else None
    return maxdev, settle


CASES = [
    # (system, controller, scenario, x0, duration, sensors): what each one exercises
    ("rotary", "stsmc", "nominal", None, 3.0, "ideal"),  # leaves the band, settles
    ("rotary", "smc", "large-angle", None, 2.0, "ideal"),  # falls
    # a strong disturbance: ends outside the band, not fallen
    ("rotary", "lqr", "disturbance", None, 1.0, {"model": "ideal", "d_Fx": 5.0}),
    ("rotary", "lqr", "nominal", {"beta": 0.0}, 1.0, "ideal"),  # never leaves it
    ("rotary", "stsmc", "nominal", {"beta": -0.05, "phi": 0.1}, 2.0, "ideal"),  # signs
    ("spherical", "stsmc", "disturbance", None, 2.0, "ideal"),
    ("spherical", "lqr", "nominal", None, 2.0, "encoders"),
]


@pytest.mark.parametrize(("system", "controller", "scenario", "x0", "duration", "sensors"), CASES)
def test_loop_metrics_equal_their_definitions(system, controller, scenario, x0, duration, sensors):
    r = pendgen.simulate(system, controller, scenario, duration=duration, x0=x0, sensors=sensors)
    maxdev, settle = _from_signals(system, r.t, r.signals)
    assert r.metrics["max_deviation"] == maxdev
    assert r.metrics["settling_time"] == settle
    for q, v in maxdev.items():
        assert abs(v) == r.metrics["max_abs"][q]
    # the batch engine keeps the same values for every run (NaN for None)
    b = pendgen.simulate_many(
        system, controller, {}, scenario=scenario, duration=duration, sensors=sensors, x0=x0
    )
    for q, v in maxdev.items():
        assert b.metrics["max_deviation"][q][0] == v
    for q, v in settle.items():
        got = float(b.metrics["settling_time"][q][0])
        assert (math.isnan(got) and v is None) or got == v


def test_the_cases_cover_every_branch():
    """Settled, fell, ended outside and never outside each occur among CASES."""
    seen = set()
    for system, controller, scenario, x0, duration, sensors in CASES:
        r = pendgen.simulate(
            system, controller, scenario, duration=duration, x0=x0, sensors=sensors
        )
        for q, v in r.metrics["settling_time"].items():
            if r.fell:
                seen.add("fell")
            elif v is None:
                seen.add("outside at the end")
            elif v == 0.0:
                seen.add("never outside")
            else:
                seen.add("settled")
            del q
    assert seen == {"fell", "outside at the end", "never outside", "settled"}
