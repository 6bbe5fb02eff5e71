"""The chosen integrator step count against an 8-substep reference (not a timed test).

``N_SUB`` (:mod:`pendgen.core.loop`) is set from this measurement: the loop run with
``N_SUB`` steps of its integrator (:func:`pendgen.core.loop.rk_step`) per 1 ms sample and
with 8 stays within :data:`TOL` rad on every angle of the plant over 10 s with ideal
sensors. Run this file as a script for the whole table (both
systems, every controller, ideal and encoder sensors, the disturbance scenario, 1, 2 and 4
substeps): ``.venv/bin/python tests/step_accuracy_test.py``.

With the encoders the loop is chaotic at the round-off level: quantization turns a tiny
difference into whole counts and the dead-reckoned heading has no absolute reference, so two
runs that differ in the last bit part after about 2 s (measured: a 1e-15 rad change of the
initial angle grows to ~4e-13 rad at 1 s, ~2e-10 rad at 2 s and ~1e-2 rad by 5 s). No
substep count meets 1e-10 rad over 10 s there; the script compares encoder runs over
:data:`ENCODER_HORIZON` and prints that round-off floor (:func:`roundoff_floor`) beside them,
and the tests apply :data:`TOL` to ideal sensors only.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from pendgen.build.closed_loop import layout, step_function
from pendgen.core.gains import load_gains
from pendgen.core.loop import N_SUB, SCENARIO_ENTRIES
from pendgen.core.params import load_params
from pendgen.core.registry import SYSTEMS
from pendgen.core.scenarios import load_scenario
from pendgen.runtime.gains import gain_vector
from pendgen.sim.simulation import initial_state

TOL = 1e-10  # rad, largest angle difference from the 8-substep reference
REFERENCE = 8
DURATION = 10.0  # s
ENCODER_HORIZON = 1.0  # s, see the module docstring


def angles(system: str) -> list[str]:
    """The plant's angles: the pendulum's and the robot's heading."""
    return [*SYSTEMS[system].pendulum, "phi"]


def run(
    system: str,
    controller: str,
    *,
    n_sub: int,
    sensors: str = "ideal",
    scenario: str = "disturbance",
    duration: float = DURATION,
    dx0: dict | None = None,
) -> np.ndarray:
    """Angles (rows, as :func:`angles`) at every sample of one run, CasADi's VM."""
    sc = load_scenario(system, scenario)
    cd = dict(sc["c"])
    cd["sensors"] = 1.0 if sensors == "encoders" else 0.0
    P = load_params(system)
    lay = layout(system)
    x0 = dict(sc["x0"])
    for k, v in (dx0 or {}).items():
        x0[k] = x0.get(k, 0.0) + v
    S0 = initial_state(system, x0, cd)
    p = np.array(P.vector(lay.p), dtype=float)
    g = gain_vector(system, controller, load_gains(system), P, Ts=cd["Ts"])
    c = np.array([cd[k] for k in SCENARIO_ENTRIES], dtype=float)
    n = int(round(duration / cd["Ts"]))
    acc = step_function(system, controller, n_sub=n_sub, sensors=sensors).mapaccum("acc", n)
    _, Y = acc(S0, p, p, g, c)
    Y = np.asarray(Y)
    return Y[[lay.Y.index(q) for q in angles(system)]]


def _horizon(sensors: str) -> float:
    return ENCODER_HORIZON if sensors == "encoders" else DURATION


def deviation(system: str, controller: str, sensors: str, n_sub: int) -> float:
    """Largest angle difference [rad] of ``n_sub`` substeps from the reference."""
    d = _horizon(sensors)
    a = run(system, controller, n_sub=n_sub, sensors=sensors, duration=d)
    b = run(system, controller, n_sub=REFERENCE, sensors=sensors, duration=d)
    return float(np.max(np.abs(a - b)))


def roundoff_floor(system: str, controller: str, sensors: str, n_sub: int = N_SUB) -> float:
    """Largest angle difference [rad] caused by a 1e-15 rad change of the first angle."""
    d = _horizon(sensors)
    q = SYSTEMS[system].pendulum[0]
    a = run(system, controller, n_sub=n_sub, sensors=sensors, duration=d)
    b = run(system, controller, n_sub=n_sub, sensors=sensors, duration=d, dx0={q: 1e-15})
    return float(np.max(np.abs(a - b)))


# One representative case per system, ideal sensors, 10 s: rotary smc is the case of the
# whole table closest to the tolerance (1 substep misses it there), spherical the paper's stsmc.
@pytest.mark.parametrize(("system", "controller"), [("rotary", "smc"), ("spherical", "stsmc")])
def test_chosen_substeps_match_the_reference(system, controller):
    dev = deviation(system, controller, "ideal", N_SUB)
    assert dev <= TOL, f"{system}/{controller}: N_SUB = {N_SUB} is {dev:.1e} rad off"


def test_deviation_is_the_integration_error():
    """Halving the substeps multiplies the deviation by about 2^4 (4th order), far above round-off.

    So the comparison measures the integrator, not noise, and would catch a step that
    ignored ``n_sub`` (ratio 1) or too few substeps.
    """
    coarse = deviation("rotary", "stsmc", "ideal", 1)
    fine = deviation("rotary", "stsmc", "ideal", 2)
    assert 8 < coarse / fine < 32
    assert fine > 10 * roundoff_floor("rotary", "stsmc", "ideal")


def main() -> int:
    print(f"angle deviation [rad] from {REFERENCE} substeps, disturbance scenario")
    print("(ideal: 10 s; encoders: first 1 s; floor: 1e-15 rad initial perturbation)")
    print(f"{'case':36s} " + " ".join(f"{f'n={n}':>9s}" for n in (1, 2, 4)) + "     floor")
    worst = dict.fromkeys((1, 2, 4), 0.0)
    for system, entry in SYSTEMS.items():
        for controller in entry.controllers:
            for sensors in ("ideal", "encoders"):
                ref = run(
                    system, controller, n_sub=REFERENCE, sensors=sensors, duration=_horizon(sensors)
                )
                row = {}
                for n in (1, 2, 4):
                    a = run(
                        system, controller, n_sub=n, sensors=sensors, duration=_horizon(sensors)
                    )
                    row[n] = float(np.max(np.abs(a - ref)))
                    worst[n] = max(worst[n], row[n])
                floor = roundoff_floor(system, controller, sensors)
                print(
                    f"{system + '/' + controller + '/' + sensors:36s} "
                    + " ".join(f"{row[n]:9.1e}" for n in (1, 2, 4))
                    + f" {floor:9.1e}",
                    flush=True,
                )
    print("worst " + ", ".join(f"n={n}: {v:.1e}" for n, v in worst.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
