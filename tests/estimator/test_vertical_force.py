"""The vertical tire forces (``vertical_force``, thesis 3.2.3): the weight shared and transferred."""

from __future__ import annotations

import math

import pytest

from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2 as G
from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters
from vehicle_estimator.vertical_force import VerticalForceEstimator

VEHICLE = VehicleModelParameters()


def test_vertical_forces_sum_and_transfer():
    est = VerticalForceEstimator(VEHICLE)
    m = 2000.0
    level = est.step(0.0, 0.0, G, 0.0, 0.0, m)
    assert sum(level) == pytest.approx(m * G)
    lf, lr = VEHICLE.cog_to_front_axle_m, VEHICLE.cog_to_rear_axle_m
    assert level[0] + level[1] == pytest.approx(m * G * lr / (lf + lr))
    accel = list(est.step(3.0, 0.0, G, 0.0, 0.0, m))
    assert sum(accel) == pytest.approx(m * G)
    assert accel[2] + accel[3] > level[2] + level[3]  # accelerating loads the rear axle
    left_turn = list(est.step(0.0, 5.0, G, 0.0, 0.0, m))
    assert left_turn[1] > left_turn[0] and left_turn[3] > left_turn[2]  # a_y > 0 loads the right wheels
    # The body rolled 0.03 rad right side down on a level road: the IMU reads gravity tilted.
    phi = 0.03
    rolled = list(est.step(0.0, G * math.sin(phi), G * math.cos(phi), phi, 0.0, m))
    assert sum(rolled) == pytest.approx(m * G)
    assert rolled[1] > rolled[0] and rolled[3] > rolled[2]  # the COG moved right: right wheels carry more
