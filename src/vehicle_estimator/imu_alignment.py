"""Online alignment of the IMU: the mounting angles the data sheet does not give, learnt from what
the accelerometer reveals while driving (not in the thesis).

An IMU turned against the body by small angles (φ_m, θ_m, ψ_m) — roll, pitch, yaw, as
``imu_mounting`` defines them — reads the body's specific force f = (f_x, f_y, f_z) as
R_x(φ_m)ᵀ R_y(θ_m)ᵀ R_z(ψ_m)ᵀ f, to first order

    a_x ≈ f_x − θ_m f_z + ψ_m f_y,     a_y ≈ f_y − ψ_m f_x + φ_m f_z,     a_z ≈ f_z + θ_m f_x − φ_m f_y.

Taking the body's own roll and pitch out (``road_plane_specific_force`` with the estimated body
angles) leaves these readings in the road plane, where f_z ≈ g cos(road angle) hardly moves while
f_x and f_y move with the driving. Two linear regressions with an intercept find the angles as their
slopes:

- **pitch** θ_m and **roll** φ_m together: a_z against a_x and a_y, any driving above
  ``MIN_SPEED_M_S``: a_z reads g + θ_m a under a longitudinal acceleration a, and g − φ_m a_y in
  a curve. (The grade moves a_x but not a_z: it does not enter the slope. This is what splits
  g(γ + θ_m), which a_x − v̇_x alone cannot; likewise a constant bank and an a_y offset only move
  the intercept, and a_y alone cannot tell a roll misalignment from a bank.)
- **yaw** ψ_m: a_y against a_x while driving straight (|ψ̇| < ``STRAIGHT_YAW_RATE_RAD_S``,
  |δ| < ``STRAIGHT_STEER_RAD``), slope −ψ_m: accelerating and braking straight, an IMU turned to
  the left reads a lateral acceleration.

Each is Bayesian linear regression: its prior is the data sheet's mounting angle (the slope 0
about the told angles, σ ``imu_mounting_angle_std_rad``) and an uninformative intercept; each
sample adds xxᵀ / σ_e² of information, weighted by dt / ``CORRELATION_S`` (samples 5 ms apart are
not independent: the suspension's heave and pitch modes and the road's texture correlate them
over ~0.1 s), σ_e² the residuals' running mean; the information beyond the prior is forgotten
with ``FORGET_S`` (the intercepts move with the road's bank and grade). The slope's posterior σ,
with the model-error floor the body angles' own error sets (``BODY_ANGLE_ERROR_RELATIVE`` of the
body's angle per specific force), is what the estimator reports and what the body and road
angles' σ carry: with no excitation yet it is the prior's, so σ says the sum g(γ + θ_m) is known
and its split is not.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .vehicle_data_sheet import GRAVITY_M_S2
from .vertical_force import road_plane_specific_force

__all__ = ["ImuAlignment", "SlopeRegression", "MIN_SPEED_M_S", "CORRELATION_S", "FORGET_S"]

MIN_SPEED_M_S = 3.0  # below it nothing is learnt (people getting in rock a standing car)
STRAIGHT_YAW_RATE_RAD_S = 0.02  # straight driving, for the yaw regression
STRAIGHT_STEER_RAD = 0.01  # road-wheel angle
CORRELATION_S = 0.1  # samples within it carry one sample's information
FORGET_S = 120.0  # the information beyond the prior is forgotten over this
INITIAL_RESIDUAL_STD_M_S2 = 0.3  # σ_e before any residual is seen (road texture on a_z)
RESIDUAL_FILTER_S = 5.0  # running mean of the squared residuals
WINDOW_S = 10.0  # the batch-means windows of learning time
SOLVE_EVERY_S = 0.1  # of learning time: the posterior is solved this often (its information each sample)
RIDGE = 1e-6  # [1/rad²] on the slopes, so that a slope not yet excited is merely unknown
INTERCEPT_PRIOR_STD_M_S2 = 30.0  # the intercept's prior (about a_z − g, a_y): uninformative
# The body's angle per specific force is known to ~10 % (the data sheet's stiffness, COG height):
# its error times a typical 2 m/s² is the slope's own error floor.
BODY_ANGLE_ERROR_RELATIVE = 0.1
TYPICAL_SPECIFIC_FORCE_M_S2 = 2.0
# An IMU away from the COG at an unknown position reads the body's roll and pitch accelerations
# and centripetal terms in a_z too (±0.3 m across and in height): chosen on the tuning set's
# aligned worlds, whose learnt roll and pitch came out up to 0.55° off on M3.
UNKNOWN_LEVER_ARM_FLOOR_RAD = 0.005
# The yaw's: gentle curves pass the straight test and the road's crown is not quite constant
# (chosen on the tuning set: the aligned worlds' learnt yaw came out up to 0.17° off on M11)
YAW_FLOOR_RAD = 0.003


class SlopeRegression:
    """y = c + k₁ x₁ + k₂ x₂ (one or two slopes), Bayesian with a prior on each slope (mean 0, σ
    ``prior_std``), an uninformative intercept and forgetting (module docstring). ``slopes`` and
    ``slope_std`` are the posterior's. Fitting pitch and roll together keeps one from taking the
    other's share when a curve and a braking come at once.

    The data's own σ of a slope is the larger of what the samples' information says and what the
    slopes of consecutive ``WINDOW_S`` windows say by their spread (batch means: residuals that
    are correlated over seconds — a road's undulation, a phone holder's sway — make the first too
    small, and windows that disagree show it). The posterior is the prior and the data combined
    with those σ, so data the windows do not agree on move the angle little."""

    def __init__(self, prior_std: float, slopes: int = 1) -> None:
        self.prior_information = 1.0 / (prior_std * prior_std) if prior_std > 0.0 else math.inf
        self.prior_std = prior_std
        self.n = 1 + slopes
        self.reset()

    def reset(self) -> None:
        n = self.n
        self.information = [[0.0] * n for _ in range(n)]  # of (c, k₁, k₂), the data's, forgotten
        self.vector = [0.0] * n
        self.window_information = [[0.0] * n for _ in range(n)]  # the current window's
        self.window_vector = [0.0] * n
        self.window_s = 0.0
        # per slope the windows' slopes: count, mean, sum of squared deviations (Welford)
        self.windows = [[0, 0.0, 0.0] for _ in range(n - 1)]
        self.residual_variance = INITIAL_RESIDUAL_STD_M_S2 ** 2
        self.slopes = [0.0] * (n - 1)
        self.slope_std = [self.prior_std] * (n - 1)
        self.samples_s = 0.0  # how long it has learnt [s]
        self.since_solved_s = 0.0
        self.estimate = [0.0] * n  # the data's (c, k₁, k₂), as last solved

    def step(self, x: tuple[float, ...], y: float, dt: float) -> None:
        """One sample of the regressors ``x`` and ``y`` [m/s²] taken ``dt`` seconds after the last."""
        if not math.isfinite(self.prior_information):
            return
        keep = 1.0 - dt / FORGET_S
        weight = (dt / CORRELATION_S) / self.residual_variance
        row = (1.0, *x)
        n, info, vec = self.n, self.information, self.vector
        window_info, window_vec = self.window_information, self.window_vector
        for i in range(n):
            vec[i] = keep * vec[i] + weight * row[i] * y
            window_vec[i] += weight * row[i] * y
            info_i, window_i = info[i], window_info[i]
            for j in range(i, n):
                info_i[j] = keep * info_i[j] + weight * row[i] * row[j]
                window_i[j] += weight * row[i] * row[j]
        estimate = self.estimate  # the last solved (the residual's scale moves slowly)
        residual = y - sum(r * e for r, e in zip(row, estimate))
        self.residual_variance += min(1.0, dt / RESIDUAL_FILTER_S) * (residual * residual - self.residual_variance)
        self.residual_variance = max(self.residual_variance, 1e-6)
        self.samples_s += dt
        self.window_s += dt
        if self.window_s >= WINDOW_S:
            self._close_window()
        self.since_solved_s += dt
        if self.since_solved_s >= SOLVE_EVERY_S:  # the information accumulates each sample, solved now and then
            self.since_solved_s = 0.0
            self._posterior()

    def _posterior(self) -> None:
        """The posterior of the slopes from the information so far (class docstring)."""
        n = self.n
        estimate, variance = _solve(self.information, self.vector)
        self.estimate = estimate
        prior_variance = self.prior_std ** 2
        for k in range(n - 1):
            count, _, squares = self.windows[k]
            data_variance = variance[k + 1]
            if count >= 2:  # the windows' spread, as the variance of their mean
                data_variance = max(data_variance, squares / (count - 1) / count)
            gain = prior_variance / (prior_variance + data_variance)
            self.slopes[k] = gain * estimate[k + 1]
            self.slope_std[k] = math.sqrt(gain * data_variance)

    def _close_window(self) -> None:
        """The window's own slopes into the windows' statistics (only where it was informative)."""
        estimate, variance = _solve(self.window_information, self.window_vector)
        for k, stats in enumerate(self.windows):
            if variance[k + 1] < self.prior_std ** 2:
                stats[0] += 1
                delta = estimate[k + 1] - stats[1]
                stats[1] += delta / stats[0]
                stats[2] += delta * (estimate[k + 1] - stats[1])
        n = self.n
        self.window_information = [[0.0] * n for _ in range(n)]
        self.window_vector = [0.0] * n
        self.window_s = 0.0


def _solve(information: list[list[float]], vector: list[float]) -> tuple[list[float], list[float]]:
    """(estimate, each parameter's variance) of the data's information (upper triangle) with the
    intercept's uninformative prior and a vanishing ridge on the slopes."""
    n = len(vector)
    a = [[information[min(i, j)][max(i, j)] + ((1.0 / INTERCEPT_PRIOR_STD_M_S2 ** 2 if i == 0 else RIDGE)
                                               if i == j else 0.0) for j in range(n)] for i in range(n)]
    inverse = _inverse(a)
    return ([sum(inverse[i][j] * vector[j] for j in range(n)) for i in range(n)],
            [max(inverse[i][i], 0.0) for i in range(n)])


def _inverse(a: list[list[float]]) -> list[list[float]]:
    """The inverse of a symmetric positive-definite 2×2 or 3×3 matrix (cofactors)."""
    if len(a) == 2:
        det = a[0][0] * a[1][1] - a[0][1] * a[1][0]
        return [[a[1][1] / det, -a[0][1] / det], [-a[1][0] / det, a[0][0] / det]]
    (p, q, r), (_, s, t), (_, _, u) = a
    c00, c01, c02 = s * u - t * t, r * t - q * u, q * t - r * s
    c11, c12, c22 = p * u - r * r, q * r - p * t, p * s - q * q
    det = p * c00 + q * c01 + r * c02
    return [[c00 / det, c01 / det, c02 / det], [c01 / det, c11 / det, c12 / det], [c02 / det, c12 / det, c22 / det]]


class ImuAlignment:
    """``reset()``, then ``step(...)`` each sample: the learnt mounting angles (roll, pitch, yaw)
    [rad] about the told ones, and their σ."""

    def __init__(self, angle_std_rad: float, roll_gain_rad_per_m_s2: float, pitch_gain_rad_per_m_s2: float) -> None:
        self.active = angle_std_rad > 0.0
        # a_z against (a_x, a_y): pitch and roll together; a_y against a_x on straight roads: yaw
        self.vertical_fit = SlopeRegression(angle_std_rad, slopes=2)
        self.yaw_fit = SlopeRegression(angle_std_rad)
        excitation = BODY_ANGLE_ERROR_RELATIVE * TYPICAL_SPECIFIC_FORCE_M_S2
        lever = UNKNOWN_LEVER_ARM_FLOOR_RAD
        self.floors = (math.hypot(excitation * roll_gain_rad_per_m_s2, lever),
                       math.hypot(excitation * pitch_gain_rad_per_m_s2, lever), YAW_FLOOR_RAD)
        self.prior_std = angle_std_rad
        self.reset()

    def reset(self) -> None:
        self.vertical_fit.reset()
        self.yaw_fit.reset()
        self.angles = (0.0, 0.0, 0.0)
        self.angle_std = (self.prior_std,) * 3

    def step(self, accel: Sequence[float], roll: float, pitch: float, vx: float,
             yaw_rate: float, delta: float, sound: tuple[bool, bool, bool], dt: float) -> tuple[float, float, float]:
        """Learn from the accelerometer ``accel`` [m/s²] turned by the told mounting only, the body's
        estimated roll and pitch [rad], v̂_x [m/s], ψ̇ [rad/s], δ [rad]; ``sound``: a_x, a_y, a_z usable.
        Returns the learnt (roll, pitch, yaw) [rad]."""
        if not self.active or vx < MIN_SPEED_M_S:
            return self.angles
        fx, fy, fz, _ = road_plane_specific_force(accel[0], accel[1], accel[2], roll, pitch)
        x_ok, y_ok, z_ok = sound
        vertical_fit, yaw_fit = self.vertical_fit, self.yaw_fit
        if x_ok and y_ok and z_ok:
            vertical_fit.step((fx, fy), fz - GRAVITY_M_S2, dt)  # a_z ≈ g + θ_m a_x − φ_m a_y
        if x_ok and y_ok and abs(yaw_rate) < STRAIGHT_YAW_RATE_RAD_S and abs(delta) < STRAIGHT_STEER_RAD:
            yaw_fit.step((fx,), fy, dt)  # a_y ≈ c − ψ_m a_x
        (pitch, minus_roll), (minus_yaw,) = vertical_fit.slopes, yaw_fit.slopes
        self.angles = (-minus_roll, pitch, -minus_yaw)
        (pitch_std, roll_std), (yaw_std,) = vertical_fit.slope_std, yaw_fit.slope_std
        floors = self.floors
        self.angle_std = (math.hypot(roll_std, floors[0]), math.hypot(pitch_std, floors[1]),
                          math.hypot(yaw_std, floors[2]))
        return self.angles
