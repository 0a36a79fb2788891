"""The slip detector's noise-aware thresholds: sound noisy wheels at speed are used, a spin-up is not."""

from __future__ import annotations

import numpy as np

from vehicle_estimator.longitudinal_velocity_kf import LongitudinalVelocityGains, SlipDetector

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
