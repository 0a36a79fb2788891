"""Lateral tire forces: random-walk UKF on the axle forces (thesis section 3.2.3, Eqs. 3-30…3-50,
Appendix I, Table 5.2), EKF alternative, distribution to the wheels by vertical load.

States (Eqs. 3-30…3-32): the corrections to a load-proportional first guess,

    x1 = F_yf − F̂_yf,temp,   x2 = F_yr − F̂_yr,temp,
    F̂_yf,temp = m f_y (F̂_zfl + F̂_zfr) / ΣF̂_z,   F̂_yr,temp = m f_y (F̂_zrl + F̂_zrr) / ΣF̂_z   (3-33, 3-34)

with random-walk dynamics X(k+1) = X(k) + w(k) (Eqs. 3-35, 3-43). Measurements, from the bicycle
model (Eqs. 3-36…3-38) and Eq. 3-41 with its erratum fixed (row 2 uses F̂_yf,temp, so that row 2
of Eq. 3-42 follows):

    y1 = m f_x + F_drag − (F_xf cos δ + F_xr − F̂_yf,temp sin δ)          = −x1 sin δ
    y2 = m f_y − (F̂_yf,temp cos δ + F̂_yr,temp + F_xf sin δ)              =  x1 cos δ + x2
    y3 = I_zz ψ̈ − M_x − ((F̂_yf,temp cos δ + F_xf sin δ) L_f − F̂_yr,temp L_r) = x1 L_f cos δ − x2 L_r

(Eq. 3-42 / 3-45: y = C(δ) X). f_x, f_y are the road-plane specific forces (the accelerometer
turned by the estimated roll and pitch; it measures the non-gravitational force per mass, so no
gravity term appears). Two known terms the thesis's bicycle model leaves out are added: the drag
F_drag = ½ ρ C_d A v_x² in row 1 and the yaw moment of the left-right longitudinal force
difference M_x = (e_f/2)(F_xfr − F_xfl) cos δ + (e_r/2)(F_xrr − F_xrl) in row 3.

Yaw acceleration ψ̈: the filtered derivative s/(τ s + 1) of the measured yaw rate (τ =
``yaw_accel_filter_s``), the only source a stock sensor set offers (a gap in the thesis).

Observability (Eq. 3-46): O = [C; C A] with A = I has rank 2 for every δ (rows 2 and 3 of C are
independent whenever L_f cos δ + L_r ≠ 0); ``observability_rank`` checks it.

UKF (Appendix I): 2n + 1 scaled sigma points with λ = n(α² − 1) + α² ε (AI-7), i.e. Merwe's
points with κ = ε; weights W0m = λ/(n+λ), W0c = λ/(n+λ) + (1 − α² + β) (AI-12, erratum fixed),
Wi = 1/(2(n+λ)); the sigma points are redrawn from the predicted covariance before the update
(AI-14). The square root is the upper Cholesky factor, rows taken as the spread directions.

Per wheel (Eqs. 3-47…3-50): each axle force is split between left and right in proportion to the
wheels' vertical loads.

Noise (deviation from Table 5.2's Q_Fy = 0.01 I, R_Fy = 1e-4 I, tuning constants whose P says
nothing about the error): R is what the sensors' data sheets put into each balance
(``LateralForceNoise``) — m σ_a in rows 1 and 2 (σ_a the accelerometer's per-sample noise), I_zz σ_ψ̈
in row 3 (the gyro's noise through the filtered derivative, ``derivative_noise_std``), the F_x
estimates' relative error where they enter, the yaw inertia's on I_zz ψ̈ — recomputed every step;
Q is the rate at which the axle forces leave the load-proportional split, a random walk
(``axle_force_walk_n_per_sqrt_s``, the model's own error). The normalised innovation squared
νᵀ S⁻¹ ν of each update is kept (``nis``) for the consistency tests.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from vehicle_common.checks import check_ranges

from .filters import FilteredDerivative
from .sensor_specification import SensorSpec, white_noise_std
from .vehicle_data_sheet import VehicleModelParameters, air_drag_n

__all__ = ["LateralForceGains", "LateralForceNoise", "derivative_noise_std", "UnscentedKalmanFilter2",
           "ExtendedKalmanFilter2", "LateralForceEstimator",
           "measurement_matrix", "measurement_residual", "observability_rank"]

Vector = Sequence[float]


@dataclass(frozen=True)
class LateralForceGains:
    """Table 5.2 parameters, plus the initial covariance and bounds it leaves open."""

    method: str = "ukf"  # "ukf" or "ekf"
    alpha: float = 0.5  # α_Fy
    epsilon: float = 0.1  # ε_Fy (κ of Merwe's points)
    beta: float = 2.0  # β_Fy
    # Q_Fy: how fast each axle force leaves the load-proportional split, as a random walk [N/√s]
    # (module docstring: R comes from the sensors' data sheets)
    axle_force_walk_n_per_sqrt_s: float = 2000.0
    initial_covariance_n2: float = 1e6  # P_0 = p0 I
    yaw_accel_filter_s: float = 0.02  # τ of the yaw-acceleration derivative
    state_limit_n: float = 30000.0  # |x| bound

    RANGES = (("alpha", 1e-4, 1.0), ("epsilon", 0.0, 10.0), ("beta", 0.0, 10.0),
              ("axle_force_walk_n_per_sqrt_s", 1e-3, 1e7), ("initial_covariance_n2", 1e-6, 1e14),
              ("yaw_accel_filter_s", 1e-3, 1.0), ("state_limit_n", 1.0, 1e6))

    def __post_init__(self) -> None:
        if self.method not in ("ukf", "ekf"):
            raise ValueError(f"lateral-force gain method={self.method!r} must be 'ukf' or 'ekf'")
        check_ranges(self, self.RANGES, "lateral-force gain")


@dataclass(frozen=True)
class LateralForceNoise:
    """What the balances' measurement noise is made of (``from_specification``), all 1σ."""

    accel_noise_density_m_s2_per_sqrt_hz: float = 0.005
    gyro_noise_density_rad_s_per_sqrt_hz: float = 2e-4
    longitudinal_force_relative_std: float = 0.025  # of the F_x estimates (torque gain, radius)
    yaw_inertia_relative_std: float = 0.06
    imu_position_std_m: float = 0.25  # each lever-arm coordinate's: a_x, a_y read ω̇ × δ + ω × (ω × δ)

    @classmethod
    def from_specification(cls, sensors: SensorSpec, radius_relative_std: float, inertia_relative_std: float,
                           imu_position_std_m: float) -> LateralForceNoise:
        return cls(sensors.accel_noise_density_m_s2_per_sqrt_hz, sensors.gyro_noise_density_rad_s_per_sqrt_hz,
                   math.hypot(sensors.torque_gain_relative_std, radius_relative_std), inertia_relative_std,
                   imu_position_std_m)


