"""Axle cornering stiffness identification on a linear single-track car, and the friction from the
tires' curvature on one whose Magic Formula tires have the shape the block is told (analytic cases)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator.cornering_stiffness import (
    CorneringStiffnessGains,
    CorneringStiffnessIdentification,
    LinearRangeInputs,
)
from vehicle_estimator.lateral_velocity import LateralVelocityEstimator, LateralVelocityInputs
from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

V = VehicleModelParameters()
CF, CR = 190e3, 160e3  # the car's axle stiffnesses [N/rad]


def magic_formula(alpha: float, stiffness: float, peak: float, shape: float, curvature: float) -> float:
    """A Magic Formula axle: F = D sin(C atan(B α − E (B α − atan B α))), B C D the stiffness."""
    x = stiffness / (shape * peak) * alpha
    return peak * math.sin(shape * math.atan(x - curvature * (x - math.atan(x))))


def _drive(steer, seconds: float, vx: float = 15.0, offset: float = 0.0, sigma: float = 0.5, dt: float = 0.005,
           gains: CorneringStiffnessGains | None = None, ay_noise: float = 0.0, yaw_noise: float = 0.0,
           yaw_bias: float = 0.0, mu: float | None = None, stiffness_std: float = 0.05,
           friction: tuple[float, float] | str | None = None) -> CorneringStiffnessIdentification:
    """A bicycle model with relaxation-length tires — linear, or with ``mu`` Magic Formula tires
    of the block's shape and peak μ W — driven by ``steer(t)``. The block sees its axle forces
    (split evenly per wheel), yaw rate, speed and a_y, and a steering angle read with ``offset``;
    the a_y and yaw-rate sensors have white noise of the given σ and a yaw-rate bias; the
    stiffnesses' relative σ and the friction estimate (μ̂, σ_μ) are as the output would report
    them ("curvature": the block's own curvature μ and σ, as the estimator feeds them back)."""
    block = CorneringStiffnessIdentification(V, gains)
    g = block.gains
    rng = np.random.default_rng(5)
    m, izz, lf, lr = V.mass_kg, V.yaw_inertia_kg_m2, V.cog_to_front_axle_m, V.cog_to_rear_axle_m
    peak_f, peak_r = (mu or 1.0) * block.load_front, (mu or 1.0) * block.load_rear
    fixed = None if friction == "curvature" else friction
    context = LinearRangeInputs(friction=fixed, stiffness_relative_std=(stiffness_std, stiffness_std))
    vy = r = 0.0
    fyf = fyr = 0.0
    for k in range(int(seconds / dt)):
        delta = steer(k * dt)
        alpha_f = delta - (vy + lf * r) / vx
        alpha_r = -(vy - lr * r) / vx
        # Relaxation length: the forces follow F(α) with time constant σ / v_x.
        a = 1.0 - math.exp(-dt * vx / sigma) if sigma > 0 else 1.0
        if mu is None:
            target_f, target_r = CF * alpha_f, CR * alpha_r
        else:
            target_f = magic_formula(alpha_f, CF, peak_f, g.curvature_shape_factor, g.curvature_factor)
            target_r = magic_formula(alpha_r, CR, peak_r, g.curvature_shape_factor, g.curvature_factor)
        fyf += a * (target_f - fyf)
        fyr += a * (target_r - fyr)
        ay = (fyf + fyr) / m
        if friction == "curvature":
            estimate, relative_std = block.curvature_friction
            context = replace(context, friction=(estimate, relative_std * estimate))
        block.step((fyf / 2, fyf / 2, fyr / 2, fyr / 2), delta + offset, r + yaw_bias + yaw_noise * rng.normal(), vx,
                   0.0, ay + ay_noise * rng.normal(), dt, context)
        vy += dt * (ay - vx * r)
        r += dt * (lf * fyf - lr * fyr) / izz
    return block


def slalom(t: float) -> float:
    return 0.03 * math.sin(2.0 * math.pi * 0.5 * t) + 0.015 * math.sin(2.0 * math.pi * 1.3 * t)


def test_a_slalom_identifies_both_axles():
    block = _drive(slalom, 20.0)
    assert block.front == pytest.approx(CF, rel=0.02) and block.rear == pytest.approx(CR, rel=0.02)
    assert block.valid


def test_a_steering_offset_and_no_lag_model_are_absorbed():
    block = _drive(slalom, 20.0, offset=math.radians(0.3))
    assert block.front == pytest.approx(CF, rel=0.03) and block.rear == pytest.approx(CR, rel=0.03)


def test_sensor_noise_and_a_gyro_bias_do_not_bias_it():
    """The regressors are sensor signals: an accelerometer's and a gyro's noise (0.05 m/s², 0.003
    rad/s per sample, their derivative's noise is what attenuated a least-squares θ) and a
    0.005 rad/s gyro bias (a constant in y, the offset's)."""
    block = _drive(slalom, 30.0, ay_noise=0.05, yaw_noise=0.003, yaw_bias=0.005)
    assert block.front == pytest.approx(CF, rel=0.04) and block.rear == pytest.approx(CR, rel=0.04)
    assert block.valid


def test_a_turn_in_identifies_and_the_steady_circle_adds_nothing():
    # The transient into the circle excites the yaw dynamics; in the steady turn the axle forces
    # keep a fixed ratio (only the understeer gradient is seen), and the high-pass removes it.
    block = _drive(lambda t: 0.02 * min(1.0, t / 2.0), 20.0)
    assert block.front == pytest.approx(CF, rel=0.02) and block.rear == pytest.approx(CR, rel=0.02)
    assert block.excited_time < 6.0


def test_nothing_is_learnt_at_low_speed_or_under_hard_acceleration():
    load_front = V.mass_kg * GRAVITY_M_S2 * V.cog_to_rear_axle_m / V.wheelbase_m
    prior = CorneringStiffnessGains().initial_per_load_per_rad * load_front
    slow = _drive(slalom, 10.0, vx=3.0)
    assert slow.excited_time == 0.0 and not slow.valid and slow.front == pytest.approx(prior)
    block = CorneringStiffnessIdentification(V)
    for k in range(2000):
        block.step((1000.0, 1000.0, -800.0, -800.0), slalom(k * 0.005), 0.1, 15.0, 3.0, 1.0, 0.005)
    assert block.excited_time == 0.0 and block.front == pytest.approx(prior)


def _plant_run(rig: str, bound: float = 0.3, duration_s: float | None = None):
    from dataclasses import replace

    from vehicle_estimator import EstimatorParameters, IntegratedEstimator, SensorSample
    from vehicle_estimator.interface import INPUT_NAMES
    from vehicle_estimator.uncertainty import ValidityBounds
    from vehicle_plant.maneuvers import MANEUVERS
    from vehicle_plant.simulation import run_maneuver

    m = MANEUVERS[rig] if duration_s is None else replace(MANEUVERS[rig], duration_s=duration_s)
    r = run_maneuver(m)
    truth = (r["cornering_stiffness_front"][0], r["cornering_stiffness_rear"][0])  # the plant's truth
    params = replace(EstimatorParameters(), validity=ValidityBounds(cornering_stiffness_relative_error=bound))
    est = IntegratedEstimator(params)
    columns = [r[f"meas_{n}"] for n in INPUT_NAMES]
    for k in range(len(r["time"])):
        yield r["time"][k], truth, abs(r["ay"][k]), est.step(SensorSample.from_list([float(c[k]) for c in columns]),
                                                             0.005)


def test_the_mixed_drive_identifies_both_axles_within_15_percent():
    """The catalogue car's first minute of the mixed drive (two city curves, their entries and
    exits): the flag becomes true and stays true for most of the time after the first curve
    (≥ 30 % of the samples from 5 s after cornering starts), and wherever it is true both
    stiffnesses are within 15 % of the tires' K_y at the static load (and within the σ's 99 %)."""
    valid, late, start = 0, 0, None
    for t, truth, ay, o in _plant_run("M11", duration_s=60.0):
        if start is None and ay > 1.0:
            start = t
        if start is not None and t >= start + 5.0:
            late += 1
            valid += o.cornering_stiffness_valid
        if o.cornering_stiffness_valid:
            for estimate, std, true in zip(o.cornering_stiffness, o.cornering_stiffness_std, truth):
                assert abs(estimate / true - 1.0) <= 0.15, (t, estimate, true)
                assert abs(estimate - true) <= 2.576 * std, (t, estimate, std, true)
    assert late and valid >= 0.3 * late, (valid, late)


@pytest.mark.parametrize("rig", ["M2", "M3"])
def test_on_the_plant_valid_only_within_its_bound(rig):
    """The lane change (its tires in their linear range for about 2 s) ends within 15 % of the
    tires' K_y on both axles; the slalom (beyond the linear range almost throughout) is never
    valid. Wherever the flag is true, with a bound of 30 % or of 100 %, both stiffnesses are
    within it and the 99 % interval is within it."""
    for bound in (1.0, 0.3):
        for t, truth, _, o in _plant_run(rig, bound):
            if o.cornering_stiffness_valid:
                assert rig == "M2"
                for estimate, true in zip(o.cornering_stiffness, truth):
                    assert abs(estimate / true - 1.0) <= bound, (t, estimate, true)
                for estimate, std in zip(o.cornering_stiffness, o.cornering_stiffness_std):
                    assert 2.576 * std <= bound * estimate
        if rig == "M2":
            for estimate, true in zip(o.cornering_stiffness, truth):
                assert abs(estimate / true - 1.0) <= 0.15, (estimate, true)


def test_the_sigma_covers_the_catalogue_identification():
    """The lane change's identified stiffnesses lie within 2σ of the truth once in use."""
    for t, truth, _, o in _plant_run("M2"):
        if t > 7.0:
            for estimate, std, true in zip(o.cornering_stiffness, o.cornering_stiffness_std, truth):
                assert abs(estimate - true) <= 2.0 * std, (t, estimate, std, true)


@pytest.mark.parametrize("axle_path", [False, True])
def test_the_rear_axle_path_anchors_v_y_in_a_long_turn(axle_path):
    """A steady 20 s turn whose lateral accelerometer reads 0.2 m/s² high: the kinematic path
    integrates the bias into v_y without bound; the rear-axle tire path (α_r = F_yr / C_r) holds it."""
    from dataclasses import replace

    from vehicle_estimator.lateral_velocity import LateralVelocityGains

    gains = replace(LateralVelocityGains(), axle_path=axle_path)
    block = LateralVelocityEstimator(V, gains=gains)
    vx, r, alpha_r = 15.0, 0.3, 0.02
    vy_true = V.cog_to_rear_axle_m * r - vx * alpha_r
    fzr = V.mass_kg * GRAVITY_M_S2 * V.cog_to_front_axle_m / V.wheelbase_m
    fyr = CR * alpha_r
    fy, fz = (2000.0, 2000.0, fyr / 2, fyr / 2), (4500.0, 4500.0, fzr / 2, fzr / 2)
    for _ in range(4000):
        vy = block.step(LateralVelocityInputs(vx * r + 0.2, r, vx, fy=list(fy), fz=list(fz), omega=[vx / 0.35] * 4,
                                              delta=0.05, bank=0.0, grade=0.0, rear_stiffness=CR,
                                              rear_stiffness_relative_std=0.05), 0.005)
    if axle_path:
        assert vy == pytest.approx(vy_true, abs=0.25)  # the bias times the fusion's ~1 s time constant
    else:
        assert abs(vy - vy_true) > 1.0


def test_the_tire_path_gets_the_prior_until_the_regression_has_been_excited():
    """A few samples of the first swing can throw the RLS to a bound: until it has seen
    ``min_excited_for_use_s`` of excitation, ``rear_for_use`` is the prior with its spread."""
    block = _drive(slalom, 0.3)  # the swing has started, not 0.5 s of excitation yet
    prior = block.load_rear * block.gains.initial_per_load_per_rad
    assert 0.0 < block.excited_time < block.gains.min_excited_for_use_s
    assert block.rear_for_use == (pytest.approx(prior), block.gains.initial_relative_std)
    block = _drive(slalom, 20.0)
    assert block.rear_for_use == (block.rear, block.rear_relative_std)
    assert block.rear_for_use[0] == pytest.approx(CR, rel=0.15)


def test_the_rear_axle_path_stays_out_of_combined_slip():
    """The driving force uses the tire's grip too: past ``axle_max_utilisation`` of the combined
    force |F_r| / F_zr the linear tire is not used, however small F_yr is; below it, it is."""
    from dataclasses import replace

    from vehicle_estimator.lateral_velocity import LateralVelocityGains

    # Without the thesis's straight-driving correction, so that only the axle path holds v_y.
    gains = replace(LateralVelocityGains(), blend_straight=0.0, blend_maneuver=0.0)
    fzr = V.mass_kg * GRAVITY_M_S2 * V.cog_to_front_axle_m / V.wheelbase_m
    moved = {}
    for fx_rear in (0.0, 0.9 * fzr):
        block = LateralVelocityEstimator(V, gains=gains)
        vy = 0.0
        for _ in range(400):  # straight: the path says v_y = 0, the accelerometer pushes v_y away
            vy = block.step(LateralVelocityInputs(0.3, 0.0, 15.0, fy=[0.0] * 4, fz=[fzr / 2] * 4,
                                                  omega=[15.0 / 0.35] * 4, delta=0.0, bank=0.0, grade=0.0,
                                                  rear_stiffness=CR, rear_stiffness_relative_std=0.05,
                                                  fx_rear=fx_rear), 0.005)
        moved[fx_rear] = vy
    assert abs(moved[0.0]) < 0.1 and moved[0.9 * fzr] > 0.5  # 0.3 m/s² for 2 s: 0.6 m/s without the path


def _gentle_then(amplitude: float):
    """Gentle curves for 20 s (the stiffness is identified), then a slalom of ``amplitude``."""
    def steer(t: float) -> float:
        a = 0.012 if t < 20.0 else amplitude
        return a * math.sin(2.0 * math.pi * 0.4 * t) + 0.3 * a * math.sin(2.0 * math.pi * 1.1 * t)
    return steer


@pytest.mark.parametrize("mu, amplitude", [(0.4, 0.04), (0.5, 0.05), (0.8, 0.07)])
def test_the_tires_bending_give_the_friction_before_their_peak(mu, amplitude):
    """After the gentle curves, a slalom that bends the tires to 70–90 % of their limit: the
    friction from the curvature within 6 % and 2.576 σ of the road's. (The linear range's
    stiffness is its samples' secant, 2–4 % below the small-slip one here: the curvature beyond
    it reads a little less bending, μ a little high.)"""
    block = _drive(_gentle_then(amplitude), 40.0, mu=mu, friction="curvature")
    estimate, relative_std = block.curvature_friction
    assert estimate == pytest.approx(mu, rel=0.06)
    assert abs(estimate / mu - 1.0) <= 2.576 * relative_std


def test_gentle_curves_say_nothing_of_the_friction():
    """Tires at a third of their limit: the curvature fit keeps about its prior's σ."""
    block = _drive(_gentle_then(0.012), 40.0, mu=1.0, friction="curvature")
    assert block.curvature_friction[1] > 0.2
