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
