"""The 1σ outputs and the flags derived from them: analytic cases where the right σ is known, the
sensors' unobservable offsets, and flags that never vouch beyond their bound."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator import EstimatorOutput, IntegratedEstimator, SensorSample
from vehicle_estimator.cornering_stiffness import CorneringStiffnessIdentification, LinearRangeInputs
from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.filters import RecursiveLeastSquares2
from vehicle_estimator.interface import INPUT_NAMES, OUTPUTS, STD_OUTPUTS
from vehicle_estimator.longitudinal_velocity_kf import (
    LongitudinalVelocityGains,
    LongitudinalVelocityKF,
    VelocityFilterNoise,
)
from vehicle_estimator.step_bus import StepBus
from vehicle_estimator.uncertainty import (
    CONFIDENCE_99,
    DatasheetSpread,
    ErrorModelGains,
    OutputUncertainty,
    SensorSpec,
    ValidityBounds,
    body_angle_gain,
)
from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

V = VehicleModelParameters()


def test_every_estimate_has_a_std_output_in_its_unit():
    real = [s for s in OUTPUTS if s.type == "Real" and s.std_of is None]
    assert {s.name for s in real} == set(STD_OUTPUTS)
    by_name = {s.name: s for s in OUTPUTS}
    for name, std in STD_OUTPUTS.items():
        assert std == f"{name}_std" and by_name[std].unit == by_name[name].unit
    out = IntegratedEstimator().step(SensorSample(), 0.005).values()
    assert all(math.isfinite(out[std]) and out[std] > 0.0 for std in STD_OUTPUTS.values())


def test_the_velocity_filter_variance_is_its_error_variance():
    """The consider filter on its own model: each run draws the four wheels' radius errors (a
    common part and each wheel's spread) and the accelerometer's scale error, the car accelerates
    and cruises, the wheels are read with white noise; across runs the error variance of v̂_x
    equals the filter's P11 (which ``vx_std`` is), though no run can learn its radii."""
    gains = replace(LongitudinalVelocityGains(), model_accel_density_m_s2_per_sqrt_hz=0.0,
                    model_accel_drift_m_s2_per_sqrt_s=0.0)
    noise = VelocityFilterNoise(radius_relative_std=0.012, wheel_radius_spread_relative_std=0.009,
                                accel_scale_relative_std=0.02)
    dt, steps, runs, wheel_std = 0.005, 800, 300, 0.1
    rng = np.random.default_rng(7)
    errors, variances = [], []
    for _ in range(runs):
        kf = LongitudinalVelocityKF(V, gains, noise)
        kf.reset(10.0)
        vx = 10.0 + rng.normal(0.0, math.sqrt(gains.initial_covariance_m2_s2))
        bias = rng.normal(0.0, noise.accel_offset_std_m_s2)
        radius = rng.normal(0.0, noise.radius_relative_std) + rng.normal(0.0, noise.wheel_radius_spread_relative_std, 4)
        scale = rng.normal(0.0, noise.accel_scale_relative_std)
        for k in range(steps):
            accel = 3.0 if k < steps // 2 else 0.0
            vx += dt * accel + rng.normal(0.0, dt * noise.accel_noise_density_m_s2_per_sqrt_hz / math.sqrt(2 * dt))
            measured = accel * (1.0 + scale) - bias  # the accelerometer's reading less its offset
            kf.predict(measured, dt, measured)
            for i in range(4):
                kf.update(vx * (1.0 + radius[i]) + rng.normal(0.0, wheel_std), i, wheel_std ** 2)
        errors.append(kf.vx - vx)
        variances.append(kf.vx_variance)
    assert np.var(errors) == pytest.approx(np.mean(variances), rel=0.2)
    # the radius errors dominate: the filter's σ is no smaller than what the wheels' mean leaves
    assert np.mean(variances) > (0.012 * 10.0) ** 2


def test_an_rls_with_known_noise_has_the_spread_its_covariance_says():
    """y = φ1 θ1 + φ2 θ2 + e with white e of σ 0.3: the spread of θ̂ over 300 runs is σ √P."""
    rng = np.random.default_rng(3)
    theta = (2.0, -1.0)
    estimates, predicted = [], []
    for _ in range(300):
        rls = RecursiveLeastSquares2((0.0, 0.0), 1e6, 1.0)
        for _ in range(200):
            phi1, phi2 = rng.normal(), rng.normal()
            rls.step(phi1 * theta[0] + phi2 * theta[1] + rng.normal(0.0, 0.3), phi1, phi2)
        estimates.append(rls.theta[0])
        predicted.append(0.3 * math.sqrt(rls.p11))
    assert np.std(estimates) == pytest.approx(np.mean(predicted), rel=0.15)