def derivative_noise_std(sample_std: float, time_constant_s: float, dt: float) -> float:
    """1σ of ``filters.FilteredDerivative``'s output for white input noise of ``sample_std`` per
    sample: with α = 1 − exp(−Δt / τ), the low-pass y has variance α σ² / (2 − α), the step
    u_k − y_(k−1) 2 σ² / (2 − α), so d = α (u_k − y_(k−1)) / Δt has σ √(2 / (2 − α)) α σ / Δt."""
    alpha = 1.0 - math.exp(-dt / time_constant_s)
    return math.sqrt(2.0 / (2.0 - alpha)) * alpha * sample_std / dt


def measurement_matrix(delta: float, lf: float, lr: float) -> list[Vector]:
    """C(δ) of Eq. 3-45."""
    c, s = math.cos(delta), math.sin(delta)
    return [[-s, 0.0], [c, 1.0], [lf * c, -lr]]


def measurement_residual(vehicle: VehicleModelParameters, ax_road: float, ay_road: float, yaw_accel: float,
                         delta: float, vx: float, fx: Sequence[float], mass: float, fyf_temp: float,
                         fyr_temp: float) -> Vector:
    """y of Eq. 3-41: what the body equations 3-36…3-38 leave of the specific forces and the yaw
    acceleration once the F_x estimates and the temporary F_y split (Eqs. 3-33, 3-34) are taken
    out. With the true axle forces F_y, y = C(δ) (F_y − F_y,temp) exactly (Eq. 3-42); row 2 uses
    F̂_yf,temp (an erratum of the thesis), and drag and the left-right F_x yaw moment are included."""
    v = vehicle
    lf, lr = v.cog_to_front_axle_m, v.cog_to_rear_axle_m
    c, s = math.cos(delta), math.sin(delta)
    fxf = fx[0] + fx[1]
    fxr = fx[2] + fx[3]
    may = mass * ay_road
    drag = air_drag_n(v, vx)
    moment_x = 0.5 * v.track_front_m * (fx[1] - fx[0]) * c + 0.5 * v.track_rear_m * (fx[3] - fx[2])
    return [
        mass * ax_road + drag - (fxf * c + fxr - fyf_temp * s),  # Eq. 3-41, row 1
        may - (fyf_temp * c + fyr_temp + fxf * s),  # row 2 (erratum: F̂_yf,temp)
        v.yaw_inertia_kg_m2 * yaw_accel - moment_x - ((fyf_temp * c + fxf * s) * lf - fyr_temp * lr),  # row 3
    ]


