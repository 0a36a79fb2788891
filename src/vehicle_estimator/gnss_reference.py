"""GNSS as an optional absolute reference: the wheels' rolling radius, the road grade with the a_x
channel's total offset, and the sideslip through a learnt heading offset.

With an IMU and wheel sensors alone, a rolling-radius error reads as speed, a pitch misalignment
(or the a_x offset) as grade, and the sideslip is only as good as the tire model. A receiver's
velocity over ground separates them. This block is an error-state Kalman filter *beside* the
estimator: its states are the errors of the estimator's own outputs (and the slowly varying
quantities behind them), its measurements the receiver's solutions compared with the estimator's
outputs of the time the solution was fixed. The fused outputs are the estimator's plus the
errors' estimate; the blocks of the thesis's scheme run exactly as without a receiver, so a car
without one (or a receiver in an outage) gets what it always got.

State (each what the estimator's output lacks, so that the truth is a function of both)::

    x = [s, e_vx, e_vy, h, b_r, e_γ, B, k, n_N, n_W, n_U, c]

- s: the wheels' rolling radius relative to the data sheet's, R = R_e (1 + s); the wheel-anchored
  v̂_x is then v̂_x (1 + s) (random walk, σ_s √t: wear, pressure, temperature);
- e_vx, e_vy: what is left of v̂_x's and v̂_y's errors — first-order Gauss–Markov processes of
  stationary σ ``estimate_sigma_share`` of the estimator's own 1σ (v̂_x's with its radius term:
  the four wheels' radii differ and move with the load, which no common s takes out) and
  correlation times ``speed_error_correlation_s`` and ``lateral_error_correlation_s``. The fused
  velocities are v_x = v̂_x (1 + s) + e_vx, v_y = v̂_y + e_vy + c a_y;
- c: the share of v̂_y's error that follows the lateral acceleration a_y [m/s per m/s²] (random
  walk from the prior ``lateral_error_gain_std_s``). A tire model's stiffness error makes the
  single-track sideslip wrong in proportion to the cornering (Eq. 3-20's β for a given a_y); a
  Gauss–Markov state alone can follow it only from solution to solution, a latency behind, while
  c a_y follows it through a slalom. Separable from h because a_y changes sign, and from k
  because a_y is in phase with r, h's k-driven error with ∫ r;
- h, b_r, k: the heading offset, ψ = ψ_int + h with ψ_int the integrated yaw rate (ISO 8855 yaw,
  counter-clockwise from north), the yaw gyro's bias left after its calibration and its scale
  error, ψ̇_int = (1 + k) r + b_r so ḣ = −b_r − k r (a 1 % scale error turns a 90° corner into a
  0.9° heading error: 0.3 m/s of v_y at 20 m/s if it were left to e_vy);
- e_γ: the grade observer's error beyond the a_x offset (Gauss–Markov, σ the grade's own 1σ,
  ``grade_error_correlation_s``), and B: the a_x offset the grade observer carries (a_x reads
  f_x + the accelerometer's offset − g θ_m for a pitch misalignment θ_m; a_x − v̇_x sees it as
  grade, Eq. 4-18's asin to first order): γ = γ̂ − B / g − e_γ. Without the mass identification's
  intercept B is the a_x channel's whole total offset; once the intercept is identified the grade
  observer sheds it over tens of seconds, which B follows (its random walk grows by the change
  the estimator expects, ``offset_change``).

- n_N, n_W, n_U: the receiver's own velocity errors, north, west and up — Gauss–Markov of its
  accuracy and ``velocity_error_correlation_s`` (a receiver's errors last seconds: as states, a
  sustained excursion is read as the receiver's, where a white model would average it into the
  estimates); a share of its accuracy is left white.

Measurements, each the solution fixed ``latency_s`` before it arrived, against the estimator's
outputs of that time (a buffer of them) and the states now. The antenna sits at r_a from the COG:
its velocity is the COG's plus ω × r_a, (v_x + q z_a − r y_a, v_y + r x_a − p z_a, p y_a − q x_a).

- speed:   V = √(v_xa² + v_ya²) cos γ                    (the car's velocity lies in the road plane)
- course:  −χ = ψ_int + h + atan2(v_ya, v_xa)           (χ clockwise from north; above
  ``course_min_speed_m_s`` only: a standing car's course is noise, σ_χ = σ_v / V)
- vertical velocity:  v_z = v_xa sin γ + p y_a − q x_a
- dual-antenna heading (accuracy > 0):  −ψ_m = ψ_int + h

linearised about the current fused estimate (an extended Kalman filter), one scalar update each.

Observability. A single receiver says nothing about roll: a constant bank and the a_y offset stay
summed, and their σ says so (this block leaves bank and roll alone). The radius is seen while the
wheels anchor v̂_x; B splits from the grade through its constancy against e_γ's correlation time;
h is seen where the sideslip is known well (straight driving: σ_vy / V small), and the sideslip
where h is known. The estimator's own σ bounds its errors' (``_bound_by_estimate``): once it is
surer of v̂_y than the filter (a straight after a corner), the course's share that was read as
sideslip moves to h. A substituted yaw gyro (a fault) makes ψ_int integrate the stand-in: h's σ
then grows by the stand-in's rate error.

Faults, none of which is ever fused:

- a value not finite or out of its range (a speed below 0, a course outside [0, 2π]): ``invalid``;
- a solution counter that advances while every value stays the same on a moving car: ``frozen``
  (a counter that stops is an outage, expected, and no fault);
- a step of the receiver's horizontal velocity less the estimate's between two solutions, beyond
  noise and what the estimate's own change explains: a multipath episode begins (the estimate's
  error changes slowly; a jump does not), and no solution is used until it steps back or for
  ``reanchor_s``;
- an innovation beyond ``innovation_gate`` of its σ (a speed contradicting the wheel-anchored
  v̂_x, a jump the step test missed): that quantity is rejected and flagged (within the gate,
  beyond ``robust_sigmas``, a value's variance is inflated by Huber's weight: a small jump counts
  less); rejected for ``reanchor_s`` on end, the error state it measures is re-opened to its prior
  (the estimator, not the receiver, may be what is wrong).

Outages: the error states keep being predicted, so the Gauss–Markov corrections fade to 0 with
their correlation times and their σ returns to the estimator's own, while s, h, b_r and B are
kept. The σ grows during an outage, not after it.

References: Bevly, D. M., Gerdes, J. C., Wilson, C. (2002), "The use of GPS based velocity
measurements for measurement of sideslip and wheel slip", Vehicle System Dynamics 38(2);
Simon, D. (2006), Optimal State Estimation, section 10.5 (delayed measurements, the "Alexander"
innovation against the buffered estimate).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

from vehicle_common.checks import check_ranges

from .vehicle_data_sheet import GRAVITY_M_S2

__all__ = ["GnssReferenceGains", "GnssReference", "GnssReferenceInputs", "GnssFault", "GNSS_SPEED", "GNSS_COURSE",
           "GNSS_VERTICAL_VELOCITY", "GNSS_SPEED_ACCURACY", "GNSS_SOLUTION_COUNT", "GNSS_HEADING",
           "GNSS_HEADING_ACCURACY", "wrap_angle"]

# positions of the receiver's values in its inputs (``interface.GNSS_INPUT_NAMES``' order)
(GNSS_SPEED, GNSS_COURSE, GNSS_VERTICAL_VELOCITY, GNSS_SPEED_ACCURACY, GNSS_SOLUTION_COUNT, GNSS_HEADING,
 GNSS_HEADING_ACCURACY) = range(7)
_S, _EVX, _EVY, _H, _BR, _EG, _B, _K, _EN, _EW, _EU, _C = range(_N := 12)
# the share of the receiver's velocity error that is white (the rest: its Gauss–Markov states)
_WHITE_SHARE = 0.3
_TWO_PI = 2.0 * math.pi
# c's random walk [m/s per m/s² per √s]: a tire's stiffness moves with its temperature and wear
# over minutes
_LATERAL_GAIN_WALK = 2e-3
# a substituted yaw rate's error [rad/s, and a share of |r|] (``fault_substitution``)
_STAND_IN_RATE_STD_RAD_S = 0.02
_STAND_IN_RATE_RELATIVE_STD = 0.1
_MOVING_M_S = 1.0  # a car this fast cannot hold a receiver's velocity to the last digit for long


def wrap_angle(angle: float) -> float:
    """``angle`` [rad] into (−π, π]."""
    return angle - _TWO_PI * math.floor((angle + math.pi) / _TWO_PI)


class GnssFault:
    """Bits of ``GnssReference.implausible``, one per GNSS input in the interface's order."""

    SPEED = 1 << GNSS_SPEED
    COURSE = 1 << GNSS_COURSE
    VERTICAL_VELOCITY = 1 << GNSS_VERTICAL_VELOCITY
    HEADING = 1 << GNSS_HEADING
    VELOCITY = SPEED | COURSE | VERTICAL_VELOCITY


