"""The data-sheet conversions: white-noise density to per-sample σ, and the tone wheel's speed σ."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_estimator.sensor_specification import (
    SensorSpec,
    integrated_white_noise_variance,
    wheel_speed_std,
    white_noise_std,
)


def test_a_density_sampled_at_200_hz_gives_the_per_sample_sigma():
    # 0.005 m/s²/√Hz over the 100 Hz Nyquist band: 0.05 m/s² per sample (the plant's default IMU)
    assert white_noise_std(0.005, 0.005) == pytest.approx(0.05)
    assert integrated_white_noise_variance(0.005, 0.005) == pytest.approx((0.05 * 0.005) ** 2)


def test_integrated_white_noise_matches_a_simulated_random_walk():
    rng = np.random.default_rng(1)
    dt, density, steps = 0.005, 0.01, 400
    sigma = white_noise_std(density, dt)
    walks = (rng.normal(0.0, sigma, (8000, steps)) * dt).sum(axis=1)
    assert np.var(walks) == pytest.approx(steps * integrated_white_noise_variance(density, dt), rel=0.1)


def test_tone_wheel_jitter_grows_with_the_square_of_the_speed_while_a_tooth_is_longer_than_a_sample():
    spec = SensorSpec(wheel_edge_jitter_s=20e-6, wheel_speed_min_rad_s=0.0)
    slow, fast = wheel_speed_std(10.0, 0.0, spec, 48, 0.005), wheel_speed_std(20.0, 0.0, spec, 48, 0.005)
    assert fast == pytest.approx(4.0 * slow)
    # √2 σ_j ω² n / 2π: at 20 rad/s with 48 teeth and 20 µs, 0.086 rad/s
    assert fast == pytest.approx(math.sqrt(2.0) * 20e-6 * 400.0 * 48 / (2 * math.pi))
    # beyond one tooth a sample the interval is the sample: σ grows linearly
    double = wheel_speed_std(80.0, 0.0, spec, 48, 0.005)
    assert double == pytest.approx(2.0 * wheel_speed_std(40.0, 0.0, spec, 48, 0.005))


def test_the_timed_edges_agree_with_the_plant_sensor_model():
    """The plant's tone-wheel model at a constant speed: the spread of its readings is the σ."""
    from vehicle_plant.sensors import SensorModel, SensorParameters

    params = SensorParameters(seed=3)
    model = SensorModel(params)
    model.tooth_angle = 2 * math.pi / params.wheel_teeth
    omega, dt, angle = 45.0, 0.005, 0.0
    readings = []
    model._angle = [0.0] * 4
    model._edge_index = [0] * 4
    model._edge_time = [-math.inf] * 4
    model._speed = [omega] * 4
    model.time = 0.0
    rng = np.random.default_rng(4)
    for _ in range(4000):
        t_prev = model.time
        model.time += dt
        angle += omega * dt
        readings.append(model._wheel_speed(0, angle, t_prev, dt, float(rng.standard_normal())))
    spec = SensorSpec(wheel_edge_jitter_s=params.wheel_edge_jitter_s, wheel_speed_min_rad_s=0.0)
    # the interval spans one or two teeth (1.7 a sample): its 1 / T varies, the mean of T is Δt
    expected = wheel_speed_std(omega, 0.0, spec, params.wheel_teeth, dt)
    assert np.std(readings[10:]) == pytest.approx(expected, rel=0.2)


def test_below_the_least_resolved_speed_the_reading_is_a_bound():
    spec = SensorSpec(wheel_speed_min_rad_s=1.0)
    assert wheel_speed_std(0.0, 0.0, spec, 48, 0.005) == pytest.approx(1.0 / math.sqrt(3.0))
    assert wheel_speed_std(5.0, 0.0, spec, 48, 0.005) < 0.1
    # pulling away, the reading stays 0 until the first tooth has passed
    assert wheel_speed_std(0.0, 10.0, spec, 48, 0.005) > math.sqrt(2 * 2 * math.pi / 48 * 10.0) * 0.99


def test_a_can_resolution_adds_its_uniform_spread():
    spec = SensorSpec(wheel_edge_jitter_s=0.0, wheel_speed_resolution_rad_s=0.12, wheel_speed_min_rad_s=0.0)
    assert wheel_speed_std(30.0, 0.0, spec, 48, 0.005) == pytest.approx(0.12 / math.sqrt(12.0))


def test_the_specification_checks_its_ranges():
    with pytest.raises(ValueError):
        SensorSpec(accel_noise_density_m_s2_per_sqrt_hz=-1.0)