def test_sensor_noise_on_a_crowned_straight_is_not_an_identification():
    """Driving straight on a 2 % crown, a_y is a constant and the sensors' noise: the band-passed
    axle forces never change by the excitation the regression needs (a constant is the offset's),
    so nothing is learnt and the identification is never valid."""
    block = CorneringStiffnessIdentification(V)
    rng = np.random.default_rng(1)
    load = V.mass_kg * GRAVITY_M_S2 / 2
    prior = block.front
    for _ in range(6000):  # 30 s at 25 m/s
        fy = tuple(rng.normal(0.05 * load / 2, 0.02 * load / 2) for _ in range(4))
        block.step(fy, rng.normal(0.0, 0.001), rng.normal(0.0, 0.002), 25.0, 0.0,
                   0.02 * GRAVITY_M_S2 + rng.normal(0.0, 0.05), 0.005,
                   LinearRangeInputs(axle_force_std=(0.02 * load / math.sqrt(2), 0.02 * load / math.sqrt(2))))
    assert block.excited_time == 0.0 and not block.valid and block.front == prior


def _uncertainty(**overrides) -> OutputUncertainty:
    return OutputUncertainty(V, SensorSpec(), DatasheetSpread(), ValidityBounds(), replace(ErrorModelGains(),
                                                                                            **overrides))


def test_a_payload_at_an_unknown_place_leans_the_body_by_its_moment_over_the_stiffness():
    """The 1-DOF models know one load at the sheet's COG; a payload Δm at σ_y across and σ_x along
    rolls and pitches the body at rest by Δm g σ / (K − m g h) (Eq. 3-5 with no acceleration)."""
    gains = dict(roll_floor_rad=0.0, pitch_floor_rad=0.0)
    centred = replace(DatasheetSpread(), payload_position_x_std_m=0.0, payload_position_y_std_m=0.0)
    placed = replace(centred, payload_position_x_std_m=0.6, payload_position_y_std_m=0.35)
    bus = StepBus(mass_identified=True, mass_covariance_std=(4.0, 0.01))
    mass = V.mass_kg + 150.0  # identified: 150 kg above the sheet
    outs = [OutputUncertainty(V, SensorSpec(), sheet, ValidityBounds(), replace(ErrorModelGains(), **gains)).step(
        EstimatorOutput(mass=mass), 0.0, 0.0, (0.0, 0.0, 0.0), bus) for sheet in (centred, placed)]
    payload = GRAVITY_M_S2 * math.sqrt(math.hypot(150.0, outs[1].mass_std) * 75.0)  # two 75 kg items or so
    roll = payload * 0.35 / (V.roll_stiffness_n_m_per_rad - V.mass_kg * GRAVITY_M_S2 * V.roll_arm_m)
    pitch = payload * 0.6 / (V.pitch_stiffness_n_m_per_rad - V.mass_kg * GRAVITY_M_S2 * abs(V.pitch_arm_m))
    assert outs[1].roll_std ** 2 - outs[0].roll_std ** 2 == pytest.approx(roll ** 2, rel=1e-9)
    assert outs[1].pitch_std ** 2 - outs[0].pitch_std ** 2 == pytest.approx(pitch ** 2, rel=1e-9)


def test_the_identified_mass_carries_the_force_s_constant_errors():
    """1/m̂ takes F_x's relative error whole: the rolling radius's and the driven axle's torque gain
    (σ_g / √2); with both declared exact, the mass's σ is the RLS's scaled covariance alone."""
    bus = StepBus(mass_identified=True, mass_covariance_std=(8.0, 0.01))
    gains = replace(ErrorModelGains(), mass_covariance_scale=2.0, mass_floor_relative=0.0)
    exact = OutputUncertainty(V, replace(SensorSpec(), torque_gain_relative_std=0.0),
                              replace(DatasheetSpread(), effective_radius_relative_std=0.0), ValidityBounds(), gains)
    declared = OutputUncertainty(V, replace(SensorSpec(), torque_gain_relative_std=0.02),
                                 replace(DatasheetSpread(), effective_radius_relative_std=0.01), ValidityBounds(),
                                 gains)
    mass = 2000.0
    assert exact.step(EstimatorOutput(mass=mass), 0.0, 0.0, (0.0, 0.0, 0.0), bus).mass_std == pytest.approx(16.0)
    relative = math.hypot(0.01, 0.02 / math.sqrt(2.0))
    assert declared.step(EstimatorOutput(mass=mass), 0.0, 0.0, (0.0, 0.0, 0.0), bus).mass_std == pytest.approx(
        math.hypot(16.0, relative * mass))


