"""The standstill gyro calibration (``gyro_calibration``): the biases a standing car's gyros read."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_estimator.gyro_calibration import GyroCalibrationGains, StandstillGyroCalibration

DT = 0.005


def test_gyro_calibration_at_standstill():
    """Standing: the three gyros' biases are found (σ 0.002 rad/s noise, 1 s: σ of the mean 1.4e-4);
    moving: nothing is learnt; the bound holds."""
    rng = np.random.default_rng(7)
    bias = (0.003, -0.002, 0.004)
    cal = StandstillGyroCalibration()
    for _ in range(int(1.0 / DT)):
        cal.step(tuple(b + 0.002 * rng.standard_normal() for b in bias), True, DT)
    assert cal.bias == pytest.approx(bias, abs=6e-4)
    found = list(cal.bias)
    for _ in range(200):  # driving: a yaw rate of 0.3 rad/s is not a bias
        cal.step((0.0, 0.0, 0.3), False, DT)
    assert cal.bias == found
    bounded = StandstillGyroCalibration(GyroCalibrationGains(limit_rad_s=0.001))
    for _ in range(50):
        bounded.step((0.01, -0.01, 0.0), True, DT)
    assert bounded.bias[:2] == [0.001, -0.001]
