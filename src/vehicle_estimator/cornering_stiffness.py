"""Axle cornering stiffness identified online (not in the thesis).

Linear single-track tires, F_y,f = C_f α_f and F_y,r = C_r α_r (wheel-frame forces summed per
axle), with the axle slip angles

    α_f = δ − (v_y + l_f ψ̇) / v_x,      α_r = −(v_y − l_r ψ̇) / v_x.

Their difference does not contain v_y — the unknown the stiffness is wanted for:

    y := α_f − α_r = δ − L ψ̇ / v_x = F_y,f / C_f − F_y,r / C_r.

Normalised by the axle's static load W (so the parameters are O(0.05 rad)):

    y = φᵀ θ,   φ = [F_y,f / W_f,  −F_y,r / W_r],   θ = [W_f / C_f,  W_r / C_r],

with a constant c beside them (a steering-angle offset, the yaw-gyro bias through L / v_x):
y = φᵀθ + c, solved by three-parameter recursive least squares with forgetting
(``filters.RecursiveLeastSquares``).

The axle forces. φ is built from the road-plane a_y and the yaw acceleration, by Eq. 3-41's rows
2 and 3 with F_x sin δ and the left-right F_x moment left out (|a_x| is small where samples are
taken): F_y,f = (m a_y l_r + I_zz ψ̈) / L, F_y,r = (m a_y l_f − I_zz ψ̈) / L, m the identified
mass. Both sides of the regression are the same linear filter of measured signals: two first-order
low-pass sections (``lowpass_hz``) on y, a_y and ψ̇, ψ̈ the exact difference of the filtered ψ̇. The
same filter on both sides of a static relation keeps it; the band it removes is where the sensors'
noise is (ψ̈ is a differentiated gyro), which least squares would read as regressor noise and
attenuate θ by σ_φ² / E[φ²] (errors in variables: C too large — on a country road's gentle curves
that doubled the stiffness). The noise left in the band (``regressor_noise_share`` of the force
estimates' 1σ, ``step``'s ``axle_force_std``) gives each axle's remaining attenuation over the
RLS's memory, part of its relative standard deviation (``relative_std``). The forces also lag the
slip by the tire's relaxation length σ (time constant σ / v_x): y is passed through the same lag.

Identifiability: the two parameters need the axle forces' ratio to vary, i.e. yaw acceleration: a
lane change, a slalom, the entry into and exit from a curve. A steady circle or a crowned straight
gives a constant φ, which is collinear with c: a sample counts only where φ changes by
``min_excitation`` over ``excitation_s`` (otherwise the RLS would only forget). The split of the
forces rests on the data sheet's I_zz and l_f; the RLS carries their errors to θ
(``datasheet_sensitivity``: δθ = −P Σ λ φ δφᵀθ), about one to one in a lane change, whose content
is ψ̈, and far less on a country road's curves.

Linear range. A sample is used while both axles' utilisation, pessimistic by one σ of the force
and of the road friction, (|F_y| + σ_F) / (F_z (μ̂ − σ_μ)), is below ``max_utilisation``, as are
|a_y| ≤ ``max_lateral_accel_m_s2`` and |a_x| ≤ ``max_longitudinal_accel_m_s2`` (combined slip lowers
F_y), and has been for ``linear_hold_s``, the low-pass's memory, so that a filtered sample carries
no part of a tire past its linear range. (The plant's Magic Formula tires need 2–9 % more slip than
their linear stiffness says at 20–50 % utilisation; the brush model, 10–20 %.)

``valid``: at least ``min_excited_s`` of such samples, each stiffness's relative standard deviation
from the covariance and the attenuation below ``max_relative_std``, and the share of y the
regression leaves unexplained, √(σ_e² / E[(y − c)²]), below ``max_unexplained_share``: a regression
that explains little of y describes noise or a tire outside the linear model, whatever its
covariance says. (σ_e² is the exponentially weighted residual variance, P the RLS covariance for
unit noise: the covariance's relative standard deviation is σ_e √P_ii / θ_i.) The output's σ and
the flag itself add the model's error and the data sheet's (``uncertainty``); ``remembered_time``
is the excitation the RLS still remembers, the maneuver segments its estimate averages.

The friction from the tires' curvature (``tire_curvature``, ``curvature_friction``): once the
identification is in use, every pure-slip sample (|a_x| ≤ ``max_longitudinal_accel_m_s2``, held
for ``linear_hold_s``) — in the linear range or beyond it — hands the slip difference's excess over
the linear model at the present θ to a fit of 1 / μ through the Magic Formula's slip ratio, with
the stiffnesses' relative σ (``LinearRangeInputs.stiffness_relative_std``) and the constant's σ
in its σ. The linear regression itself is unchanged by it.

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

from .filters import HighPass, LowPass, RecursiveLeastSquares, relaxation_lag
from .tire_curvature import CurvatureFriction, CurvatureModel
from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["CorneringStiffnessGains", "CorneringStiffnessIdentification", "LinearRangeInputs"]

MIN_FRICTION = 0.05  # μ̂ − σ_μ is kept above it in the utilisation (a friction estimate that says nothing)


@dataclass(frozen=True)
class LinearRangeInputs:
    """What judges the tires' linear range, and the mass the axle forces are built with."""

    axle_force_std: tuple[float, float] = (0.0, 0.0)  # 1σ of the front and rear axle's F_y estimate [N]
    axle_loads: tuple[float, float] | None = None  # the axles' estimated F_z [N] (None: the static loads)
    friction: tuple[float, float] | None = None  # the road friction estimate and its 1σ (None: μ 1 known)
    mass_kg: float | None = None  # the identified mass (None: the data sheet's)
    # the stiffnesses' relative 1σ as the output reports them (front, rear): what they leave open
    # in the friction from the tires' curvature (``tire_curvature``)
    stiffness_relative_std: tuple[float, float] = (0.5, 0.5)


