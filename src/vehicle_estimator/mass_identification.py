"""Vehicle mass identification by recursive least squares (thesis section 4.2.2, Eqs. 4-23…4-32).

Longitudinal dynamics (Eq. 4-23) with the front axle's lateral force from the yaw balance about
the rear axle (Eqs. 4-27, 4-28) give the regression (Eqs. 4-29…4-32):

    Y = f_x − (f_y L_r / L) tan δ
    φ = [F_xf cos δ − ((I_zz ψ̈ − F_xf sin δ L) / L) tan δ + F_xr − ½ ρ C_d A v_x²,  −g]
    Ψ = [1/m,  γ cos α + sin α]

f_x, f_y are the accelerometer's road-plane specific forces. An accelerometer measures the
non-gravitational force per unit mass, so with tire forces at the contact patch and the rolling
resistance already in the force observer's wheel model, the grade does not enter: what Ψ2 takes up
is the accelerometer's own x bias, −g Ψ2 = b_x (deviation from the thesis, where Ψ2 holds grade and
rolling resistance). Unidentified, that bias is the largest error of the mass: 0.1 m/s² on a
5 m/s² launch is 2 %.

Samples. The intercept is identifiable only if the regression also sees samples with little force
(φ1 ≈ 0 pins it), so the RLS runs on every clean sample: steering below ``max_steer_rad``, v_x
above ``min_speed_m_s``, at least ``min_gripping_wheels`` wheels gripping (the slip detector's
noise-robust test), pitch gyro below ``max_pitch_rate_rad_s``. Only samples with |F_xf + F_xr|
above ``min_force_n`` count as mass excitation (``braking_excitation``: braking ones too); the
low-force ones are taken only while the yaw rate is below ``max_unexcited_yaw_rate_rad_s`` (in a
turn the cornering drag and the yaw-balance terms of Eq. 4-31 carry model errors of 0.1 m/s² that
would be learnt as bias). Transients are skipped: when the force estimate or the accelerometer
departs from its own low-pass (``transient_time_constant_s``) by more than ``max_transient_n``
(the accelerometer scaled by the nominal mass). At a throttle release the accelerometer drops at
once while F̂_x, which differentiates the wheel speed through a filter, follows 50 ms later; two
such samples moved the mass by 5 %.

Outputs. ``accel_bias`` is the identified b_x, zero until g √P22 (the RLS covariance for unit
measurement noise) is below ``bias_tolerance_m_s2``; it keeps its last identified value while
the covariance is above it again. The identified mass is reported once
``min_excited_s`` of excitation has been seen; the nominal mass stands until then (on ice a
fraction of a second of force leaves 1/m so loosely pinned that the low-force samples would move
it by 30 %).

Stop rule (the thesis: "a switch ... until the changes in the identified vehicle mass are small
... over a period of time"): the RLS stops, and ``converged`` becomes true, once it has seen
``min_excited_s`` + ``window_s`` of excitation, the mass has moved less than ``tolerance``
(relative) over the last ``window_s`` of excited time, and g √P22 is below
``stop_bias_tolerance_m_s2`` (stricter than the bias's own use: once stopped, nothing improves).
The mass is bounded to [``min_ratio``, ``max_ratio``] × nominal, the bias to ±``max_bias_m_s2``.
Re-identification (``reopen_after_stop``; deviation: the thesis identifies once per journey): a
standstill of ``reopen_stop_s`` or more — people or luggage may have got in or out — re-opens the
RLS when the car drives off (``reopen``).

With ``enabled`` false nothing is identified: the data-sheet mass (and no accelerometer bias) is
used throughout, as in the thesis's sensitivity study of section 4.2.1, before 4.2.2 adds the RLS.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from vehicle_common.checks import check_ranges
from vehicle_common.units import SAMPLE_TIME_S

from .filters import FilteredDerivative, LowPass, RecursiveLeastSquares2
from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["MassIdentificationGains", "MassIdentification"]


@dataclass(frozen=True)
class MassIdentificationGains:
    enabled: bool = True  # False: the data-sheet mass throughout (the thesis's sensitivity study, 4.2.1)
    reopen_after_stop: bool = True  # a long stop may change the load: identify again when driving off
    reopen_stop_s: float = 1.0  # the wheels standing this long re-opens (people get in within seconds)
    forgetting: float = 0.9995  # λ per 5 ms (SAMPLE_TIME_S): memory ~ 10 s
    initial_covariance_inverse_mass_per_kg2: float = 1e-7  # P0 of Ψ1 [1/kg²]
    initial_covariance_grade: float = 1e-3  # P0 of Ψ2 (σ 0.03: a bias of ±0.3 m/s²)
    bias_tolerance_m_s2: float = 0.08  # g √P22 (RLS covariance, unit noise) below which the bias is used
    stop_bias_tolerance_m_s2: float = 0.05  # g √P22 below which the stop rule may switch the RLS off
    max_bias_m_s2: float = 0.5
    max_unexcited_yaw_rate_rad_s: float = 0.03  # low-force samples only when driving straight
    braking_excitation: bool = True  # whether braking (F_xf + F_xr < −min_force_n) is used
    transient_time_constant_s: float = 0.1  # low-pass of F_xf + F_xr and of f_x for the transient gate
    max_transient_n: float = 1200.0  # |F − its low-pass| (or m0 |f_x − its low-pass|) that skips a sample
    min_force_n: float = 1500.0
    max_steer_rad: float = 0.05
    min_speed_m_s: float = 1.0
    min_gripping_wheels: int = 2
    max_pitch_rate_rad_s: float = 0.03
    min_excited_s: float = 0.3  # excitation before the mass is reported (the loads use it from then on)
    window_s: float = 1.0
    tolerance: float = 0.005
    min_ratio: float = 0.7
    max_ratio: float = 1.8
    yaw_accel_filter_s: float = 0.02

    RANGES = (
        ("forgetting", 0.9, 1.0), ("initial_covariance_inverse_mass_per_kg2", 1e-14, 1.0),
        ("initial_covariance_grade", 1e-12, 1.0),
        ("bias_tolerance_m_s2", 1e-5, 10.0), ("stop_bias_tolerance_m_s2", 1e-5, 10.0), ("max_bias_m_s2", 0.0, 5.0),
        ("max_unexcited_yaw_rate_rad_s", 0.0, 10.0), ("transient_time_constant_s", 1e-3, 10.0),
        ("max_transient_n", 0.0, 1e6), ("min_force_n", 0.0, 1e5), ("max_steer_rad", 0.0, 1.0),
        ("min_speed_m_s", 0.0, 50.0), ("min_gripping_wheels", 0, 4),
        ("max_pitch_rate_rad_s", 0.0, 10.0), ("min_excited_s", 0.0, 100.0),
        ("window_s", 0.01, 100.0),
        ("tolerance", 1e-5, 1.0), ("min_ratio", 0.1, 1.0), ("max_ratio", 1.0, 10.0),
        ("yaw_accel_filter_s", 1e-3, 1.0), ("reopen_stop_s", 0.0, 1e4),
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "mass-identification gain")


# σ_e² [m²/s⁴] before the first sample: an accelerometer's noise and the force model's error
RESIDUAL_PRIOR_M2_S4 = 0.04


class MassIdentification:
    def __init__(self, vehicle: VehicleModelParameters, gains: MassIdentificationGains | None = None) -> None:
        self.vehicle = vehicle
        self.gains = g = gains or MassIdentificationGains()
        m0 = vehicle.mass_kg
        # The intercept is the a_x channel's whole offset: the accelerometer's and g θ_m of a
        # mounting pitch the data sheet leaves open (σ ``imu_mounting_angle_std_rad``), which
        # widens its prior and its bound (three σ of the mounting beyond the accelerometer's).
        mounting = vehicle.imu_mounting_angle_std_rad
        self._intercept_prior = g.initial_covariance_grade + mounting * mounting
        limit = g.max_bias_m_s2 / GRAVITY_M_S2 + 3.0 * mounting
        self.rls = RecursiveLeastSquares2(
            (1.0 / m0, 0.0), 1.0, g.forgetting,
            theta_min=(1.0 / (g.max_ratio * m0), -limit), theta_max=(1.0 / (g.min_ratio * m0), limit))
        self.yaw_accel = FilteredDerivative(g.yaw_accel_filter_s)
        self.force_trend = LowPass(1.0 / (2.0 * math.pi * g.transient_time_constant_s))
        self.accel_trend = LowPass(1.0 / (2.0 * math.pi * g.transient_time_constant_s))
        # σ_e²: the exponentially weighted squared regression error, over the RLS's own memory
        memory_s = SAMPLE_TIME_S / max(1.0 - g.forgetting, 1e-6)
        self._residual = LowPass(1.0 / (2.0 * math.pi * memory_s))
        self.reset()

    def reset(self) -> None:
        g = self.gains
        self.rls.reset()
        self.rls.p11, self.rls.p22 = g.initial_covariance_inverse_mass_per_kg2, self._intercept_prior
        self.yaw_accel.reset()
        self.force_trend.reset()
        self.accel_trend.reset()
        self._residual.reset(RESIDUAL_PRIOR_M2_S4)
        self.mass = self.vehicle.mass_kg
        self.accel_bias = 0.0
        self.converged = False
        self.excited_time = 0.0
        self.history: deque[tuple[float, float]] = deque()

    def reopen(self) -> None:
        """After a stop long enough to change the load (not in the thesis, whose RLS runs
        once per journey): identify the mass again. The covariance of 1/m returns to its initial
        value, so the new samples outweigh the old load's; the accelerometer bias (a sensor
        property) and its covariance are kept. The last identified mass is reported until
        ``min_excited_s`` of new excitation."""
        self.rls.p11 = self.gains.initial_covariance_inverse_mass_per_kg2
        self.rls.p12 = 0.0
        self.converged = False
        self.excited_time = 0.0
        self.history.clear()

    def step(self, specific_force: tuple[float, float], yaw_rate: float, delta: float, vx: float, fx: Sequence[float],
             dt: float, *, gripping_wheels: int = 4, pitch_rate: float = 0.0) -> float:
        """Mass [kg] from the road-plane specific forces (``ax_road``, ``ay_road``) [m/s²], the yaw
        rate, road-wheel angle, previous v̂_x and F̂_x per wheel. ``gripping_wheels`` is how many
        wheels the slip detector finds gripping: with fewer
        than ``min_gripping_wheels`` the wheels are spinning or locked, their speeds (and hence the
        force estimates, which differentiate them) are noisy, and the RLS would be biased (errors in
        the regressor), so it does not run. Nor while the pitch gyro reads more than
        ``max_pitch_rate_rad_s``: the body or the road is pitching, and the road-plane specific force
        f_x (the accelerometer turned by the estimated pitch) is off by g times the pitch error."""
        ax_road, ay_road = specific_force
        v, g = self.vehicle, self.gains
        psi_dd = self.yaw_accel.step(yaw_rate, dt)
        if self.converged or not g.enabled:
            return self.mass
        fxf, fxr = fx[0] + fx[1], fx[2] + fx[3]
        total = fxf + fxr
        force_step = abs(total - self.force_trend.step(total, dt))
        accel_step = v.mass_kg * abs(ax_road - self.accel_trend.step(ax_road, dt))
        if max(force_step, accel_step) > g.max_transient_n:
            return self.mass  # a transient: the force observer's ω̇ filter lags the accelerometer
        if not (abs(delta) < g.max_steer_rad and vx > g.min_speed_m_s
                and gripping_wheels >= g.min_gripping_wheels and abs(pitch_rate) < g.max_pitch_rate_rad_s):
            return self.mass
        excited = total > g.min_force_n or (g.braking_excitation and total < -g.min_force_n)
        if not excited and abs(total) > g.min_force_n:
            return self.mass
        if not excited and abs(yaw_rate) > g.max_unexcited_yaw_rate_rad_s:
            return self.mass  # cornering: the model errors of Eq. 4-31 would land in the intercept
        wheelbase = v.wheelbase_m
        tan_d = math.tan(delta)
        y = ax_road - ay_road * v.cog_to_rear_axle_m / wheelbase * tan_d  # Eq. 4-30
        drag = 0.5 * v.air_density_kg_m3 * v.drag_area_m2 * vx * vx
        phi1 = (fxf * math.cos(delta) - (v.yaw_inertia_kg_m2 * psi_dd - fxf * math.sin(delta) * wheelbase)
                / wheelbase * tan_d + fxr - drag)  # Eq. 4-31
        theta = self.rls.theta
        error = y - phi1 * theta[0] + GRAVITY_M_S2 * theta[1]
        self._residual.step(error * error, dt)
        inverse_mass, intercept = self.rls.step(y, phi1, -GRAVITY_M_S2, dt)
        bias_sigma = GRAVITY_M_S2 * math.sqrt(max(self.rls.p22, 0.0))  # for unit measurement noise
        if bias_sigma < g.bias_tolerance_m_s2:  # else the last identified value stands (0 at first)
            self.accel_bias = -GRAVITY_M_S2 * intercept
        if excited:
            self.excited_time += dt
        if self.excited_time < g.min_excited_s:
            return self.mass  # too little excitation yet: the nominal mass stands
        self.mass = 1.0 / inverse_mass
        if not excited:
            return self.mass
        self.history.append((self.excited_time, self.mass))
        while self.history and self.history[0][0] < self.excited_time - g.window_s:
            self.history.popleft()
        if self.excited_time >= g.min_excited_s + g.window_s and bias_sigma < g.stop_bias_tolerance_m_s2:
            masses = [m for _, m in self.history]
            if (max(masses) - min(masses)) / self.mass < g.tolerance:
                self.converged = True  # the stop rule: the RLS is switched off for the journey
        return self.mass

    @property
    def identified(self) -> bool:
        """Whether the reported mass is the RLS's (``min_excited_s`` of excitation since the start
        or the last ``reopen``), not the nominal or the last load's."""
        return self.excited_time >= self.gains.min_excited_s

    @property
    def residual_std(self) -> float:
        """σ_e [m/s²]: the regression error's exponentially weighted RMS (Eq. 4-30 − φᵀθ̂)."""
        return math.sqrt(self._residual.y)

    def covariance_std(self) -> tuple[float, float]:
        """(σ of 1/m̂ turned into kg, σ of the a_x bias [m/s²]) from the RLS covariance scaled by
        σ_e: σ_m = m̂² σ_e √P11, σ_b = g σ_e √P22 (P is for unit noise). The regressor's errors
        (the force estimates') are not in it: the error model scales it (``uncertainty``)."""
        sigma = self.residual_std
        rls = self.rls
        mass = 1.0 / rls.theta[0] if rls.theta[0] > 0.0 else self.mass
        return (mass * mass * sigma * math.sqrt(max(rls.p11, 0.0)),
                GRAVITY_M_S2 * sigma * math.sqrt(max(rls.p22, 0.0)))

    @property
    def bias_identified(self) -> bool:
        """Whether ``accel_bias`` is the RLS's intercept (else 0: not yet identified)."""
        return self.accel_bias != 0.0
