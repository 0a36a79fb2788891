"""The vehicle's data sheet (``vehicle_data_sheet``): checked ranges, derived quantities, forgetting
per step."""

from __future__ import annotations

from dataclasses import replace

import pytest

from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

VEHICLE = VehicleModelParameters()


@pytest.mark.parametrize("name, kwargs, pattern", [
    ("vehicle", {"mass_kg": -5.0}, r"mass_kg=-5.0 outside allowed range \[100.0, 20000.0\]"),
    ("vehicle", {"cog_to_front_axle_m": 0.0}, "cog_to_front_axle_m"),
    ("vehicle", {"roll_stiffness_n_m_per_rad": 2000.0}, "roll_stiffness"),
])
def test_invalid_parameters_are_named(name, kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        replace(VEHICLE, **kwargs)


def test_a_forgetting_factor_keeps_its_memory_in_seconds_at_any_step():
    """λ is given per default sample: at another step it is λ^(ΔT / T), exactly λ at T, and the
    memory ΔT / (1 − λ_ΔT) stays the same number of seconds (to first order in 1 − λ)."""
    from vehicle_common.units import SAMPLE_TIME_S
    from vehicle_estimator.vehicle_data_sheet import forgetting_per_step

    assert forgetting_per_step(0.9995, SAMPLE_TIME_S) == 0.9995
    assert forgetting_per_step(0.9995, 2 * SAMPLE_TIME_S) == pytest.approx(0.9995 ** 2, rel=1e-15)
    memory_s = SAMPLE_TIME_S / (1.0 - 0.9995)
    for dt in (0.001, 0.002, 0.01):
        assert dt / (1.0 - forgetting_per_step(0.9995, dt)) == pytest.approx(memory_s, rel=1e-3)
    assert forgetting_per_step(1.0, 0.001) == 1.0  # no forgetting stays none


def test_the_data_sheet_derives_its_wheelbase_and_static_axle_shares():
    v = replace(VEHICLE, cog_to_front_axle_m=1.2, cog_to_rear_axle_m=1.8)
    assert v.wheelbase_m == pytest.approx(3.0)
    front, rear = v.static_axle_shares  # the axle nearer the COG carries more
    assert (front, rear) == pytest.approx((0.6, 0.4)) and front + rear == pytest.approx(1.0)
