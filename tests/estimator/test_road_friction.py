"""Road friction from force utilisation at saturation: analytic cases and the plant."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.estimator_parameters import static_wheel_loads
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.road_friction import RoadFrictionEstimator, RoadFrictionGains, TireEvidence, brush_friction
from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters
from vehicle_plant.maneuvers import maneuver
from vehicle_plant.simulation import run_maneuver

V = VehicleModelParameters()
STATIC = static_wheel_loads(V)
DT = 0.005


def brush_force(z: float, limit: float) -> float:
    """The brush model's force for linear force z and friction limit μ F_z (saturated beyond 3 μ F_z)."""
    if abs(z) >= 3.0 * limit:
        return math.copysign(limit, z)
    a = abs(z)
    return math.copysign(a - a * a / (3.0 * limit) + a**3 / (27.0 * limit * limit), z)


@pytest.mark.parametrize("z", [1000.0, 4000.0, 8000.0, 12000.0, 14500.0])
def test_the_brush_inversion_recovers_the_friction_limit(z):
    limit = 5000.0
    assert brush_friction(brush_force(z, limit), z) == pytest.approx(limit, rel=1e-9)


def test_a_linear_reading_gives_the_force_itself():
    assert brush_friction(3000.0, 3000.0) == 3000.0
    assert brush_friction(-3000.0, -2000.0) == 3000.0


def _straight(block: RoadFrictionEstimator, seconds: float, fx, kappa, vx: float = 10.0) -> list[tuple[float, bool]]:
    """Drive straight at ``vx`` with wheel forces ``fx`` and slips ``kappa`` (static loads)."""
    out = []
    cog = [vx * (1.0 + k) for k in kappa]
    for _ in range(int(seconds / DT)):
        mu = block.step((fx, (0.0,) * 4, STATIC), cog, vx, 0.0, 0.0, None, (True,) * 4, DT)
        out.append((mu, block.valid))
    return out


def test_a_wheel_spinning_far_beyond_its_peak_gives_the_sliding_friction_from_below():
    """κ = 2 (a driven wheel spinning on ice): its force is the road's sliding friction, taken as
    the middle of [u, u / (1 − spin_fall)] with that interval's uniform σ; a braked wheel locked
    (κ < 0 beyond the limit) still says nothing."""
    gains = RoadFrictionGains()
    block = RoadFrictionEstimator(V.wheelbase_m, STATIC, gains)
    rear = STATIC[3]
    fx = (0.0, 0.0, 0.08 * rear, 0.08 * rear)
    mu, _ = _straight(block, 1.0, fx, (0.0, 0.0, 2.0, 2.0))[-1]
    fall = gains.spin_fall
    assert block.source == "spinning"
    assert mu == pytest.approx(0.08 * (1.0 + 0.5 * fall / (1.0 - fall)), rel=0.02)
    assert block.brush_model_std == pytest.approx(mu * fall / (1.0 - fall) / math.sqrt(12.0), rel=0.05)
    locked = RoadFrictionEstimator(V.wheelbase_m, STATIC, gains)
    _straight(locked, 1.0, (-0.3 * STATIC[0], -0.3 * STATIC[1], 0.0, 0.0), (-1.0, -1.0, 0.0, 0.0))
    assert not locked.identified


def test_a_locked_wheels_brake_torque_does_not_raise_the_friction():
    """μ 0.35 identified from a wheel at its peak; then the front wheels lock under braking: their
    F_x estimate is the brake torque (here 0.6 F_z), which says nothing about the road, so μ̂ keeps
    what the road showed."""
    block = RoadFrictionEstimator(V.wheelbase_m, STATIC, RoadFrictionGains())
    rear = STATIC[3]
    _straight(block, 1.0, (0.0, 0.0, 0.35 * rear, 0.35 * rear), (0.0, 0.0, 0.2, 0.2))
    assert block.mu == pytest.approx(0.35, abs=0.01)
    _straight(block, 0.5, (-0.6 * STATIC[0], -0.6 * STATIC[1], 0.0, 0.0), (-1.0, -1.0, 0.0, 0.0))
    assert block.mu == pytest.approx(0.35, abs=0.01)


