"""Physical sanity of the 14-DOF plant: parked facts, coasting, cornering, braking, launch."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_plant import SUV_EQUINOX, Payload, Road, VehicleInputs, VehicleModel, payload_case
from vehicle_plant.road import GRAVITY_M_S2 as G
from vehicle_plant.road import Profile
from vehicle_plant.sensors import SensorModel, SensorParameters
from vehicle_plant.tire import combined_slip_forces

DT = 0.005
HELD = VehicleInputs(0.0, (0.0,) * 4, (2000.0,) * 4)
FREE = VehicleInputs()


def run(model: VehicleModel, inputs: VehicleInputs, seconds: float):
    truths = [model.step(inputs, DT) for _ in range(int(round(seconds / DT)))]
    return truths


def ideal_measurement(model: VehicleModel) -> dict[str, float]:
    sensors = SensorModel(SensorParameters(enabled=False))
    sensors.reset(model.truth)
    return sensors.sample(model.truth, DT, 0.0)


def test_parked_level_weight_and_accelerometer():
    model = VehicleModel(SUV_EQUINOX, payload=payload_case("case1_driver"))
    run(model, HELD, 2.0)
    truth = model.truth
    assert sum(truth.fz) == pytest.approx(model.m_total * G, rel=1e-3)
    meas = ideal_measurement(model)
    assert meas["az"] == pytest.approx(9.81, abs=0.01)
    assert abs(meas["ax"]) < 0.01 and abs(meas["ay"]) < 0.02  # driver's weight rolls the body a little
    assert abs(truth.vx) < 1e-4 and abs(truth.vy) < 1e-4


def test_parked_nose_up_on_ten_percent_grade():
    grade = math.atan(0.10)
    model = VehicleModel(SUV_EQUINOX, Road(grade=Profile.constant(grade)))
    run(model, HELD, 2.0)  # settle
    x0 = model.state[31]
    run(model, HELD, 1.0)
    creep = abs(model.state[31] - x0) / 1.0
    assert creep < 1e-3  # m/s
    meas = ideal_measurement(model)
    # The accelerometer sees gravity along the road plus the body's own pitch on its springs.
    assert meas["ax"] == pytest.approx(G * math.sin(grade - model.truth.pitch), abs=2e-3)
    assert meas["ax"] == pytest.approx(0.976, abs=0.05)
    assert model.truth.pitch < 0.0  # the body pitches nose-up relative to the road (weight shifts back)
    rear, front = model.truth.fz[2] + model.truth.fz[3], model.truth.fz[0] + model.truth.fz[1]
    level = VehicleModel(SUV_EQUINOX).truth
    assert rear - front > (level.fz[2] + level.fz[3]) - (level.fz[0] + level.fz[1])


def test_parked_on_five_degree_bank():
    model = VehicleModel(SUV_EQUINOX, Road(bank=Profile.constant(math.radians(5.0))))
    run(model, HELD, 2.0)
    meas = ideal_measurement(model)
    assert meas["ay"] == pytest.approx(G * math.sin(math.radians(5.0) + model.truth.roll), abs=2e-3)
    assert meas["ay"] == pytest.approx(0.855, rel=0.10)
    assert model.truth.roll > 0.0  # the body leans further toward the low (right) side
    fz = model.truth.fz
    assert fz[1] > fz[0] and fz[3] > fz[2]  # the right (lower) tires carry more load
    assert abs(model.truth.vy) < 1e-3


def test_coasting_on_five_percent_grade_matches_analytic_deceleration():
    grade = math.atan(0.05)
    p = SUV_EQUINOX
    model = VehicleModel(p, Road(grade=Profile.constant(grade)), initial_speed_m_s=20.0)
    run(model, FREE, 2.0)  # let the tire transients settle
    v0 = model.truth.vx
    run(model, FREE, 1.0)
    v1 = model.truth.vx
    measured = (v1 - v0) / 1.0
    v_mean = 0.5 * (v0 + v1)
    m = model.m_total
    # Rotating wheels add I/R² each to the inertia the forces decelerate.
    m_eff = m + 4.0 * p.wheel_inertia_kg_m2 / p.effective_radius_m**2
    resist = m * G * math.sin(grade) + p.rolling_resistance * m * G * math.cos(grade) \
        + 0.5 * p.air_density_kg_m3 * p.drag_area_m2 * v_mean**2
    analytic = -resist / m_eff
    assert measured == pytest.approx(analytic, rel=0.02)


def cornering_stiffness(fz: float) -> float:
    eps = 1e-4
    return combined_slip_forces(0.0, eps, fz, SUV_EQUINOX.tire)[1] / eps


def test_steady_cornering_matches_linear_single_track():
    from vehicle_plant.driver import DriverParameters, ManeuverDriver

    p = SUV_EQUINOX
    v = 60 / 3.6
    swa = 0.25  # rad at the steering wheel: ay ≈ 1.6 m/s², linear range
    model = VehicleModel(p, initial_speed_m_s=v)
    driver = ManeuverDriver(DriverParameters(speed_profile=f"0:{v}", steering_profile="step",
                                             steer_amplitude_rad=swa, steer_start_s=0.5, steer_ramp_s=0.5))
    t = 0.0
    for _ in range(int(8.0 / DT)):
        cmd = driver.step(t, DT, model.truth.vx)
        model.step(VehicleInputs(cmd.steering_wheel_angle, cmd.drive_torque, cmd.brake_torque), DT)
        t += DT
    truth = model.truth
    static = VehicleModel(p).truth.fz
    c_front = cornering_stiffness(static[0]) + cornering_stiffness(static[1])
    c_rear = cornering_stiffness(static[2]) + cornering_stiffness(static[3])
    m, lf, lr = model.m_total, p.cog_to_front_axle_m, p.cog_to_rear_axle_m
    wheelbase = lf + lr
    understeer = m * (lr * c_rear - lf * c_front) / (wheelbase * c_front * c_rear)  # K [rad/(m/s²)]
    delta = swa / p.steering_ratio
    r_linear = truth.vx * delta / (wheelbase + understeer * truth.vx**2)
    assert truth.yaw_rate == pytest.approx(r_linear, rel=0.05)
    assert truth.yaw_rate > 0.0  # left steer turns left
    assert truth.roll > 0.0  # left turn rolls the body right side down (positive)


@pytest.mark.parametrize("mu", [0.8, 0.4])
def test_full_lock_braking_from_20_m_s(mu: float):
    model = VehicleModel(SUV_EQUINOX, Road(mu=Profile.constant(mu)), initial_speed_m_s=20.0)
    brake = VehicleInputs(0.0, (0.0,) * 4, (5000.0,) * 4)
    t = 0.0
    locked_seen = False
    while model.truth.vx > 0.05 and t < 20.0:
        truth = model.step(brake, DT)
        t += DT
        assert all(math.isfinite(x) for x in model.state)
        if t > 0.5:
            assert all(truth.wheel_locked) and all(w == 0.0 for w in truth.omega)
            locked_seen = True
    assert locked_seen
    mean_decel = 20.0 / t
    assert mean_decel == pytest.approx(mu * G, rel=0.10)
    run(model, brake, 2.0)  # stopped with locked wheels: no NaN, no creep back
    assert abs(model.truth.vx) < 0.05 and all(math.isfinite(x) for x in model.state)


def test_launch_on_ice_spins_driven_wheels_and_respects_friction():
    mu = 0.1
    model = VehicleModel(SUV_EQUINOX, Road(mu=Profile.constant(mu)))
    launch = VehicleInputs(0.0, (400.0,) * 4, (0.0,) * 4)
    ax, slips = [], []
    for _ in range(int(4.0 / DT)):
        truth = model.step(launch, DT)
        ax.append(truth.ax)
        slips.append(truth.long_slip)
        assert all(math.isfinite(x) for x in model.state)
    slips = np.array(slips)
    assert np.all(slips[-1] > 0.5)  # all four driven wheels spin
    smooth = np.convolve(ax, np.ones(20) / 20, mode="valid")  # 0.1 s mean
    assert smooth.max() < mu * G
    assert model.truth.vx > 0.5


def test_held_wheels_break_free_once_the_drive_exceeds_the_brake():
    """M4's pull-away from the parking hold (μ 0.4, +200 kg): the brake pressure fades while the
    drive torque builds. No wheel may stay locked once its drive beats its brake, nor push
    backwards while driven forwards. (The lock used to be judged on the last RK4 stage, where the
    wheel already turns and its stiff low-speed tire force masks the drive: the wheels stayed
    locked 0.13 s too long and were dragged along with F_x down to −660 N under +500 N m.)"""
    from vehicle_plant.driver import ManeuverDriver
    from vehicle_plant.maneuvers import maneuver
    from vehicle_plant.simulation import build_plant

    m = maneuver("M4")
    plant, driver = build_plant(m, 2.5e-3), ManeuverDriver(m.driver)
    truth, pulled_away = plant.truth, False
    for k in range(int(2.0 / DT)):
        cmd = driver.step(k * DT, DT, truth.vx, truth.heading, truth.position_y)
        truth = plant.step(VehicleInputs(cmd.steering_wheel_angle, cmd.drive_torque, cmd.brake_torque), DT)
        for i in range(4):
            if cmd.drive_torque[i] > cmd.brake_torque[i] + 50.0:
                assert truth.omega[i] > 0.0, (k * DT, i, truth.omega)
                pulled_away = True
            if cmd.drive_torque[i] > cmd.brake_torque[i]:
                assert truth.fx[i] > -50.0, (k * DT, i, truth.fx)
    assert pulled_away


def test_standstill_and_free_wheels_stay_finite():
    model = VehicleModel(SUV_EQUINOX)
    truths = run(model, FREE, 3.0)
    assert all(abs(t.vx) < 1e-3 for t in truths)
    assert all(math.isfinite(x) for x in model.state)


def test_payload_moves_cog_as_table_4_1():
    full = SUV_EQUINOX.with_payload(payload_case("case5_driver_3_bags"))
    assert full.mass_kg == pytest.approx(SUV_EQUINOX.mass_kg + 4 * 80 + 2 * 30)
    assert SUV_EQUINOX.cog_to_front_axle_m - full.cog_to_front_axle_m == pytest.approx(-0.122, abs=0.04)
    assert full.cog_height_m < SUV_EQUINOX.cog_height_m
    assert full.yaw_inertia_kg_m2 > SUV_EQUINOX.yaw_inertia_kg_m2


def test_substep_size_converges():
    """The default 2.5 ms RK4 sub-step agrees with 0.5 ms on a harsh maneuver while rolling.

    At the launch (t ≈ 1 s) and the stop (t > 14 s) the brake stiction switches, and the sub-step
    in which the wheel breaks free or locks depends on the step size: those instants are excluded.
    """
    from vehicle_plant.maneuvers import MANEUVERS
    from vehicle_plant.simulation import run_maneuver

    m = MANEUVERS["M3"]
    coarse = run_maneuver(m, max_substep_s=2.5e-3)
    fine = run_maneuver(m, max_substep_s=0.5e-3)
    moving = (coarse["time"] > 2.0) & (coarse["time"] < 14.0)
    for key, tol in (("vx", 0.01), ("vy", 0.01), ("ay", 0.05), ("fx_fl", 50.0), ("fz_fl", 20.0),
                     ("fy_fl", 30.0), ("roll", 1e-3)):
        assert np.max(np.abs(coarse[key] - fine[key])[moving]) < tol, key


@pytest.mark.parametrize("name, value", [("mass_kg", -5.0), ("cog_to_front_axle_m", 0.0),
                                         ("spring_rate_front_n_per_m", float("nan"))])
def test_invalid_parameters_are_named(name: str, value: float):
    from dataclasses import replace

    with pytest.raises(ValueError, match=name):
        replace(SUV_EQUINOX, **{name: value})


def test_invalid_inputs_raise_and_keep_state():
    model = VehicleModel(SUV_EQUINOX)
    before = model.state.copy()
    with pytest.raises(ValueError, match="drive_torque_fl"):
        model.step(VehicleInputs(0.0, (math.nan, 0.0, 0.0, 0.0), (0.0,) * 4), DT)
    with pytest.raises(ValueError, match="brake_torque_rr"):
        model.step(VehicleInputs(0.0, (0.0,) * 4, (0.0, 0.0, 0.0, -1.0)), DT)
    assert (model.state == before).all()
    with pytest.raises(ValueError, match="payload_mass_kg"):
        Payload(mass_kg=-1.0)


def test_rolling_radius_follows_the_load_and_the_wheel_rolls_on_it():
    # The plant's own rolling radius, R (1 + offset) − (F_z − F_z,static) / (3 k_t). A
    # free-rolling wheel (no torque, straight) turns at v / R_i: the loaded front wheels of a
    # braking car roll on a smaller radius than the unloaded rears.
    from vehicle_plant.vehicle import VehicleInputs

    p = replace(SUV_EQUINOX, rolling_radius_offset_fl=0.01, rolling_radius_offset_rr=-0.015,
                rolling_radius_load_factor=1.0 / 3.0)
    model = VehicleModel(p, initial_speed_m_s=20.0)
    k_t = p.tire_vertical_stiffness_n_per_m
    truth = model.truth
    for _ in range(200):
        truth = model.step(VehicleInputs(), 0.005)  # coasting straight
    for i, offset in enumerate((0.01, 0.0, 0.0, -0.015)):
        expected = p.effective_radius_m * (1.0 + offset) - (truth.fz[i] - model.tire_static[i]) / (3.0 * k_t)
        assert truth.rolling_radius[i] == pytest.approx(expected, abs=1e-9)
        # Free rolling: the wheel's peripheral speed matches the ground's (tiny rolling-resistance slip).
        assert truth.omega[i] * truth.rolling_radius[i] == pytest.approx(truth.vx, rel=2e-3)
    assert truth.omega[0] < truth.omega[1]  # the larger fl radius turns slower ...
    assert truth.omega[3] > truth.omega[2]  # ... the smaller rr radius faster
    # Under braking the front loads rise and their radii shrink.
    for _ in range(100):
        truth = model.step(VehicleInputs(brake_torque=(900.0, 900.0, 400.0, 400.0)), 0.005)
    assert truth.fz[1] > model.tire_static[1] and truth.rolling_radius[1] < p.effective_radius_m


def test_speed_dependent_rolling_resistance_decelerates_more_at_speed():
    from vehicle_plant.vehicle import VehicleInputs

    def decel(p, v):
        model = VehicleModel(replace(p, drag_area_m2=0.0), initial_speed_m_s=v)
        for _ in range(100):
            truth = model.step(VehicleInputs(), 0.005)
        return -truth.ax

    base = decel(replace(SUV_EQUINOX, rolling_resistance_v2_s2_per_m2=0.0), 30.0)
    fast = decel(replace(SUV_EQUINOX, rolling_resistance_v2_s2_per_m2=1e-5), 30.0)
    # f grows by f2 v² = 0.009: about 0.09 m/s² more deceleration at 30 m/s.
    assert fast - base == pytest.approx(1e-5 * 30.0**2 * G, rel=0.15)


def test_load_change_at_a_stop_settles_the_parked_car_on_the_new_load():
    """People getting in (LoadChange): the weight on the wheels becomes the new mass's, the body
    sinks, the truth's static-load tire values follow, and reset() restores the first load."""
    from vehicle_plant.vehicle import LoadChange

    after = payload_case("case5_driver_3_bags")
    model = VehicleModel(SUV_EQUINOX, payload=payload_case("case1_driver"),
                         load_change=LoadChange(1.0, after))
    from vehicle_plant.vehicle import STATE_NAMES

    heave = STATE_NAMES.index("heave")
    before = run(model, HELD, 0.9)[-1]
    heave_before = model.state[heave]
    settled = run(model, HELD, 2.1)[-1]
    m_after = SUV_EQUINOX.mass_kg + after.mass_kg
    assert before.mass == pytest.approx(SUV_EQUINOX.mass_kg + payload_case("case1_driver").mass_kg)
    assert settled.mass == pytest.approx(m_after)
    assert sum(settled.fz) == pytest.approx(m_after * G, rel=2e-3)
    assert abs(model.state[heave] - heave_before) > 1e-3  # the body moved on its springs to the new load
    assert settled.cornering_stiffness[1] > before.cornering_stiffness[1]  # more load on the rear tires
    assert settled.peak_friction < before.peak_friction  # load sensitivity of the peak
    model.reset()
    assert model.truth.mass == pytest.approx(before.mass)
    assert model.truth.cornering_stiffness == pytest.approx(before.cornering_stiffness)
    with pytest.raises(ValueError, match="load_change_time_s"):
        LoadChange(float("nan"), after)
