"""Sensor models: noise and bias statistics, reproducibility, wheel-speed quantisation."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_plant import SUV_EQUINOX, VehicleModel
from vehicle_plant.sensors import SensorModel, SensorParameters
from vehicle_plant.vehicle import VehicleTruth

DT = 0.005
N_60S = int(60.0 / DT)


def parked_truth() -> VehicleTruth:
    return VehicleModel(SUV_EQUINOX).truth


def sample_series(params: SensorParameters, truth: VehicleTruth, n: int = N_60S):
    sensors = SensorModel(params)
    sensors.reset(truth)
    rows, biases = [], []
    for _ in range(n):
        rows.append(dict(sensors.sample(truth, DT, 0.0)))
        biases.append(list(sensors.accel_bias) + list(sensors.gyro_bias))
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}, np.array(biases)


def test_white_noise_and_constant_bias_match_configuration():
    params = SensorParameters(seed=7, accel_bias_walk_m_s2_per_sqrt_s=0.0, gyro_bias_walk_rad_s_per_sqrt_s=0.0)
    truth = parked_truth()
    series, _ = sample_series(params, truth)
    true = {"ax": truth.specific_force[0], "ay": truth.specific_force[1], "az": truth.specific_force[2],
            "roll_rate": 0.0, "pitch_rate": 0.0, "yaw_rate": 0.0}
    bias = {"ax": params.accel_bias_x_m_s2, "ay": params.accel_bias_y_m_s2, "az": params.accel_bias_z_m_s2,
            "roll_rate": params.gyro_bias_x_rad_s, "pitch_rate": params.gyro_bias_y_rad_s,
            "yaw_rate": params.gyro_bias_z_rad_s}
    for name in true:
        sigma = params.accel_noise_std_m_s2 if name in ("ax", "ay", "az") else params.gyro_noise_std_rad_s
        error = series[name] - true[name]
        assert error.std() == pytest.approx(sigma, rel=0.10), name
        assert error.mean() == pytest.approx(bias[name], rel=0.10), name


def test_bias_random_walk_matches_configuration():
    params = SensorParameters(seed=3)
    _, biases = sample_series(params, parked_truth())
    steps = np.diff(biases, axis=0)
    expected_accel = params.accel_bias_walk_m_s2_per_sqrt_s * math.sqrt(DT)
    expected_gyro = params.gyro_bias_walk_rad_s_per_sqrt_s * math.sqrt(DT)
    for k in range(3):
        assert steps[:, k].std() == pytest.approx(expected_accel, rel=0.10)
        assert steps[:, 3 + k].std() == pytest.approx(expected_gyro, rel=0.10)


def test_same_seed_is_bit_identical_and_other_seed_differs():
    truth = parked_truth()
    a, _ = sample_series(SensorParameters(seed=11), truth, 2000)
    b, _ = sample_series(SensorParameters(seed=11), truth, 2000)
    c, _ = sample_series(SensorParameters(seed=12), truth, 2000)
    for key in a:
        assert np.array_equal(a[key], b[key]), key
    assert not np.array_equal(a["ax"], c["ax"])


def test_torque_gain_error_within_configured_bound():
    params = SensorParameters(seed=5, torque_noise_std_n_m=0.0)
    sensors = SensorModel(params)
    sensors.reset(parked_truth())
    assert all(abs(g - 1.0) <= params.torque_gain_error_max for g in sensors.torque_gain)
    assert len(set(sensors.torque_gain)) == 4


def rolling_truth(angle: float, omega: float) -> VehicleTruth:
    return VehicleTruth(omega=(omega,) * 4, wheel_angle=(angle,) * 4)


def test_wheel_speed_period_measurement_and_stop():
    params = SensorParameters(seed=1, wheel_edge_jitter_s=0.0)
    omega = 10.0
    sensors = SensorModel(params)
    sensors.reset(rolling_truth(0.0, omega))
    readings = []
    for k in range(1, 400):
        readings.append(sensors.sample(rolling_truth(omega * k * DT, omega), DT, 0.0)["omega_fl"])
    assert np.allclose(readings[5:], omega, rtol=1e-9)  # no jitter: the edge period is exact
    # At 10 rad/s a tooth (0.131 rad) passes every 2.6 steps: a counting sensor would read 0 or
    # 26 rad/s; the period measurement holds the last value between edges.
    stopped_angle = omega * 399 * DT
    for _ in range(200):
        last = sensors.sample(rolling_truth(stopped_angle, 0.0), DT, 0.0)["omega_fl"]
    assert 0.0 <= last < 0.2  # a stopped wheel decays toward zero (one tooth per elapsed time)


def test_wheel_speed_jitter_gives_small_relative_noise():
    params = SensorParameters(seed=2)
    omega = 40.0
    sensors = SensorModel(params)
    sensors.reset(rolling_truth(0.0, omega))
    readings = [sensors.sample(rolling_truth(omega * k * DT, omega), DT, 0.0)["omega_rr"] for k in range(1, 2000)]
    rel = np.std(readings[10:]) / omega
    assert 1e-4 < rel < 0.01


def test_ideal_sensors_return_truth():
    truth = parked_truth()
    sensors = SensorModel(SensorParameters(enabled=False))
    sensors.reset(truth)
    meas = sensors.sample(truth, DT, 0.3)
    assert meas["az"] == truth.specific_force[2] and meas["steering_wheel_angle"] == 0.3


def test_invalid_sensor_parameter_is_named():
    with pytest.raises(ValueError, match="accel_noise_std_m_s2"):
        replace(SensorParameters(), accel_noise_std_m_s2=-1.0)


# -- mounting, calibration and latency ---------------------------------------------------------
QUIET = SensorParameters(accel_noise_std_m_s2=0.0, gyro_noise_std_rad_s=0.0, accel_bias_x_m_s2=0.0,
                         accel_bias_y_m_s2=0.0, accel_bias_z_m_s2=0.0, gyro_bias_x_rad_s=0.0, gyro_bias_y_rad_s=0.0,
                         gyro_bias_z_rad_s=0.0, accel_bias_walk_m_s2_per_sqrt_s=0.0,
                         gyro_bias_walk_rad_s_per_sqrt_s=0.0, steering_noise_std_rad=0.0,
                         steering_resolution_rad=0.0)


def _turning(yaw_rate: float, ay: float = 3.0) -> VehicleTruth:
    return VehicleTruth(specific_force=(0.0, ay, 9.81), angular_rate=(0.0, 0.0, yaw_rate))


def test_lever_arm_adds_the_centripetal_and_tangential_terms():
    # IMU 1 m ahead of and 0.3 m left of the COG in a steady turn at r = 0.5 rad/s:
    # ω × (ω × r) = (−r² x, −r² y, 0); then the yaw rate ramps at 2 rad/s²: ω̇ × r = (−ω̇ y, ω̇ x, 0).
    params = replace(QUIET, imu_position_x_m=1.0, imu_position_y_m=0.3)
    model = SensorModel(params)
    model.reset(_turning(0.5))
    m = model.sample(_turning(0.5), 0.005, 0.0)
    assert m["ax"] == pytest.approx(-0.25 * 1.0, abs=1e-12)
    assert m["ay"] == pytest.approx(3.0 - 0.25 * 0.3, abs=1e-12)
    assert m["az"] == pytest.approx(9.81, abs=1e-12) and m["yaw_rate"] == 0.5
    m = model.sample(_turning(0.51), 0.005, 0.0)  # ω̇ = 2 rad/s²
    assert m["ax"] == pytest.approx(-0.51**2 * 1.0 - 2.0 * 0.3, abs=1e-9)
    assert m["ay"] == pytest.approx(3.0 - 0.51**2 * 0.3 + 2.0 * 1.0, abs=1e-9)


def test_lever_arm_matches_the_plant_kinematics_in_a_steady_circle():
    # The plant's own truth in a steady turn: an IMU at x = +1 m reads a_x lower by r² x.
    plant = VehicleModel(SUV_EQUINOX, initial_speed_m_s=15.0)
    from vehicle_plant.vehicle import VehicleInputs

    inputs = VehicleInputs(steering_wheel_angle=1.2, drive_torque=(0.0, 0.0, 120.0, 120.0))
    for _ in range(800):  # 4 s: the turn settles
        truth = plant.step(inputs, 0.005)
    at_cog, ahead = SensorModel(QUIET), SensorModel(replace(QUIET, imu_position_x_m=1.0))
    at_cog.reset(truth)
    ahead.reset(truth)
    truth = plant.step(inputs, 0.005)
    a, b = at_cog.sample(truth, 0.005, 1.2), ahead.sample(truth, 0.005, 1.2)
    r = truth.angular_rate[2]
    assert abs(r) > 0.3
    assert b["ax"] - a["ax"] == pytest.approx(-(r**2 + truth.angular_rate[1] ** 2) * 1.0, abs=2e-3)


def test_misalignment_and_scale_factors():
    # A yaw misalignment of 0.01 rad turns 3 m/s² of lateral specific force into +0.03 m/s² of a_x;
    # a roll misalignment of 0.02 rad turns g into a_y = +g sin(0.02)... with the sensor's sign.
    model = SensorModel(replace(QUIET, imu_misalignment_z_rad=0.01, accel_scale_y=0.01, gyro_scale_z=-0.02))
    model.reset(_turning(0.5))
    m = model.sample(_turning(0.5), 0.005, 0.0)
    assert m["ax"] == pytest.approx(3.0 * math.sin(0.01), rel=1e-9)
    assert m["ay"] == pytest.approx(3.0 * math.cos(0.01) * 1.01, rel=1e-9)
    assert m["yaw_rate"] == pytest.approx(0.5 * 0.98, rel=1e-12)
    model = SensorModel(replace(QUIET, imu_misalignment_x_rad=0.02))
    model.reset(_turning(0.0, ay=0.0))
    m = model.sample(_turning(0.0, ay=0.0), 0.005, 0.0)
    assert m["ay"] == pytest.approx(9.81 * math.sin(0.02), rel=1e-9)
    assert m["az"] == pytest.approx(9.81 * math.cos(0.02), rel=1e-9)


def test_latency_delays_every_channel_and_steering_offset():
    params = replace(QUIET, latency_s=0.0075, steering_offset_rad=math.radians(1.0))
    model = SensorModel(params)
    model.reset(_turning(0.0, ay=0.0))
    out = [model.sample(_turning(0.0, ay=0.1 * k), 0.005, 0.01 * k) for k in range(1, 11)]
    # At t = 50 ms the reading is the ramp's value at 42.5 ms: a_y = 0.1 * 8.5, steering 0.085 + 1°.
    assert out[-1]["ay"] == pytest.approx(0.85, abs=1e-12)
    assert out[-1]["steering_wheel_angle"] == pytest.approx(0.085 + math.radians(1.0), abs=1e-12)
    assert out[0]["ay"] == 0.0  # before the first sample there is nothing newer than the start


def test_can_quantised_channels_come_in_steps():
    """A CAN signal's quantisation: every accelerometer and gyro reading a whole number of steps,
    its noise and bias still there (the mean keeps the bias to within a step)."""
    step_a, step_g = 0.1, math.radians(1.0)
    params = SensorParameters(seed=3, accel_resolution_m_s2=step_a, gyro_resolution_rad_s=step_g,
                              gyro_bias_z_rad_s=0.01, gyro_noise_std_rad_s=0.02)
    series, _ = sample_series(params, parked_truth(), n=2000)
    for name, step in (("ax", step_a), ("ay", step_a), ("az", step_a), ("yaw_rate", step_g)):
        steps = series[name] / step
        assert np.allclose(steps, np.round(steps), atol=1e-9), name
    assert series["yaw_rate"].mean() == pytest.approx(0.01, abs=step_g / 2)
