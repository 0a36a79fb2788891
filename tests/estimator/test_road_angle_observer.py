"""The road bank and grade (``road_angle_observer``, thesis 4.1)."""

from __future__ import annotations

import math

import numpy as np

from vehicle_estimator.lateral_velocity import (
    LateralVelocityEstimator,
    LateralVelocityInputs,
)
from vehicle_estimator.road_angle_observer import RoadAngleInputs, RoadAngleObserver
from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

VEHICLE = VehicleModelParameters()


DT = 0.005


def test_excitation_switches_wait_for_a_settled_straight():
    """After a turn ends, the road observer's corrections and the lateral velocity's tire path come
    back only once the yaw rate has stayed low for their hold times (0.6 s each): a slalom's zero
    crossings are not straight driving."""
    from vehicle_estimator.road_angle_observer import RoadAngleObserver

    road = RoadAngleObserver()
    lateral = LateralVelocityEstimator(VEHICLE)
    fz = [4500.0] * 4
    quiet, blend = [], []
    for k in range(int(2.0 / DT)):
        yaw_rate = 0.3 if k * DT < 0.5 else 0.0  # a turn, then straight from 0.5 s
        road.step(RoadAngleInputs((0.0, 0.0, yaw_rate), 0.0, 0.0, roll=0.0, pitch=0.0, body_rates=(0.0, 0.0), vx=15.0,
                                  vy=0.0, anchored_s=1.0), DT)
        lateral.step(LateralVelocityInputs(0.0, yaw_rate, 15.0, fy=[0.0] * 4, fz=fz,
                                           omega=[15.0 / VEHICLE.effective_radius_m] * 4, delta=0.0, bank=0.0,
                                           grade=0.0, bank_observed=road.quiet), DT)
        quiet.append(road.quiet)
        blend.append(lateral.blend)
    t = np.arange(1, len(quiet) + 1) * DT
    settled = t > 0.5 + 0.6 + 0.25  # the hold plus the yaw-acceleration filters' tails
    assert not any(np.array(quiet)[(t > 0.5) & (t < 1.05)]) and all(np.array(quiet)[settled])
    assert all(np.array(blend)[(t > 0.5) & (t < 1.05)] == 0.0) and all(np.array(blend)[settled] == 1.0)


def test_grade_reference_follows_no_change_of_acceleration():
    """A flat road, v̂_x exact: a 4 m/s² launch released in 0.2 s, a cruise, a 6 m/s² brake. The
    accelerometer reads v̇_x (no bias, no pitch). v̇_x is a filtered derivative, so the measured
    side of the quasi-static grade must go through the same lag — else every change of the
    acceleration is a grade for a few filter time constants (2.6° held on M1)."""

    road = RoadAngleObserver()
    vx, worst = 0.0, 0.0
    for k in range(int(16.0 / DT)):
        t = k * DT
        accel = (4.0 if 1.0 <= t < 4.0 else 4.0 * (4.2 - t) / 0.2 if 4.0 <= t < 4.2 else
                 -6.0 if 9.0 <= t < 10.5 else 0.0)
        vx += accel * DT
        grade = road.step(RoadAngleInputs((0.0, 0.0, 0.0), accel, 0.0, roll=0.0, pitch=0.0, body_rates=(0.0, 0.0),
                                          vx=vx, vy=0.0, anchored_s=10.0, wheels_stopped=vx == 0.0), DT)[1]
        worst = max(worst, abs(grade))
    assert worst < math.radians(0.1)
