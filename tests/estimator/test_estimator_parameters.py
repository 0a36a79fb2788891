"""The estimator's parameters (``estimator_parameters``): choices checked, physical quantities as Reals."""

from __future__ import annotations

import pytest

from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.parameter_names import flat_parameters


@pytest.mark.parametrize("name, allowed", [("roll_reference", ("dynamic", "static")),
                                           ("pitch_reference", ("dynamic", "static")),
                                           ("fx_method", ("inverse", "observer")), ("fy_method", ("ukf", "ekf"))])
def test_a_choice_lists_its_allowed_values_and_refuses_others(name, allowed):
    from vehicle_estimator.interface import parameter_description
    from vehicle_estimator.parameter_names import flat_parameter_groups, parameters_from_flat

    flat = flat_parameters(EstimatorParameters())
    assert all(f"'{value}'" in parameter_description(*flat_parameter_groups()[name]) for value in allowed)
    for value in allowed:
        parameters_from_flat({**flat, name: value})
    with pytest.raises(ValueError):
        parameters_from_flat({**flat, name: "neither"})


def test_estimator_parameters_with_real_meaning_are_reals():
    """A float field whose default is written as an integer would become an FMI Integer."""
    for name, value in flat_parameters(EstimatorParameters()).items():
        if type(value) is int:
            assert name in ("mass_id_min_gripping_wheels", "guard_wheel_teeth", "gnss_frozen_solutions"), name
