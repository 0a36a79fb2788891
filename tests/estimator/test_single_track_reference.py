"""The single-track reference (``single_track_reference``): the linear steady turn, following the sound
sensors, saturation, the change since a fault's onset."""

from __future__ import annotations

import pytest

from vehicle_estimator.single_track_reference import SingleTrackGains, SingleTrackReference
from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

V = VehicleModelParameters()


G = GRAVITY_M_S2


DT = 0.005


STIFFNESS = (90000.0, 100000.0)  # C_f, C_r [N/rad]


def steady_state(delta: float, vx: float, mass: float) -> tuple[float, float]:
    """(v_y, ψ̇) of the linear single-track model in a steady turn: the two equations
    0 = (F_yf + F_yr) / m − ψ̇ v_x and 0 = l_f F_yf − l_r F_yr, solved for v_y and ψ̇."""
    cf, cr = STIFFNESS
    lf, lr = V.cog_to_front_axle_m, V.cog_to_rear_axle_m
    # F_yf = cf (δ − (v_y + lf r) / vx), F_yr = −cr (v_y − lr r) / vx: linear in (v_y, r)
    a11, a12, b1 = -(cf + cr) / vx, -(cf * lf - cr * lr) / vx - mass * vx, -cf * delta
    a21, a22, b2 = -(lf * cf - lr * cr) / vx, -(lf * lf * cf + lr * lr * cr) / vx, -lf * cf * delta
    det = a11 * a22 - a12 * a21
    return (b1 * a22 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det


def test_the_single_track_model_reaches_the_linear_steady_turn():
    model = SingleTrackReference(V)
    delta, vx, mass = 0.02, 20.0, V.mass_kg
    for _ in range(2000):  # 10 s, no sensor to follow
        model.step(delta, vx, 0.0, 0.0, (False, False), mass, (STIFFNESS, 1.0), DT)
    vy, r = steady_state(delta, vx, mass)
    assert model.yaw_rate == pytest.approx(r, rel=1e-3)
    assert model.vy == pytest.approx(vy, rel=1e-3, abs=1e-4)


def test_the_single_track_model_follows_the_sound_sensors():
    """Started at rest in a steady turn, the model corrected towards the gyro and the
    accelerometer is in the turn within a second; without them it is still far from it."""
    delta, vx = 0.02, 20.0
    vy, r = steady_state(delta, vx, V.mass_kg)
    followed, free = SingleTrackReference(V), SingleTrackReference(V)
    for _ in range(200):
        followed.step(delta, vx, r, r * vx, (True, True), V.mass_kg, (STIFFNESS, 1.0), DT)
        free.step(delta, vx, r, r * vx, (False, False), V.mass_kg, (STIFFNESS, 1.0), DT)
    assert followed.yaw_rate == pytest.approx(r, rel=0.02)
    assert followed.vy == pytest.approx(vy, abs=0.02)
    assert abs(followed.yaw_rate - r) < 0.5 * abs(free.yaw_rate - r)


def test_the_single_track_model_s_forces_saturate_at_the_friction_limit():
    """Each axle's force is clipped at μ̂ × its load: the model's a_y = v̇_y + ψ̇ v_x never exceeds μ̂ g."""
    model = SingleTrackReference(V)
    vx, mu = 20.0, 0.3
    for _ in range(400):  # a steering angle far beyond the limit on μ 0.3
        vy, r = model.vy, model.yaw_rate
        model.step(0.2, vx, 0.0, 0.0, (False, False), V.mass_kg, (STIFFNESS, mu), DT)
        ay_model = (model.vy - vy) / DT + r * vx
        assert abs(ay_model) <= mu * G * (1.0 + 1e-9)
    assert abs(ay_model) == pytest.approx(mu * G, rel=1e-6)  # at the limit


def test_below_its_speed_the_model_is_the_measurement():
    model = SingleTrackReference(V, SingleTrackGains(min_speed_m_s=3.0))
    model.step(0.1, 2.0, 0.25, 1.0, (True, True), V.mass_kg, (None, 1.0), DT)
    assert (model.vy, model.yaw_rate) == (0.0, 0.25)
    model.step(0.1, 2.0, 0.25, 1.0, (False, True), V.mass_kg, (None, 1.0), DT)
    assert model.yaw_rate == 0.0


def test_the_model_s_change_is_counted_from_the_fault_s_onset():
    model = SingleTrackReference(V)
    assert model.delta_since_onset(False) == (0.0, 0.0)
    model.vy, model.yaw_rate = 0.2, 0.1
    assert not model.fault_onset_known
    model.mark_onset(0.15, 0.05)  # the fault began earlier, found now
    assert model.fault_onset_known
    assert model.delta_since_onset(True) == pytest.approx((0.05, 0.05))
    assert model.delta_since_onset(False) == (0.0, 0.0)
    assert not model.fault_onset_known
    assert model.delta_since_onset(True) == (0.0, 0.0)  # an onset found at once: from now
