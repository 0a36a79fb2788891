"""The integrated step's data bus (``step_bus``): one field per published value, typed, slotted."""

from __future__ import annotations

import dataclasses

import pytest

from vehicle_estimator.estimator_io import EstimatorOutput, ImuSample, imu_sample
from vehicle_estimator.integrated import COMPOSITION
from vehicle_estimator.step_bus import BUS_FIELDS, StepBus


def test_every_field_of_the_bus_has_its_writer_and_every_writer_its_field():
    written = [name for stage in COMPOSITION for name in stage.writes]
    assert sorted(written) == sorted(set(written))  # one writer per field
    assert set(written) | {"sample"} == set(BUS_FIELDS)  # nothing on the bus that no stage writes


def test_the_bus_takes_no_field_it_does_not_declare():
    bus = StepBus()
    with pytest.raises(AttributeError):
        bus.vx_estimate = 1.0  # a typo is an error, not a new attribute nobody reads


def test_two_buses_share_no_mutable_default():
    a, b = StepBus(), StepBus()
    a.wheel_speeds[0] = 5.0
    a.inputs.append(1.0)
    assert b.wheel_speeds[0] == 0.0 and b.inputs == []


def test_the_estimates_keep_the_outputs_names_and_types():
    outputs = {f.name: f for f in dataclasses.fields(EstimatorOutput)}
    for name in ("vx", "vy", "roll", "pitch", "fx", "fy", "fz", "mass", "road_bank", "road_grade", "road_friction",
                 "road_friction_std", "fy_std", "wheel_valid", "cornering_stiffness"):
        assert name in BUS_FIELDS and name in outputs, name


def test_the_imu_sample_is_a_tuple_with_named_fields():
    imu = imu_sample(0.1, 0.2, 9.8, 0.01, 0.02, 0.3)
    assert isinstance(imu, ImuSample) and imu == ImuSample(0.1, 0.2, 9.8, 0.01, 0.02, 0.3)
    assert (imu.ax, imu.az, imu.yaw_rate) == (0.1, 9.8, 0.3) and imu[3:] == (0.01, 0.02, 0.3)
    assert ImuSample().az == pytest.approx(9.81, abs=0.01)  # a level car at rest