def test_the_road_angles_never_claim_more_than_the_offsets_allow():
    """A constant a_y offset and a constant bank read the same: σ_bank ≥ σ_ay-offset / g, and
    σ_grade ≥ σ_ax-offset / g until the mass identification has found the a_x offset."""
    model = _uncertainty(road_floor_rad=0.0, roll_floor_rad=0.0, roll_per_unexplained_rate_s=0.0,
                         mass_covariance_scale=1.0)
    spec = SensorSpec()
    out = model.step(EstimatorOutput(mass=V.mass_kg, vx=20.0), 0.0, 0.0, (0.0, 0.0, 0.0), StepBus())
    assert out.road_bank_std >= spec.accel_offset_std_m_s2 / GRAVITY_M_S2
    assert out.road_grade_std >= spec.accel_offset_std_m_s2 / GRAVITY_M_S2
    # just found, the grade still holds the offset it had: it settles at the grade observer's pace
    found = StepBus(bias_identified=True, mass_identified=True, mass_covariance_std=(10.0, 0.01))
    out = model.step(EstimatorOutput(mass=V.mass_kg, vx=20.0), 0.0, 0.0, (0.0, 0.0, 0.0), found)
    assert out.road_grade_std >= spec.accel_offset_std_m_s2 / GRAVITY_M_S2
    found.bias_identified_s = 100.0
    out = model.step(EstimatorOutput(mass=V.mass_kg, vx=20.0), 0.0, 0.0, (0.0, 0.0, 0.0), found)
    assert out.road_bank_std >= spec.accel_offset_std_m_s2 / GRAVITY_M_S2
    assert out.road_grade_std < 0.5 * spec.accel_offset_std_m_s2 / GRAVITY_M_S2
    assert out.sensor_bias_std[0] == pytest.approx(0.01)


def test_a_mounting_the_data_sheet_leaves_open_is_in_the_road_angles_sigma():
    """The sum g(γ + θ_m) is what a_x − v̇_x sees: with a mounting σ_m declared, σ_grade and σ_bank
    are at least σ_m (until the mass identification has found the a_x channel's whole offset)."""
    phone = replace(V, imu_mounting_angle_std_rad=0.05)
    model = OutputUncertainty(phone, SensorSpec(), DatasheetSpread(), ValidityBounds(), ErrorModelGains())
    out = model.step(EstimatorOutput(mass=V.mass_kg, vx=20.0), 0.0, 0.0, (0.0, 0.0, 0.0), StepBus())
    assert out.road_grade_std >= 0.05 and out.road_bank_std >= 0.05
    cluster = _uncertainty().step(EstimatorOutput(mass=V.mass_kg, vx=20.0), 0.0, 0.0, (0.0, 0.0, 0.0), StepBus())
    assert cluster.road_grade_std < 0.5 * out.road_grade_std


def test_the_body_angles_carry_the_offsets_through_the_roll_model():
    """An a_y offset δ tilts the 1-DOF model's angle by m H δ / (K − m g H) (Eq. 3-5) (the payload
    declared at the COG here: its own term is tested below)."""
    centred = replace(DatasheetSpread(), payload_position_x_std_m=0.0, payload_position_y_std_m=0.0)
    model = OutputUncertainty(V, SensorSpec(), centred, ValidityBounds(),
                              replace(ErrorModelGains(), roll_floor_rad=0.0, roll_per_unexplained_rate_s=0.0))
    out = model.step(EstimatorOutput(mass=V.mass_kg), 0.0, 0.0, (0.0, 0.0, 0.0), StepBus())
    gain = body_angle_gain(V.mass_kg, V.roll_arm_m, V.roll_stiffness_n_m_per_rad)
    assert gain == pytest.approx(V.mass_kg * V.roll_arm_m / (V.roll_stiffness_n_m_per_rad
                                                             - V.mass_kg * GRAVITY_M_S2 * V.roll_arm_m))
    # the a_y channel's whole offset: the accelerometer's and g times the mounting roll left open
    offset = math.hypot(SensorSpec().accel_offset_std_m_s2, GRAVITY_M_S2 * V.imu_mounting_angle_std_rad)
    assert out.roll_std == pytest.approx(offset * gain)


