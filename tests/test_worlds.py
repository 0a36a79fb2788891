"""The wider world of SPEC 10: every vehicle on every tire family, parked facts and FMU = library."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_plant import Road, VehicleInputs, VehicleModel
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.parameters import TIRE_FAMILIES, VEHICLES, vehicle_with_tires
from vehicle_plant.road import GRAVITY_M_S2 as G
from vehicle_plant.road import Profile
from vehicle_plant.sensors import SensorModel, SensorParameters
from vehicle_plant.simulation import run_maneuver
from vehicle_plant.tire import pure_lateral_force, pure_longitudinal_force
from vehicle_rigs.fmu_runner import run_plant_rig

DT = 0.005
HELD = VehicleInputs(brake_torque=(3000.0,) * 4)
WORLDS = [(v, f) for v in VEHICLES for f in TIRE_FAMILIES]


def _settle(model: VehicleModel, seconds: float = 2.0):
    for _ in range(int(seconds / DT)):
        truth = model.step(HELD, DT)
    sensors = SensorModel(SensorParameters(enabled=False))
    sensors.reset(truth)
    return truth, sensors.sample(truth, DT, 0.0)


@pytest.mark.parametrize(("vehicle", "family"), WORLDS)
def test_parked_facts_hold_for_every_vehicle_and_tire(vehicle, family):
    v = vehicle_with_tires(VEHICLES[vehicle], family)
    truth, meas = _settle(VehicleModel(v))
    assert sum(truth.fz) == pytest.approx(v.mass_kg * G, rel=1e-3)
    assert meas["az"] == pytest.approx(G, abs=0.01) and abs(meas["ax"]) < 0.01
    grade = math.atan(0.10)
    truth, meas = _settle(VehicleModel(v, Road(grade=Profile.constant(grade))))
    assert abs(truth.vx) < 1e-3  # held on the grade
    assert meas["ax"] == pytest.approx(G * math.sin(grade - truth.pitch), abs=2e-3)
    assert truth.pitch < 0.0  # nose-up relative to the road
    bank = math.radians(5.0)
    truth, meas = _settle(VehicleModel(v, Road(bank=Profile.constant(bank))))
    assert meas["ay"] == pytest.approx(G * math.sin(bank + truth.roll), abs=2e-3)
    assert truth.roll > 0.0 and truth.fz[1] > truth.fz[0] and truth.fz[3] > truth.fz[2]


@pytest.mark.parametrize("vehicle", list(VEHICLES))
def test_tire_families_differ_as_specified(vehicle):
    summer = VEHICLES[vehicle].tire
    fz = summer.fz_nominal_n
    stiffness = {f: pure_lateral_force(0.002, fz, vehicle_with_tires(VEHICLES[vehicle], f).tire)[0] / 0.002
                 for f in TIRE_FAMILIES}
    peak = {f: max(pure_longitudinal_force(k, fz, vehicle_with_tires(VEHICLES[vehicle], f).tire)
                   for k in np.linspace(0.02, 0.4, 60)) for f in TIRE_FAMILIES}
    assert stiffness["winter"] == pytest.approx(0.7 * stiffness["summer"], rel=0.03)  # SPEC 10: ±30 %
    assert stiffness["worn"] == pytest.approx(1.15 * stiffness["summer"], rel=0.03)
    assert peak["winter"] < 0.92 * peak["summer"] and peak["worn"] < peak["summer"]
    # Load sensitivity: the winter tire's friction falls faster with load.
    def mu(family, load):
        tire = vehicle_with_tires(VEHICLES[vehicle], family).tire
        return max(pure_longitudinal_force(k, load, tire) for k in np.linspace(0.02, 0.4, 60)) / load
    assert mu("winter", 1.5 * fz) / mu("winter", fz) < mu("summer", 1.5 * fz) / mu("summer", fz)


@pytest.mark.parametrize(("vehicle", "family"), [("light_van", "summer"), ("sports_sedan", "winter"),
                                                 ("compact_corsa", "worn")])
def test_new_worlds_run_through_the_fmus_as_the_library_does(fmu_dir, vehicle, family):
    m = replace(MANEUVERS["M3"].on_vehicle(vehicle, family), duration_s=8.0)
    fmu, lib = run_plant_rig(m, fmu_dir), run_maneuver(m)
    for key in ("vx", "vy", "roll", "pitch", "fz_fl", "fy_rr", "rolling_radius_rl"):
        assert np.array_equal(fmu[f"true_{key}"], lib[key]), key
    assert np.array_equal(fmu["meas_ay"], lib["meas_ay"])
    assert lib["vx"][-1] > 10.0 and np.max(np.abs(lib["ay"])) > 3.0  # it drives the slalom


def test_parked_on_a_crowned_road():
    # The right half of a road with a 2 % crown: its left edge is higher, bank = atan(0.02).
    crown = math.atan(0.02)
    m = replace(MANEUVERS["M1"], road_bank=f"{crown!r}", duration_s=2.0)
    truth, meas = _settle(VehicleModel(m.vehicle_parameters(), m.road()))
    assert meas["ay"] == pytest.approx(G * math.sin(crown + truth.roll), abs=2e-3)
    assert meas["ay"] == pytest.approx(0.196, rel=0.15)
    assert truth.road_bank == pytest.approx(crown) and truth.roll > 0.0 and abs(truth.vy) < 1e-3


def test_mu_split_braking_yaws_toward_the_grippy_side():
    # Left wheels on ice (μ 0.2), right on dry asphalt: hard braking pulls the car to the right.
    m = replace(MANEUVERS["M1"], road_mu="0.2", road_mu_right="1.0")
    model = VehicleModel(m.vehicle_parameters(), m.road(), initial_speed_m_s=20.0)
    for _ in range(int(1.0 / DT)):
        truth = model.step(VehicleInputs(brake_torque=(1500.0, 1500.0, 800.0, 800.0)), DT)
    assert truth.mu == (0.2, 1.0, 0.2, 1.0)
    assert truth.yaw_rate < -0.02  # clockwise: toward the right, high-μ side
    assert abs(truth.fx[1]) > 2.0 * abs(truth.fx[0])


def test_mu_split_reaches_the_plant_fmu(fmu_dir):
    m = replace(MANEUVERS["M6"], road_mu="0.3", road_mu_right="0.9", duration_s=3.0)
    fmu = run_plant_rig(m, fmu_dir)
    assert fmu["true_mu_fl"][-1] == pytest.approx(0.3) and fmu["true_mu_rr"][-1] == pytest.approx(0.9)
    assert np.array_equal(fmu["true_vx"], run_maneuver(m)["vx"])
