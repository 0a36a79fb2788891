"""Lateral velocity: kinematics blended with an inverse LuGre tire model whose slip velocity is
identified by recursive least squares (thesis section 3.3.2, Eqs. 3-61…3-76, Table 5.4).

Kinematic path (Eq. 3-61, the conventions of docs/conventions.md, road-plane specific force f_y):

    v̇_y,kin = f_y − ψ̇ v_x − g cos θ_r sin φ_r

Tire path, per wheel (Eqs. 3-63…3-71). The LuGre friction force opposes the contact patch's
lateral velocity v_r, so in ISO axes (force positive to the left) the model is written for the
state z' = −z:

    μ = F_y / F_z = σ0 z' + σ1 ż'                                         (Eq. 3-64, σ2 = 0)
    ż' = −v_r − σ0 |v_r| z' / (ϑ g(v_r)) − K |R_e ω| z'                   (Eq. 3-63)

z' and ż' follow from the estimated forces by integrating σ1 ż' + σ0 z' = μ (a gap in the thesis),
exactly for a held μ: z'(k) = μ/σ0 + (z'(k−1) − μ/σ0) exp(−σ0 ΔT/σ1). Then

    y = ż' + K |R_e ω| z' = φᵀ Ψ,   φ = [1, z'],   Ψ = [−v_r, −σ0 |v_r| / (ϑ g(v_r))]   (3-68…3-71)

and least squares with forgetting (Eqs. 3-72…3-74) identifies Ψ1 = −v_r, with Ψ2 from the model
(see ``InverseLuGreWheel`` for why). The wheel's lateral
velocity follows from Eq. 3-66, v_r = −v_x,i sin δ + v_y,i cos δ, and is moved to the COG by
Eqs. 3-75, 3-76 (front: v_y = v_y,i − ψ̇ L_f; rear: v_y = v_y,i + ψ̇ L_r); their mean is v_y,tire.

Blend (Eq. 3-62) — deviation: integrating α v̇_y,tire + (1 − α) v̇_y,kin keeps any offset the
integral has picked up (the derivative of v_y,tire carries no absolute information), so the blend
is implemented in its complementary-filter form

    v̇_y = v̇_y,kin + α k_c (v_y,tire − v_y)

where α ∈ [0, 1] is large when the yaw rate and its derivative are small (straight driving: trust
the tire path) and small in a maneuver (trust kinematics), as section 3.3.2 prescribes — straight
only once it has lasted ``straight_hold_s`` (deviation: at the end of a slalom the tire forces are
still settling and the inverse model's slip velocity is off by several tenths of a m/s; pulling
toward it then would leave the error behind) — and k_c
[1/s] sets how fast the tire path pulls the estimate. Below ``min_speed_m_s`` the lateral velocity
decays to zero (a car that barely moves has no side slip to speak of and kinematics divide by v_x).

Rear-axle tire path (deviation, ``axle_path``; see ``step``): v_y = l_r ψ̇ − v_x α_r from the
unsteered axle's force, α_r = F_yr / C_r (``axle_tire_model = "linear"``) or the brush tire's slip
for that force on the identified stiffness and road friction (``"brush"``, ``rear_slip_angle``:
usable up to the limit, its error growing with the tire's falling slope), fused with the kinematic
path by a Kalman filter. The filter's second state is the IMU's distance x ahead of the COG beyond
what the data sheet's mounting position has taken out (``imu_mounting``; deviation): the
accelerometer then reads a_y,COG + x ψ̈, so Eq. 3-61 integrates v_y + x ψ̇, and the tire
path, which measures v_y at the COG, sees the difference wherever the yaw rate moves
(``imu_lever_arm_std_m``; its information is weak where the tire path's own error is large: a
stiffness error looks much like a lever arm in a slalom).

Bank in the kinematic path (deviation, ``hold_bank_in_maneuvers``): the bank the road observer had
when it last saw a quiet road (``bank_observed`` in ``step``), not its current estimate. In a
maneuver that observer can only integrate the frame's roll rate, i.e. the body-roll-rate errors,
and g sin(φ_r) is the kinematic path's largest error term (1° of bank is 0.17 m/s² of v̇_y).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from vehicle_common.checks import check_ranges

from .filters import FilteredDerivative
from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters, forgetting_per_step

__all__ = ["LuGreParameters", "LateralVelocityGains", "InverseLuGreWheel", "LateralVelocityInputs",
           "LateralVelocityEstimator",
           "rear_slip_angle"]


# Below min_speed_m_s v̂_y decays to 0 with this time constant (a slow car has no lateral velocity
# worth estimating, and neither path is defined at v_x = 0).
STANDSTILL_DECAY_S = 0.2


@dataclass(frozen=True)
class LuGreParameters:
    """1-D LuGre tire (Table 5.4), the same for the four tires."""

    sigma0_per_m: float = 100.0
    sigma1_s_per_m: float = 0.8
    # σ2 (viscous friction) is neglected, as the thesis does (its contribution is small): the
    # inverse model of Eqs. 3-63…3-71 has no σ2 term, so it is no parameter either.
    k_per_m: float = 18.0
    mu_coulomb: float = 1.1
    mu_static: float = 1.4
    stribeck_velocity_m_s: float = 3.0  # v_s of Eq. 3-65 (not in Table 5.4: chosen)

    RANGES = (
        ("sigma0_per_m", 1.0, 1e5), ("sigma1_s_per_m", 1e-3, 100.0),
        ("k_per_m", 0.0, 1e3), ("mu_coulomb", 0.01, 3.0),
        ("mu_static", 0.01, 3.0), ("stribeck_velocity_m_s", 0.01, 100.0)
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "LuGre parameter")


@dataclass(frozen=True)
class LateralVelocityGains:
    forgetting: float = 0.98  # λ of Eqs. 3-73, 3-74, per 5 ms (SAMPLE_TIME_S)
    adhesion: float = 1.0  # ϑ of Eq. 3-63 (road adhesion level)
    slip_velocity_limit_m_s: float = 5.0  # |v_r| bound
    blend_straight: float = 1.0  # α when driving straight
    blend_maneuver: float = 0.0  # α in a maneuver (the inverse LuGre tire path is too soft in maneuvers)
    yaw_rate_threshold_rad_s: float = 0.05
    yaw_accel_threshold_rad_s2: float = 0.2
    yaw_accel_filter_s: float = 0.05
    correction_per_s: float = 2.0  # k_c
    min_speed_m_s: float = 1.0
    min_load_n: float = 300.0  # wheels below it are not used by the tire path
    straight_hold_s: float = 0.6  # straight driving must last this long before the tire path is trusted
    hold_bank_in_maneuvers: bool = True  # the kinematic path keeps the last bank observed on a quiet road
    # Rear-axle tire path: v_y = l_r ψ̇ − v_x F_yr / C_r fused by a scalar Kalman filter.
    axle_path: bool = True
    axle_process_noise_m2_s3: float = 0.04  # growth rate of the kinematic path's variance ((0.2 m/s²)² per s)
    axle_noise_m_s: float = 0.05  # the rear-axle path's noise floor
    axle_stiffness_floor: float = 0.1  # least relative uncertainty granted to an identified stiffness
    axle_error_correlation_s: float = 1.0  # the path's error is a bias (stiffness), not white: its time scale
    axle_yaw_accel_noise_m_s_per_rad_s2: float = 3.0  # transients (tire lag, the force split), per |ψ̈|
    # The IMU's unknown longitudinal distance ahead of the COG, x: its a_y reads a_y,COG + x ψ̈, so the
    # kinematic path integrates v_y + x ψ̇ (``step``). Identified by the rear-axle path's Kalman
    # filter as a second state, from this prior 1σ [m] (0: the IMU is taken to sit at the COG).
    imu_lever_arm_std_m: float = 0.3
    imu_lever_arm_limit_m: float = 1.5  # |x̂| bound
    # The rear tire's slip from its force: "linear" (α = F / C, its error growing towards the peak)
    # or "brush" (a saturating tire on the identified stiffness and road friction, ``rear_slip_angle``)
    axle_tire_model: str = "linear"
    axle_max_utilisation: float = 0.8  # linear tire: |F_r| / F_zr beyond which it is not used at all
    axle_utilisation_scale: float = 0.5  # linear tire: u0, its relative error grows as (|F_r| / F_zr / u0)²
    # brush tire: used up to this share of the friction the lateral force may use, √((μ F_z)² − F_x²)
    axle_brush_max_utilisation: float = 0.95
    # brush tire: the relative error of its saturation correction α − F / C (its shape is not the tire's)
    axle_brush_shape_error: float = 0.5

    RANGES = (
        ("forgetting", 0.5, 1.0), ("adhesion", 0.01, 2.0),
        ("slip_velocity_limit_m_s", 0.01, 100.0), ("blend_straight", 0.0, 1.0), ("blend_maneuver", 0.0, 1.0),
        ("yaw_rate_threshold_rad_s", 0.0, 10.0), ("yaw_accel_threshold_rad_s2", 0.0, 100.0),
        ("yaw_accel_filter_s", 1e-3, 1.0), ("correction_per_s", 0.0, 100.0),
        ("min_speed_m_s", 0.0, 20.0),
        ("min_load_n", 0.0, 1e5), ("straight_hold_s", 0.0, 10.0),
        ("axle_process_noise_m2_s3", 1e-8, 100.0), ("axle_noise_m_s", 1e-4, 10.0),
        ("axle_stiffness_floor", 0.0, 10.0), ("axle_max_utilisation", 0.0, 3.0),
        ("axle_utilisation_scale", 0.01, 10.0), ("axle_error_correlation_s", 0.0, 100.0),
        ("axle_brush_max_utilisation", 0.05, 0.999), ("axle_brush_shape_error", 0.0, 10.0),
        ("axle_yaw_accel_noise_m_s_per_rad_s2", 0.0, 100.0), ("imu_lever_arm_std_m", 0.0, 5.0),
        ("imu_lever_arm_limit_m", 0.0, 5.0),
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "lateral-velocity gain")
        if self.axle_tire_model not in ("brush", "linear"):
            raise ValueError(f"lateral-velocity gain axle_tire_model={self.axle_tire_model!r} must be "
                             "'brush' or 'linear'")


def rear_slip_angle(force: float, load: float, stiffness: float, mu: float, longitudinal: float = 0.0) -> float | None:
    """Slip angle [rad] of an axle's brush tire (Pacejka, *Tire and Vehicle Dynamics*, 3.2.2) giving
    lateral ``force`` [N] at ``load`` [N] on a road of friction ``mu``, with cornering ``stiffness``
    C [N/rad] and the ``longitudinal`` force [N] using part of the grip; None past its peak.

    The brush tire's force, with z = C tan α and F_max the friction the lateral force may use,
    F_max = √((μ F_z)² − F_x²) (the friction ellipse of a circle), is for |z| < 3 F_max

        F = z − z |z| / (3 F_max) + z³ / (27 F_max²) = F_max sgn(z) (1 − (1 − |z| / (3 F_max))³),

    so with u = |F| / F_max, z = 3 F_max (1 − (1 − u)^(1/3)) sgn(F): the linear F / C for u → 0,
    growing without bound towards the peak (u → 1), where the slip is no longer told by the force.
    """
    grip = mu * load
    available = math.sqrt(max(grip * grip - longitudinal * longitudinal, 0.0))
    if available <= 0.0 or stiffness <= 0.0:
        return None
    u = abs(force) / available
    if u >= 1.0:
        return None
    z = 3.0 * available * (1.0 - (1.0 - u) ** (1.0 / 3.0))
    return math.atan(math.copysign(z, force) / stiffness)


class InverseLuGreWheel:
    """One wheel's inverse LuGre model: v_r [m/s] from F_y, F_z and the rolling speed.

    Deviation from Eqs. 3-68…3-74 (identifying both Ψ1 and Ψ2 by RLS): the LuGre state settles
    in 1/(K |R ω| + σ0 |v_r| / g) ≈ 4 ms, so z' hardly varies while Ψ is constant, and the two
    regressors [1, z'] are collinear: the RLS trades Ψ2 against Ψ1 and v_r is biased (measured
    in ``test_inverse_lugre_recovers_slip_velocity``). Ψ2 is known from the model up to the
    adhesion ϑ, Ψ2 = −σ0 |v_r| / (ϑ g(v_r)) with g of Eq. 3-65, so it is evaluated at the previous
    estimate and the one remaining parameter Ψ1 = −v_r = y − Ψ2 z' is estimated by least squares
    with the same forgetting factor λ (for one constant parameter that is the exponentially
    weighted mean).
    """

    def __init__(self, tire: LuGreParameters, gains: LateralVelocityGains) -> None:
        self.tire, self.gains = tire, gains
        self.reset()

    def reset(self) -> None:
        self.z = 0.0
        self.slip_velocity = 0.0
        self.weight = 0.0  # Σ λ^k, the least-squares normaliser
        self._dt = math.nan  # the step size the bristle decay is for

    def step(self, fy: float, fz: float, rolling_speed: float, dt: float) -> float:
        t, g = self.tire, self.gains
        if dt != self._dt:  # the bristle's decay over one step, recomputed only when the step size changes
            self._dt = dt
            self._bristle_decay = math.exp(-t.sigma0_per_m * dt / t.sigma1_s_per_m)
            self._forgetting = forgetting_per_step(g.forgetting, dt)
        sigma0 = t.sigma0_per_m
        mu = fy / fz
        if not -2.0 <= mu <= 2.0:  # clipped to ±2 (NaN → 2, as max(−2, min(2, ·)) would)
            mu = -2.0 if mu < -2.0 else 2.0
        target = mu / sigma0
        z_new = target + (self.z - target) * self._bristle_decay  # σ1 ż' + σ0 z' = μ
        z_dot = (mu - sigma0 * z_new) / t.sigma1_s_per_m
        self.z = z_new
        y = z_dot + t.k_per_m * abs(rolling_speed) * z_new  # Eq. 3-69
        v_prev = self.slip_velocity
        speed = abs(v_prev)
        decay = math.exp(-math.sqrt(speed / t.stribeck_velocity_m_s))
        stribeck = t.mu_coulomb + (t.mu_static - t.mu_coulomb) * decay  # g(v_r), Eq. 3-65
        psi2 = -sigma0 * speed / (g.adhesion * stribeck)  # Eq. 3-70, second entry
        raw = psi2 * z_new - y  # v_r = −Ψ1 = Ψ2 z' − y
        weight = self.weight = self._forgetting * self.weight + 1.0
        v_r = v_prev + (raw - v_prev) / weight  # recursive weighted least squares of a constant
        limit = g.slip_velocity_limit_m_s
        if not -limit <= v_r <= limit:  # NaN → the limit, as max(−l, min(l, ·)) would
            v_r = -limit if v_r < -limit else limit
        self.slip_velocity = v_r
        return v_r


@dataclass(slots=True)
class LateralVelocityInputs:
    """What ``LateralVelocityEstimator.step`` reads of a step (the composition refills one each step)."""

    ay_road: float = 0.0  # road-plane specific force [m/s²]
    yaw_rate: float = 0.0  # [rad/s]
    vx: float = 0.0  # the previous step's v̂_x [m/s]
    fy: Sequence[float] = (0.0, 0.0, 0.0, 0.0)  # the previous step's tire forces [N]
    fz: Sequence[float] = (0.0, 0.0, 0.0, 0.0)
    omega: Sequence[float] = (0.0, 0.0, 0.0, 0.0)  # wheel speeds [rad/s]
    delta: float = 0.0  # road-wheel angle [rad]
    bank: float = 0.0  # the previous step's road angles [rad]
    grade: float = 0.0
    bank_observed: bool = True  # the road observer's bank comes from its quasi-static angle now
    rear_stiffness: float = 0.0  # the rear axle's cornering stiffness to use [N/rad] (0: none)
    rear_stiffness_relative_std: float = 1.0
    fx_rear: float = 0.0  # the rear axle's longitudinal force [N]
    kinematic_rate: float | None = None  # v̇_y to integrate through a lateral fault (None: its own)
    mu: float = 1.0  # the road friction estimate and its σ
    mu_std: float = 0.3
    fy_rear_std: float = 0.0  # the rear tires' lateral-force σ [N]


class LateralVelocityEstimator:
    def __init__(self, vehicle: VehicleModelParameters, tire: LuGreParameters | None = None,
                 gains: LateralVelocityGains | None = None) -> None:
        self.vehicle = vehicle
        self.tire = tire or LuGreParameters()
        self.gains = g = gains or LateralVelocityGains()
        self.wheels = [InverseLuGreWheel(self.tire, g) for _ in range(4)]
        self.yaw_accel = FilteredDerivative(g.yaw_accel_filter_s)
        self.reset()

    def reset(self) -> None:
        for w in self.wheels:
            w.reset()
        self.yaw_accel.reset()
        self.vy = 0.0  # v̂_y at the COG (the output)
        self.vy_imu = 0.0  # the kinematic state: v_y at the IMU, v_y + x ψ̇
        self.lever_arm = 0.0  # x̂ [m]
        self.lever_arm_variance = self.gains.imu_lever_arm_std_m ** 2
        self.covariance_vy_lever = 0.0  # cov(v_y,IMU, x) [m²/s]
        self.yaw_rate = 0.0
        self.vy_tire = 0.0
        self.blend = 0.0
        self.straight_time = 0.0
        self.bank = 0.0
        self.variance = 1.0  # of v̂_y [m²/s²] (the rear-axle path's Kalman filter)
        self.vy_axle = 0.0

    @property
    def slip_velocity(self) -> list[float]:
        return [w.slip_velocity for w in self.wheels]

    def reseed(self, vy: float) -> None:
        """Restart v̂_y from ``vy`` [m/s] (a sound value from before a lateral sensor fault)."""
        self.vy = vy
        self.vy_imu = vy + self.lever_arm * self.yaw_rate

    def step(self, inputs: LateralVelocityInputs, dt: float) -> float:
        """v̂_y [m/s]. ``bank_observed``: the road observer's bank comes from its quasi-static angle
        now (the road is quiet); otherwise, with ``hold_bank_in_maneuvers``, the last such bank is used.
        ``rear_stiffness`` [N/rad] and its relative standard deviation feed the rear-axle path.
        ``kinematic_rate`` [m/s²], when given, stands in for Eq. 3-61's v̇_y,kin (a lateral sensor
        fault: the composition's single-track model predicts instead).

        Rear-axle path (``axle_path``; not in the thesis): the unsteered axle's slip angle
        α_r = −(v_y − l_r ψ̇)/v_x = F_yr / C_r gives v_y,r = l_r ψ̇ − v_x F_yr / C_r, with variance
        σ² = σ0² + (v_x α_r s)², s = s_C + (u / u0)² for a stiffness known to s_C (relative) at the
        axle's utilisation u = |F_r| / F_zr, F_r = (F_xr, F_yr) (the linear tire's error grows
        towards the peak, and a driving or braking force uses the same grip: combined slip), plus
        ``axle_yaw_accel_noise_m_s_per_rad_s2`` × |ψ̈| in transients (tire lag, the axle split). That
        error is a bias lasting ``axle_error_correlation_s``, so each sample's variance is σ² times
        that time over the step (else 200 samples a second of one bias would be believed). A scalar Kalman filter on
        v̂_y predicts with the kinematic path (variance growing at q) and updates with v_y,r, so
        the tire path weighs in by its uncertainty: fully when straight (α_r ≈ 0), little in a hard
        turn on an unidentified stiffness. Not at all with |F_r| / F_zr above ``axle_max_utilisation``.
        The gate is the combined utilisation, not the slip detector's gripping rear wheels (the
        lateral-force estimates hold while the wheels spin) nor |a_x| (a path kept out of every
        straight acceleration would enter the next slalom on its initial variance and take its
        first samples at full gain). Until the stiffness identification has 0.5 s of excitation
        the path uses the prior stiffness (``CorneringStiffnessIdentification.rear_for_use``): a
        slalom's first swing can throw the RLS to a bound, and a path that believed it would
        carry that error. With the kinematic path alone, a bank the road observer made out of a
        maneuver and the tire path's lag both stay in v̂_y; the rear-axle path removes most of
        both on the drawn worlds. ``axle_path = False`` restores the thesis's path alone."""
        ay_road, yaw_rate, vx, fy, fz = inputs.ay_road, inputs.yaw_rate, inputs.vx, inputs.fy, inputs.fz
        omega, delta, bank, grade = inputs.omega, inputs.delta, inputs.bank, inputs.grade
        bank_observed, rear_stiffness = inputs.bank_observed, inputs.rear_stiffness
        rear_stiffness_relative_std, fx_rear = inputs.rear_stiffness_relative_std, inputs.fx_rear
        kinematic_rate, mu, mu_std, fy_rear_std = inputs.kinematic_rate, inputs.mu, inputs.mu_std, inputs.fy_rear_std
        v, g = self.vehicle, self.gains
        psi_dd = self.yaw_accel.step(yaw_rate, dt)
        if bank_observed or not g.hold_bank_in_maneuvers:
            self.bank = bank
        radius = v.effective_radius_m
        lf, lr = v.cog_to_front_axle_m, v.cog_to_rear_axle_m
        half = (0.5 * v.track_front_m, -0.5 * v.track_front_m, 0.5 * v.track_rear_m, -0.5 * v.track_rear_m)
        c, s = math.cos(delta), math.sin(delta)
        vy_sum, used = 0.0, 0
        for i in range(4):
            if fz[i] < g.min_load_n:
                continue
            v_r = self.wheels[i].step(fy[i], fz[i], radius * omega[i], dt)
            vx_i = vx - yaw_rate * half[i]  # the corner's longitudinal velocity
            if i < 2:
                vy_wheel = (v_r + vx_i * s) / c  # Eq. 3-66
                vy_sum += vy_wheel - yaw_rate * lf  # Eq. 3-75
            else:
                vy_sum += v_r + yaw_rate * lr  # Eq. 3-76 (δ = 0 at the rear)
            used += 1
        if used:
            self.vy_tire = vy_sum / used
        self.yaw_rate = yaw_rate
        if abs(vx) < g.min_speed_m_s:
            self.vy *= math.exp(-dt / STANDSTILL_DECAY_S)
            self.vy_imu = self.vy + self.lever_arm * yaw_rate
            return self.vy
        straight = abs(yaw_rate) < g.yaw_rate_threshold_rad_s and abs(psi_dd) < g.yaw_accel_threshold_rad_s2
        self.straight_time = self.straight_time + dt if straight else 0.0
        self.blend = g.blend_straight if straight and self.straight_time >= g.straight_hold_s else g.blend_maneuver
        if kinematic_rate is None:
            vy_dot_kin = ay_road - yaw_rate * vx - GRAVITY_M_S2 * math.cos(grade) * math.sin(self.bank)  # Eq. 3-61
        else:
            vy_dot_kin = kinematic_rate
        correction = self.blend * g.correction_per_s * (self.vy_tire - self.vy) if used else 0.0
        # The kinematic path at the IMU: d/dt (v_y + x ψ̇) = a_y,IMU − ψ̇ v_x (Eq. 3-61 with the
        # accelerometer's a_y,COG + x ψ̈); the output is v_y = (v_y + x ψ̇) − x̂ ψ̇.
        self.vy_imu += dt * (vy_dot_kin + correction)  # Eq. 3-62, complementary form
        self.variance += g.axle_process_noise_m2_s3 * dt
        if g.axle_path and rear_stiffness > 0.0 and fz[2] >= g.min_load_n and fz[3] >= g.min_load_n:
            self._axle_update(yaw_rate, vx, dt, fy[2] + fy[3], fz[2] + fz[3], rear_stiffness,
                              rear_stiffness_relative_std, fx_rear, psi_dd, mu, mu_std, fy_rear_std)
        bound = 0.5 * abs(vx) + 1.0
        vy = self.vy_imu - self.lever_arm * yaw_rate
        if not -bound <= vy <= bound:
            vy = max(-bound, min(bound, vy))
            self.vy_imu = vy + self.lever_arm * yaw_rate
        self.vy = vy
        return self.vy

    def _axle_update(self, yaw_rate: float, vx: float, dt: float, fyr: float, fzr: float,
                     rear_stiffness: float, rear_stiffness_relative_std: float, fx_rear: float,
                     psi_dd: float, mu: float = 1.0, mu_std: float = 0.3, fy_rear_std: float = 0.0) -> None:
        """The rear-axle path's Kalman update of the state (v_y + x ψ̇, x) (``step``'s docstring):
        the path measures v_y at the COG, v_y,r = (v_y + x ψ̇) − x ψ̇, H = [1, −ψ̇]; x is seen
        wherever the yaw rate varies while the tire is in its usable range."""
        g = self.gains
        lr = self.vehicle.cog_to_rear_axle_m
        relative = max(rear_stiffness_relative_std, g.axle_stiffness_floor)
        if g.axle_tire_model == "brush":
            brush = self._brush_slip(vx, fyr, fzr, rear_stiffness, relative, fx_rear, mu, mu_std, fy_rear_std)
            if brush is None:
                return  # at or past the peak: the force no longer tells the slip
            alpha_r, spread = brush
        else:
            force = math.hypot(fx_rear, fyr)  # combined slip: driving or braking force uses the tire's grip too
            if force > g.axle_max_utilisation * fzr:
                return  # near the peak: the linear tire does not hold
            alpha_r = fyr / rear_stiffness
            utilisation = force / fzr / g.axle_utilisation_scale
            spread = vx * alpha_r * (relative + utilisation * utilisation)
        self.vy_axle = lr * yaw_rate - vx * alpha_r
        transient = g.axle_yaw_accel_noise_m_s_per_rad_s2 * psi_dd
        # Per sample: the error persists for ~axle_error_correlation_s, so 200 samples a second
        # of it are worth one sample per correlation time, not 200 independent ones.
        noise = (g.axle_noise_m_s * g.axle_noise_m_s + spread * spread + transient * transient) * max(
            1.0, g.axle_error_correlation_s / dt)
        p11, p12, p22 = self.variance, self.covariance_vy_lever, self.lever_arm_variance
        h2 = -yaw_rate if g.imu_lever_arm_std_m > 0.0 else 0.0
        ph1, ph2 = p11 + p12 * h2, p12 + p22 * h2  # P Hᵀ
        innovation_variance = ph1 + h2 * ph2 + noise
        k1, k2 = ph1 / innovation_variance, ph2 / innovation_variance
        innovation = self.vy_axle - (self.vy_imu + h2 * self.lever_arm)
        self.vy_imu += k1 * innovation
        limit = g.imu_lever_arm_limit_m
        self.lever_arm = max(-limit, min(limit, self.lever_arm + k2 * innovation))
        self.variance = p11 - k1 * ph1
        self.covariance_vy_lever = p12 - k1 * ph2
        self.lever_arm_variance = p22 - k2 * ph2

    def _brush_slip(self, vx: float, fyr: float, fzr: float, stiffness: float, relative: float, fx_rear: float,
                    mu: float, mu_std: float, fy_rear_std: float) -> tuple[float, float] | None:
        """The brush path's α_r (``rear_slip_angle``) and the 1σ [m/s] of v_x α_r, or None
        beyond ``axle_brush_max_utilisation``: the stiffness's relative error on α, the friction's
        1σ (α at μ − σ_μ), the force estimate's 1σ through the tire's local slope dα/dF =
        1 / (C (1 − u)^(2/3)), and ``axle_brush_shape_error`` of the saturation correction."""
        g = self.gains
        grip = mu * fzr
        available = math.sqrt(max(grip * grip - fx_rear * fx_rear, 0.0))
        if available <= 0.0 or abs(fyr) > g.axle_brush_max_utilisation * available:
            return None
        alpha = rear_slip_angle(fyr, fzr, stiffness, mu, fx_rear)
        # the friction's error on the side that saturates the tire sooner (α grows without bound there)
        alpha_mu = rear_slip_angle(fyr, fzr, stiffness, max(mu - mu_std, 0.05), fx_rear)
        if alpha is None or alpha_mu is None:
            return None
        u = abs(fyr) / available
        slope = 1.0 / (stiffness * (1.0 - u) ** (2.0 / 3.0))
        linear = fyr / stiffness
        return alpha, vx * math.sqrt((alpha * relative) ** 2 + (alpha - alpha_mu) ** 2 + (slope * fy_rear_std) ** 2
                                     + (g.axle_brush_shape_error * (alpha - linear)) ** 2)