def test_an_identified_stiffness_sees_a_low_friction_axle_bend_before_its_peak():
    """A brush-model front axle on μ 0.3 at 85 % of its limit, the car's stiffnesses identified
    within 5 %: the axle needs 40 % more slip than its linear stiffness says — 0.006 rad, below
    the absolute threshold, beyond the share a 5 % stiffness error explains — so μ is sampled;
    with the stiffness unknown (the prior's spread) it is not."""
    c_front, c_rear = 150e3, 140e3
    load_front, load_rear = STATIC[0] + STATIC[1], STATIC[2] + STATIC[3]
    limit = 0.3 * load_front
    vx = 10.0
    results = []
    for spread in (0.05, math.inf):
        block = RoadFrictionEstimator(V.wheelbase_m, STATIC, RoadFrictionGains())
        for k in range(int(4.0 / DT)):
            t = k * DT
            use = 0.85 * math.sin(2.0 * math.pi * 0.5 * t)  # the front's share of its limit
            force_front = use * limit
            # the brush tire's slip for that force, and a rear axle in its linear range
            w = 1.0 / limit
            u = min(abs(force_front) * w, 0.999)
            alpha_front = math.copysign(3.0 * (1.0 - (1.0 - u) ** (1.0 / 3.0)) / (c_front * w), force_front)
            force_rear = force_front * load_rear / load_front * 0.6
            alpha_rear = force_rear / c_rear
            # y = α_f − α_r = δ − L ψ̇ / v_x: a steering angle that gives it at a yaw rate of 0
            delta = alpha_front - alpha_rear
            fy = (force_front / 2, force_front / 2, force_rear / 2, force_rear / 2)
            block.step(((0.0,) * 4, fy, STATIC), (vx,) * 4, vx, delta, 0.0, TireEvidence((c_front, c_rear), spread),
                       (True,) * 4, DT)
        results.append((block.identified, block.mu))
    (known, mu_known), (unknown, _) = results
    assert known and not unknown
    assert mu_known == pytest.approx(0.3, abs=0.03)


def test_a_spinning_wheel_gives_its_utilisation_then_validity_expires():
    gains = RoadFrictionGains()
    block = RoadFrictionEstimator(V.wheelbase_m, STATIC, gains)
    rear = STATIC[3]
    fx = (0.0, 0.0, 0.25 * rear, 0.25 * rear)
    history = _straight(block, 1.0, fx, (0.0, 0.0, 0.3, 0.3))
    assert history[-1][1] and history[-1][0] == pytest.approx(0.25, abs=0.01)
    history = _straight(block, gains.valid_hold_s + 0.5, (0.0, 0.0, 0.05 * rear, 0.05 * rear), (0.0,) * 4)
    assert not history[-1][1]
    assert history[-1][0] == pytest.approx(0.25, abs=0.01)  # the last identified μ is kept, not as valid


def test_a_locked_or_free_wheel_and_slip_against_the_force_are_no_evidence():
    block = RoadFrictionEstimator(V.wheelbase_m, STATIC)
    front = STATIC[0]
    _straight(block, 1.0, (-0.9 * front, -0.9 * front, 0.0, 0.0), (-1.0, -1.0, 0.0, 0.0))  # locked: brake torque
    _straight(block, 1.0, (-0.3 * front, -0.3 * front, 0.0, 0.0), (0.3, 0.3, 0.0, 0.0))  # slip against the force
    assert not block.identified and not block.valid
    assert block.mu == pytest.approx(1.0)  # the prior (the lower bound 0.9 is below it)