@dataclass(frozen=True)
class GnssReferenceGains:
    """The receiver and how it is fused (parameters ``gnss_*``)."""

    latency_s: float = 0.1  # a solution's age when it arrives [s]
    antenna_position_x_m: float = 0.0  # from the COG, body axes, as the IMU's
    antenna_position_y_m: float = 0.0
    antenna_position_z_m: float = 0.0
    antenna_position_std_m: float = 0.05  # 1σ of each coordinate
    # σ of the receiver's values where it gives none (gnss_speed_accuracy = 0)
    speed_std_m_s: float = 0.1  # of the speed, and of the horizontal velocity across the track (course)
    vertical_velocity_std_m_s: float = 0.15
    # the receiver's velocity errors are correlated over about this time [s]: n solutions within it
    # average down like 1 + 2 τ / T of them, not n (each solution's variance is inflated by that)
    velocity_error_correlation_s: float = 0.5
    course_min_speed_m_s: float = 3.0  # below it the course is not used
    # below it the vertical velocity is not used: σ_vz / V is then degrees per solution, far worse
    # than the IMU path's grade
    flight_path_min_speed_m_s: float = 18.0
    innovation_gate: float = 5.0  # an innovation beyond this many σ is a jump, not data
    # beyond this many σ (and within the gate) a value counts for less: its variance grows with
    # its normalised innovation d as d / robust_sigmas (Huber's weight)
    robust_sigmas: float = 2.0
    reanchor_s: float = 3.0  # a quantity rejected this long re-opens the error state it measures
    frozen_solutions: int = 3  # this many new solutions with the very same values on a moving car: frozen
    timeout_s: float = 1.0  # no solution fused for this long: gnss_in_use turns false
    radius_walk_relative_per_sqrt_s: float = 2e-5  # the rolling radius's random walk
    speed_error_correlation_s: float = 5.0  # e_vx's Gauss–Markov time
    lateral_error_correlation_s: float = 2.0  # e_vy's
    # c's prior 1σ [m/s per m/s²]: a 20 % stiffness error on a mid-size car's axle is about 0.03
    lateral_error_gain_std_s: float = 0.05
    grade_error_correlation_s: float = 5.0  # e_γ's
    straight_yaw_rate_rad_s: float = 0.03  # the heading offset is first set on a straight
    straight_lateral_accel_m_s2: float = 0.5
    steady_accel_m_s2: float = 0.5  # below this |v̇_x| the a_x total offset is learnt
    # The estimator's own σ of v_x, v_y and the grade are made to cover (2σ coverage 0.93–0.99);
    # their RMS error is about this share of them, which the error states take as their σ (else
    # the receiver would be trusted more than it deserves against the estimator)
    estimate_sigma_share: float = 0.8
    # validity flags: true while the learnt quantity's 99 % interval is within the bound
    radius_valid_relative_error: float = 0.005
    heading_valid_error_rad: float = 0.03
    offset_valid_error_m_s2: float = 0.05

    RANGES = (("latency_s", 0.0, 5.0), ("antenna_position_x_m", -10.0, 10.0), ("antenna_position_y_m", -5.0, 5.0),
              ("antenna_position_z_m", -5.0, 5.0), ("antenna_position_std_m", 0.0, 5.0),
              ("speed_std_m_s", 1e-4, 10.0), ("vertical_velocity_std_m_s", 1e-4, 10.0),
              ("velocity_error_correlation_s", 0.0, 100.0),
              ("course_min_speed_m_s", 0.1, 100.0), ("flight_path_min_speed_m_s", 0.0, 100.0),
              ("innovation_gate", 1.0, 100.0), ("robust_sigmas", 0.5, 100.0),
              ("reanchor_s", 0.0, 1000.0),
              ("frozen_solutions", 2, 1000), ("timeout_s", 0.01, 1000.0),
              ("radius_walk_relative_per_sqrt_s", 0.0, 0.1), ("speed_error_correlation_s", 0.01, 1000.0),
              ("lateral_error_correlation_s", 0.01, 1000.0), ("lateral_error_gain_std_s", 0.0, 10.0),
              ("grade_error_correlation_s", 0.01, 1000.0),
              ("straight_yaw_rate_rad_s", 0.0, 1.0), ("straight_lateral_accel_m_s2", 0.0, 10.0),
              ("steady_accel_m_s2", 0.0, 10.0), ("estimate_sigma_share", 0.05, 2.0),
              ("radius_valid_relative_error", 1e-5, 1.0), ("heading_valid_error_rad", 1e-5, 3.2),
              ("offset_valid_error_m_s2", 1e-5, 10.0))

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "GNSS reference")


