"""Axle cornering stiffness identified online (not in the thesis).

Linear single-track tires, F_y,f = C_f α_f and F_y,r = C_r α_r (wheel-frame forces summed per
axle), with the axle slip angles

    α_f = δ − (v_y + l_f ψ̇) / v_x,      α_r = −(v_y − l_r ψ̇) / v_x.

Their difference does not contain v_y — the unknown the stiffness is wanted for:

    y := α_f − α_r = δ − L ψ̇ / v_x = F_y,f / C_f − F_y,r / C_r.

Normalised by the axle's static load W (so the parameters are O(0.05 rad)):

    y = φᵀ θ,   φ = [F_y,f / W_f,  −F_y,r / W_r],   θ = [W_f / C_f,  W_r / C_r],

a linear regression in measured signals (δ, ψ̇), the velocity estimate and the lateral-force
estimates (which come from a_y and ψ̈, not from v_y), solved by two-parameter recursive least
squares with forgetting (``filters.RecursiveLeastSquares2``).

Identifiability: both parameters need the axle forces' ratio to vary, i.e. yaw acceleration
(F_y,f l_f − F_y,r l_r = I_zz ψ̈): a slalom or a lane change. A steady circle fixes only the
understeer gradient (one direction of θ), which the covariance shows: the result is not reported
valid there.

Dynamics and offsets. The forces follow the slip through the tire's relaxation length σ (time
constant σ / v_x), so y is passed through the same first-order lag. A steering-angle offset and the
yaw-gyro bias are constants in y (0.2° of road-wheel angle is 10 % of α at 3 m/s²); both sides of
the regression are high-passed (``highpass_s``), which removes them and keeps a maneuver's content.

Samples are used in the linear range only: v̂_x ≥ ``min_speed_m_s``, |a_y| ≤ ``max_lateral_accel_m_s2``,
|a_x| ≤ ``max_longitudinal_accel_m_s2`` (combined slip lowers F_y) and the axle forces' excitation
|φ1| + |φ2| ≥ ``min_excitation``. ``valid``: at least ``min_excited_s`` of such samples, each
stiffness's relative standard deviation σ_e √P_ii / θ_i below ``max_relative_std`` (σ_e² the
exponentially weighted residual variance, P the RLS covariance for unit noise), and the share of y
the regression leaves unexplained, √(σ_e² / E[y²]), below ``max_unexplained_share``: a regression
that explains little of y describes noise or a tire outside the linear model, whatever its
covariance says.

Errors in the regressor. The forces are estimates: noise of variance σ_φ² on φ_i attenuates the
least-squares θ_i by σ_φ² / E[φ_i²] (errors-in-variables; θ̂ too small, C too large), which the
RLS covariance does not show — on a straight road the forces are noise only, φ carries nothing
else, and the regression fits the noise with a small residual. Each axle's attenuation, from the
force estimates' 1σ (``step``'s ``axle_force_std``) and the exponentially weighted E[φ_i²] over
the RLS's memory, is added to its relative standard deviation (``relative_std``): a regression
whose regressor is mostly noise is never valid.

For the lateral-velocity tire path (``rear_for_use``): the prior C / W = ``initial_per_load_per_rad``
with its spread until ``min_excited_for_use_s`` of excitation — a few samples of a slalom's first
swing can throw the RLS to a bound (C / W from 15 to 98 /rad in one step on a μ-0.4 slalom),
which a tire path then believes; the estimate and its covariance's spread after that, valid or
not (where it never becomes valid — a constant bank, a circle — it still beats the prior).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from vehicle_common.checks import check_ranges
from vehicle_common.units import SAMPLE_TIME_S

from .filters import HighPass, LowPass, RecursiveLeastSquares2, relaxation_lag
from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["CorneringStiffnessGains", "CorneringStiffnessIdentification"]


@dataclass(frozen=True)
class CorneringStiffnessGains:
    initial_per_load_per_rad: float = 15.0  # C / W before identification (a typical passenger tire)
    initial_relative_std: float = 0.5  # prior uncertainty of W / C, relative
    slip_noise_rad: float = 1e-3  # σ of y's error (gyro noise and bias through L / v_x, steering resolution)
    forgetting: float = 0.9995  # λ per 5 ms (SAMPLE_TIME_S): memory ~ 10 s
    relaxation_length_m: float = 0.5  # lateral relaxation length σ of a passenger tire
    highpass_s: float = 2.0  # time constant of the high-pass on both sides of the regression
    min_speed_m_s: float = 5.0
    max_lateral_accel_m_s2: float = 3.0  # beyond it the tires leave their linear range
    max_longitudinal_accel_m_s2: float = 2.0
    min_excitation: float = 0.05  # |F_y,f / W_f| + |F_y,r / W_r|
    min_excited_s: float = 3.0
    min_excited_for_use_s: float = 0.5  # before this much excitation the tire path gets the prior
    max_relative_std: float = 0.1
    # √(σ_e² / E[y²]) above it the regression does not describe the data (``unexplained_share``):
    # not valid (it is 0.1-0.3 where the identification is within 40 %, near 1 on a straight
    # crowned highway, where the regression fits noise)
    max_unexplained_share: float = 0.5
    residual_time_constant_s: float = 5.0

    RANGES = (
        ("initial_per_load_per_rad", 1.0, 100.0), ("initial_relative_std", 1e-3, 10.0),
        ("slip_noise_rad", 1e-6, 1.0),
        ("forgetting", 0.9, 1.0), ("relaxation_length_m", 0.0, 5.0), ("highpass_s", 0.05, 100.0),
        ("min_speed_m_s", 0.5, 70.0), ("max_lateral_accel_m_s2", 0.1, 20.0),
        ("max_longitudinal_accel_m_s2", 0.1, 20.0), ("min_excitation", 0.0, 2.0),
        ("min_excited_s", 0.0, 1000.0), ("min_excited_for_use_s", 0.0, 1000.0), ("max_relative_std", 1e-3, 10.0),
        ("max_unexplained_share", 0.0, 1.0),
        ("residual_time_constant_s", 0.01, 1000.0),
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "cornering-stiffness gain")


class CorneringStiffnessIdentification:
    """``reset()``, then ``step(...)`` each sample; ``front``, ``rear`` [N/rad] and ``valid``."""

    def __init__(self, vehicle: VehicleModelParameters, gains: CorneringStiffnessGains | None = None) -> None:
        self.vehicle = v = vehicle
        self.gains = g = gains or CorneringStiffnessGains()
        wheelbase = v.wheelbase_m
        self.load_front = v.mass_kg * GRAVITY_M_S2 * v.cog_to_rear_axle_m / wheelbase
        self.load_rear = v.mass_kg * GRAVITY_M_S2 * v.cog_to_front_axle_m / wheelbase
        theta0 = 1.0 / g.initial_per_load_per_rad
        # The RLS covariance is for unit measurement noise: the prior variance over the noise's.
        p0 = (g.initial_relative_std * theta0 / g.slip_noise_rad) ** 2
        self.rls = RecursiveLeastSquares2((theta0, theta0), p0, g.forgetting, p_max=20.0 * p0,
                                          theta_min=(0.01, 0.01), theta_max=(1.0, 1.0))  # C / W in 1…100 /rad
        self._filters = [HighPass(g.highpass_s) for _ in range(3)]
        self._residual = LowPass(1.0 / (2.0 * math.pi * g.residual_time_constant_s))  # of the squared error
        self._output_power = LowPass(1.0 / (2.0 * math.pi * g.residual_time_constant_s))  # of y²
        # E[φ_i²] and E[σ_φ,i²] over the RLS's memory (the attenuation of ``relative_std``)
        memory_hz = (1.0 - g.forgetting) / SAMPLE_TIME_S / (2.0 * math.pi)
        self._regressor_power = [LowPass(memory_hz), LowPass(memory_hz)]
        self._regressor_noise = [LowPass(memory_hz), LowPass(memory_hz)]
        self.reset()

    def reset(self) -> None:
        self.rls.reset()
        for f in self._filters:
            f.reset()
        self.lagged_slip = 0.0
        self._residual.reset()
        self._output_power.reset()
        for power in (*self._regressor_power, *self._regressor_noise):
            power.reset(0.0)
        self.attenuation = [1.0, 1.0]  # σ_φ² / E[φ²] per axle: 1 before any sample
        self.excited_time = 0.0
        self.valid = False
        self._update_outputs()

    def _update_outputs(self) -> None:
        theta_f, theta_r = self.rls.theta
        self.front = self.load_front / theta_f
        self.rear = self.load_rear / theta_r

    @property
    def identified(self) -> tuple[float, float] | None:
        """(C_f, C_r) [N/rad] once the identification is valid, else None."""
        return (self.front, self.rear) if self.valid else None

    @property
    def rear_for_use(self) -> tuple[float, float]:
        """The rear stiffness [N/rad] to run a tire model on, and its relative standard deviation:
        the prior's until ``min_excited_for_use_s`` of excitation, then the estimate's."""
        if self.excited_time < self.gains.min_excited_for_use_s:
            return self.load_rear * self.gains.initial_per_load_per_rad, self.gains.initial_relative_std
        return self.rear, self.rear_relative_std

    @property
    def rear_relative_std(self) -> float:
        """The rear stiffness's relative standard deviation: the covariance's once valid, the
        prior's before."""
        return self.relative_std()[1] if self.valid else self.gains.initial_relative_std

    @property
    def residual_variance(self) -> float:
        """σ_e²: the exponentially weighted mean of the squared regression error."""
        return self._residual.y

    def covariance_relative_std(self) -> tuple[float, float]:
        """σ_e √P_ii / θ_i, front and rear: the RLS's relative standard deviations (white residuals)."""
        sigma = math.sqrt(self.residual_variance)
        theta_f, theta_r = self.rls.theta
        return sigma * math.sqrt(max(self.rls.p11, 0.0)) / theta_f, sigma * math.sqrt(max(self.rls.p22, 0.0)) / theta_r

    def relative_std(self) -> tuple[float, float]:
        """The stiffnesses' relative standard deviations, front and rear: the RLS's and the
        errors-in-variables attenuation σ_φ² / E[φ_i²] (module docstring) in quadrature."""
        front, rear = self.covariance_relative_std()
        a_front, a_rear = self.attenuation
        return math.sqrt(front * front + a_front * a_front), math.sqrt(rear * rear + a_rear * a_rear)

    @property
    def unexplained_share(self) -> float:
        """√(σ_e² / E[y²]) over the residual's time constant: 0 when the regression explains the
        slip difference y, 1 when it explains nothing (y and the forces unrelated: noise, or
        excitation the linear model does not describe)."""
        power = self._output_power.y
        return min(math.sqrt(self._residual.y / power), 1.0) if power > 0.0 else 1.0

    @property
    def in_use(self) -> bool:
        """Whether the estimate has seen ``min_excited_for_use_s`` of excitation (before, the
        lateral-velocity tire path is given the prior)."""
        return self.excited_time >= self.gains.min_excited_for_use_s

    def prior_std(self) -> tuple[float, float]:
        """1σ of (C_f, C_r) [N/rad] before ``in_use``: the prior's (``initial_relative_std`` of the
        prior C) with the distance the first samples have thrown the estimate from it. (Once in
        use, the covariance, the attenuation and ``unexplained_share`` describe it.)"""
        g = self.gains
        prior = g.initial_relative_std
        c_front, c_rear = self.load_front * g.initial_per_load_per_rad, self.load_rear * g.initial_per_load_per_rad
        return (math.hypot(prior * c_front, self.front - c_front), math.hypot(prior * c_rear, self.rear - c_rear))

    def step(self, fy: Sequence[float] | tuple[float, ...], delta: float, yaw_rate: float, vx: float, ax_road: float,
             ay_road: float, dt: float, axle_force_std: tuple[float, float] = (0.0, 0.0)) -> tuple[float, float]:
        """(C_f, C_r) [N/rad] from the wheel-frame lateral-force estimates ``fy`` (fl, fr, rl, rr),
        the road-wheel angle ``delta`` [rad], yaw rate, v̂_x and the road-plane specific forces;
        ``axle_force_std`` is the 1σ [N] of the front and rear axle's force estimate."""
        g = self.gains
        if vx < g.min_speed_m_s:
            self.lagged_slip = 0.0
            for f in self._filters:
                f.reset()
            return self.front, self.rear
        slip = delta - self.vehicle.wheelbase_m * yaw_rate / vx  # α_f − α_r
        # The forces lag the slip by the relaxation length: lag the slip the same way.
        self.lagged_slip = relaxation_lag(self.lagged_slip, slip, vx, g.relaxation_length_m, dt)
        y = self._filters[0].step(self.lagged_slip, dt)
        phi_f = self._filters[1].step((fy[0] + fy[1]) / self.load_front, dt)
        phi_r = self._filters[2].step(-(fy[2] + fy[3]) / self.load_rear, dt)
        linear = abs(ay_road) <= g.max_lateral_accel_m_s2 and abs(ax_road) <= g.max_longitudinal_accel_m_s2
        if not (linear and abs(phi_f) + abs(phi_r) >= g.min_excitation and math.isfinite(y)):
            return self.front, self.rear
        theta_f, theta_r = self.rls.theta
        error = y - (phi_f * theta_f + phi_r * theta_r)
        self.rls.step(y, phi_f, phi_r, dt)
        self._residual.step(error * error, dt)
        self._output_power.step(y * y, dt)
        for k, (phi, load) in enumerate(((phi_f, self.load_front), (phi_r, self.load_rear))):
            noise = axle_force_std[k] / load
            power = self._regressor_power[k].step(phi * phi, dt)
            noise_power = self._regressor_noise[k].step(noise * noise, dt)
            self.attenuation[k] = min(noise_power / power, 1.0) if power > 0.0 else 1.0
        self.excited_time += dt
        self._update_outputs()
        std_f, std_r = self.relative_std()
        self.valid = (self.excited_time >= g.min_excited_s and max(std_f, std_r) <= g.max_relative_std
                      and self.unexplained_share <= g.max_unexplained_share)
        return self.front, self.rear
