"""The lateral velocity's rear-axle tire path: the brush tire near the limit and the IMU's lever arm
(analytic cases on a steady turn and a synthetic slalom)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator.lateral_velocity import (
    InverseLuGreWheel,
    LateralVelocityEstimator,
    LateralVelocityGains,
    LateralVelocityInputs,
    LuGreParameters,
    rear_slip_angle,
)
from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

V = VehicleModelParameters()
CR = 160e3  # the rear axle's cornering stiffness [N/rad]
DT = 0.005
FZR = V.mass_kg * GRAVITY_M_S2 * V.cog_to_front_axle_m / V.wheelbase_m


def brush_force(alpha: float, load: float, stiffness: float, mu: float) -> float:
    """The brush tire's lateral force (Pacejka 3.2.2) at slip angle ``alpha``: the forward model."""
    z = stiffness * math.tan(alpha)
    limit = 3.0 * mu * load
    if abs(z) >= limit:
        return math.copysign(mu * load, z)
    return z - z * abs(z) / (3.0 * mu * load) + z**3 / (27.0 * (mu * load) ** 2)


@pytest.mark.parametrize("alpha", [-0.06, -0.01, 0.0, 0.002, 0.03, 0.05, 0.07])
def test_brush_slip_angle_inverts_the_brush_force(alpha):
    force = brush_force(alpha, FZR, CR, 0.9)
    assert rear_slip_angle(force, FZR, CR, 0.9) == pytest.approx(alpha, abs=1e-9)


def test_brush_slip_angle_limits():
    """Linear for a small force, none at or past the peak, and a driving force using grip raises
    the slip a lateral force needs (the friction circle)."""
    assert rear_slip_angle(10.0, FZR, CR, 1.0) == pytest.approx(10.0 / CR, rel=1e-3)  # z = F (1 + u / 3 + …)
    assert rear_slip_angle(FZR, FZR, CR, 1.0) is None  # at μ F_z: any slip beyond the peak's
    assert rear_slip_angle(0.5 * FZR, FZR, CR, 0.4) is None  # more than the road gives
    alone = rear_slip_angle(0.4 * FZR, FZR, CR, 1.0)
    combined = rear_slip_angle(0.4 * FZR, FZR, CR, 1.0, longitudinal=0.7 * FZR)
    assert combined > alone > 0.4 * FZR / CR


@pytest.mark.parametrize("model", ["brush", "linear"])
def test_the_brush_path_holds_v_y_in_a_turn_near_the_limit(model):
    """A 20 s turn at 85 % of the rear tires' grip on μ 0.9, their forces those of a brush tire, the
    lateral accelerometer 0.2 m/s² high. The linear tire is gated off up there (utilisation above
    ``axle_max_utilisation``) and the bias runs into v_y; the brush tire, on the known stiffness
    and friction, holds v_y near the truth."""
    gains = replace(LateralVelocityGains(), axle_tire_model=model, imu_lever_arm_std_m=0.0)
    block = LateralVelocityEstimator(V, gains=gains)
    mu, vx, r = 0.9, 15.0, 0.45
    fyr = 0.85 * mu * FZR
    alpha_r = rear_slip_angle(fyr, FZR, CR, mu)
    vy_true = V.cog_to_rear_axle_m * r - vx * math.tan(alpha_r)
    fy, fz = (3000.0, 3000.0, fyr / 2, fyr / 2), (4000.0, 4000.0, FZR / 2, FZR / 2)
    for _ in range(4000):
        vy = block.step(LateralVelocityInputs(vx * r + 0.2, r, vx, fy=list(fy), fz=list(fz), omega=[vx / 0.35] * 4,
                                              delta=0.05, bank=0.0, grade=0.0, rear_stiffness=CR,
                                              rear_stiffness_relative_std=0.05, mu=mu, mu_std=0.02), DT)
    if model == "brush":
        assert vy == pytest.approx(vy_true, abs=0.3)  # the bias times the fusion's time constant
    else:
        assert abs(vy - vy_true) > 1.0


def _slalom(lever_arm_m: float, lever_arm_std_m: float, seconds: float = 30.0) -> tuple[float, float]:
    """A synthetic slalom at 15 m/s, v_y = 0.4 sin(ωt), ψ̇ = 0.5 sin(ωt + 0.4) (2.5 s period), the
    rear axle's force that of a linear tire on the true slip; the IMU ``lever_arm_m`` ahead of the
    COG reads a_y = v̇_y + ψ̇ v_x + x ψ̈. Returns the RMS v_y error over the last 10 s and x̂."""
    gains = replace(LateralVelocityGains(), axle_tire_model="linear", imu_lever_arm_std_m=lever_arm_std_m,
                    blend_straight=0.0)
    block = LateralVelocityEstimator(V, gains=gains)
    vx, w = 15.0, 2.0 * math.pi / 2.5
    lr = V.cog_to_rear_axle_m
    squares, count = 0.0, 0
    for k in range(int(seconds / DT)):
        t = (k + 1) * DT
        vy, vy_dot = 0.4 * math.sin(w * t), 0.4 * w * math.cos(w * t)
        r, r_dot = 0.5 * math.sin(w * t + 0.4), 0.5 * w * math.cos(w * t + 0.4)
        fyr = CR * (-(vy - lr * r) / vx)
        ay = vy_dot + r * vx + lever_arm_m * r_dot
        estimate = block.step(LateralVelocityInputs(ay, r, vx, fy=[0.0, 0.0, fyr / 2, fyr / 2],
                                                    fz=[4000.0, 4000.0, FZR / 2, FZR / 2], omega=[vx / 0.35] * 4,
                                                    delta=0.0, bank=0.0, grade=0.0, rear_stiffness=CR,
                                                    rear_stiffness_relative_std=0.05), DT)
        if t > seconds - 10.0:
            squares += (estimate - vy) ** 2
            count += 1
    return math.sqrt(squares / count), block.lever_arm


def test_the_imu_lever_arm_is_learnt_from_the_rear_axle_path():
    """An IMU 0.4 m ahead of the COG: the kinematic path integrates v_y + x ψ̇ (0.2 m/s of error at
    the yaw-rate peaks). With the lever arm a state of the rear-axle path's filter, x̂ moves towards
    it as the slalom goes on (the path's error model trusts it only near the yaw-rate peaks, where
    the yaw acceleration is small) and the error falls; with the IMU taken to sit at the COG it stays."""
    learnt_error, learnt_x = _slalom(0.4, 0.3, 60.0)
    fixed_error, fixed_x = _slalom(0.4, 0.0, 60.0)
    assert fixed_x == 0.0 and fixed_error > 0.12
    assert 0.15 < learnt_x < 0.45
    assert learnt_error < 0.5 * fixed_error


def test_an_imu_at_the_cog_learns_no_lever_arm():
    error, x = _slalom(0.0, 0.3)
    assert abs(x) < 0.02 and error < 0.02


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
