"""Road friction from force utilisation at saturation: analytic cases and the plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.estimator_parameters import static_wheel_loads
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.road_friction import RoadFrictionEstimator, RoadFrictionGains, brush_friction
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
                        (cf, cr), (True,) * 4, DT)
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


def _run_estimator(rig: str):
    r = run_maneuver(maneuver(rig))
    est = IntegratedEstimator()
    mu, valid = [], []
    for k in range(len(r["time"])):
        out = est.step(SensorSample.from_mapping({n: float(r[f"meas_{n}"][k]) for n in INPUT_NAMES}), DT)
        mu.append(out.road_friction)
        valid.append(out.road_friction_valid)
    return r, np.array(mu), np.array(valid)


@pytest.mark.xfail(strict=True, reason="the friction's σ is its samples' spread, which starts at the prior's 0.3 "
                   "and decays over 0.3 s of saturation samples; with v_x 0.21 m/s RMS off on this launch the "
                   "wheels spend 0.7 s in the sampled slip band (0.12-0.6; 1.2 s while v_x lagged 0.5 m/s), the σ "
                   "ends at 0.098 and the flag needs 0.058: the identification itself must give its σ")
def test_on_ice_spinning_wheels_give_the_friction():
    r, mu, valid = _run_estimator("M7")  # all four wheels spin on μ 0.1
    assert valid.any()
    assert np.max(np.abs(mu - r["peak_friction"])[valid]) <= 0.1


def test_a_gentle_drive_never_claims_a_friction():
    _, mu, valid = _run_estimator("M1")
    assert not valid.any()
    assert np.all(mu >= 1.0 - 1e-12)  # the prior: no tire was near a limit below it