@dataclass(frozen=True)
class CorneringStiffnessGains:
    initial_per_load_per_rad: float = 15.0  # C / W before identification (a typical passenger tire)
    initial_relative_std: float = 0.5  # prior uncertainty of W / C, relative
    slip_noise_rad: float = 1e-3  # σ of y's error (gyro noise and bias through L / v_x, steering resolution)
    forgetting: float = 0.9995  # λ per 5 ms (SAMPLE_TIME_S): memory ~ 10 s
    relaxation_length_m: float = 0.5  # lateral relaxation length σ of a passenger tire
    # 1σ of the slip difference's constant (a steering-angle offset, the yaw-gyro bias through L / v_x)
    offset_prior_rad: float = 0.02
    lowpass_hz: float = 2.0  # cut-off of the two low-pass sections on both sides (the force noise above it)
    # the share of the force estimates' 1σ that is white noise left in the band-pass (the rest of
    # it is the estimates' model error, common to both sides' signal, not noise)
    regressor_noise_share: float = 0.1
    min_speed_m_s: float = 5.0
    max_lateral_accel_m_s2: float = 3.0  # beyond it the tires leave their linear range on any road
    max_longitudinal_accel_m_s2: float = 2.0
    max_utilisation: float = 0.5  # axle (|F_y| + σ_F) / (F_z (μ̂ − σ_μ)) beyond it: not linear
    linear_hold_s: float = 0.2  # the linear-range conditions must have held this long (the band-pass's memory)
    min_excitation: float = 0.05  # |Δφ_f| + |Δφ_r|: the axle forces' change per load over ``excitation_s``
    excitation_s: float = 2.0
    min_excited_s: float = 2.0
    min_excited_for_use_s: float = 0.5  # before this much excitation the tire path gets the prior
    max_relative_std: float = 0.1
    # √(σ_e² / E[y²]) above it the regression does not describe the data (``unexplained_share``):
    # not valid (it is 0.1-0.3 where the identification is within 40 %, near 1 on a straight
    # crowned highway, where the regression fits noise)
    max_unexplained_share: float = 0.5
    residual_time_constant_s: float = 5.0
    # The friction from the tires' curvature (``tire_curvature``): the tire's Magic Formula shape
    # and curvature factors C_y, E_y (a tire file's PCY1 and PEY1) and what the user knows of E_y.
    curvature_enabled: bool = True
    curvature_shape_factor: float = 1.3
    curvature_factor: float = -0.25  # passenger tires lie between about −1 and +0.5
    curvature_factor_std: float = 0.4  # a measured tire ~0.1
    curvature_prior_relative_std: float = 0.5  # of μ before the tires have bent

    RANGES = (
        ("initial_per_load_per_rad", 1.0, 100.0), ("initial_relative_std", 1e-3, 10.0),
        ("slip_noise_rad", 1e-6, 1.0),
        ("forgetting", 0.9, 1.0), ("relaxation_length_m", 0.0, 5.0), ("offset_prior_rad", 1e-6, 1.0),
        ("lowpass_hz", 0.1, 50.0), ("regressor_noise_share", 0.0, 1.0),
        ("min_speed_m_s", 0.5, 70.0), ("max_lateral_accel_m_s2", 0.1, 20.0),
        ("max_longitudinal_accel_m_s2", 0.1, 20.0), ("max_utilisation", 0.01, 1.0), ("linear_hold_s", 0.0, 10.0),
        ("min_excitation", 0.0, 2.0), ("excitation_s", 0.05, 100.0),
        ("min_excited_s", 0.0, 1000.0), ("min_excited_for_use_s", 0.0, 1000.0), ("max_relative_std", 1e-3, 10.0),
        ("max_unexplained_share", 0.0, 1.0),
        ("residual_time_constant_s", 0.01, 1000.0), ("curvature_shape_factor", 1.0, 1.9),
        ("curvature_factor", -5.0, 0.9), ("curvature_factor_std", 0.0, 5.0),
        ("curvature_prior_relative_std", 1e-3, 10.0),
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "cornering-stiffness gain")


