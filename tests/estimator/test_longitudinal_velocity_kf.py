"""The slip detector's noise-aware thresholds: sound noisy wheels at speed are used, a spin-up is not."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator.longitudinal_velocity_kf import (
    LongitudinalVelocityGains,
    LongitudinalVelocityKF,
    SlipDetector,
    VelocityFilterNoise,
)
from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

RADIUS = 0.3
DT = 0.005


def _cruise(gains: LongitudinalVelocityGains, seconds: float = 4.0, spin_accel: float = 0.0,
            speed: float = 22.0, noise_rad_s: float = 0.5):
    """Wheels at ``speed`` with white timing noise; from 2 s the rear-right wheel spins up at
    ``spin_accel`` [m/s²] beyond the car. Returns the share of steps each wheel was used after 1 s,
    and when the spinning wheel was first left out (None if never)."""
    rng = np.random.default_rng(7)
    detector = SlipDetector(gains, RADIUS)
    used = np.zeros(4)
    steps, first_out, extra = 0, None, 0.0
    for k in range(int(seconds / DT)):
        t = k * DT
        if t >= 2.0:
            extra += spin_accel * DT
        v = np.full(4, speed)
        v[3] += extra
        omega = list(v / RADIUS + rng.normal(0.0, noise_rad_s, 4))
        v_cog = [w * RADIUS for w in omega]
        valid = detector.step(omega, v_cog, speed, 0.0, DT, [True] * 4)
        if t >= 1.0:
            steps += 1
            used += valid
        if t >= 2.0 and spin_accel and not valid[3] and first_out is None:
            first_out = t - 2.0
    return used / steps, first_out


def test_noisy_sound_wheels_at_speed_are_used():
    share, _ = _cruise(LongitudinalVelocityGains())
    assert share.min() > 0.9
    fixed, _ = _cruise(LongitudinalVelocityGains(rule2_noise_sigmas=0.0))
    assert fixed.max() < 0.5  # the fixed α3 rejects sound wheels on most steps (what the change fixes)


def test_a_spin_up_at_speed_is_still_left_out():
    _, first_out = _cruise(LongitudinalVelocityGains(), spin_accel=8.0)
    assert first_out is not None and first_out < 0.4  # rule 3 at 0.6 m/s of excess at the latest


VEHICLE = VehicleModelParameters()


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


kalman = pytest.importorskip("filterpy.kalman")


def test_longitudinal_kf_matches_filterpy_with_the_trusted_rows():
    """Without consider parameters (no scale or radius error) the filter is the plain Kalman filter
    of Eqs. 3-53, 3-60: its Q from the noise densities, R per wheel as given."""
    gains = LongitudinalVelocityGains()
    noise = VelocityFilterNoise(accel_scale_relative_std=0.0, radius_relative_std=0.0,
                                wheel_radius_spread_relative_std=0.0)
    ours = LongitudinalVelocityKF(VehicleModelParameters(), gains, noise)
    ours.reset(vx=3.0)
    dt = 0.005
    theirs = kalman.KalmanFilter(dim_x=2, dim_z=4)
    theirs.x = np.array([3.0, 0.0])
    theirs.P = np.diag([gains.initial_covariance_m2_s2, noise.accel_offset_std_m_s2 ** 2])
    theirs.Q = np.diag([0.5 * dt * (noise.accel_noise_density_m_s2_per_sqrt_hz ** 2
                                    + gains.model_accel_density_m_s2_per_sqrt_hz ** 2),
                        dt * (noise.accel_offset_walk_m_s2_per_sqrt_s ** 2
                              + gains.model_accel_drift_m_s2_per_sqrt_s ** 2)])
    rng = np.random.default_rng(6)
    variance = 0.05 ** 2
    for _ in range(500):
        accel = rng.normal(0.0, 2.0)
        trusted = rng.random(4) < 0.6
        z = 3.0 + rng.normal(0.0, 0.05, 4)
        ours.predict(accel, dt)
        for i in range(4):
            if trusted[i]:
                ours.update(float(z[i]), i, variance)
        theirs.F = np.array([[1.0, dt], [0.0, 1.0]])  # Eq. 3-53 with the sample time (erratum)
        theirs.predict(u=np.array([accel * dt]), B=np.array([[1.0], [0.0]]))
        k = int(trusted.sum())
        if k:
            theirs.update(z[trusted], R=np.eye(k) * variance, H=np.tile([1.0, 0.0], (k, 1)))
        assert ours.vx == pytest.approx(theirs.x[0], abs=1e-9)
        assert ours.bias == pytest.approx(theirs.x[1], abs=1e-9)
        assert np.allclose([[ours.p11, ours.p12], [ours.p12, ours.p22]], theirs.P, rtol=1e-7, atol=1e-12)


def test_a_reading_below_the_least_resolved_speed_is_a_bound():
    """Wheels that read (nearly) 0 say only |v| < ω_min R_e: an estimate far above is pulled back
    to the bound, one within it (a car creeping away before its first tooth edge) is left alone."""
    vehicle = VehicleModelParameters()
    kf = LongitudinalVelocityKF(vehicle)
    kf.reset(3.0)
    kf.started = True
    for _ in range(100):  # 0.5 s of wheels at rest while the estimate says 3 m/s
        kf.step(0.0, 0.0, 0.0, 0.0, ([0.0] * 4, [0.0] * 4), 0.0, DT)
    assert abs(kf.vx) < vehicle.effective_radius_m * kf.noise.wheel_sensor.wheel_speed_min_rad_s
    creeping = LongitudinalVelocityKF(vehicle)
    creeping.reset(0.0)
    creeping.started = True
    for _ in range(40):  # pulling away at 1 m/s² before the first edge: 0.2 m/s after 0.2 s
        creeping.step(1.0, 0.0, 0.0, 0.0, ([0.0] * 4, [300.0] * 4), 0.0, DT)
    assert creeping.vx == pytest.approx(0.2, abs=0.01)
    assert abs(creeping.bias) < 0.01


def test_a_stopped_car_does_not_drift_with_the_accelerometer_before_the_standstill_update():
    """Every wheel below its least resolved speed and no acceleration: |v_x| < ω_min R_e, taken as
    a uniform reading once per correlation time. A stopped car whose accelerometer reads a 0.1 m/s²
    offset stays near 0 through the 1.5 s before a standstill is declared, and its bias state
    learns part of the offset, where an estimate left alone within the bound integrates it."""
    vehicle = VehicleModelParameters()

    def stopped(correlation_s: float) -> float:
        kf = LongitudinalVelocityKF(vehicle, replace(LongitudinalVelocityGains(),
                                                     slow_reading_correlation_s=correlation_s))
        kf.reset(0.0)
        kf.started = True
        for _ in range(300):  # 1.5 s, the wheels reading one tooth over the time since the last edge
            kf.step(0.1, 0.0, 0.0, 0.0, ([0.2] * 4, [0.0] * 4), 0.0, DT)
        return kf.vx

    pulled, left = stopped(LongitudinalVelocityGains().slow_reading_correlation_s), stopped(10.0)
    assert abs(pulled) < 0.05
    assert left > 0.08 and abs(pulled) < 0.6 * left  # once per 10 s: the offset integrates


def _drifted_estimate(gains: LongitudinalVelocityGains, seconds: float = 2.0) -> float | None:
    """A cruise at 22 m/s on four sound tires whose rolling radii differ by up to 2.6 % (within
    their ±1.5 % tolerance), with tooth-timing noise, while v̂_x has drifted 1.5 m/s above them
    (open-loop integration on a wrong grade). Returns when the wheels were taken back, or None."""
    rng = np.random.default_rng(3)
    detector = SlipDetector(gains, RADIUS)
    speeds = 22.0 * np.array([1.0, 0.995, 1.021, 1.004])  # each wheel's ω R_e at 22 m/s
    for k in range(int(seconds / DT)):
        omega = list(speeds / RADIUS + rng.normal(0.0, 0.3, 4))
        valid = detector.step(omega, [w * RADIUS for w in omega], 23.5, 0.0, DT, [True] * 4)
        if any(valid):
            return k * DT
    return None


def test_wheels_are_taken_back_when_the_estimate_has_drifted_at_speed():
    """Rule 3 keeps every wheel out of a drifted estimate; the wheels agree among themselves within
    the tires' rolling-radius spread, so they are taken back — their noise and the radii's 0.6 m/s
    spread at 22 m/s must not keep restarting the recovery's clock."""
    taken_back = _drifted_estimate(LongitudinalVelocityGains())
    assert taken_back is not None and taken_back < 1.0
    # judged against α2 alone, the radii's spread keeps them out (the estimate runs open loop)
    assert _drifted_estimate(LongitudinalVelocityGains(recovery_spread_per_speed=0.0)) is None


def test_spinning_wheels_are_not_taken_back_by_the_recovery():
    """Two driven wheels spinning 15 % above the car do not agree with the two that roll."""
    detector = SlipDetector(LongitudinalVelocityGains(), RADIUS)
    speeds = 20.0 * np.array([1.15, 1.15, 1.0, 1.0])
    taken = False
    for _ in range(int(2.0 / DT)):
        omega = list(speeds / RADIUS)
        valid = detector.step(omega, [w * RADIUS for w in omega], 21.5, 0.0, DT, [True] * 4)
        taken = taken or valid[0] or valid[1]
    assert not taken