def observability_rank(delta: float, lf: float, lr: float, tol: float = 1e-9) -> int:
    """Rank of O = [C; C A], A = I (Eq. 3-46), by its 2×2 minors."""
    rows = measurement_matrix(delta, lf, lr) * 2
    best = 0.0
    for i in range(len(rows)):
        for j in range(i + 1, len(rows)):
            best = max(best, abs(rows[i][0] * rows[j][1] - rows[i][1] * rows[j][0]))
    if best > tol:
        return 2
    return 1 if any(abs(v) > tol for row in rows for v in row) else 0


def _inverse3(a: Sequence[Vector]) -> list[Vector]:
    """Inverse of a symmetric positive-definite 3×3 matrix by its adjugate."""
    (a11, a12, a13), (_, a22, a23), (_, _, a33) = a
    c11 = a22 * a33 - a23 * a23
    c12 = a13 * a23 - a12 * a33
    c13 = a12 * a23 - a13 * a22
    c22 = a11 * a33 - a13 * a13
    c23 = a12 * a13 - a11 * a23
    c33 = a11 * a22 - a12 * a12
    det = a11 * c11 + a12 * c12 + a13 * c13
    inv = 1.0 / det
    return [[c11 * inv, c12 * inv, c13 * inv], [c12 * inv, c22 * inv, c23 * inv], [c13 * inv, c23 * inv, c33 * inv]]


