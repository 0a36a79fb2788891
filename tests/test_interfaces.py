"""The interface tables (vehicle_estimator.interface, vehicle_plant.interface) and what reads them."""

from __future__ import annotations

import dataclasses
import math

import pytest
from fmpy import read_model_description

from vehicle_estimator import parameter_names as flat_parameter_module
from vehicle_estimator.estimator_io import EstimatorOutput, SensorSample
from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.input_guard import ACCELEROMETER, GYROSCOPE, InputFault, InputGuard, InputGuardParameters
from vehicle_estimator.interface import FROZEN_SHIFT, INPUT_NAMES, INPUTS, OUTPUTS, signal, to_display
from vehicle_estimator.parameter_names import flat_parameters
from vehicle_plant.interface import DRIVER_COMMANDS, MEASUREMENTS, TRUTH, TRUTH_NAMES
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.vehicle import VehicleTruth
from vehicle_rigs.scoring import PAIRS
from vehicle_rigs.ssp_sources import ssd_text


def test_the_plant_measures_what_the_estimator_reads():
    # The two libraries may not import each other (each FMU packs only its own): the tables must agree.
    assert [c.name for c in MEASUREMENTS] == list(INPUT_NAMES)
    assert [c.unit for c in MEASUREMENTS] == [s.unit for s in INPUTS]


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


def test_every_scored_output_has_a_plant_truth():
    for s in OUTPUTS:
        if s.scored_as is not None:
            assert s.truth in TRUTH_NAMES, s.name
    assert set(PAIRS) == {s.name for s in OUTPUTS if s.scored_as == "signal"}
    assert PAIRS["roll"][1] == "deg" and PAIRS["vx"][1] == "m/s" and PAIRS["fz_rr"] == ("true_fz_rr", "N", 1.0)


def test_truth_rows_name_real_attributes():
    truth = VehicleTruth()
    for c in TRUTH:
        value = getattr(truth, c.source)
        if c.index is not None:
            value[c.index]  # noqa: B018 - raises IndexError on a wrong index


def test_sensor_sample_round_trip_in_interface_order():
    values = {name: float(i) + 0.5 for i, name in enumerate(INPUT_NAMES)}
    sample = SensorSample.from_mapping(values)
    assert sample.as_list() == [values[n] for n in INPUT_NAMES]
    assert SensorSample.from_list(sample.as_list()) == sample
    assert sample.omega[2] == values["omega_rl"] and sample.torque[3] == values["torque_rr"]