def test_the_vertical_forces_carry_the_cog_height():
    """Braking at 8 m/s²: the load transfer m a H / L per axle is uncertain by the COG height's share."""
    model = _uncertainty(fz_floor_n=0.0, fz_per_accel_kg=0.0)
    sheet, spec = DatasheetSpread(), SensorSpec()
    fz = (6000.0, 6000.0, 3000.0, 3000.0)
    out = model.step(EstimatorOutput(mass=V.mass_kg, fz=fz), -8.0, 0.0, (0.0, 0.0, 0.0),
                     StepBus(mass_identified=False))
    transfer = V.mass_kg * 8.0 * V.cog_height_m / (2 * V.wheelbase_m)
    # the a_x and a_y channels' whole offsets: the accelerometer's, g σ_m of the mounting the data
    # sheet leaves open, and (a_y) σ_m times a_x
    mounting = V.imu_mounting_angle_std_rad
    offset_x = math.hypot(spec.accel_offset_std_m_s2, GRAVITY_M_S2 * mounting)
    offset_y = math.sqrt(spec.accel_offset_std_m_s2 ** 2 + (GRAVITY_M_S2 * mounting) ** 2 + (8.0 * mounting) ** 2)
    offset = V.mass_kg * offset_x * V.cog_height_m / (2 * V.wheelbase_m)
    lateral_offset = V.mass_kg * V.cog_to_rear_axle_m / V.wheelbase_m * V.cog_height_m / V.track_front_m
    lateral_offset *= offset_y
    weight = sheet.mass_relative_std * fz[0]
    # the static split: the COG's position along, and the payload (the mass's σ here) at a place
    # the equations do not know, along and across
    # (the payload unknown: Δm is the mass's σ, in items of 75 kg whose moments add in quadrature)
    payload = GRAVITY_M_S2 * math.sqrt(sheet.mass_relative_std * V.mass_kg * sheet.payload_item_mass_kg)
    cog = GRAVITY_M_S2 * V.mass_kg * sheet.cog_position_relative_std * V.cog_to_front_axle_m / (2 * V.wheelbase_m)
    payload_x = payload * sheet.payload_position_x_std_m / (2 * V.wheelbase_m)
    payload_y = payload * V.cog_to_rear_axle_m / V.wheelbase_m * sheet.payload_position_y_std_m / V.track_front_m
    expected = math.sqrt((sheet.cog_height_relative_std * transfer) ** 2 + weight ** 2 + offset ** 2
                         + lateral_offset ** 2 + cog ** 2 + payload_x ** 2 + payload_y ** 2)
    assert out.fz_std[0] == pytest.approx(expected)


def test_a_weighed_car_with_a_known_payload_has_the_static_loads_sharp():
    """A user who weighed the axles and knows where the payload sits declares both at 0: at rest on
    a level road the static loads' σ is then the mass's and the offsets' alone, and a payload's
    position uncertainty widens it by its moment Δm g σ_x / 2L per wheel."""
    fz = (5000.0, 5000.0, 4300.0, 4300.0)
    gains = dict(fz_floor_n=0.0, fz_per_accel_kg=0.0)
    weighed = DatasheetSpread(cog_position_relative_std=0.0, payload_position_x_std_m=0.0,
                              payload_position_y_std_m=0.0)
    loose = replace(weighed, payload_position_x_std_m=0.5)
    bus = StepBus(mass_identified=True, mass_covariance_std=(5.0, 0.01))
    mass = V.mass_kg + 200.0  # a 200 kg payload, identified
    sharp = OutputUncertainty(V, SensorSpec(), weighed, ValidityBounds(), replace(ErrorModelGains(), **gains))
    wide = OutputUncertainty(V, SensorSpec(), loose, ValidityBounds(), replace(ErrorModelGains(), **gains))
    out = sharp.step(EstimatorOutput(mass=mass, fz=fz), 0.0, 0.0, (0.0, 0.0, 0.0), bus)
    a = out.fz_std[0]
    b = wide.step(EstimatorOutput(mass=mass, fz=fz), 0.0, 0.0, (0.0, 0.0, 0.0), bus).fz_std[0]
    # E[Δm²]: the identified payload and the mass's σ, in 75 kg items whose moments add in quadrature
    payload_std = math.sqrt(math.hypot(200.0, out.mass_std) * 75.0)
    moment = GRAVITY_M_S2 * 0.5 * payload_std / (2 * V.wheelbase_m)
    assert a < 1.2 * out.mass_std / mass * fz[0] + 40.0  # the mass's σ on the load and the offsets only
    assert b ** 2 - a ** 2 == pytest.approx(moment ** 2, rel=1e-9)