class UnscentedKalmanFilter2:
    """UKF for a 2-state random walk X(k+1) = X(k) + w with a measurement y = h(X) (Appendix I)."""

    def __init__(self, alpha: float, beta: float, kappa: float, q: float, r: Vector, x0: Vector, p0: float
                 ) -> None:
        n = 2
        self.lam = alpha * alpha * (n + kappa) - n  # AI-7 with κ = ε
        self.wm0 = self.lam / (n + self.lam)  # AI-11
        self.wc0 = self.wm0 + (1.0 - alpha * alpha + beta)  # AI-12 (erratum fixed)
        self.wi = 0.5 / (n + self.lam)  # AI-13
        self.q, self.r, self.x0, self.p0 = q, list(r), list(x0), p0
        self.reset()

    def reset(self) -> None:
        self.x = list(self.x0)
        self.p = [[self.p0, 0.0], [0.0, self.p0]]
        self.nis = 0.0  # the last update's νᵀ S⁻¹ ν

    def sigma_points(self) -> tuple[tuple[float, float, float], tuple[tuple[float, float], ...]]:
        """(u11, u12, u22), (χ1, χ2, χ3, χ4): the upper Cholesky factor of (n + λ) P, whose rows
        u1 = (u11, u12), u2 = (0, u22) are the spread directions, and the points x + u1, x + u2,
        x − u1, x − u2 (χ0 = x) (AI-5, AI-6, AI-14)."""
        p = self.p
        scale = 2.0 + self.lam
        u11 = math.sqrt(scale * p[0][0])
        u12 = scale * p[0][1] / u11
        u22 = math.sqrt(max(scale * p[1][1] - u12 * u12, 0.0))
        x1, x2 = self.x
        return (u11, u12, u22), ((x1 + u11, x2 + u12), (x1, x2 + u22), (x1 - u11, x2 - u12), (x1, x2 - u22))

    def predict(self) -> None:
        """AI-8…AI-10 with f = identity; then the sigma points are redrawn (AI-14).

        Written out for the five points of n = 2 (it runs every sample)."""
        (x1, x2), (_, points) = self.x, self.sigma_points()
        wm0, wc0, wi = self.wm0, self.wc0, self.wi
        m1 = wm0 * x1 + wi * (points[0][0] + points[1][0] + points[2][0] + points[3][0])  # AI-8
        m2 = wm0 * x2 + wi * (points[0][1] + points[1][1] + points[2][1] + points[3][1])
        d1, d2 = x1 - m1, x2 - m2
        p11, p12, p22 = wc0 * d1 * d1, wc0 * d1 * d2, wc0 * d2 * d2  # AI-9
        for s1, s2 in points:
            d1, d2 = s1 - m1, s2 - m2
            p11 += wi * d1 * d1
            p12 += wi * d1 * d2
            p22 += wi * d2 * d2
        self.x = [m1, m2]
        q = self.q
        self.p = [[p11 + q, p12], [p12, p22 + q]]  # AI-10

    def update(self, y: Vector, h: Callable[[Vector], Vector]) -> None:
        """AI-14…AI-21, written out for five sigma points and three measurements."""
        x1, x2 = self.x
        (u11, u12, u22), (chi1, chi2, chi3, chi4) = self.sigma_points()
        wm0, wc0, wi = self.wm0, self.wc0, self.wi
        g0 = h((x1, x2))
        # the spread directions ±u1, ±u2 and their images
        ga, gb, gc, gd = h(chi1), h(chi2), h(chi3), h(chi4)
        spread = ((u11, u12, ga), (0.0, u22, gb), (-u11, -u12, gc), (0.0, -u22, gd))
        ym0 = wm0 * g0[0] + wi * (ga[0] + gb[0] + gc[0] + gd[0])  # AI-16
        ym1 = wm0 * g0[1] + wi * (ga[1] + gb[1] + gc[1] + gd[1])
        ym2 = wm0 * g0[2] + wi * (ga[2] + gb[2] + gc[2] + gd[2])
        # the centre point: its state deviation is 0, so it adds to S only (AI-17, AI-18)
        e0, e1, e2 = g0[0] - ym0, g0[1] - ym1, g0[2] - ym2
        s00, s01, s02 = wc0 * e0 * e0, wc0 * e0 * e1, wc0 * e0 * e2
        s11, s12, s22 = wc0 * e1 * e1, wc0 * e1 * e2, wc0 * e2 * e2
        c00 = c01 = c02 = c10 = c11 = c12 = 0.0  # Pxy
        for dx1, dx2, gk in spread:
            e0, e1, e2 = gk[0] - ym0, gk[1] - ym1, gk[2] - ym2
            s00 += wi * e0 * e0
            s01 += wi * e0 * e1
            s02 += wi * e0 * e2
            s11 += wi * e1 * e1
            s12 += wi * e1 * e2
            s22 += wi * e2 * e2
            a, b = wi * dx1, wi * dx2
            c00 += a * e0
            c01 += a * e1
            c02 += a * e2
            c10 += b * e0
            c11 += b * e1
            c12 += b * e2
        r = self.r
        s = [[s00 + r[0], s01, s02], [s01, s11 + r[1], s12], [s02, s12, s22 + r[2]]]
        _gain_update(self, s, [[c00, c01, c02], [c10, c11, c12]], [y[0] - ym0, y[1] - ym1, y[2] - ym2])


class ExtendedKalmanFilter2:
    """EKF for the same model: h linearised as H = ∂h/∂X (here exactly C(δ) of Eq. 3-45)."""

    def __init__(self, q: float, r: Vector, x0: Vector, p0: float) -> None:
        self.q, self.r, self.x0, self.p0 = q, list(r), list(x0), p0
        self.reset()

    def reset(self) -> None:
        self.x = list(self.x0)
        self.p = [[self.p0, 0.0], [0.0, self.p0]]
        self.nis = 0.0  # the last update's νᵀ S⁻¹ ν

    def predict(self) -> None:
        self.p = [[self.p[0][0] + self.q, self.p[0][1]], [self.p[1][0], self.p[1][1] + self.q]]

    def update(self, y: Vector, h: Callable[[Vector], Vector], jacobian: list[Vector]) -> None:
        p = self.p
        hp = [[row[0] * p[0][0] + row[1] * p[1][0], row[0] * p[0][1] + row[1] * p[1][1]] for row in jacobian]
        s = [[hp[i][0] * jacobian[j][0] + hp[i][1] * jacobian[j][1] + (self.r[i] if i == j else 0.0)
              for j in range(3)] for i in range(3)]
        pxy = [[hp[j][i] for j in range(3)] for i in range(2)]  # P Hᵀ
        hx = h(self.x)
        _gain_update(self, s, pxy, [y[j] - hx[j] for j in range(3)])


