"""Seeded initial states and single-run references for the batch comparisons (the JAX part).

The batch engine itself is measured in :mod:`targets` (part 2) through
``pendgen.simulate_many``; this module keeps what the JAX part compares against: seeded
initial loop vectors and the final loop vector of one run through the generated ``_run``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from pendgen.build import closed_loop as cl
from pendgen.sim.simulation import initial_state

__all__ = ["initial_states", "sequential"]


def initial_states(loop, n: int, seed: int = 0) -> np.ndarray:
    """``n`` loop vectors ``S0`` with random initial deviations (seeded, reproducible).

    beta in +-0.2 rad, phi in +-0.3 rad, x and y in +-0.1 m; the rates zero.
    """
    rng = np.random.default_rng(seed)
    lo = np.array([-0.2, -0.3, -0.1, -0.1])
    draws = rng.uniform(lo, -lo, size=(n, 4))
    return np.array(
        [
            initial_state(
                loop.system, dict(zip(("beta", "phi", "x", "y"), row, strict=True)), loop.cd
            )
            for row in draws
        ]
    )


def sequential(run: ca.Function, S0: np.ndarray, loop) -> np.ndarray:
    """One run's final loop vector through the single-run ``_run`` function."""
    S = S0
    for _ in range(loop.n_steps // cl.CHUNK):
        S = np.asarray(run(S, loop.p, loop.pn, loop.gains, loop.c)).ravel()
    return S
