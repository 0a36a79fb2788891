"""Unit tests per estimator block, on analytic or synthetic cases whose answer is known."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator.filters import RecursiveLeastSquares2
from vehicle_estimator.gyro_calibration import GyroCalibrationGains, StandstillGyroCalibration
from vehicle_estimator.lateral_velocity import (
    InverseLuGreWheel,
    LateralVelocityEstimator,
    LateralVelocityGains,
    LateralVelocityInputs,
    LuGreParameters,
)
from vehicle_estimator.longitudinal_force_observer import (
    LongitudinalForceGains,
    LongitudinalForceObserver,
    specific_force_from_tires,
)
from vehicle_estimator.longitudinal_velocity_kf import LongitudinalVelocityGains, SlipDetector
from vehicle_estimator.mass_identification import MassIdentification
from vehicle_estimator.road_angle_observer import RoadAngleInputs, RoadAngleObserver
from vehicle_estimator.roll_pitch_observer import (
    ROLL_GAINS,
    BodyAngleGains,
    BodyAngleInputs,
    BodyAngleObserver,
    RollPitchObserver,
)
from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2 as G
from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters
from vehicle_estimator.vertical_force import VerticalForceEstimator

VEHICLE = VehicleModelParameters()
DT = 0.005


def test_roll_observer_rejects_gyro_bias_for_120_s():
    """Constant a_y, a 0.005 rad/s roll-rate bias: the error stays below 0.5° for 120 s."""
    obs = RollPitchObserver(VEHICLE)
    m, ay = VEHICLE.mass_kg, 3.0
    v = VEHICLE
    k_eff = v.roll_stiffness_n_m_per_rad - m * G * v.roll_arm_m
    true_roll = m * v.roll_arm_m * ay / k_eff  # the body's steady roll under this a_y
    rng = np.random.default_rng(1)
    worst = 0.0
    for k in range(int(120.0 / DT)):
        roll, _ = obs.step(BodyAngleInputs(0.005 + rng.normal(0, 0.002), rng.normal(0, 0.002), 0.0, 0.0,
                                           ay + rng.normal(0, 0.05), m), DT)
        if k * DT > 2.0:  # after the start-up transient of the filters
            worst = max(worst, abs(roll - true_roll))
    assert worst < math.radians(0.5)
    assert obs.roll.bias == pytest.approx(0.005, abs=0.001)  # the bias state found the gyro bias


def test_gyro_calibration_at_standstill():
    """Standing: the three gyros' biases are found (σ 0.002 rad/s noise, 1 s: σ of the mean 1.4e-4);
    moving: nothing is learnt; the bound holds."""
    rng = np.random.default_rng(7)
    bias = (0.003, -0.002, 0.004)
    cal = StandstillGyroCalibration()
    for _ in range(int(1.0 / DT)):
        cal.step(tuple(b + 0.002 * rng.standard_normal() for b in bias), True, DT)
    assert cal.bias == pytest.approx(bias, abs=6e-4)
    found = list(cal.bias)
    for _ in range(200):  # driving: a yaw rate of 0.3 rad/s is not a bias
        cal.step((0.0, 0.0, 0.3), False, DT)
    assert cal.bias == found
    bounded = StandstillGyroCalibration(GyroCalibrationGains(limit_rad_s=0.001))
    for _ in range(50):
        bounded.step((0.01, -0.01, 0.0), True, DT)
    assert bounded.bias[:2] == [0.001, -0.001]


@pytest.mark.parametrize("separate, worst_deg", [(True, 1.6), (False, None)])
def test_pitch_observer_leaves_a_road_ramp_to_the_road(separate, worst_deg):
    """Driving onto a 9° ramp in 2 s at constant speed: the pitch gyro sees the road's 0.079 rad/s,
    the specific force along the road grows by g sin(grade) (the body squats a little: the model
    rate, about 0.3°). With the road-rate separation (deviation 5) the estimate stays within that
    plus its dead band's error (0.02 rad/s / K1 ≈ 1.1°); the thesis's observer integrates the ramp
    into 3.7° of body pitch."""
    gains = BodyAngleGains(separate_road_rate=separate)
    obs = RollPitchObserver(VEHICLE, pitch_gains=gains)
    ramp_rate = math.radians(9.0) / 2.0
    worst = 0.0
    for k in range(int(4.0 / DT)):
        t = k * DT
        grade = ramp_rate * min(t, 2.0)
        q = -ramp_rate if t < 2.0 else 0.0  # nose up: negative pitch rate
        _, pitch = obs.step(BodyAngleInputs(0.0, q, 0.0, G * math.sin(grade), 0.0, VEHICLE.mass_kg), DT)
        worst = max(worst, abs(math.degrees(pitch)))
    if worst_deg is not None:
        assert worst < worst_deg
    else:
        assert worst > 3.0


def test_pitch_follows_acceleration_with_spec_sign():
    obs = RollPitchObserver(VEHICLE)
    for _ in range(int(5.0 / DT)):
        _, pitch = obs.step(BodyAngleInputs(0.0, 0.0, 0.0, 3.0, 0.0, VEHICLE.mass_kg), DT)
    assert pitch < 0.0  # accelerating pitches the nose up: negative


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


def test_vertical_forces_sum_and_transfer():
    est = VerticalForceEstimator(VEHICLE)
    m = 2000.0
    level = est.step(0.0, 0.0, G, 0.0, 0.0, m)
    assert sum(level) == pytest.approx(m * G)
    lf, lr = VEHICLE.cog_to_front_axle_m, VEHICLE.cog_to_rear_axle_m
    assert level[0] + level[1] == pytest.approx(m * G * lr / (lf + lr))
    accel = list(est.step(3.0, 0.0, G, 0.0, 0.0, m))
    assert sum(accel) == pytest.approx(m * G)
    assert accel[2] + accel[3] > level[2] + level[3]  # accelerating loads the rear axle
    left_turn = list(est.step(0.0, 5.0, G, 0.0, 0.0, m))
    assert left_turn[1] > left_turn[0] and left_turn[3] > left_turn[2]  # a_y > 0 loads the right wheels
    # The body rolled 0.03 rad right side down on a level road: the IMU reads gravity tilted.
    phi = 0.03
    rolled = list(est.step(0.0, G * math.sin(phi), G * math.cos(phi), phi, 0.0, m))
    assert sum(rolled) == pytest.approx(m * G)
    assert rolled[1] > rolled[0] and rolled[3] > rolled[2]  # the COG moved right: right wheels carry more


def lugre_forces(v_r: np.ndarray, rolling_speed: float, tire: LuGreParameters, v_s: float = 3.0):
    """Simulate the LuGre tire of Eqs. 3-63…3-65 (ISO sign: the force opposes v_r)."""
    z, out = 0.0, []
    for vr in v_r:
        g = tire.mu_coulomb + (tire.mu_static - tire.mu_coulomb) * math.exp(-math.sqrt(abs(vr / v_s)))
        z_dot = -vr - tire.sigma0_per_m * abs(vr) * z / g - tire.k_per_m * abs(rolling_speed) * z
        z += DT * z_dot
        out.append(tire.sigma0_per_m * z + tire.sigma1_s_per_m * z_dot)
    return np.array(out)


def test_inverse_lugre_recovers_slip_velocity():
    tire = LuGreParameters()
    gains = LateralVelocityGains(forgetting=0.95)
    wheel = InverseLuGreWheel(tire, gains)
    t = np.arange(0.0, 12.0, DT)
    v_r = np.where((t // 2) % 2 == 0, -0.3, 0.2)  # steps every 2 s: each excites the regression
    mu = lugre_forces(v_r, 12.0, tire)
    fz = 4000.0
    estimate = np.array([wheel.step(m * fz, fz, 12.0, DT) for m in mu])
    settled = (t % 2.0) > 1.0
    assert np.all(np.abs(estimate[settled & (t > 4)] - v_r[settled & (t > 4)]) < 0.05 * 0.3)


def test_mass_rls_recovers_known_mass_and_accelerometer_bias_and_converges():
    """Drive pulses (4 kN ± 2.5 kN) between coasting phases, accelerometer with a 0.1 m/s² bias:
    the coasting samples pin the intercept (the bias), the pulses the mass."""
    true_mass, bias = 2260.0, 0.1
    mass_id = MassIdentification(VEHICLE)
    rng = np.random.default_rng(2)
    v = VEHICLE
    vx = 5.0
    for k in range(int(12.0 / DT)):
        t = k * DT
        driving = (t % 3.0) < 2.0
        total = 4000.0 + 2500.0 * math.sin(2 * math.pi * 0.4 * t) if driving else 0.0
        fx = [0.3 * total, 0.3 * total, 0.2 * total, 0.2 * total]
        drag = 0.5 * v.air_density_kg_m3 * v.drag_area_m2 * vx * vx
        f_x = (total - drag) / true_mass + bias + rng.normal(0, 0.05)
        mass_id.step(f_x, 0.0, 0.0, 0.0, vx, fx, DT)
        vx += DT * (total - drag) / true_mass
    assert mass_id.mass == pytest.approx(true_mass, rel=0.01)
    assert mass_id.accel_bias == pytest.approx(bias, abs=0.02)
    assert mass_id.converged


def test_mass_rls_skips_force_transients():
    """A throttle release: the accelerometer drops at once, the force estimate (which
    differentiates the wheel speed through a filter) follows over 50 ms. Those samples say
    "a big force and no acceleration" and must not be learnt."""
    mass_id = MassIdentification(VEHICLE)
    for k in range(600):  # 6 ± 1 kN at 2000 kg
        force = 6000.0 + 1000.0 * math.sin(2 * math.pi * 0.5 * k * DT)
        mass_id.step(force / 2000.0, 0.0, 0.0, 0.0, 10.0, [force / 2, force / 2, 0.0, 0.0], DT)
    settled = mass_id.mass
    force = 6000.0 + 1000.0 * math.sin(2 * math.pi * 0.5 * 600 * DT)
    for k in range(10):
        lagging = force * (1.0 - k / 10.0)
        mass_id.step(0.0, 0.0, 0.0, 0.0, 10.0, [lagging / 2, lagging / 2, 0.0, 0.0], DT)
    assert mass_id.mass == pytest.approx(settled, rel=2e-3)


def test_recursive_least_squares_two_parameters():
    rls = RecursiveLeastSquares2((0.0, 0.0), 1e6, 1.0)
    rng = np.random.default_rng(3)
    for _ in range(500):
        phi = rng.normal(size=2)
        rls.step(2.0 * phi[0] - 0.5 * phi[1], phi[0], phi[1])
    assert rls.theta == pytest.approx([2.0, -0.5], abs=1e-6)


class TestSlipRules:
    gains = LongitudinalVelocityGains()

    def run(self, omegas, accel, vx):
        det = SlipDetector(self.gains, VEHICLE.effective_radius_m)
        out = []
        for k, omega in enumerate(omegas):
            v_cog = [w * VEHICLE.effective_radius_m for w in omega]
            out.append((list(det.step(list(omega), v_cog, vx[k], accel[k], DT, [True] * 4)), list(det.reasons)))
        return out

    def test_rule1_fast_axle_out_when_accelerating(self):
        n = 100
        base = np.linspace(20.0, 21.0, n)
        omegas = [(b + 0.5, b + 0.5, b, b) for b in base]
        vx = base * VEHICLE.effective_radius_m
        out = self.run(omegas, [1.0] * n, vx)
        valid, reasons = out[-1]
        assert valid == [False, False, True, True] and reasons[0] & 1

    def test_rule1_needs_the_torques_to_drive_the_car(self):
        """A steady cruise with the front wheels 1 % larger in speed (their radii): a grade estimate
        4° too low makes v̇_x read +0.7 m/s² "accelerating", but the torques drive nothing beyond the
        resistances — rule 1 must not reject an axle on the grade estimate's word (on
        M11's hill the drifted grade kept every wheel out for 80 s). With the torques driving,
        the faster axle is out as before."""
        radius = VEHICLE.effective_radius_m
        omega = [60.6, 60.6, 60.0, 60.0]
        for drive_accel, front_out in ((0.0, False), (1.0, True)):
            det = SlipDetector(self.gains, radius)
            for _ in range(100):
                det.step(omega, [w * radius for w in omega], 60.3 * radius, 0.7, DT, [True] * 4,
                         drive_accel=drive_accel)
            assert bool(det.reasons[0] & 1) is front_out and bool(det.reasons[1] & 1) is front_out
            assert det.valid[2:] == [True, True]

    def test_rule2_jump_fires_and_releases(self):
        n = 200
        omegas = [(20.0 + (3.0 if 50 <= k < 52 else 0.0), 20.0, 20.0, 20.0) for k in range(n)]
        out = self.run(omegas, [0.0] * n, [20.0 * VEHICLE.effective_radius_m] * n)
        assert out[50][1][0] & 2 and not out[50][0][0]
        assert out[-1][0] == [True] * 4  # released once the jump has left the window

    def test_rule3_far_from_vehicle_speed(self):
        n = 50
        omegas = [(20.0, 20.0, 20.0, 25.0)] * n
        out = self.run(omegas, [0.0] * n, [20.0 * VEHICLE.effective_radius_m] * n)
        valid, reasons = out[-1]
        assert valid == [True, True, True, False] and reasons[3] & 4

    def test_rule4_wheel_slowing_while_accelerating(self):
        n = 60
        omegas = [(20.0, 20.0, 20.0, 20.0 - 0.02 * k) for k in range(n)]
        out = self.run(omegas, [0.5] * n, [20.0 * VEHICLE.effective_radius_m] * n)
        valid, reasons = out[-1]
        assert not valid[3] and reasons[3] & 8

    def test_relative_rule2_catches_slow_spin_up(self):
        n = 80
        omegas = [(5.0 + 0.1 * k, 5.0, 5.0, 5.0) for k in range(n)]  # 20 rad/s²: 7 m/s² at the tire
        vx = [5.0 * VEHICLE.effective_radius_m] * n
        out = self.run(omegas, [0.2] * n, vx)  # the car itself barely accelerates
        assert not out[-1][0][0] and out[-1][0][1:] == [True, True, True]

    def test_gripping_test_ignores_sensor_noise_and_catches_a_creep(self):
        """Tooth-timing noise of σ 0.1 m/s on every wheel at a steady 15 m/s: the filter's fast
        relative rule rejects the wheels much of the time, the gripping test almost never. A wheel
        creeping away at 0.7 m/s² beyond the car (ice) is no longer gripping within 0.6 s."""
        rng = np.random.default_rng(4)
        radius = VEHICLE.effective_radius_m
        n = 600
        det = SlipDetector(self.gains, radius)
        gripping, valid = [], []
        for k in range(n):
            creep = 0.7 * max(0.0, k * DT - 1.5)  # m/s gained by wheel 0 after 1.5 s
            speeds = 15.0 + 0.1 * rng.standard_normal(4)
            speeds[0] += creep
            det.step(list(speeds / radius), list(speeds), 15.0, 0.0, DT, [True] * 4)
            gripping.append(list(det.gripping))
            valid.append(list(det.valid))
        steady = np.array(gripping[:300])
        assert steady.mean() > 0.98
        assert np.array(valid[:300]).mean() < 0.9  # the fast rule: the noise costs it samples
        assert not any(g[0] for g in gripping[int(2.1 / DT):])
        assert np.array(gripping)[int(2.1 / DT):, 1:].mean() > 0.98  # the others stay in


@pytest.mark.parametrize("name, kwargs, pattern", [
    ("vehicle", {"mass_kg": -5.0}, r"mass_kg=-5.0 outside allowed range \[100.0, 20000.0\]"),
    ("vehicle", {"cog_to_front_axle_m": 0.0}, "cog_to_front_axle_m"),
    ("vehicle", {"roll_stiffness_n_m_per_rad": 2000.0}, "roll_stiffness"),
])
def test_invalid_parameters_are_named(name, kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        replace(VEHICLE, **kwargs)


def test_excitation_switches_wait_for_a_settled_straight():
    """After a turn ends, the road observer's corrections and the lateral velocity's tire path come
    back only once the yaw rate has stayed low for their hold times (0.6 s each): a slalom's zero
    crossings are not straight driving."""
    from vehicle_estimator.road_angle_observer import RoadAngleObserver

    road = RoadAngleObserver()
    lateral = LateralVelocityEstimator(VEHICLE)
    fz = [4500.0] * 4
    quiet, blend = [], []
    for k in range(int(2.0 / DT)):
        yaw_rate = 0.3 if k * DT < 0.5 else 0.0  # a turn, then straight from 0.5 s
        road.step(RoadAngleInputs((0.0, 0.0, yaw_rate), 0.0, 0.0, roll=0.0, pitch=0.0, body_rates=(0.0, 0.0), vx=15.0,
                                  vy=0.0, anchored_s=1.0), DT)
        lateral.step(LateralVelocityInputs(0.0, yaw_rate, 15.0, fy=[0.0] * 4, fz=fz,
                                           omega=[15.0 / VEHICLE.effective_radius_m] * 4, delta=0.0, bank=0.0,
                                           grade=0.0, bank_observed=road.quiet), DT)
        quiet.append(road.quiet)
        blend.append(lateral.blend)
    t = np.arange(1, len(quiet) + 1) * DT
    settled = t > 0.5 + 0.6 + 0.25  # the hold plus the yaw-acceleration filters' tails
    assert not any(np.array(quiet)[(t > 0.5) & (t < 1.05)]) and all(np.array(quiet)[settled])
    assert all(np.array(blend)[(t > 0.5) & (t < 1.05)] == 0.0) and all(np.array(blend)[settled] == 1.0)


def test_grade_reference_follows_no_change_of_acceleration():
    """A flat road, v̂_x exact: a 4 m/s² launch released in 0.2 s, a cruise, a 6 m/s² brake. The
    accelerometer reads v̇_x (no bias, no pitch). v̇_x is a filtered derivative, so the measured
    side of the quasi-static grade must go through the same lag — else every change of the
    acceleration is a grade for a few filter time constants (2.6° held on M1)."""

    road = RoadAngleObserver()
    vx, worst = 0.0, 0.0
    for k in range(int(16.0 / DT)):
        t = k * DT
        accel = (4.0 if 1.0 <= t < 4.0 else 4.0 * (4.2 - t) / 0.2 if 4.0 <= t < 4.2 else
                 -6.0 if 9.0 <= t < 10.5 else 0.0)
        vx += accel * DT
        grade = road.step(RoadAngleInputs((0.0, 0.0, 0.0), accel, 0.0, roll=0.0, pitch=0.0, body_rates=(0.0, 0.0),
                                          vx=vx, vy=0.0, anchored_s=10.0, wheels_stopped=vx == 0.0), DT)[1]
        worst = max(worst, abs(grade))
    assert worst < math.radians(0.1)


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


@pytest.mark.parametrize("fit", [True, False])
def test_the_roll_substitute_learns_the_body_it_stands_in_for(fit):
    """A body that rolls 0.8 × the data sheet's model (a stiffer car) in a 0.5 Hz slalom: with the
    gyro sound for 20 s the substitute's scale is fitted to the observer's angle, so that through a
    1 s gyro outage the angle follows the body, not the model (0.2 × the roll amplitude off)."""
    gains = replace(ROLL_GAINS, substitute_fit_forgetting=0.999 if fit else 1.0)
    v = VEHICLE
    args = (v.roll_stiffness_n_m_per_rad, v.roll_damping_n_m_s_per_rad, v.roll_inertia_kg_m2, v.roll_arm_m, 1.0)
    observer, body = BodyAngleObserver(gains, *args), BodyAngleObserver(gains, *args)
    m = v.mass_kg
    previous = 0.0
    errors = []
    for k in range(int(21.0 / DT)):
        ay = 5.0 * math.sin(2.0 * math.pi * 0.5 * k * DT)
        body.reference_angle(ay, m, DT)
        true_angle = 0.8 * body.model_angle
        rate = (true_angle - previous) / DT
        previous = true_angle
        outage = k * DT >= 20.0
        angle = observer.step(0.0 if outage else rate, ay, m, DT, rate_substituted=outage)
        if outage:
            errors.append(abs(angle - true_angle))
    amplitude = 0.8 * m * v.roll_arm_m * 5.0 / (v.roll_stiffness_n_m_per_rad - m * G * v.roll_arm_m)
    if fit:
        assert observer.substitute_fit.theta[0] == pytest.approx(0.8, abs=0.05)
        assert max(errors) < 0.08 * amplitude
    else:
        assert max(errors) > 0.15 * amplitude