def _gain_update(f, s: Sequence[Vector], pxy: Sequence[Vector], innovation: Vector) -> None:
    """K = Pxy S⁻¹ (AI-19); X += K ν (AI-21); P −= K S Kᵀ (AI-20).

    K S Kᵀ is computed as K Pxyᵀ (the same matrix, since K S = Pxy): with Table 5.2's R ≪ H P Hᵀ,
    S is ill-conditioned and multiplying by it again loses the small covariance entirely. The
    result is symmetrised and its diagonal kept positive (thesis 6.2: bounded states). Written out
    for 2 states and 3 measurements."""
    (i00, i01, i02), (_, i11, i12), (_, _, i22) = _inverse3(s)
    (a0, a1, a2), (b0, b1, b2) = pxy
    k00, k01, k02 = a0 * i00 + a1 * i01 + a2 * i02, a0 * i01 + a1 * i11 + a2 * i12, a0 * i02 + a1 * i12 + a2 * i22
    k10, k11, k12 = b0 * i00 + b1 * i01 + b2 * i02, b0 * i01 + b1 * i11 + b2 * i12, b0 * i02 + b1 * i12 + b2 * i22
    n0, n1, n2 = innovation
    f.nis = (n0 * (i00 * n0 + i01 * n1 + i02 * n2) + n1 * (i01 * n0 + i11 * n1 + i12 * n2)
             + n2 * (i02 * n0 + i12 * n1 + i22 * n2))  # νᵀ S⁻¹ ν
    x = f.x
    f.x = [x[0] + (k00 * n0 + k01 * n1 + k02 * n2), x[1] + (k10 * n0 + k11 * n1 + k12 * n2)]
    p = f.p
    p11 = p[0][0] - (k00 * a0 + k01 * a1 + k02 * a2)
    p22 = p[1][1] - (k10 * b0 + k11 * b1 + k12 * b2)
    p12 = p[0][1] - 0.5 * ((k00 * b0 + k10 * a0) + (k01 * b1 + k11 * a1) + (k02 * b2 + k12 * a2))
    floor = 1e-12
    f.p = [[p11 if p11 > floor else floor, p12], [p12, p22 if p22 > floor else floor]]