def test_a_flag_is_true_only_while_its_99_percent_interval_is_within_its_bound():
    bounds = ValidityBounds()
    gains = replace(ErrorModelGains(), mass_covariance_scale=1.0)  # σ_m is the RLS's σ here
    model = OutputUncertainty(V, SensorSpec(), DatasheetSpread(), bounds, gains)
    tight = StepBus(mass_identified=True, mass_covariance_std=(1.0, 0.01), friction_identified=True,
                        friction_age_s=0.5)
    out = model.step(EstimatorOutput(mass=V.mass_kg, mass_converged=True, road_friction_valid=True), 0.0, 0.0,
                     (0.0, 0.0, 0.0), tight)
    assert out.mass_converged == (CONFIDENCE_99 * out.mass_std <= bounds.mass_relative_error * out.mass)
    assert out.road_friction_valid == (CONFIDENCE_99 * out.road_friction_std <= bounds.road_friction_error)
    assert out.mass_converged and out.road_friction_valid
    # the block's own gate can only make it stricter
    out = model.step(EstimatorOutput(mass=V.mass_kg, mass_converged=False), 0.0, 0.0, (0.0, 0.0, 0.0), tight)
    assert not out.mass_converged
    # a σ beyond the bound: false whatever the block says
    loose = StepBus(mass_identified=True, mass_covariance_std=(500.0, 0.01), friction_identified=True,
                        friction_spread=0.3, friction_age_s=0.5)
    out = model.step(EstimatorOutput(mass=V.mass_kg, mass_converged=True, road_friction_valid=True), 0.0, 0.0,
                     (0.0, 0.0, 0.0), loose)
    assert not out.mass_converged and not out.road_friction_valid


def _crowned_highway(seed: int):
    """The mixed drive's 80 km/h stretch on its 2 % crown, on a world the defaults were not tuned on."""
    from vehicle_plant.maneuvers import maneuver
    from vehicle_plant.simulation import run_maneuver
    from vehicle_rigs.worlds import draw_world

    world = draw_world(replace(maneuver("M11"), duration_s=150.0), seed, vehicle="compact_corsa")
    run = run_maneuver(world.maneuver)
    est = IntegratedEstimator(world.estimator)
    columns = [run[f"meas_{n}"] for n in INPUT_NAMES]
    for k in range(len(run["time"])):
        yield run, k, est.step(SensorSample.from_list([float(c[k]) for c in columns]), 0.005)


def test_on_a_crowned_highway_the_flags_and_the_bank_sigma_stay_honest():
    """At 22 m/s on a 2 % crown (a constant bank) after the city's and the country road's curves:
    the cornering stiffness is valid only within its bound of the tires' (the crown's constant
    a_y is no excitation); the bank's σ never falls below the a_y offset's over g; the mass flag is
    true only within its bound."""
    bounds = ValidityBounds()
    floor = SensorSpec().accel_offset_std_m_s2 / GRAVITY_M_S2
    valid_mass = 0
    for run, k, out in _crowned_highway(201):
        assert out.road_bank_std >= floor
        if out.cornering_stiffness_valid:
            for axle, estimate in zip(("front", "rear"), out.cornering_stiffness):
                truth = float(run[f"cornering_stiffness_{axle}"][k])
                assert abs(estimate / truth - 1.0) <= bounds.cornering_stiffness_relative_error, run["time"][k]
        if out.mass_converged:
            valid_mass += 1
            assert abs(out.mass - run["mass"][k]) <= bounds.mass_relative_error * out.mass
    assert valid_mass > 0


def test_parameters_reach_the_flat_names():
    from vehicle_estimator.parameter_names import flat_parameters, parameters_from_flat

    flat = flat_parameters(EstimatorParameters())
    assert flat["spec_accel_offset_std_m_s2"] == SensorSpec().accel_offset_std_m_s2
    assert flat["sheet_cog_height_relative_std"] == DatasheetSpread().cog_height_relative_std
    assert flat["valid_mass_relative_error"] == ValidityBounds().mass_relative_error
    flat["valid_mass_relative_error"] = 0.2
    assert parameters_from_flat(flat).validity.mass_relative_error == 0.2
    with pytest.raises(ValueError, match="spec_accel_offset_std_m_s2"):
        parameters_from_flat({**flat, "spec_accel_offset_std_m_s2": -1.0})
