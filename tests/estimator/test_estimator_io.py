"""What the estimator takes and gives (``estimator_io``): the sample and the output in the interface's
order and names."""

from __future__ import annotations

import dataclasses

from vehicle_estimator.estimator_io import EstimatorOutput, SensorSample
from vehicle_estimator.interface import INPUT_NAMES, OUTPUTS


def test_every_output_row_has_its_field_and_every_field_a_row():
    out = EstimatorOutput()
    for s in OUTPUTS:
        value = getattr(out, s.field)
        if s.wheel is not None:
            value = value[s.wheel]
        assert isinstance(value, {"Real": float, "Boolean": bool, "Integer": int}[s.type]), s.name
    covered = {s.field for s in OUTPUTS}
    assert covered == {f.name for f in dataclasses.fields(EstimatorOutput)}
    assert list(out.values()) == [s.name for s in OUTPUTS]
    assert EstimatorOutput(fx=(1.0, 2.0, 3.0, 4.0)).values()["fx_rl"] == 3.0


def test_sensor_sample_round_trip_in_interface_order():
    values = {name: float(i) + 0.5 for i, name in enumerate(INPUT_NAMES)}
    sample = SensorSample.from_mapping(values)
    assert sample.as_list() == [values[n] for n in INPUT_NAMES]
    assert SensorSample.from_list(sample.as_list()) == sample
    assert sample.omega[2] == values["omega_rl"] and sample.torque[3] == values["torque_rr"]


def test_storing_the_outputs_writes_what_values_gives():
    out = EstimatorOutput(vx=12.5, fz=(4000.0, 4100.0, 3900.0, 3950.0), mass=1850.0, road_friction_valid=True,
                          input_fault=5, sensor_biases=(0.01, 0.0, 0.0, 0.002))
    store = {"unrelated": 1.0}
    out.store_values(store)
    assert store == {"unrelated": 1.0, **out.values()}
