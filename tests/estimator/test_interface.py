"""The interface tables (``interface``): the inputs, outputs and parameters every FMU, rig and document is made from."""

from __future__ import annotations

import math

import pytest
from fmpy import read_model_description

from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.interface import INPUT_NAMES, INPUTS, OUTPUTS, signal, to_display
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


def test_display_units():
    assert to_display("roll", math.radians(2.0)) == pytest.approx((2.0, "deg"))
    assert to_display("vx", 10.0) == pytest.approx((36.0, "km/h"))
    assert to_display("fx_fl", 5.0) == (5.0, "N")
    with pytest.raises(KeyError, match="no input or output 'speed'"):
        signal("speed")


def test_no_unit_override_is_needed(fmu_dir):
    # Every Real parameter's unit comes from its name's suffix; a name without one is dimensionless.
    md = read_model_description(str(fmu_dir / "IntegratedEstimatorFmu.fmu"))
    units = {v.name: v.unit for v in md.modelVariables if v.type == "Real"}
    assert units["vx_initial_covariance_m2_s2"] == "m2/s2"
    assert units["spec_accel_noise_density_m_s2_per_sqrt_hz"] == "m/s2/Hz0.5"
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
