"""The loop's integrator (:func:`pendgen.core.loop.rk_step`) is a fourth-order method.

By property: its tableau satisfies the eight order conditions of order 4 to round-off, and on
a nonlinear ODE with a known solution halving the step divides the global error by about
2^4; the same function gives the same bits on NumPy arrays and on CasADi SX evaluated.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from pendgen.core.loop import RK_A, RK_B, rk_step


def _matrix() -> np.ndarray:
    n = len(RK_B)
    A = np.zeros((n, n))
    for i, row in enumerate(RK_A):
        A[i, : len(row)] = row
    return A


def test_order_conditions_of_order_four():
    A, b = _matrix(), np.array(RK_B)
    c = A.sum(axis=1)
    conditions = {
        "b 1": (b.sum(), 1),
        "b c": (b @ c, 1 / 2),
        "b c^2": (b @ c**2, 1 / 3),
        "b A c": (b @ A @ c, 1 / 6),
        "b c^3": (b @ c**3, 1 / 4),
        "b (c * A c)": (b @ (c * (A @ c)), 1 / 8),
        "b A c^2": (b @ A @ c**2, 1 / 12),
        "b A A c": (b @ A @ A @ c, 1 / 24),
    }
    for name, (got, want) in conditions.items():
        assert got == pytest.approx(want, abs=1e-14), name
    # not of order 5: one of the fifth-order conditions fails (so the test above can fail)
    assert abs(b @ c**4 - 1 / 5) > 1e-4


def _pendulum(x):
    return np.array([x[1], -math.sin(x[0])])


def _energy(x):
    return 0.5 * x[1] ** 2 - math.cos(x[0])


def test_global_error_falls_as_the_fourth_power_of_the_step():
    """A pendulum released at 1 rad: the solution at T = 2 s from h and h/2 against h/64."""

    def solve(h: float) -> np.ndarray:
        x = np.array([1.0, 0.0])
        for _ in range(round(2.0 / h)):
            x = rk_step(_pendulum, x, h)
        return x

    ref = solve(0.1 / 64)
    e1 = np.max(np.abs(solve(0.1) - ref))
    e2 = np.max(np.abs(solve(0.05) - ref))
    assert 12 < e1 / e2 < 20  # 2^4 = 16
    assert abs(_energy(solve(0.1 / 64)) - _energy(np.array([1.0, 0.0]))) < 1e-12


def test_the_same_bits_on_numpy_and_on_casadi_sx():
    x = ca.SX.sym("x", 2)
    h = ca.SX.sym("h")

    def f_sx(z):
        return ca.vertcat(z[1], -ca.sin(z[0]))

    step = ca.Function("step", [x, h], [rk_step(f_sx, x, h)])
    x0 = np.array([0.7, -0.3])
    got = np.asarray(step(x0, 1e-3)).ravel()
    assert np.array_equal(got, rk_step(_pendulum, x0, 1e-3))