class LateralForceEstimator:
    """F̂_y per wheel [N] from the measured accelerations and the estimated F_x, F_z and mass."""

    def __init__(self, vehicle: VehicleModelParameters, gains: LateralForceGains | None = None,
                 noise: LateralForceNoise | None = None) -> None:
        self.vehicle = vehicle
        self.gains = g = gains or LateralForceGains()
        self.noise = noise or LateralForceNoise()
        r = [1.0] * 3  # set every step from the data sheets (``step``)
        self.filter: UnscentedKalmanFilter2 | ExtendedKalmanFilter2
        if g.method == "ukf":
            self.filter = UnscentedKalmanFilter2(g.alpha, g.beta, g.epsilon, 0.0, r, [0.0, 0.0],
                                                 g.initial_covariance_n2)
        else:
            self.filter = ExtendedKalmanFilter2(0.0, r, [0.0, 0.0], g.initial_covariance_n2)
        self.yaw_accel = FilteredDerivative(g.yaw_accel_filter_s)
        self.reset()

    def reset(self) -> None:
        self.filter.reset()
        self.yaw_accel.reset()
        self.force = [0.0] * 4
        self.axle = (0.0, 0.0)
        self.yaw_moment_force = 0.0  # I_zz ψ̈ / L [N]: the axle-force difference the yaw acceleration asks for
        self._dt = math.nan  # the step the filter's process noise is for

    def step(self, specific_force: tuple[float, float], yaw_rate: float, delta: float, vx: float,
             fx: Sequence[float], fz: Sequence[float], mass: float, dt: float) -> list[float]:
        """F̂_y per wheel [N] from the road-plane specific force (a_x, a_y) [m/s²], the yaw rate,
        road-wheel angle, the previous step's v̂_x, F̂_x, F̂_z and mass (thesis 3.2.2)."""
        ax_road, ay_road = specific_force
        v, g = self.vehicle, self.gains
        n = self.noise
        if dt != self._dt:  # the random walk's and the sensors' per-step variances
            self._dt = dt
            self.filter.q = g.axle_force_walk_n_per_sqrt_s ** 2 * dt
            self._accel_std = white_noise_std(n.accel_noise_density_m_s2_per_sqrt_hz, dt)
            self._yaw_accel_std = derivative_noise_std(white_noise_std(n.gyro_noise_density_rad_s_per_sqrt_hz, dt),
                                                       g.yaw_accel_filter_s, dt)
        lf, lr = v.cog_to_front_axle_m, v.cog_to_rear_axle_m
        psi_dd = self.yaw_accel.step(yaw_rate, dt)
        self.yaw_moment_force = v.yaw_inertia_kg_m2 * psi_dd / (lf + lr)
        fz_front = fz[0] + fz[1]
        fz_rear = fz[2] + fz[3]
        fz_total = fz_front + fz_rear
        may = mass * ay_road
        if fz_total > 1.0:
            fyf_temp = fz_front / fz_total * may  # Eq. 3-33
            fyr_temp = fz_rear / fz_total * may  # Eq. 3-34
        else:
            fyf_temp = may * lr / (lf + lr)
            fyr_temp = may * lf / (lf + lr)
        c, s = math.cos(delta), math.sin(delta)
        # R: the accelerometer's noise on m f, the gyro's on I_zz ψ̈, the F_x estimates' and the
        # yaw inertia's relative errors where they enter the balances
        fx_rel, inertia = n.longitudinal_force_relative_std, v.yaw_inertia_kg_m2
        # the lever arm's error δ: a_x reads −ψ̈ δ_y − ψ̇² δ_x, a_y ψ̈ δ_x − ψ̇² δ_y
        lever = n.imu_position_std_m * math.hypot(psi_dd, yaw_rate * yaw_rate)
        accel_force2 = (mass * self._accel_std) ** 2 + (mass * lever) ** 2
        fx_front, fx_rear = abs(fx[0]) + abs(fx[1]), abs(fx[2]) + abs(fx[3])
        fx_moment = fx_rel * (0.5 * (v.track_front_m * fx_front + v.track_rear_m * fx_rear) + lf * fx_front * abs(s))
        self.filter.r = [accel_force2 + (fx_rel * (fx_front + fx_rear)) ** 2,
                         accel_force2 + (fx_rel * fx_front * s) ** 2,
                         (inertia * self._yaw_accel_std) ** 2 + (n.yaw_inertia_relative_std * inertia * psi_dd) ** 2
                         + fx_moment * fx_moment]
        y = measurement_residual(v, ax_road, ay_road, psi_dd, delta, vx, fx, mass, fyf_temp, fyr_temp)
        c_lf = c * lf

        def h(x: Vector) -> Vector:  # Eq. 3-42
            x1 = x[0]
            return (-x1 * s, x1 * c + x[1], x1 * c_lf - x[1] * lr)

        f = self.filter
        f.predict()  # Eq. 3-43
        if isinstance(f, UnscentedKalmanFilter2):
            f.update(y, h)  # Eq. 3-44
        else:
            f.update(y, h, measurement_matrix(delta, lf, lr))
        limit = g.state_limit_n
        x1, x2 = f.x
        x1 = f.x[0] = min(max(x1, -limit), limit)
        x2 = f.x[1] = min(max(x2, -limit), limit)
        fyf = fyf_temp + x1
        fyr = fyr_temp + x2
        self.axle = (fyf, fyr)
        out = self.force
        left, right = fz[0], fz[1]
        total = left + right
        share = left / total if total > 1.0 else 0.5
        out[0] = share * fyf  # Eq. 3-47
        out[1] = (1.0 - share) * fyf  # Eq. 3-48
        left, right = fz[2], fz[3]
        total = left + right
        share = left / total if total > 1.0 else 0.5
        out[2] = share * fyr  # Eq. 3-49
        out[3] = (1.0 - share) * fyr  # Eq. 3-50
        return out

    @property
    def axle_force_std(self) -> tuple[float, float]:
        """The filter's 1σ of the front and rear axle forces [N] (√P of the two states, Eq. AI-21):
        what the measurement residuals leave open, not the model's own error."""
        p = self.filter.p
        return math.sqrt(max(p[0][0], 0.0)), math.sqrt(max(p[1][1], 0.0))