def _bicycle(steer, seconds: float, front_limit_share: float | None, vx: float = 15.0):
    """A single-track car with relaxation-length tires (front: a brush tire saturating at
    ``front_limit_share`` × its load, or linear with None; rear linear) driven by ``steer(t)``;
    the friction block sees its axle forces split evenly over the wheels."""
    block = RoadFrictionEstimator(V.wheelbase_m, STATIC)
    m, izz, lf, lr = V.mass_kg, V.yaw_inertia_kg_m2, V.cog_to_front_axle_m, V.cog_to_rear_axle_m
    load_f, load_r = STATIC[0] + STATIC[1], STATIC[2] + STATIC[3]
    cf, cr = 15.0 * load_f, 18.0 * load_r
    vy = r = fyf = fyr = 0.0
    history = []
    for k in range(int(seconds / DT)):
        delta = steer(k * DT)
        alpha_f = delta - (vy + lf * r) / vx
        alpha_r = -(vy - lr * r) / vx
        target_f = cf * alpha_f if front_limit_share is None else brush_force(cf * alpha_f, front_limit_share * load_f)
        a = 1.0 - math.exp(-DT * vx / 0.5)
        fyf += a * (target_f - fyf)
        fyr += a * (cr * alpha_r - fyr)
        mu = block.step(((0.0,) * 4, (fyf / 2, fyf / 2, fyr / 2, fyr / 2), STATIC), (vx,) * 4, vx, delta, r,
                        TireEvidence((cf, cr)), (True,) * 4, DT)
        history.append((mu, block.valid))
        ay = (fyf + fyr) / m
        vy += DT * (ay - vx * r)
        r += DT * (lf * fyf - lr * fyr) / izz
    return block, history


def _slalom(amplitude: float):
    return lambda t: amplitude * math.sin(2.0 * math.pi * 0.5 * t) if t > 1.0 else 0.0


def test_a_linear_car_in_a_slalom_never_claims_a_friction():
    _, history = _bicycle(_slalom(0.03), 12.0, None)
    assert not any(valid for _, valid in history)
    assert history[-1][0] == pytest.approx(1.0)  # utilisation ~0.5 stays below the prior


@pytest.mark.parametrize("mu", [0.4, 0.8])
def test_a_saturating_front_axle_in_a_slalom_gives_its_friction(mu):
    _, history = _bicycle(_slalom(0.12), 12.0, mu)
    valid = [m for m, v in history if v]
    assert valid, "a front axle driven beyond its peak must be seen"
    assert max(abs(m - mu) for m in valid) <= 0.1


def _curvature_drive(block: RoadFrictionEstimator, seconds: float, evidence: TireEvidence) -> list[tuple]:
    """Straight, unsaturated wheels; the cornering block's curvature evidence each step."""
    out = []
    for _ in range(int(seconds / DT)):
        mu = block.step(((0.0,) * 4, (0.0,) * 4, STATIC), (10.0,) * 4, 10.0, 0.0, 0.0, evidence, (True,) * 4, DT)
        out.append((mu, block.valid, block.from_curvature))
    return out


def test_the_curvature_is_the_estimate_while_it_beats_the_prior_and_an_axle_bends():
    """μ 0.5 ± 0.03 from the curvature, an axle at 60 % of it: the estimate and valid; with the
    axle back in its linear range it stays valid for ``valid_hold_s``, then falls back; a
    curvature σ above the prior's is never taken."""
    gains = RoadFrictionGains()
    block = RoadFrictionEstimator(V.wheelbase_m, STATIC, gains, prior_std=0.3)
    bending = TireEvidence(curvature_mu=0.5, curvature_relative_std=0.06, curvature_utilisation=0.3)
    mu, valid, taken = _curvature_drive(block, 1.0, bending)[-1]
    assert taken and valid and mu == pytest.approx(0.5)
    linear = replace(bending, curvature_utilisation=0.1)  # 20 % of the curvature's μ
    history = _curvature_drive(block, gains.valid_hold_s + 0.5, linear)
    held = int(gains.valid_hold_s / DT) - 1
    assert all(v and t for _, v, t in history[:held])
    assert not history[-1][1] and not history[-1][2]
    fresh = RoadFrictionEstimator(V.wheelbase_m, STATIC, gains, prior_std=0.3)
    vague = replace(bending, curvature_relative_std=0.7)  # 0.35 against the prior's 0.3
    assert not any(t for _, _, t in _curvature_drive(fresh, 1.0, vague))
    assert fresh.mu == pytest.approx(gains.prior)