_NO_CONTEXT = LinearRangeInputs()


class CorneringStiffnessIdentification:
    """``reset()``, then ``step(...)`` each sample; ``front``, ``rear`` [N/rad] and ``valid``."""

    def __init__(self, vehicle: VehicleModelParameters, gains: CorneringStiffnessGains | None = None,
                 friction_prior: float = 1.0) -> None:
        """``friction_prior``: the road friction before any evidence (the curvature fit's prior μ)."""
        self.vehicle = v = vehicle
        self.gains = g = gains or CorneringStiffnessGains()
        wheelbase = v.wheelbase_m
        self.load_front = v.mass_kg * GRAVITY_M_S2 * v.cog_to_rear_axle_m / wheelbase
        self.load_rear = v.mass_kg * GRAVITY_M_S2 * v.cog_to_front_axle_m / wheelbase
        theta0 = 1.0 / g.initial_per_load_per_rad
        # The RLS covariance is for unit measurement noise: the prior variance over the noise's.
        p_theta = (g.initial_relative_std * theta0 / g.slip_noise_rad) ** 2
        p_offset = (g.offset_prior_rad / g.slip_noise_rad) ** 2
        self.rls = RecursiveLeastSquares((theta0, theta0, 0.0), (p_theta, p_theta, p_offset), g.forgetting,
                                         trace_max=20.0 * (2.0 * p_theta + p_offset),
                                         theta_min=(0.01, 0.01, -1.0), theta_max=(1.0, 1.0, 1.0))  # C / W 1…100
        # two first-order low-pass sections per signal: y, a_y, ψ̇
        self._lowpass = [(LowPass(g.lowpass_hz), LowPass(g.lowpass_hz)) for _ in range(3)]
        # φ's change over ``excitation_s``: the excitation (a constant φ, a steady circle or a
        # crowned straight, is collinear with the offset and would only make the RLS forget)
        self._excitation = [HighPass(g.excitation_s), HighPass(g.excitation_s)]
        self._residual = LowPass(1.0 / (2.0 * math.pi * g.residual_time_constant_s))  # of the squared error
        self._output_power = LowPass(1.0 / (2.0 * math.pi * g.residual_time_constant_s))  # of (y − c)²
        # E[φ_i²] and E[σ_φ,i²] over the RLS's memory (the attenuation of ``relative_std``)
        memory_hz = max((1.0 - g.forgetting) / SAMPLE_TIME_S / (2.0 * math.pi), 1e-9)  # λ = 1: no forgetting
        self._regressor_power = [LowPass(memory_hz), LowPass(memory_hz)]
        self._regressor_noise = [LowPass(memory_hz), LowPass(memory_hz)]
        self.curvature_model = CurvatureModel(
            shape_factor=g.curvature_shape_factor, curvature_factor=g.curvature_factor,
            curvature_factor_std=g.curvature_factor_std, prior=friction_prior,
            prior_relative_std=g.curvature_prior_relative_std,
            forgetting=g.forgetting, slip_noise_rad=g.slip_noise_rad)
        self.curvature = CurvatureFriction(self.curvature_model)
        self.reset()

    def reset(self) -> None:
        self.rls.reset()
        self.curvature.reset()
        self.curvature_relative_std = self.curvature_model.prior_relative_std
        self.curvature_offset_std = 0.0  # the regression's constant's 1σ [rad] (what it leaves in the curvature)
        self._reset_filters()
        self._residual.reset()
        self._output_power.reset()
        for power in (*self._regressor_power, *self._regressor_noise):
            power.reset(0.0)
        # Σ λ φ (δφ_pᵀ θ) for a relative yaw-inertia error and a COG shift along of 1 m (``datasheet_sensitivity``)
        self._inertia_moment = [0.0, 0.0, 0.0]
        self._cog_moment = [0.0, 0.0, 0.0]
        self.attenuation = [1.0, 1.0]  # σ_φ² / E[φ²] per axle: 1 before any sample
        self.excited_time = 0.0
        # the excited time the RLS still remembers, Σ λ^(n−j) Δt over the samples it took (at most
        # Δt / (1 − λ), its memory): the maneuver segments its estimate averages
        self.remembered_time = 0.0
        self.valid = False
        self._update_outputs()

    def _reset_filters(self) -> None:
        self.lagged_slip = 0.0
        self.linear_time = 0.0  # how long the linear-range conditions have held
        self.curvature_time = 0.0  # how long the curvature fit's conditions (pure slip) have held
        self._filters_fresh = True  # the next sample starts the low-passes at its value
        self._band_rate = 0.0  # the last band-passed yaw rate (ψ̈ is its difference)
        for highpass in self._excitation:
            highpass.reset()

    def _band(self, k: int, x: float, dt: float) -> float:
        first, second = self._lowpass[k]
        if self._filters_fresh:
            first.reset(x)
            second.reset(x)
        return second.step(first.step(x, dt), dt)

    def _update_outputs(self) -> None:
        theta_f, theta_r = self.rls.theta[0], self.rls.theta[1]
        self.front = self.load_front / theta_f
        self.rear = self.load_rear / theta_r

    def _curvature_step(self, y: float, phi: tuple[float, float], load_ratio: tuple[float, float],
                        stiffness_relative_std: tuple[float, float], dt: float) -> None:
        """The friction from the tires' curvature (``tire_curvature``, Eq. 2): the slip
        difference's excess over the linear model at the present θ, and its σ."""
        theta = self.rls.theta
        excess = y - (phi[0] * theta[0] + phi[1] * theta[1] + theta[2])
        self.curvature.step(excess, phi, (theta[0], theta[1]), load_ratio, dt)
        self.curvature_offset_std = math.sqrt(self.residual_variance * max(self.rls.p[2][2], 0.0))
        self.curvature_relative_std = self.curvature.relative_std(stiffness_relative_std, self.curvature_offset_std)

    @property
    def curvature_friction(self) -> tuple[float, float]:
        """μ from the tires' curvature and its relative 1σ (the prior's until the tires bend)."""
        return self.curvature.mu, self.curvature_relative_std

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
        theta, p = self.rls.theta, self.rls.p
        return sigma * math.sqrt(max(p[0][0], 0.0)) / theta[0], sigma * math.sqrt(max(p[1][1], 0.0)) / theta[1]

    def datasheet_sensitivity(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The stiffnesses' relative change, front and rear, per relative error of the data sheet's
        yaw inertia and per metre of error of its COG position along (l_f): the force estimates
        split m a_y and I_zz ψ̈ between the axles by them (Eq. 3-41), and δθ = −P Σ λ φ δφᵀθ
        carries a force error through the regression (``filters.RecursiveLeastSquares``)."""
        theta = self.rls.theta
        out = []
        for moment in (self._inertia_moment, self._cog_moment):
            shift = self.rls.times_covariance(moment)
            out.append((abs(shift[0]) / theta[0], abs(shift[1]) / theta[1]))
        return out[0], out[1]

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
             ay_road: float, dt: float, linear_range: LinearRangeInputs | None = None) -> tuple[float, float]:
        """(C_f, C_r) [N/rad] from the road-wheel angle ``delta`` [rad], the yaw rate, v̂_x, the
        road-plane specific forces and the mass estimate; the wheel-frame lateral-force estimates
        ``fy`` (fl, fr, rl, rr) [N] with the rest of ``linear_range`` judge the linear range."""
        context = linear_range or _NO_CONTEXT
        axle_force_std, axle_loads, friction, mass_kg = (context.axle_force_std, context.axle_loads,
                                                         context.friction, context.mass_kg)
        g, v = self.gains, self.vehicle
        if vx < g.min_speed_m_s:
            self._reset_filters()
            return self.front, self.rear
        slip = delta - v.wheelbase_m * yaw_rate / vx  # α_f − α_r
        # The forces lag the slip by the relaxation length: lag the slip the same way.
        if self._filters_fresh:
            self.lagged_slip = slip
        self.lagged_slip = relaxation_lag(self.lagged_slip, slip, vx, g.relaxation_length_m, dt)
        force_front, force_rear = fy[0] + fy[1], fy[2] + fy[3]
        load_front, load_rear = axle_loads if axle_loads is not None else (self.load_front, self.load_rear)
        mu, mu_std = friction if friction is not None else (1.0, 0.0)
        grip = max(mu - mu_std, MIN_FRICTION) * g.max_utilisation
        linear = (abs(ay_road) <= g.max_lateral_accel_m_s2 and abs(ax_road) <= g.max_longitudinal_accel_m_s2
                  and abs(force_front) + axle_force_std[0] <= grip * max(load_front, 1.0)
                  and abs(force_rear) + axle_force_std[1] <= grip * max(load_rear, 1.0))
        self.linear_time = self.linear_time + dt if linear else 0.0
        pure_slip = abs(ax_road) <= g.max_longitudinal_accel_m_s2  # combined slip lowers F_y
        self.curvature_time = self.curvature_time + dt if pure_slip else 0.0
        fresh = self._filters_fresh
        y = self._band(0, self.lagged_slip, dt)
        ay = self._band(1, ay_road, dt)
        previous_rate = self._band_rate
        self._band_rate = rate = self._band(2, yaw_rate, dt)
        self._filters_fresh = False
        if fresh:
            return self.front, self.rear
        # The axle forces from the band-passed a_y and ψ̈ (Eq. 3-41 rows 2 and 3, F_x sin δ and the
        # left-right F_x moment left out: |a_x| is small here), so that both sides of the
        # regression are the same linear filter of measured signals: ψ̈ is the exact difference
        # of the low-passed yaw rate.
        wheelbase = v.wheelbase_m
        mass = mass_kg if mass_kg is not None and mass_kg > 0.0 else v.mass_kg
        lateral = mass * ay
        yaw_moment = v.yaw_inertia_kg_m2 * (rate - previous_rate) / dt / wheelbase  # I_zz ψ̈ / L
        axle_f = lateral * v.cog_to_rear_axle_m / wheelbase + yaw_moment
        axle_r = lateral * v.cog_to_front_axle_m / wheelbase - yaw_moment
        phi_f, phi_r = axle_f / self.load_front, -axle_r / self.load_rear
        change = abs(self._excitation[0].step(phi_f, dt)) + abs(self._excitation[1].step(phi_r, dt))
        # each axle's load ratio ρ = W / F_z (its utilisation is |φ| ρ / μ)
        load_ratio = (self.load_front / max(load_front, 0.1 * self.load_front),
                      self.load_rear / max(load_rear, 0.1 * self.load_rear))
        if (g.curvature_enabled and self.in_use and self.curvature_time >= g.linear_hold_s and math.isfinite(y)
                and math.isfinite(phi_f) and math.isfinite(phi_r)):
            self._curvature_step(y, (phi_f, phi_r), load_ratio, context.stiffness_relative_std, dt)
        if not (self.linear_time >= g.linear_hold_s and change >= g.min_excitation and math.isfinite(y)):
            return self.front, self.rear
        rls = self.rls
        theta = rls.theta
        error = y - (phi_f * theta[0] + phi_r * theta[1] + theta[2])
        phi = (phi_f, phi_r, 1.0)
        rls.step(y, phi, dt)
        self._residual.step(error * error, dt)
        centred = y - theta[2]
        self._output_power.step(centred * centred, dt)
        # The data sheet's errors in the axle forces (``datasheet_sensitivity``): a yaw-inertia
        # error ε moves ε I_zz ψ̈ / L from the rear axle to the front; a COG δl_f further forward
        # moves m a_y δl_f / L from the front to the rear.
        per_load = theta[0] / self.load_front + theta[1] / self.load_rear  # δφᵀθ per newton moved
        rls.weighted_sum(self._inertia_moment, phi, yaw_moment * per_load)
        rls.weighted_sum(self._cog_moment, phi, -lateral / wheelbase * per_load)
        share = g.regressor_noise_share
        for k, (phi_k, load) in enumerate(((phi_f, self.load_front), (phi_r, self.load_rear))):
            noise = share * axle_force_std[k] / load
            power = self._regressor_power[k].step(phi_k * phi_k, dt)
            noise_power = self._regressor_noise[k].step(noise * noise, dt)
            self.attenuation[k] = min(noise_power / power, 1.0) if power > 0.0 else 1.0
        self.excited_time += dt
        self.remembered_time = rls.lam * self.remembered_time + dt
        self._update_outputs()
        std_f, std_r = self.relative_std()
        self.valid = (self.excited_time >= g.min_excited_s and max(std_f, std_r) <= g.max_relative_std
                      and self.unexplained_share <= g.max_unexplained_share)
        return self.front, self.rear