def test_input_fault_bits_follow_the_table():
    for s in INPUTS:
        assert InputFault[s.name.upper()] == 1 << s.fault_bit
        assert InputFault[f"{s.name.upper()}_FROZEN"] == 1 << (s.fault_bit + FROZEN_SHIFT)
    assert len(InputFault) == 2 * len(INPUTS)  # one invalid and one frozen bit per input, no other
    assert ACCELEROMETER == 0b111 and GYROSCOPE == 0b111000
    guard = InputGuard()
    x = [0.0, 0.0, 9.81, 0.0, 0.0, 0.0, 10.0, 10.0, 10.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    x[INPUT_NAMES.index("yaw_rate")] = math.nan
    x[INPUT_NAMES.index("torque_rl")] = 1e9
    guard.step(x, 0.005)
    assert InputFault(guard.fault) == InputFault.YAW_RATE | InputFault.TORQUE_RL
    assert guard.invalid(GYROSCOPE) and not guard.invalid(ACCELEROMETER)
    assert guard.wheel_usable == [True, True, False, True]


def test_input_limits_come_from_the_guard_parameters():
    params = InputGuardParameters(accel_limit_m_s2=30.0, plausible_accel_m_s2=25.0, steering_limit_rad=3.0)
    limits = params.limits()
    assert limits[INPUT_NAMES.index("az")] == 30.0 and limits[-1] == 3.0
    assert limits[INPUT_NAMES.index("ay")] == 25.0  # no more than a car on a road can reach
    assert all(hasattr(params, s.limit) for s in INPUTS)


def test_display_units():
    assert to_display("roll", math.radians(2.0)) == pytest.approx((2.0, "deg"))
    assert to_display("vx", 10.0) == pytest.approx((36.0, "km/h"))
    assert to_display("fx_fl", 5.0) == (5.0, "N")
    with pytest.raises(KeyError, match="no input or output 'speed'"):
        signal("speed")


def test_flat_parameter_names_are_checked_for_collisions(monkeypatch):
    names = flat_parameter_module.flat_parameter_groups()
    assert len(names) == len(flat_parameters(EstimatorParameters()))
    # A block prefix that would flatten its fields onto another block's is refused.
    monkeypatch.setitem(flat_parameter_module.GROUP_PREFIXES, "roll", "pitch")
    with pytest.raises(ValueError, match="'pitch_gain_slow_per_s' of pitch.gain_slow_per_s collides with roll"):
        flat_parameter_module.flat_parameter_groups()


def test_no_unit_override_is_needed(fmu_dir):
    # Every Real parameter's unit comes from its name's suffix; a name without one is dimensionless.
    md = read_model_description(str(fmu_dir / "IntegratedEstimatorFmu.fmu"))
    units = {v.name: v.unit for v in md.modelVariables if v.type == "Real"}
    assert units["vx_process_noise_velocity_m2_s2"] == "m2/s2"
    assert units["fx_kp_n_m_s_per_rad"] == "N.m.s/rad"
    assert units["mass_id_initial_covariance_inverse_mass_per_kg2"] == "1/kg2"
    assert units["rolling_resistance_coefficient"] == "1"
    for s in INPUTS + OUTPUTS:
        if s.type == "Real":
            assert units[s.name] == s.unit


def test_rig_connectors_come_from_the_tables():
    text = ssd_text(MANEUVERS["M3"])
    for c in DRIVER_COMMANDS:
        assert f'startElement="driver" startConnector="{c.name}" endElement="plant"' in text
    for name in INPUT_NAMES:
        assert f'startConnector="meas_{name}" endElement="estimator" endConnector="{name}"' in text
    for s in OUTPUTS:
        assert f'<ssd:Connector name="{s.name}" kind="output"><ssc:{s.type}/>' in text


def test_interface_document_is_rendered_from_the_tables(capsys):
    from vehicle_rigs.cli import main

    assert main(["interface"]) == 0
    text = capsys.readouterr().out
    for s in INPUTS + OUTPUTS:
        assert f"| `{s.name}` |" in text
    for name in flat_parameters(EstimatorParameters()):
        assert f"| `{name}` |" in text
    assert "| `fx_kp_n_m_s_per_rad` | 100.0 | N.m.s/rad | [1e-06, 1e+06] |" in text
    assert "| `omega_rl` | rad/s |  | 8 / 24 | `guard_wheel_speed_limit_rad_s` |" in text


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
            assert name in ("mass_id_min_gripping_wheels", "guard_wheel_teeth"), name


def test_the_inputs_index_constants_name_their_rows_and_the_groups_lie_together():
    """The composition slices the gyros, the wheel speeds and the torques out of the inputs: each
    group must be contiguous in the table's order."""
    from vehicle_estimator import interface

    assert INPUT_NAMES[interface.INPUT_AX] == "ax" and INPUT_NAMES[interface.INPUT_YAW_RATE] == "yaw_rate"
    assert INPUT_NAMES[interface.INPUT_STEERING] == "steering_wheel_angle"
    assert [INPUT_NAMES[i] for i in interface.INPUT_OMEGA] == ["omega_fl", "omega_fr", "omega_rl", "omega_rr"]
    gyros = (interface.INPUT_ROLL_RATE, interface.INPUT_PITCH_RATE, interface.INPUT_YAW_RATE)
    for group in (gyros, interface.INPUT_OMEGA, interface.INPUT_TORQUE):
        assert list(group) == list(range(group[0], group[0] + len(group)))