def test_a_tire_at_its_peak_overrules_a_vaguer_curvature():
    """A wheel at its peak gives μ 0.35 with no model width; the curvature's 0.5 ± 0.1 is not taken."""
    block = RoadFrictionEstimator(V.wheelbase_m, STATIC, RoadFrictionGains(), prior_std=0.3)
    rear = STATIC[3]
    evidence = TireEvidence(curvature_mu=0.5, curvature_relative_std=0.2, curvature_utilisation=0.3)
    cog = [10.0, 10.0, 10.0 * 1.2, 10.0 * 1.2]
    for _ in range(int(1.0 / DT)):
        block.step(((0.0, 0.0, 0.35 * rear, 0.35 * rear), (0.0,) * 4, STATIC), cog, 10.0, 0.0, 0.0, evidence,
                   (True,) * 4, DT)
    assert not block.from_curvature and block.valid
    assert block.mu == pytest.approx(0.35, abs=0.01)


def _run_estimator(rig: str):
    r = run_maneuver(maneuver(rig))
    est = IntegratedEstimator()
    mu, valid = [], []
    for k in range(len(r["time"])):
        out = est.step(SensorSample.from_mapping({n: float(r[f"meas_{n}"][k]) for n in INPUT_NAMES}), DT)
        mu.append(out.road_friction)
        valid.append(out.road_friction_valid)
    return r, np.array(mu), np.array(valid)


def test_on_ice_spinning_wheels_give_the_friction():
    """All four wheels spin on μ 0.1: a spinning wheel's force is the road's sliding friction, a
    sample of the peak from below; within 0.1 wherever valid, and within 0.05 once the wheels
    have spun for 2 s."""
    r, mu, valid = _run_estimator("M7")
    assert valid.any()
    assert np.max(np.abs(mu - r["peak_friction"])[valid]) <= 0.1
    spin = np.flatnonzero(np.asarray(r["long_slip_rl"]) > 0.6)
    assert spin.size and abs(mu[spin[0] + 400] - r["peak_friction"][spin[0] + 400]) <= 0.05


def test_a_gentle_drive_never_claims_a_friction():
    _, mu, valid = _run_estimator("M1")
    assert not valid.any()
    assert np.all(mu >= 1.0 - 1e-12)  # the prior: no tire was near a limit below it


def test_a_slippery_slalom_gives_the_friction_from_the_tires_curvature():
    """M4: a slalom on μ 0.38 whose tires bend to about 60 % of their limit and never reach it.
    The friction from the curvature becomes the estimate, within 2.576 σ of the truth wherever it
    is, and within 0.05 from 2 s after it first is."""
    r = run_maneuver(maneuver("M4"))
    est = IntegratedEstimator()
    mu, std, taken = [], [], []
    for k in range(len(r["time"])):
        out = est.step(SensorSample.from_mapping({n: float(r[f"meas_{n}"][k]) for n in INPUT_NAMES}), DT)
        mu.append(out.road_friction)
        std.append(out.road_friction_std)
        taken.append(est.road_friction.from_curvature)
    mu, std, taken = np.array(mu), np.array(std), np.array(taken)
    truth = r["peak_friction"]
    assert taken.any()
    error = np.abs(mu - truth)
    assert np.all(error[taken] <= 2.576 * std[taken])
    first = np.flatnonzero(taken)[0]
    later = taken & (np.arange(len(mu)) >= first + int(2.0 / DT))
    assert later.any() and np.max(error[later]) <= 0.05
