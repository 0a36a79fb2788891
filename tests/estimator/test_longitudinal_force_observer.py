"""The longitudinal tire forces (``longitudinal_force_observer``, thesis 3.2.1) and the specific force
the tires give."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_estimator.longitudinal_force_observer import (
    LongitudinalForceGains,
    LongitudinalForceObserver,
    specific_force_from_tires,
)
from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2 as G
from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

VEHICLE = VehicleModelParameters()


DT = 0.005


def wheel_plant(force: float, torque: float, omega0: float, seconds: float, gains=None):
    """A wheel with a constant tire force; the observer sees its exact speed."""
    v = VEHICLE
    obs = LongitudinalForceObserver(v, gains)
    omega = omega0
    fz = [4600.0] * 4
    estimates = []
    for _ in range(int(seconds / DT)):
        radius = v.effective_radius_m
        m_rr = v.rolling_resistance_coefficient * radius * fz[0] * math.tanh(omega * radius / 0.1)
        omega += DT * (torque - v.effective_radius_m * force - m_rr) / v.wheel_inertia_kg_m2
        estimates.append(obs.step([omega] * 4, [torque] * 4, fz, DT)[0])
    return np.array(estimates)


@pytest.mark.parametrize("method, settle_s", [("observer", 0.2), ("inverse", 0.6)])
def test_longitudinal_force_converges(method, settle_s):
    """A wheel decelerating at 357 rad/s² under a constant 3 kN: the thesis's observer from a far
    initial value F_x0 within 0.2 s; the inverse model within five time constants of its ω̇ filter."""
    force = 3000.0
    est = wheel_plant(force, torque=500.0, omega0=30.0, seconds=1.0,
                      gains=LongitudinalForceGains(method=method))
    t = np.arange(1, len(est) + 1) * DT
    assert np.all(np.abs(est[t >= settle_s] - force) < 0.02 * force)
    assert abs(est[-1] - force) < 1.0


def test_inverse_wheel_model_follows_a_torque_ramp_without_the_observers_lag():
    """Why the inverse model is the default: a wheel held at constant speed while the tire force
    ramps 0 → 3 kN in 0.3 s (the torque ramps with it). The inverse model is exact at once; the
    observer trails by its pole (tens of newtons per kN/s)."""
    v = VEHICLE
    radius, fz, omega = v.effective_radius_m, [4600.0] * 4, 30.0
    m_rr = v.rolling_resistance_coefficient * radius * fz[0] * math.tanh(omega * radius / 0.1)
    errors = {}
    for method in ("inverse", "observer"):
        obs = LongitudinalForceObserver(v, LongitudinalForceGains(method=method))
        worst = 0.0
        for k in range(int(0.6 / DT)):
            force = min(k * DT / 0.3, 1.0) * 3000.0
            est = obs.step([omega] * 4, [radius * force + m_rr] * 4, fz, DT)[0]
            worst = max(worst, abs(est - force)) if k > 0 else worst
        errors[method] = worst
    assert errors["inverse"] < 1.0
    assert errors["observer"] > 100.0


def test_longitudinal_force_gains_check_lyapunov_conditions():
    with pytest.raises(ValueError, match="3-19"):
        LongitudinalForceGains(kp_ratio=1.0)
    kp1, ki1, kd1 = LongitudinalForceGains().primed(1.6)
    assert 0.0 < kp1 < 100.0 and ki1 == 1.0 and kd1 == pytest.approx(0.001 + 1.6)  # Table 5.1, Eq. 3-19


def test_specific_force_from_tires_analytic_cases():
    """Driving straight, the tire forces over the mass less the air drag; steered, the front
    lateral forces' component along the car; climbing a grade at constant speed, the tires carry
    m g sin θ, which is what an accelerometer reads (its specific force), so no gravity term."""
    v = VehicleModelParameters()
    m = 2000.0
    assert specific_force_from_tires(v, [500.0] * 4, [0.0] * 4, 0.0, 0.0, m) == pytest.approx(1.0)
    drag = 0.5 * v.air_density_kg_m3 * v.drag_area_m2 * 20.0**2
    assert specific_force_from_tires(v, [drag / 4.0] * 4, [0.0] * 4, 0.0, 20.0, m) == pytest.approx(0.0, abs=1e-12)
    delta = 0.1
    steered = specific_force_from_tires(v, [0.0] * 4, [1000.0, 1000.0, 800.0, 800.0], delta, 0.0, m)
    assert steered == pytest.approx(-2000.0 * math.sin(delta) / m)
    grade = math.radians(5.0)
    climbing = specific_force_from_tires(v, [m * G * math.sin(grade) / 4.0] * 4, [0.0] * 4, 0.0, 0.0, m)
    assert climbing == pytest.approx(G * math.sin(grade))


def test_without_torques_the_total_is_the_measured_acceleration_split_by_the_layout():
    from vehicle_estimator.longitudinal_force_observer import LongitudinalForceFromAcceleration
    from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

    vehicle = VehicleModelParameters(drive_front_share=0.0, brake_front_share=0.7, drag_area_m2=0.0)
    block = LongitudinalForceFromAcceleration(vehicle)
    fz = (4000.0, 4000.0, 4000.0, 4000.0)
    wheels = (20.0, 20.0, 20.0, 20.0)  # no slip seen
    drive = block.step(2.0, (0.0,) * 4, 0.0, 20.0, 1500.0, fz, wheels, 0.005)
    assert sum(drive) == pytest.approx(3000.0) and drive[0] == drive[1] == pytest.approx(0.0, abs=0.01)
    brake = block.step(-5.0, (0.0,) * 4, 0.0, 20.0, 1500.0, fz, wheels, 0.005)
    assert brake[0] + brake[1] == pytest.approx(0.7 * -7500.0)


def test_without_torques_a_visible_slip_splits_the_force():
    from vehicle_estimator.longitudinal_force_observer import LongitudinalForceFromAcceleration
    from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

    block = LongitudinalForceFromAcceleration(VehicleModelParameters(brake_front_share=0.5, drag_area_m2=0.0))
    fz = (4000.0,) * 4
    for _ in range(200):  # braking at 6 m/s² on the front wheels only: they slip 4 %, the rear none
        forces = block.step(-6.0, (0.0,) * 4, 0.0, 20.0, 1500.0, fz, (19.2, 19.2, 20.0, 20.0), 0.005)
    assert (forces[0] + forces[1]) / sum(forces) > 0.95
    assert max(block.share_std) > 0.0
