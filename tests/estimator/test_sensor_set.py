"""The car's sensor set (``sensor_set``): one flag per input, and what the composition does with it."""

from __future__ import annotations

import math
from dataclasses import fields

import pytest

from vehicle_estimator import EstimatorParameters, IntegratedEstimator
from vehicle_estimator.input_guard import InputGuard
from vehicle_estimator.interface import INPUT_AX, INPUT_NAMES, INPUT_TORQUE
from vehicle_estimator.parameter_names import flat_parameters
from vehicle_estimator.sensor_set import AVAILABLE_SUFFIX, SensorSet


def test_one_flag_per_input_in_interface_order_under_its_own_name():
    assert [f.name for f in fields(SensorSet)] == [name + AVAILABLE_SUFFIX for name in INPUT_NAMES]
    flat = flat_parameters(EstimatorParameters())
    assert all(flat[name + AVAILABLE_SUFFIX] is True for name in INPUT_NAMES)


def test_unavailable_bits_and_torques():
    lacking = SensorSet.without(INPUT_NAMES[INPUT_AX], INPUT_NAMES[INPUT_TORQUE[2]])
    assert lacking.unavailable == (1 << INPUT_AX) | (1 << INPUT_TORQUE[2])
    assert not lacking.torques_available and SensorSet().torques_available
    with pytest.raises(ValueError, match="no estimator input 'speed'"):
        SensorSet.without("speed")
    with pytest.raises(ValueError, match="ax_available=1"):
        SensorSet(ax_available=1)


def test_the_guard_never_reads_an_unavailable_input():
    guard = InputGuard(unavailable=1 << INPUT_AX)
    values = [0.0] * len(INPUT_NAMES)
    for value in (math.nan, 1e12, -math.inf, 3.0):
        values[INPUT_AX] = value
        cleaned = guard.step(values, 0.005)
        assert guard.fault == 0 and cleaned[INPUT_AX] == 0.0


def test_a_car_without_torques_keeps_the_data_sheet_mass_and_flags_nothing():
    params = EstimatorParameters(sensors=SensorSet.without(*(INPUT_NAMES[i] for i in INPUT_TORQUE)))
    estimator = IntegratedEstimator(params)
    values = [0.0] * len(INPUT_NAMES)
    values[2] = 9.81
    for k in range(400):  # accelerating at 1 m/s² from 10 m/s, garbage on the torques
        speed = 10.0 + k * 0.005
        values[0] = 1.0
        values[6:10] = [speed / params.vehicle.effective_radius_m] * 4
        values[10:14] = [math.nan, 1e9, -1e9, 0.0]
        out = estimator.step_values(values, 0.005)
    assert out.mass == params.vehicle.mass_kg and not out.mass_converged
    assert out.mass_std == pytest.approx(params.datasheet_spread.mass_relative_std * params.vehicle.mass_kg)
    assert out.input_fault == 0 and not out.estimate_degraded
    # Σ F_x = m a + drag, split by the drive layout (0.5 front at the default)
    drag = 0.5 * params.vehicle.air_density_kg_m3 * params.vehicle.drag_area_m2 * out.vx ** 2
    # (within the body pitch the synthetic a_x leaves out: g θ ≈ 0.035 m/s² here)
    assert sum(out.fx) == pytest.approx(params.vehicle.mass_kg * 1.0 + drag, rel=0.05)
    assert out.fx[0] + out.fx[1] == pytest.approx(out.fx[2] + out.fx[3], rel=0.05)
