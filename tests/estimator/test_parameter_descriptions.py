"""The parameters' descriptions (``parameter_descriptions``): what each does and when to change it."""

from __future__ import annotations

import dataclasses

from vehicle_estimator.estimator_parameters import EstimatorParameters


def test_every_parameter_is_described():
    from vehicle_plant.driver import DriverParameters
    from vehicle_plant.interface import DRIVER_DESCRIPTIONS, VEHICLE_DESCRIPTIONS
    from vehicle_plant.parameters import SUV_EQUINOX

    assert set(VEHICLE_DESCRIPTIONS) == set(SUV_EQUINOX.scalar_parameters())
    assert set(DRIVER_DESCRIPTIONS) == {f.name for f in dataclasses.fields(DriverParameters)}


def test_every_estimator_parameter_says_what_it_does_and_when_to_change_it():
    """Each field of every group has its own text (a new field without one fails here), no text is
    a field name spelt out, and each ends with its group's advice on when to change it."""
    from vehicle_estimator.parameter_descriptions import FIELD_DESCRIPTIONS, GROUP_GUIDANCE, describe_parameter
    from vehicle_estimator.parameter_names import flat_parameter_groups

    groups = flat_parameter_groups()
    parameters = EstimatorParameters()
    for f in dataclasses.fields(parameters):
        fields = {g.name for g in dataclasses.fields(getattr(parameters, f.name))}
        assert set(FIELD_DESCRIPTIONS[f.name]) == fields, f.name  # described, and nothing stale
    texts = {}
    for flat, (group, field_name) in groups.items():
        text = describe_parameter(group, field_name)
        assert text.endswith(GROUP_GUIDANCE[group]), flat
        what = text[: -len(GROUP_GUIDANCE[group])]
        assert len(what.split()) >= 3 and what.lower().strip(". ") != field_name.replace("_", " "), flat
        assert "{" not in text and "block:" not in text, flat
        texts[flat] = what
    # the two channels that share texts name their own quantities
    assert "roll angle" in texts["roll_angle_limit_rad"] and "pitch angle" in texts["pitch_angle_limit_rad"]
    assert "road bank" in texts["bank_angle_limit_rad"] and "road grade" in texts["grade_angle_limit_rad"]