@dataclass
class GnssReferenceInputs:
    """One step's inputs (``GnssReference.step``): the receiver's values (``GNSS_*`` order), the
    estimator's v̂_x, v̂_y [m/s] and γ̂ [rad] of this step, the body rates (p, q, r) it used
    [rad/s], the a_x offset it removed [m/s²], its own σ of v̂_x, v̂_y, γ̂ (the last step's) and
    whether the car drives straight and at a steady speed; the road-plane a_y [m/s²]."""

    gnss: Sequence[float] = (0.0,) * 7
    vx: float = 0.0
    vy: float = 0.0
    ay: float = 0.0
    yaw_rate_substituted: bool = False  # the yaw gyro is bad: ψ_int then integrates its stand-in
    grade: float = 0.0
    rates: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sigma: tuple[float, float, float] = (0.0, 0.0, 0.0)
    straight: bool = False
    steady: bool = True  # |v̇_x| small: the grade observer's error is then its a_x offset's
    # how much of the a_x offset the grade observer is expected to have shed this step [m/s²]
    offset_change: float = 0.0


class _Past(NamedTuple):
    """The estimator's outputs of one step, as a delayed solution is compared with them."""

    time: float
    vx: float
    vy: float
    grade: float
    heading: float  # ψ_int
    rates: tuple[float, float, float]
    ay: float


# The error states are predicted at least this often [s] (and at every solution): between, the
# outputs use the last prediction (the states change over seconds, their correlation times)
PREDICT_EVERY_S = 0.05


