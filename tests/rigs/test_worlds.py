"""The drawn worlds: every vehicle on every tire family, parked facts and FMU = library."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_plant import Road, VehicleInputs, VehicleModel, payload_case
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
    assert stiffness["winter"] == pytest.approx(0.7 * stiffness["summer"], rel=0.03)  # ±30 %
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


# -- world draws (vehicle_rigs.worlds) -------------------------------------------------------------
def test_datasheet_is_what_a_kc_rig_measures():
    from vehicle_estimator.vehicle_data_sheet import COMPACT_NOMINAL, SUV_NOMINAL
    from vehicle_plant.parameters import COMPACT_CAR, SUV_EQUINOX
    from vehicle_rigs.worlds import datasheet

    for plant, nominal in ((SUV_EQUINOX, SUV_NOMINAL), (COMPACT_CAR, COMPACT_NOMINAL)):
        sheet = datasheet(plant)
        # The hand-derived nominal data of the catalogue: the same stiffness to 0.5 %.
        assert sheet.roll_stiffness_n_m_per_rad == pytest.approx(nominal.roll_stiffness_n_m_per_rad, rel=5e-3)
        assert sheet.pitch_stiffness_n_m_per_rad == pytest.approx(nominal.pitch_stiffness_n_m_per_rad, rel=5e-3)
        assert sheet.mass_kg == plant.mass_kg and sheet.cog_height_m == plant.cog_height_m
    for v in VEHICLES.values():
        datasheet(v)  # every vehicle gives a valid data sheet (its range checks pass)


def test_world_draws_are_reproducible_within_spec_10_and_run_through_the_fmus(fmu_dir, tmp_path):
    from vehicle_estimator.parameter_names import flat_parameters
    from vehicle_rigs.ssp_master import load_rig, pack_rig, run_rig
    from vehicle_rigs.ssp_sources import rig_files, write_rig
    from vehicle_rigs.worlds import datasheet, draw_world

    base = replace(MANEUVERS["M3"], duration_s=6.0)
    worlds = [draw_world(base, seed) for seed in range(200, 230)]
    assert draw_world(base, 207) == worlds[7]  # the seed is the world
    assert len({w.drawn["vehicle"] for w in worlds}) == 4 and len({w.drawn["tire_family"] for w in worlds}) == 3
    for w in worlds:
        s = w.maneuver.sensors
        assert abs(s.accel_bias_x_m_s2) <= 0.25 and abs(s.imu_position_x_m) <= 0.5 and abs(s.imu_position_y_m) <= 0.3
        assert 0.0 <= s.latency_s <= 0.010 and abs(s.steering_offset_rad) <= math.radians(1.0)
        assert abs(s.imu_misalignment_z_rad) <= math.radians(0.5) and abs(s.gyro_scale_x) <= 0.01
        v = w.maneuver.vehicle_parameters()
        assert all(abs(getattr(v, f"rolling_radius_offset_{x}")) <= 0.015 for x in ("fl", "fr", "rl", "rr"))
        nominal, sheet = datasheet(VEHICLES[w.drawn["vehicle"]]), w.estimator.vehicle
        assert sheet.wheelbase_m == pytest.approx(nominal.wheelbase_m)
        assert abs(sheet.cog_height_m / nominal.cog_height_m - 1.0) <= 0.05
        assert abs(sheet.roll_stiffness_n_m_per_rad / nominal.roll_stiffness_n_m_per_rad - 1.0) <= 0.15
        assert sheet.mass_kg == nominal.mass_kg  # the payload stays unknown
    # One world end to end: its rig files carry every drawn value, and the FMU run equals the library.
    w = worlds[0]
    files = rig_files(w.maneuver, flat_parameters(w.estimator))
    assert f'name="sensor_latency_s"><ssv:Real value="{w.maneuver.sensors.latency_s!r}"' in files["resources/plant.ssv"]
    folder = write_rig(w.maneuver, tmp_path / w.name, flat_parameters(w.estimator))
    result = run_rig(load_rig(pack_rig(folder, fmu_dir, tmp_path / "w.ssp")))
    lib = run_maneuver(w.maneuver)
    assert np.array_equal(result["plant.true_vx"], lib["vx"])
    assert np.array_equal(result["plant.meas_ax"], lib["meas_ax"])
    assert np.all(np.isfinite(result["estimator.vx"]))
    loaded = w.maneuver.vehicle_parameters().with_payload(payload_case(w.maneuver.payload))
    assert result["plant.true_mass"][-1] == pytest.approx(loaded.mass_kg)


def test_a_mid_drive_start_is_steady_from_the_first_step():
    # M10 starts at 15 m/s: the plant is put in its rolling equilibrium (tread deflections, body
    # on its springs), so nothing jumps at t = 0 and the sensors read a car cruising.
    r = run_maneuver(replace(MANEUVERS["M10"], duration_s=1.5))
    first = r["time"] < 1.5  # before the steering ramp starts at 2 s
    assert np.all(np.abs(r["vx"][first] - 15.0) < 0.05)
    assert np.max(np.abs(r["ax"][first])) < 0.3 and np.max(np.abs(r["pitch"][first])) < math.radians(0.2)
    assert np.all(np.abs(r["omega_fl"] * r["rolling_radius_fl"] - r["vx"]) < 0.05)  # rolling from the start
    # The wheel-speed sensor has its tooth-timing noise from the first sample, and no bias.
    assert np.mean(r["meas_omega_fl"][1:] * r["rolling_radius_fl"][1:] - r["vx"][1:]) == pytest.approx(0.0, abs=0.05)


def test_drawn_worlds_drive_with_traction_control_on_low_mu(fmu_dir):
    # Without it a robot driver's PI launch spun a 2WD car's front wheels to 2200 rad/s on M4's μ 0.4.
    from vehicle_rigs.campaign import RunSpec, simulate

    _, _, r = simulate(RunSpec("M4", world_seed=200, vehicle="compact_corsa", tire_family="winter",
                               duration_s=8.0), fmu_dir)
    assert np.max(r["plant.true_omega_fl"]) < 1.5 * np.max(r["plant.true_vx"]) / 0.29
    assert r["plant.true_vx"][-1] > 6.0  # it still reaches the maneuver's speed


# -- GNSS receivers (vehicle_rigs.worlds.with_gnss) --------------------------------------------------

def test_a_world_s_receiver_is_drawn_in_its_own_stream():
    from vehicle_rigs.worlds import GNSS_NONE_SHARE, draw_gnss, draw_world, with_gnss

    world = draw_world(MANEUVERS["M1"], 211)
    with_receiver, told, drawn = with_gnss(world.maneuver, world.estimator, 211, "drawn")
    without, _, none = with_gnss(world.maneuver, world.estimator, 211, "none")
    # every other draw stays the same: the sensors, the vehicle, the data sheet
    assert with_receiver.sensors == without.sensors == world.maneuver.sensors
    assert with_receiver.vehicle_overrides == world.maneuver.vehicle_overrides
    assert told.vehicle == world.estimator.vehicle
    assert not without.gnss.enabled and none["gnss"] == "none"
    # the dual antenna: the very same receiver, with a heading
    dual, _, dual_drawn = with_gnss(world.maneuver, world.estimator, 211, "dual_antenna")
    assert dual.gnss.heading_std_rad > 0.0 and dual_drawn["gnss_dual_antenna"] == 1.0
    assert replace(dual.gnss, heading_std_rad=with_receiver.gnss.heading_std_rad) == with_receiver.gnss
    assert told.gnss.latency_s == with_receiver.gnss.latency_s
    assert abs(told.gnss.antenna_position_z_m - with_receiver.gnss.antenna_position_z_m) < 0.15
    receivers = [draw_gnss(seed, 30.0) for seed in range(200, 400)]
    share = np.mean([not r.enabled for r in receivers])
    assert share == pytest.approx(GNSS_NONE_SHARE, abs=0.06)
    assert {r.rate_hz for r in receivers} == {1.0, 2.0, 5.0, 10.0, 20.0}
    # a_x reads f_x − g θ_m for a pitch misalignment θ_m, plus its offset (the mounting told: none)
    sensors = world.maneuver.sensors
    assert drawn["ax_total_offset_m_s2"] == pytest.approx(
        sensors.accel_bias_x_m_s2 - G * math.sin(sensors.imu_misalignment_y_rad), abs=0.005)


def test_the_plant_reports_the_receiver_s_solutions():
    from vehicle_plant.gnss import GnssParameters

    m = replace(MANEUVERS["M3"], duration_s=8.0,
                gnss=GnssParameters(enabled=True, rate_hz=5.0, latency_s=0.1, initial_course_rad=1.0,
                                    horizontal_velocity_std_m_s=0.02))
    run = run_maneuver(m)
    count = run["meas_gnss_solution_count"]
    # a solution every 0.2 s from t = 0, each arriving 0.1 s later
    assert count[-1] == pytest.approx(8.0 / 0.2, abs=1) and count[0] == 0.0
    # the latest solution arrived at t was fixed at ⌊(t − latency) rate⌋ / rate: the truth of then
    time = run["time"]
    fixed = np.floor((time - 0.1) * 5.0 + 1e-9) / 5.0
    then = np.clip(np.round(fixed / 0.005).astype(int), 0, len(time) - 1)
    moving = (run["vx"][then] > 5.0) & (count > 0)
    speed = np.hypot(run["vx"], run["vy"])[then]
    assert np.max(np.abs(run["meas_gnss_speed"][moving] - speed[moving])) < 0.1
    course = ((1.0 - run["heading"] - np.arctan2(run["vy"], run["vx"])) % (2 * math.pi))[then]
    error = np.abs((run["meas_gnss_course"] - course + math.pi) % (2 * math.pi) - math.pi)[moving]
    assert np.max(error) < 0.02
    assert np.all(run["meas_gnss_speed"][count == 0] == 0.0)
