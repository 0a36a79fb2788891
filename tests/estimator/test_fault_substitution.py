"""Stand-ins for faulty inputs and the lateral state taken back to a fault's onset
(``fault_substitution``), on analytic cases."""

from __future__ import annotations

import math

import pytest

from vehicle_estimator.estimator_io import EstimatorOutput
from vehicle_estimator.fault_substitution import (
    AX,
    AY,
    AZ,
    IMPLAUSIBLE_LOOKBACK_S,
    LATERAL_HISTORY_S,
    PITCH_RATE,
    ROLL_RATE,
    STEERING,
    YAW_RATE,
    LateralFaultRecovery,
    detection_lookback_s,
    substitute_inputs,
    vertical_specific_force,
)
from vehicle_estimator.input_guard import InputGuard
from vehicle_estimator.interface import FROZEN_SHIFT, INPUT_AY, INPUT_YAW_RATE
from vehicle_estimator.longitudinal_force_observer import specific_force_from_tires
from vehicle_estimator.single_track_reference import SingleTrackReference
from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

V = VehicleModelParameters()


G = GRAVITY_M_S2


DT = 0.005


IMU = [0.5, 1.2, 9.7, 0.01, -0.02, 0.15]  # a_x, a_y, a_z, p, q, r


PREV = EstimatorOutput(vx=20.0, vy=0.3, roll=0.02, pitch=-0.01, fx=(300.0, 310.0, 200.0, 210.0),
                       fy=(1500.0, 1400.0, 1300.0, 1200.0), mass=2000.0, road_bank=0.03, road_grade=0.05)


def substitute(bad, yaw_from_model=0.2, rear=0.18, wheel_accel=0.7, rates=(0.04, 0.05), all_usable=True,
               prev=PREV, delta=0.02):
    return substitute_inputs(V, bad, list(IMU), delta, prev, yaw_from_model, rear, wheel_accel, rates, all_usable)


class _Guard:
    """The two things detection_lookback_s asks an InputGuard."""

    def __init__(self, fault: int, onset_s: float) -> None:
        self.fault, self.onset_s = fault, onset_s

    def frozen_onset_s(self, i: int, dt: float) -> float:
        return self.onset_s + dt


def test_nothing_is_replaced_while_every_input_is_sound():
    assert substitute(0) == (IMU, 0.02)


def test_the_yaw_rate_stand_ins_in_their_order():
    assert substitute(YAW_RATE)[0][5] == 0.2  # the model's change on the last sound rate
    assert substitute(YAW_RATE, yaw_from_model=None)[0][5] == 0.18  # the rear wheels
    # neither: the steering's neutral-steer yaw rate v_x δ / L
    neutral = substitute(YAW_RATE, yaw_from_model=None, rear=None)[0][5]
    assert neutral == pytest.approx(20.0 * 0.02 / V.wheelbase_m)


def test_a_faulty_steering_angle_is_the_yaw_rate_s_neutral_steer_angle_above_walking_speed():
    assert substitute(STEERING)[1] == pytest.approx(V.wheelbase_m * IMU[5] / 20.0)
    slow = EstimatorOutput(vx=0.5)
    assert substitute(STEERING, prev=slow)[1] == 0.02  # held


def test_the_accelerometer_stand_ins():
    imu, delta = substitute(AY | AZ)
    assert imu[1] == pytest.approx(IMU[5] * 20.0 + G * math.sin(0.02 + 0.03))  # quasi-steady turn
    # the road's normal force turned into the body with the lateral one read (vertical_specific_force)
    assert imu[2] == pytest.approx(vertical_specific_force(IMU[0], imu[1], PREV.roll, PREV.pitch, PREV.road_bank,
                                                           PREV.road_grade))
    assert imu[2] == pytest.approx(G * math.cos(0.02 + 0.03) * math.cos(-0.01 - 0.05), abs=0.2)
    # a_x from the tire forces while every wheel is sound and the car rolls, turned into the pitched body
    forces = specific_force_from_tires(V, PREV.fx, PREV.fy, delta, 20.0, 2000.0)
    assert substitute(AX)[0][0] == pytest.approx(forces * math.cos(-0.01) - G * math.sin(-0.01))
    # else the wheels' acceleration plus the grade's gravity less the yaw rate's share of v_y
    wheels = substitute(AX, all_usable=False)[0][0]
    assert wheels == pytest.approx(0.7 + G * math.sin(0.05 + 0.01) - IMU[5] * 0.3)


def test_a_substituted_yaw_rate_feeds_the_a_y_stand_in():
    imu, _ = substitute(YAW_RATE | AY)
    assert imu[1] == pytest.approx(0.2 * 20.0 + G * math.sin(0.05))


def test_the_body_rates_are_the_models_rates():
    imu, _ = substitute(ROLL_RATE | PITCH_RATE)
    assert imu[3:5] == [0.04, 0.05]
    assert imu[5] == IMU[5]