class GnssReference:
    """``reset()``, then ``step(...)`` every sample; the fused corrections and their σ as attributes
    (module docstring). ``radius_m``: the data sheet's effective radius R_e; the priors from the
    data sheets: the radius's relative σ, the a_x total offset's σ [m/s²] (the accelerometer's
    offset and g times the mounting σ), the yaw gyro's offset σ [rad/s] left after its calibration
    and its noise density [rad/s/√Hz]."""

    def __init__(self, gains: GnssReferenceGains, radius_m: float, radius_relative_std: float,
                 offset_prior_std_m_s2: float, yaw_bias_std_rad_s: float, gyro_noise_density: float,
                 yaw_scale_relative_std: float = 0.01) -> None:
        self.gains = gains
        self.radius_m = radius_m
        self._prior_std = (radius_relative_std, 0.0, 0.0, math.pi, yaw_bias_std_rad_s, 0.0, offset_prior_std_m_s2,
                           yaw_scale_relative_std, 0.0, 0.0, 0.0, gains.lateral_error_gain_std_s)
        self._gyro_noise_density = gyro_noise_density
        self.reset()

    def reset(self) -> None:
        # plain lists (the estimator needs no numpy): x, and P row by row
        self.x = [0.0] * _N
        self.P = [[(self._prior_std[i] ** 2 if i == j else 0.0) for j in range(_N)] for i in range(_N)]
        self.heading_int = 0.0  # ψ_int [rad]
        self.heading_known = False
        self.active = False  # a solution has arrived (the error states are predicted from then on)
        self.time = 0.0
        self.last_count = 0.0
        self.last_values: tuple[float, float, float] | None = None
        self.frozen_run = 0
        self.since_fused_s = math.inf
        self.invalid = False  # the current solution has a value not finite or out of range
        self.frozen = False  # the counter advances while the values stay the same
        self._gated = 0  # GnssFault bits of the quantities the innovation gate rejected last
        self._rejected_s = [0.0] * 7  # per GNSS input: how long its values have been rejected
        self._last_seen = [0.0] * 7  # when each was last compared [s]
        self._past: deque[_Past] = deque()
        self._ay = 0.0  # this step's road-plane a_y [m/s²]
        self._heading_growth_rad = 0.0  # h's σ to add at the next prediction (a substituted yaw rate)
        self._sigma = (0.0, 0.0, 0.0)  # the Gauss–Markov states' stationary σ (of v_x, v_y, γ)
        self._estimate_sigma = (math.inf, math.inf, math.inf)  # the estimator's own σ of v̂_x, v̂_y, γ̂
        self._unpredicted_s = 0.0  # time since the error states were last predicted [s]
        self._offset_change = 0.0  # the offset the grade observer is expected to have shed since [m/s²]
        self._receiver_sigma = (self.gains.speed_std_m_s, self.gains.vertical_velocity_std_m_s)  # horizontal, up
        self._residual: tuple[float, tuple[float, float]] | None = None  # the last solution's, and its time
        self._suspect_until = -math.inf  # a multipath episode: no solution used until then [s]
        self._turned_rad = 0.0  # the integrated yaw rate over that time [rad]
        self._cache()

    @property
    def implausible(self) -> int:
        """``GnssFault`` bits: the quantities frozen or rejected by the innovation gate."""
        return self._gated | (GnssFault.VELOCITY if self.frozen else 0)

    @property
    def in_use(self) -> bool:
        """A solution was fused within ``timeout_s``."""
        return self.since_fused_s <= self.gains.timeout_s

    # -- the corrections (0 until a solution has arrived) ----------------------------------------
    def _cache(self) -> None:
        """The states and covariances the outputs read, as floats (after every prediction or update)."""
        x, P = self.x, self.P
        self._x = list(x)
        self._p = (P[_S][_S], P[_EVX][_EVX], P[_S][_EVX], P[_EVY][_EVY], P[_EG][_EG], P[_B][_B], P[_EG][_B], P[_H][_H],
                   P[_C][_C], P[_EVY][_C])

    def vx(self, vx: float) -> float:
        """The fused v_x [m/s] of the estimator's ``vx``."""
        x = self._x
        return vx * (1.0 + x[_S]) + x[_EVX] if self.active else vx

    def vx_std(self, vx: float, vx_std: float) -> float:
        """The fused v_x's 1σ; never above the estimator's own (whose radius term s's prior repeats)."""
        if not self.active:
            return vx_std
        p_ss, p_ee, p_se = self._p[0], self._p[1], self._p[2]
        var = p_ee + vx * vx * p_ss + 2.0 * vx * p_se
        return min(math.sqrt(max(var, 0.0)), vx_std)

    def vy(self, vy: float) -> float:
        """The fused v_y [m/s] of the estimator's ``vy`` (at this step's a_y)."""
        x = self._x
        return vy + x[_EVY] + x[_C] * self._ay if self.active else vy

    def vy_std(self, vy_std: float) -> float:
        if not self.active:
            return vy_std
        ay, p = self._ay, self._p
        return min(math.sqrt(max(p[3] + ay * ay * p[8] + 2.0 * ay * p[9], 0.0)), vy_std)

    def grade(self, grade: float) -> float:
        """The fused grade [rad] of the estimator's ``grade``."""
        if not self.active:
            return grade
        x = self._x
        return grade - x[_B] / GRAVITY_M_S2 - x[_EG]

    def grade_std(self, grade_std: float) -> float:
        if not self.active:
            return grade_std
        g = GRAVITY_M_S2
        p_gg, p_bb, p_gb = self._p[4], self._p[5], self._p[6]
        var = p_gg + p_bb / (g * g) + 2.0 * p_gb / g
        return min(math.sqrt(max(var, 0.0)), grade_std)

    @property
    def rolling_radius(self) -> tuple[float, float]:
        """The wheels' rolling radius R_e (1 + s) [m] and its 1σ."""
        return self.radius_m * (1.0 + self._x[_S]), self.radius_m * math.sqrt(self._p[0])

    @property
    def heading_offset(self) -> tuple[float, float]:
        """h [rad], ψ = ψ_int + h, in (−π, π], and its 1σ (π/√3, a uniform angle, until it is first set)."""
        if not self.heading_known:
            return 0.0, math.pi / math.sqrt(3.0)
        return wrap_angle(self._x[_H]), math.sqrt(self._p[7])

    def ax_total_offset(self, intercept: float | None, intercept_std: float) -> tuple[float, float]:
        """The a_x channel's total offset [m/s²] and its 1σ: the mass identification's intercept
        once identified (it holds the accelerometer's offset and g θ_m alike); before, B, which is
        then all of it (the data sheet's prior without a receiver)."""
        if intercept is not None:
            return intercept, intercept_std
        return self._x[_B], math.sqrt(self._p[5])

    def flags(self) -> tuple[bool, bool]:
        """Radius and heading offset learnt: their 99 % interval within the bound."""
        if not self.active:
            return False, False
        g, p = self.gains, self._p
        z = 2.576
        return (z * math.sqrt(p[0]) <= g.radius_valid_relative_error,
                self.heading_known and z * math.sqrt(p[7]) <= g.heading_valid_error_rad)

    # -- the step ----------------------------------------------------------------------------------
    def step(self, inputs: GnssReferenceInputs, dt: float) -> None:
        """One sample of ``dt`` seconds (``GnssReferenceInputs``)."""
        gnss, vx, vy, grade, rates = inputs.gnss, inputs.vx, inputs.vy, inputs.grade, inputs.rates
        sigma, straight = inputs.sigma, inputs.straight
        self._offset_change += abs(inputs.offset_change)
        self._ay = inputs.ay
        if inputs.yaw_rate_substituted:
            # ψ_int integrates the stand-in: its error, a rate error lasting the fault, grows h's σ
            # linearly (the single-track model's yaw rate: within about 10 % and 0.02 rad/s)
            self._heading_growth_rad += (_STAND_IN_RATE_STD_RAD_S + _STAND_IN_RATE_RELATIVE_STD * abs(rates[2])) * dt
        self.time += dt
        self.heading_int += rates[2] * dt
        self._turned_rad += rates[2] * dt
        self.since_fused_s += dt
        count = gnss[GNSS_SOLUTION_COUNT]
        if count == 0 and not self.active:  # no receiver, or no fix yet: nothing to buffer for
            self.invalid = False
            return
        past = self._past
        past.append(_Past(self.time, vx, vy, grade, self.heading_int, rates, inputs.ay))
        horizon = self.time - self.gains.latency_s - 0.05
        while past[0].time <= horizon and len(past) > 2 and past[1].time <= horizon:
            past.popleft()
        self._unpredicted_s += dt
        if self.active and self._unpredicted_s >= PREDICT_EVERY_S:
            self._sigma_from(vx, sigma)
            self._predict(self._unpredicted_s)
            self._unpredicted_s = 0.0
            self._cache()
        if not math.isfinite(count) or count <= 0.0:
            self.invalid = not math.isfinite(count) or count < 0.0
            return
        if count == self.last_count:  # between solutions, or an outage: nothing new
            return
        self.last_count = count
        self.invalid = not _valid(gnss)
        if self.invalid:
            return
        values = (gnss[GNSS_SPEED], gnss[GNSS_COURSE], gnss[GNSS_VERTICAL_VELOCITY])
        if values == self.last_values and abs(vx) > _MOVING_M_S:
            self.frozen_run += 1
        else:
            self.frozen_run = 0
        self.last_values = values
        self.frozen = self.frozen_run >= self.gains.frozen_solutions - 1
        if self.frozen:
            return
        self._sigma_from(vx, sigma)
        accuracy = gnss[GNSS_SPEED_ACCURACY]
        self._receiver_sigma = (accuracy if accuracy > 0.0 else self.gains.speed_std_m_s,
                                self.gains.vertical_velocity_std_m_s)
        if not self.active:
            self.active = True
            self._reset_errors()
        else:
            self._predict(self._unpredicted_s)
        self._unpredicted_s = 0.0
        self._fuse(gnss, straight, inputs.steady)
        self._cache()

    def _sigma_from(self, vx: float, sigma: tuple[float, float, float]) -> None:
        """The Gauss–Markov states' stationary σ: a share of the estimator's own."""
        share = self.gains.estimate_sigma_share
        self._estimate_sigma = sigma
        # v_x's whole σ, its radius term too (which s also carries): the wheels' radii differ from
        # one another and with the load, which no common radius takes out
        self._sigma = (share * sigma[0], share * sigma[1], share * sigma[2])

    def _reset_errors(self) -> None:
        """The Gauss–Markov states at their stationary σ (the estimator's own, the receiver's)."""
        sx, sy, sg = self._sigma
        sh, su = self._receiver_sigma
        for i, s in ((_EVX, sx), (_EVY, sy), (_EG, sg), (_EN, sh), (_EW, sh), (_EU, su)):
            self.x[i] = 0.0
            self._set_variance(i, s * s)

    def _set_variance(self, i: int, variance: float) -> None:
        """State i uncorrelated with the others, of ``variance``."""
        P = self.P
        for j in range(_N):
            P[i][j] = P[j][i] = 0.0
        P[i][i] = variance

    def _predict(self, dt: float) -> None:
        g = self.gains
        P = self.P
        decay = [1.0] * _N
        q = [0.0] * _N
        receiver_tau = max(g.velocity_error_correlation_s, 1e-3)
        sh, su = self._receiver_sigma
        coloured = math.sqrt(1.0 - _WHITE_SHARE ** 2)
        for i, tau, sigma in ((_EVX, g.speed_error_correlation_s, self._sigma[0]),
                              (_EVY, g.lateral_error_correlation_s, self._sigma[1]),
                              (_EG, g.grade_error_correlation_s, self._sigma[2]),
                              (_EN, receiver_tau, coloured * sh), (_EW, receiver_tau, coloured * sh),
                              (_EU, receiver_tau, coloured * su)):
            a = math.exp(-dt / tau)
            decay[i] = a
            q[i] = (1.0 - a * a) * sigma * sigma
        q[_S] = g.radius_walk_relative_per_sqrt_s ** 2 * dt
        q[_H] = 0.5 * self._gyro_noise_density ** 2 * dt
        q[_BR] = (1e-5) ** 2 * dt  # the yaw gyro's bias drift after its calibration [rad/s/√s]
        q[_C] = _LATERAL_GAIN_WALK ** 2 * dt
        # the accelerometer's offset walk [m/s²/√s], and the offset the grade observer shed
        q[_B] = (2e-3) ** 2 * dt + self._offset_change ** 2
        self._offset_change = 0.0
        x = self.x
        for i in (_EVX, _EVY, _EG, _EN, _EW, _EU):
            x[i] *= decay[i]
        turned = self._turned_rad
        self._turned_rad = 0.0
        x[_H] -= x[_BR] * dt + x[_K] * turned  # ḣ = −b_r − k r
        for i in range(_N):
            row, di = P[i], decay[i]
            for j in range(_N):
                row[j] *= di * decay[j]
        # the heading's coupling, F = I + e_h uᵀ with u = −dt e_br − Δψ e_k: P ← F P Fᵀ
        Pu = [-dt * P[i][_BR] - turned * P[i][_K] for i in range(_N)]
        uPu = -dt * Pu[_BR] - turned * Pu[_K]
        for i in range(_N):
            P[_H][i] += Pu[i]
        for i in range(_N):
            P[i][_H] += Pu[i]
        P[_H][_H] += uPu
        for i in range(_N):
            P[i][i] += q[i]
        if self._heading_growth_rad > 0.0:
            sd = math.sqrt(P[_H][_H])
            P[_H][_H] = (sd + self._heading_growth_rad) ** 2
            self._heading_growth_rad = 0.0
        self._bound_by_estimate({_EVY: 1.0, _C: self._ay}, self._estimate_sigma[1])

    def _bound_by_estimate(self, H: dict[int, float], sigma: float) -> None:
        """The estimator's own σ bounds its error's: where it has become surer of its output than
        the states' variance says (a straight after a corner: v̂_y is then the model's, within
        centimetres per second), the error H x is fused with the estimator's claim H x = 0 of the
        variance R that brings its variance p = H P Hᵀ down to σ², 1/p⁺ = 1/p + 1/R (the
        correlated states, h above all, take their share: a course that was read as sideslip goes
        to the heading offset)."""
        x = self.x
        terms, PH, p = self._project(H)
        if not (0.0 < sigma < math.inf) or p <= sigma * sigma * 1.0001:
            return
        R = 1.0 / (1.0 / (sigma * sigma) - 1.0 / p)
        self._apply(PH, p + R, -sum(x[j] * h for j, h in terms))

    def _past_at(self, time: float) -> _Past:
        past = self._past
        for entry in reversed(past):
            if entry.time <= time + 1e-9:
                return entry
        return past[0]

    def _fuse(self, gnss: Sequence[float], straight: bool, steady: bool) -> None:
        g = self.gains
        x = self.x
        then = self._past_at(self.time - g.latency_s)
        p_rate, q_rate, r_rate = then.rates
        xa, ya, za = g.antenna_position_x_m, g.antenna_position_y_m, g.antenna_position_z_m
        vx_f = then.vx * (1.0 + x[_S]) + x[_EVX]
        vy_f = then.vy + x[_EVY] + x[_C] * then.ay
        vxa = vx_f + q_rate * za - r_rate * ya
        vya = vy_f + r_rate * xa - p_rate * za
        gamma = then.grade - x[_B] / GRAVITY_M_S2 - x[_EG]
        cos_g, sin_g = math.cos(gamma), math.sin(gamma)
        lever_var = (g.antenna_position_std_m ** 2) * (p_rate * p_rate + q_rate * q_rate + r_rate * r_rate)
        accuracy = gnss[GNSS_SPEED_ACCURACY]
        if self._jumped(gnss, then, vxa, vya, gamma, accuracy if accuracy > 0.0 else g.speed_std_m_s):
            self._gated |= GnssFault.VELOCITY
            return
        # the receiver's correlated errors are states (north, west, up); what is left is white
        speed_std = _WHITE_SHARE * (accuracy if accuracy > 0.0 else g.speed_std_m_s)
        horizontal = math.hypot(vxa, vya)
        track = -gnss[GNSS_COURSE]  # the direction of travel, counter-clockwise from north
        along, across = (math.cos(track), math.sin(track)), (-math.sin(track), math.cos(track))
        receiver_along = along[0] * x[_EN] + along[1] * x[_EW]
        receiver_across = across[0] * x[_EN] + across[1] * x[_EW]
        accepted = False
        # speed over ground: V = |v_a| cos γ (a standing car's speed is noise about 0, which v̂_x
        # knows already)
        if horizontal > _MOVING_M_S:
            H: dict[int, float] = {}
            ux, uy = vxa / horizontal * cos_g, vya / horizontal * cos_g
            H[_S], H[_EVX], H[_EVY], H[_C] = ux * then.vx, ux, uy, uy * then.ay
            # (its grade term, −|v_a| sin γ δγ, is left out: a fraction of a per cent of the speed,
            # it would read a rolling-radius error as grade on a hill)
            H[_EN], H[_EW] = along
            accepted |= self._update(GNSS_SPEED, gnss[GNSS_SPEED] - horizontal * cos_g - receiver_along, H,
                                     speed_std ** 2 + lever_var, (_S, _EVX))
        # vertical velocity: v_z = v_xa sin γ + p y_a − q x_a
        H = {_EU: 1.0}  # slower than flight_path_min_speed_m_s it only tells the receiver's own error
        if horizontal >= g.flight_path_min_speed_m_s:
            H[_S], H[_EVX] = sin_g * then.vx, sin_g
            H[_EG] = -vxa * cos_g
            # the a_x total offset is learnt at a steady speed only: while the car accelerates, the
            # grade observer's error is its v̇_x and body-pitch transients, which would read as an offset
            H[_B] = H[_EG] / GRAVITY_M_S2 if steady else 0.0
        predicted = vxa * sin_g + p_rate * ya - q_rate * xa + x[_EU]
        vertical_std = _WHITE_SHARE * g.vertical_velocity_std_m_s
        accepted |= self._update(GNSS_VERTICAL_VELOCITY, gnss[GNSS_VERTICAL_VELOCITY] - predicted, H,
                                 vertical_std ** 2 + lever_var, (_EG, _B))
        # heading: a dual-antenna one sets and keeps h directly
        heading_accuracy = gnss[GNSS_HEADING_ACCURACY]
        if heading_accuracy > 0.0:
            measured = -gnss[GNSS_HEADING]
            if not self.heading_known:
                self._set_heading(measured - then.heading, heading_accuracy ** 2)
            H = {}
            H[_H] = 1.0
            accepted |= self._update(GNSS_HEADING, wrap_angle(measured - then.heading - x[_H]), H,
                                     heading_accuracy ** 2, (_H,))
        # course: −χ = ψ_int + h + β_a, above the least speed
        speed = gnss[GNSS_SPEED]
        if speed >= g.course_min_speed_m_s and horizontal > 1e-3:
            beta = math.atan2(vya, vxa)
            course_var = (speed_std / speed) ** 2 + lever_var / (speed * speed)
            measured = -gnss[GNSS_COURSE]
            if not self.heading_known:
                if straight:
                    sy = self._sigma[1]
                    self._set_heading(measured - then.heading - beta, course_var + (sy / horizontal) ** 2)
            else:
                H = {}
                h2 = horizontal * horizontal
                H[_H] = 1.0
                H[_EVY] = vxa / h2
                H[_C] = vxa / h2 * then.ay
                H[_EVX] = -vya / h2
                H[_S] = -vya / h2 * then.vx
                H[_EN], H[_EW] = across[0] / speed, across[1] / speed
                accepted |= self._update(GNSS_COURSE, wrap_angle(measured - then.heading - x[_H] - beta
                                                                 - receiver_across / speed), H,
                                         course_var, (_EVY, _H, _C))
        if accepted:
            self.since_fused_s = 0.0

    def _jumped(self, gnss: Sequence[float], then: _Past, vxa: float, vya: float, gamma: float,
                speed_std: float) -> bool:
        """A multipath episode: the receiver's horizontal velocity less the estimate's steps
        between two solutions by more than noise and the estimate's own change can explain; the
        solutions are not used until it steps back (or for ``reanchor_s``). The estimate's error
        changes slowly, so the step shows a jump that a level test would take for a moving car."""
        horizontal = math.hypot(vxa, vya) * math.cos(gamma)
        direction = then.heading + self._x[_H] + math.atan2(vya, vxa) if self.heading_known else None
        course = -gnss[GNSS_COURSE]
        speed = gnss[GNSS_SPEED]
        # horizontal only: the vertical residual carries the grade observer's transients (0.5° at
        # 20 m/s is 0.17 m/s), which step with every change of the car's acceleration
        if direction is None:  # without the heading: the speed only
            residual = (speed - horizontal, 0.0)
        else:
            residual = (speed * math.cos(course) - horizontal * math.cos(direction),
                        speed * math.sin(course) - horizontal * math.sin(direction))
        previous, self._residual = self._residual, (then.time, residual)
        if previous is None or then.time - previous[0] > 2.0:
            return self._suspect_until > then.time
        interval = then.time - previous[0]
        step = math.sqrt(sum((a - b) ** 2 for a, b in zip(residual, previous[1])))
        threshold = 4.0 * math.sqrt(2.0) * speed_std + 0.3 * interval + 0.1
        if step > threshold:
            if self._suspect_until > then.time:  # it stepped back: the episode is over
                self._suspect_until = -math.inf
                return False
            self._suspect_until = then.time + self.gains.reanchor_s
            return True
        return self._suspect_until > then.time

    def _set_heading(self, offset: float, variance: float) -> None:
        self.x[_H] = wrap_angle(offset)
        self._set_variance(_H, variance)
        self.heading_known = True

    def _update(self, which: int, innovation: float, H: dict[int, float], variance: float,
                reopens: tuple[int, ...]) -> bool:
        """One scalar update with the sparse row ``H`` (state → ∂h/∂x), gated; a quantity rejected
        for ``reanchor_s`` on end re-opens the error states it measures (``reopens``) to their
        priors and is then fused."""
        _, PH, S = self._project(H)
        S += variance
        bit = 1 << which
        since = self.time - self._last_seen[which]
        self._last_seen[which] = self.time
        if innovation * innovation > self.gains.innovation_gate ** 2 * S:
            self._rejected_s[which] += since
            self._gated |= bit
            if self._rejected_s[which] < self.gains.reanchor_s or not reopens:
                return False
            self._reopen(reopens)
            if not self.heading_known:  # the heading offset is set again on the next straight
                return False
            _, PH, S = self._project(H)
            S += variance
        self._rejected_s[which] = 0.0
        self._gated &= ~bit
        d = abs(innovation) / math.sqrt(S)
        if d > self.gains.robust_sigmas:  # Huber: a moderate outlier (a small multipath jump) counts less
            S += variance * (d / self.gains.robust_sigmas - 1.0)
        self._apply(PH, S, innovation)
        return True

    def _project(self, H: dict[int, float]) -> tuple[list[tuple[int, float]], list[float], float]:
        """The sparse row ``H``'s nonzero terms, P Hᵀ and H P Hᵀ."""
        P = self.P
        terms = [(j, h) for j, h in H.items() if h != 0.0]
        PH = [sum(P[i][j] * h for j, h in terms) for i in range(_N)]
        return terms, PH, sum(PH[j] * h for j, h in terms)

    def _apply(self, PH: list[float], S: float, innovation: float) -> None:
        """x ← x + K ν, P ← P − K (PH)ᵀ with K = PH / S, P kept symmetric."""
        P = self.P
        K = [v / S for v in PH]
        x = self.x
        for i in range(_N):
            x[i] += K[i] * innovation
        for i in range(_N):  # P ← P − K (PH)ᵀ, kept symmetric
            row, k = P[i], K[i]
            for j in range(i, _N):
                row[j] -= k * PH[j]
                P[j][i] = row[j]

    def _reopen(self, states: tuple[int, ...]) -> None:
        sx, sy, sg = self._sigma
        stationary = {_EVX: sx, _EVY: sy, _EG: sg}
        for i in states:
            prior = stationary.get(i, self._prior_std[i])
            if i == _H:
                self.heading_known = False
            self._set_variance(i, prior * prior)


def _valid(gnss: Sequence[float]) -> bool:
    """Every value finite and within its range (speed ≥ 0, angles in [0, 2π], accuracies ≥ 0)."""
    speed, course, vertical = gnss[GNSS_SPEED], gnss[GNSS_COURSE], gnss[GNSS_VERTICAL_VELOCITY]
    accuracy, heading, heading_accuracy = gnss[GNSS_SPEED_ACCURACY], gnss[GNSS_HEADING], gnss[GNSS_HEADING_ACCURACY]
    if not all(math.isfinite(v) for v in (speed, course, vertical, accuracy, heading, heading_accuracy)):
        return False
    return (0.0 <= speed <= 150.0 and 0.0 <= course <= _TWO_PI + 1e-9 and abs(vertical) <= 50.0
            and 0.0 <= accuracy <= 100.0 and 0.0 <= heading <= _TWO_PI + 1e-9 and 0.0 <= heading_accuracy <= 10.0)
