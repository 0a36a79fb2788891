"""Online IMU alignment (``imu_alignment``): the mounting angles from what the accelerometer reads."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_estimator.imu_alignment import ImuAlignment, SlopeRegression
from vehicle_estimator.imu_mounting import mounting_rotation
from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2


def read_by(angles, f):
    """The body's specific force ``f`` as an IMU turned by ``angles`` (roll, pitch, yaw) reads it."""
    return tuple(np.array(mounting_rotation(*angles)).T @ np.asarray(f))


def test_a_regression_without_excitation_keeps_its_prior():
    fit = SlopeRegression(0.05)
    for _ in range(1000):
        fit.step((0.0,), 0.0, 0.005)
    assert fit.slopes == [pytest.approx(0.0)] and fit.slope_std[0] == pytest.approx(0.05, rel=1e-3)


def test_pitch_roll_and_yaw_are_learnt_from_driving():
    truth = (0.03, -0.05, 0.07)
    alignment = ImuAlignment(0.05, 0.005, 0.004)
    rng = np.random.default_rng(1)
    dt = 0.005
    for k in range(int(60 / dt)):  # a minute: straight accelerations and brakings, then curves
        t = k * dt
        straight = t < 30.0
        ax = 3.0 * math.sin(2 * math.pi * t / 10.0)
        ay = 0.0 if straight else 4.0 * math.sin(2 * math.pi * t / 6.0)
        f = (ax, ay, GRAVITY_M_S2)
        read = np.array(read_by(truth, f)) + rng.normal(0.0, 0.05, 3)
        yaw_rate = 0.0 if straight else ay / 15.0
        alignment.step(tuple(read), 0.0, 0.0, 15.0, yaw_rate, 0.0 if straight else 0.05, (True, True, True), dt)
    learnt, std = alignment.angles, alignment.angle_std
    for angle, estimate, sigma in zip(truth, learnt, std):
        assert abs(estimate - angle) < 0.004
        assert abs(estimate - angle) < 3.0 * sigma < 0.05


def test_standing_or_faulty_axes_teach_nothing():
    alignment = ImuAlignment(0.05, 0.005, 0.004)
    for _ in range(2000):
        alignment.step((3.0, 1.0, 9.0), 0.0, 0.0, 1.0, 0.0, 0.0, (True, True, True), 0.005)  # too slow
        alignment.step((3.0, 1.0, 9.0), 0.0, 0.0, 15.0, 0.0, 0.0, (True, True, False), 0.005)  # a_z bad
    assert alignment.angles[:2] == (0.0, 0.0) and alignment.angle_std[1] == pytest.approx(0.05, rel=0.01)


def test_a_sure_user_turns_the_alignment_off():
    alignment = ImuAlignment(0.0, 0.005, 0.004)
    alignment.step((3.0, 1.0, 9.0), 0.0, 0.0, 15.0, 0.0, 0.0, (True, True, True), 0.005)
    assert not alignment.active and alignment.angles == (0.0, 0.0, 0.0)