def test_a_fault_s_onset_is_looked_for_where_its_kind_says():
    assert detection_lookback_s(_Guard(YAW_RATE, 0.3), YAW_RATE, DT) == 0.0  # invalid: found at once
    frozen = _Guard(YAW_RATE << FROZEN_SHIFT, 0.12)
    assert detection_lookback_s(frozen, YAW_RATE, DT) == pytest.approx(0.125)
    assert detection_lookback_s(_Guard(0, 0.0), AY, DT) == IMPLAUSIBLE_LOOKBACK_S  # a plausibility alarm
    assert detection_lookback_s(_Guard(0, 0.0), AX, DT) == 0.0  # not a lateral channel


def test_the_guard_dates_a_frozen_channel_from_its_last_change():
    guard = InputGuard()
    values = [0.0] * 15
    values[2] = G
    for k in range(400):  # a noisy, rolling car; the yaw rate then freezes
        values[6:10] = [30.0 + 0.01 * (k % 7)] * 4
        values[INPUT_AY] = 0.01 * ((k * 37) % 11)
        if k < 300:
            values[INPUT_YAW_RATE] = 0.001 * ((k * 13) % 17)
        guard.step(values, DT)
    assert guard.fault & (YAW_RATE << FROZEN_SHIFT)
    assert guard.frozen_for_s(INPUT_YAW_RATE) == pytest.approx(100 * DT)  # 100 repeats of sample 299
    assert guard.frozen_onset_s(INPUT_YAW_RATE, DT) == pytest.approx(101 * DT)
    assert guard.frozen_for_s(INPUT_AY) == 0.0  # not frozen


@pytest.mark.parametrize("dt", [0.001, 0.002, 0.005, 0.01])
def test_the_history_spans_its_seconds_at_any_step_size(dt):
    recovery = LateralFaultRecovery(min_model_speed_m_s=3.0)
    model = SingleTrackReference(V)  # its state set by hand below
    for k in range(2000):
        model.vy, model.yaw_rate = 0.01 * k, 0.001 * k
        recovery.record(0.1 * k, 0.2 * k, model, dt)
    assert len(recovery.history) * dt == pytest.approx(LATERAL_HISTORY_S, abs=dt)


def test_a_fault_found_late_restarts_from_the_sample_it_began_at():
    recovery = LateralFaultRecovery(min_model_speed_m_s=3.0)
    model = SingleTrackReference(V)  # its state set by hand below
    for k in range(100):
        model.vy, model.yaw_rate = 0.01 * k, 0.001 * k
        recovery.record(0.1 * k, 0.2 * k, model, DT)
    # a plausibility alarm now: the fault began IMPLAUSIBLE_LOOKBACK_S = 20 samples ago
    change = recovery.restart(True, _Guard(0, 0.0), AY, model, DT)
    then = 99 - 20
    assert recovery.sound == pytest.approx((0.1 * then, 0.2 * then))
    assert model.onset == pytest.approx((0.01 * then, 0.001 * then))
    assert change == pytest.approx((0.01 * 20, 0.001 * 20))  # the model's change since then
    assert recovery.yaw_rate(change[1], vx=10.0) == pytest.approx(0.2 * then + 0.02)
    assert recovery.yaw_rate(change[1], vx=2.0) is None  # below the model's speed
    # the fault's first step restarts v̂_y from the sound value plus the model's change ...
    restart, rate = recovery.kinematic_rate(True, 10.0, change[0], DT)
    assert restart == pytest.approx(0.1 * then + 0.2) and rate == 0.0
    # ... then v̂_y integrates the model's change
    restart, rate = recovery.kinematic_rate(True, 10.0, change[0] + 0.001, DT)
    assert restart is None and rate == pytest.approx(0.001 / DT)
    # sound again: the block's own kinematics
    assert recovery.kinematic_rate(False, 10.0, 0.0, DT) == (None, None)
    assert recovery.restart(False, _Guard(0, 0.0), 0, model, DT) == (0.0, 0.0) and model.onset is None


def test_a_substituted_az_is_the_road_plane_force_turned_into_the_rolled_body():
    """A steady turn on a flat road, f = (0.5, 7, g) in the road plane, the body rolled by 4° and
    pitched by 1°: the body reads R_y(θ)ᵀ R_x(φ)ᵀ f, and a_z follows from the a_x and a_y it reads."""
    from vehicle_estimator.fault_substitution import vertical_specific_force
    from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2

    roll, pitch = math.radians(4.0), math.radians(1.0)
    fx, fy, fz = 0.5, 7.0, GRAVITY_M_S2
    # body axes: first the roll (about x), then the pitch (about y)
    ay_body = fy * math.cos(roll) + fz * math.sin(roll)
    fz_rolled = fz * math.cos(roll) - fy * math.sin(roll)
    ax_body = fx * math.cos(pitch) - fz_rolled * math.sin(pitch)
    az_body = fx * math.sin(pitch) + fz_rolled * math.cos(pitch)
    estimate = vertical_specific_force(ax_body, ay_body, roll, pitch, 0.0, 0.0)
    assert estimate == pytest.approx(az_body, abs=0.01)
    # gravity alone, as the stand-in was before, is off by the lateral force's share
    assert abs(GRAVITY_M_S2 * math.cos(roll) * math.cos(pitch) - az_body) > 0.4
