"""The flat parameter names (``parameter_names``): every estimator parameter under one unique FMU/SSV name."""

from __future__ import annotations

import pytest

from vehicle_estimator import parameter_names as flat_parameter_module
from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.parameter_names import flat_parameters


def test_flat_parameter_names_are_checked_for_collisions(monkeypatch):
    names = flat_parameter_module.flat_parameter_groups()
    assert len(names) == len(flat_parameters(EstimatorParameters()))
    # A block prefix that would flatten its fields onto another block's is refused.
    monkeypatch.setitem(flat_parameter_module.GROUP_PREFIXES, "roll", "pitch")
    with pytest.raises(ValueError, match="'pitch_gain_slow_per_s' of pitch.gain_slow_per_s collides with roll"):
        flat_parameter_module.flat_parameter_groups()
