"""The flat parameter names (``parameter_names``): every estimator parameter under one unique FMU/SSV name."""

from __future__ import annotations

import pytest

from vehicle_estimator import parameter_names as flat_parameter_module
from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.parameter_names import flat_parameters, parameters_from_flat


def test_flat_parameter_names_are_checked_for_collisions(monkeypatch):
    names = flat_parameter_module.flat_parameter_groups()
    assert len(names) == len(flat_parameters(EstimatorParameters()))
    # A block prefix that would flatten its fields onto another block's is refused.
    monkeypatch.setitem(flat_parameter_module.GROUP_PREFIXES, "roll", "pitch")
    with pytest.raises(ValueError, match="'pitch_gain_slow_per_s' of pitch.gain_slow_per_s collides with roll"):
        flat_parameter_module.flat_parameter_groups()


def test_a_previous_releases_names_are_accepted():
    from vehicle_estimator.parameter_names import canonical_parameter_name

    assert canonical_parameter_name("std_vy_floor_m_s") == "error_model_vy_floor_m_s"
    flat = flat_parameters(EstimatorParameters())
    old = {("std_" + k[len("error_model_"):] if k.startswith("error_model_") else k): v for k, v in flat.items()}
    old["std_vy_floor_m_s"] = 0.02
    assert parameters_from_flat(old).error_model.vy_floor_m_s == 0.02


def test_a_retired_name_says_why():
    from vehicle_estimator.parameter_names import canonical_parameter_name

    with pytest.raises(ValueError, match="data sheets"):
        canonical_parameter_name("vx_measurement_noise_m2_s2")
