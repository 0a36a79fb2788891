"""Analytic cases of the shared filters (``vehicle_estimator.filters``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_estimator.filters import HighPass, RecursiveLeastSquares2, relaxation_lag


def test_the_high_pass_starts_at_zero_and_forgets_a_constant():
    hp = HighPass(0.5)
    assert hp.step(3.0, 0.005) == 0.0  # no step from an unknown past
    for _ in range(2000):  # 10 s = 20 τ
        y = hp.step(3.0, 0.005)
    assert abs(y) < 1e-6
    hp.reset()
    assert hp.step(-7.0, 0.005) == 0.0


def test_the_high_pass_passes_a_fast_step():
    hp = HighPass(2.0)
    hp.step(0.0, 0.005)
    assert hp.step(1.0, 0.005) == pytest.approx(1.0, abs=0.01)


def test_the_relaxation_lag_is_first_order_with_time_constant_length_over_speed():
    lagged, speed, length, dt = 0.0, 10.0, 0.5, 0.005
    for _ in range(10):  # 0.05 s = one time constant σ / v_x
        lagged = relaxation_lag(lagged, 1.0, speed, length, dt)
    assert lagged == pytest.approx(1.0 - math.exp(-1.0), rel=1e-12)
    assert relaxation_lag(0.2, 0.9, speed, 0.0, dt) == 0.9  # no relaxation length: no lag


def test_recursive_least_squares_two_parameters():
    rls = RecursiveLeastSquares2((0.0, 0.0), 1e6, 1.0)
    rng = np.random.default_rng(3)
    for _ in range(500):
        phi = rng.normal(size=2)
        rls.step(2.0 * phi[0] - 0.5 * phi[1], phi[0], phi[1])
    assert rls.theta == pytest.approx([2.0, -0.5], abs=1e-6)
