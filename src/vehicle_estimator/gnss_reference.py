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

    x = [s, e_vx, e_vy, h, b_r, e_γ, B, k]

- s: the wheels' rolling radius relative to the data sheet's, R = R_e (1 + s); the wheel-anchored
  v̂_x is then v̂_x (1 + s) (random walk, σ_s √t: wear, pressure, temperature);
- e_vx, e_vy: what is left of v̂_x's and v̂_y's errors — first-order Gauss–Markov processes of
  stationary σ the estimator's own 1σ (v̂_x's without its radius term, which s carries) and
  correlation times ``speed_error_correlation_s`` and ``lateral_error_correlation_s``. The fused
  velocities are v_x = v̂_x (1 + s) + e_vx, v_y = v̂_y + e_vy;
- h, b_r, k: the heading offset, ψ = ψ_int + h with ψ_int the integrated yaw rate (ISO 8855 yaw,
  counter-clockwise from north), the yaw gyro's bias left after its calibration and its scale
  error, ψ̇_int = (1 + k) r + b_r so ḣ = −b_r − k r (a 1 % scale error turns a 90° corner into a
  0.9° heading error: 0.3 m/s of v_y at 20 m/s if it were left to e_vy);
- e_γ: the grade observer's error beyond the a_x offset (Gauss–Markov, σ the grade's own 1σ,
  ``grade_error_correlation_s``), and B: the a_x channel's total offset, the accelerometer's plus
  g times the pitch misalignment (a_x reads f_x + B). The grade observer sees a_x less the mass
  identification's intercept b̂_x, so its grade is high by (B − b̂_x) / g (Eq. 4-18's asin, to
  first order): γ = γ̂ − (B − b̂_x) / g − e_γ.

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
where h is known.

Faults, none of which is ever fused:

- a value not finite or out of its range (a speed below 0, a course outside [0, 2π]): ``invalid``;
- a solution counter that advances while every value stays the same on a moving car: ``frozen``
  (a counter that stops is an outage, expected, and no fault);
- an innovation beyond ``innovation_gate`` of its σ (multipath, or a speed contradicting the
  wheel-anchored v̂_x): that quantity is rejected and flagged; rejected for ``reanchor_s`` on
  end, the error state it measures is re-opened to its prior (the estimator, not the receiver,
  may be what is wrong).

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
_S, _EVX, _EVY, _H, _BR, _EG, _B, _K = range(_N := 8)
_TWO_PI = 2.0 * math.pi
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
    innovation_gate: float = 5.0  # an innovation beyond this many σ is a jump, not data
    reanchor_s: float = 3.0  # a quantity rejected this long re-opens the error state it measures
    frozen_solutions: int = 3  # this many new solutions with the very same values on a moving car: frozen
    timeout_s: float = 1.0  # no solution fused for this long: gnss_in_use turns false
    radius_walk_relative_per_sqrt_s: float = 2e-5  # the rolling radius's random walk
    speed_error_correlation_s: float = 5.0  # e_vx's Gauss–Markov time
    lateral_error_correlation_s: float = 2.0  # e_vy's
    grade_error_correlation_s: float = 5.0  # e_γ's
    straight_yaw_rate_rad_s: float = 0.03  # the heading offset is first set on a straight
    straight_lateral_accel_m_s2: float = 0.5
    # validity flags: true while the learnt quantity's 99 % interval is within the bound
    radius_valid_relative_error: float = 0.005
    heading_valid_error_rad: float = 0.03
    offset_valid_error_m_s2: float = 0.05

    RANGES = (("latency_s", 0.0, 5.0), ("antenna_position_x_m", -10.0, 10.0), ("antenna_position_y_m", -5.0, 5.0),
              ("antenna_position_z_m", -5.0, 5.0), ("antenna_position_std_m", 0.0, 5.0),
              ("speed_std_m_s", 1e-4, 10.0), ("vertical_velocity_std_m_s", 1e-4, 10.0),
              ("velocity_error_correlation_s", 0.0, 100.0),
              ("course_min_speed_m_s", 0.1, 100.0), ("innovation_gate", 1.0, 100.0), ("reanchor_s", 0.0, 1000.0),
              ("frozen_solutions", 2, 1000), ("timeout_s", 0.01, 1000.0),
              ("radius_walk_relative_per_sqrt_s", 0.0, 0.1), ("speed_error_correlation_s", 0.01, 1000.0),
              ("lateral_error_correlation_s", 0.01, 1000.0), ("grade_error_correlation_s", 0.01, 1000.0),
              ("straight_yaw_rate_rad_s", 0.0, 1.0), ("straight_lateral_accel_m_s2", 0.0, 10.0),
              ("radius_valid_relative_error", 1e-5, 1.0), ("heading_valid_error_rad", 1e-5, 3.2),
              ("offset_valid_error_m_s2", 1e-5, 10.0))

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "GNSS reference")


@dataclass
class GnssReferenceInputs:
    """One step's inputs (``GnssReference.step``): the receiver's values (``GNSS_*`` order), the
    estimator's v̂_x, v̂_y [m/s] and γ̂ [rad] of this step, the body rates (p, q, r) it used
    [rad/s], the a_x offset it removed [m/s²], its own σ of v̂_x, v̂_y, γ̂ (the last step's) and
    whether the car drives straight."""

    gnss: Sequence[float] = (0.0,) * 7
    vx: float = 0.0
    vy: float = 0.0
    grade: float = 0.0
    rates: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_bias: float = 0.0
    sigma: tuple[float, float, float] = (0.0, 0.0, 0.0)
    straight: bool = False


class _Past(NamedTuple):
    """The estimator's outputs of one step, as a delayed solution is compared with them."""

    time: float
    vx: float
    vy: float
    grade: float
    heading: float  # ψ_int
    rates: tuple[float, float, float]
    accel_bias: float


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
                           yaw_scale_relative_std)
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
        self._sigma = (0.0, 0.0, 0.0)  # the estimator's own σ of v_x (radius term removed), v_y, γ
        self._unpredicted_s = 0.0  # time since the error states were last predicted [s]
        self._turned_rad = 0.0  # the integrated yaw rate over that time [rad]
        self._cache()
        self.fused = 0  # solutions fused so far
        self._arrival_s = -math.inf
        self._interval_s = 0.1  # between solutions (its running mean) [s]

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
        self._p = (P[_S][_S], P[_EVX][_EVX], P[_S][_EVX], P[_EVY][_EVY], P[_EG][_EG], P[_B][_B], P[_EG][_B], P[_H][_H])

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
        return vy + self._x[_EVY] if self.active else vy

    def vy_std(self, vy_std: float) -> float:
        return min(math.sqrt(self._p[3]), vy_std) if self.active else vy_std

    def grade(self, grade: float, accel_bias: float) -> float:
        """The fused grade [rad] of the estimator's ``grade`` (its a_x with ``accel_bias`` removed)."""
        if not self.active:
            return grade
        x = self._x
        return grade - (x[_B] - accel_bias) / GRAVITY_M_S2 - x[_EG]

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

    def ax_total_offset(self, accel_bias: float, accel_bias_std: float) -> tuple[float, float]:
        """The a_x channel's total offset B [m/s²] and its 1σ; without a receiver, the mass
        identification's intercept (which holds g θ_m too) and its σ."""
        if not self.active:
            return accel_bias, accel_bias_std
        return self._x[_B], math.sqrt(self._p[5])

    def flags(self) -> tuple[bool, bool, bool]:
        """Radius, heading offset and a_x total offset learnt: their 99 % interval within the bound."""
        if not self.active:
            return False, False, False
        g, p = self.gains, self._p
        z = 2.576
        return (z * math.sqrt(p[0]) <= g.radius_valid_relative_error,
                self.heading_known and z * math.sqrt(p[7]) <= g.heading_valid_error_rad,
                z * math.sqrt(p[5]) <= g.offset_valid_error_m_s2)

    # -- the step ----------------------------------------------------------------------------------
    def step(self, inputs: GnssReferenceInputs, dt: float) -> None:
        """One sample of ``dt`` seconds (``GnssReferenceInputs``)."""
        gnss, vx, vy, grade, rates = inputs.gnss, inputs.vx, inputs.vy, inputs.grade, inputs.rates
        accel_bias, sigma, straight = inputs.accel_bias, inputs.sigma, inputs.straight
        self.time += dt
        self.heading_int += rates[2] * dt
        self._turned_rad += rates[2] * dt
        self.since_fused_s += dt
        count = gnss[GNSS_SOLUTION_COUNT]
        if count == 0 and not self.active:  # no receiver, or no fix yet: nothing to buffer for
            self.invalid = False
            return
        past = self._past
        past.append(_Past(self.time, vx, vy, grade, self.heading_int, rates, accel_bias))
        horizon = self.time - self.gains.latency_s - 0.05
        while past[0].time <= horizon and len(past) > 2 and past[1].time <= horizon:
            past.popleft()
        self._unpredicted_s += dt
        if self.active and self._unpredicted_s >= PREDICT_EVERY_S:
            self._sigma_from(vx, sigma)
            self._predict(self._unpredicted_s)
            self._cache()
        if not math.isfinite(count) or count <= 0.0:
            self.invalid = not math.isfinite(count) or count < 0.0
            return
        if count == self.last_count:  # between solutions, or an outage: nothing new
            return
        self.last_count = count
        if math.isfinite(self._arrival_s):
            self._interval_s += 0.2 * (min(self.time - self._arrival_s, 10.0) - self._interval_s)
        self._arrival_s = self.time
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
        if not self.active:
            self.active = True
            self._reset_errors()
        else:
            self._predict(self._unpredicted_s)
        self._unpredicted_s = 0.0
        self._fuse(gnss, straight)
        self._cache()

    def _sigma_from(self, vx: float, sigma: tuple[float, float, float]) -> None:
        """The Gauss–Markov states' stationary σ: the estimator's own, v_x's without its radius term."""
        radius_term = vx * self._prior_std[_S]
        self._sigma = (math.sqrt(max(sigma[0] ** 2 - radius_term ** 2, (0.1 * sigma[0]) ** 2)), sigma[1], sigma[2])

    def _reset_errors(self) -> None:
        """The Gauss–Markov states at their stationary σ (the estimator's own)."""
        sx, sy, sg = self._sigma
        for i, s in ((_EVX, sx), (_EVY, sy), (_EG, sg)):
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
        for i, tau, sigma in ((_EVX, g.speed_error_correlation_s, self._sigma[0]),
                              (_EVY, g.lateral_error_correlation_s, self._sigma[1]),
                              (_EG, g.grade_error_correlation_s, self._sigma[2])):
            a = math.exp(-dt / tau)
            decay[i] = a
            q[i] = (1.0 - a * a) * sigma * sigma
        q[_S] = g.radius_walk_relative_per_sqrt_s ** 2 * dt
        q[_H] = 0.5 * self._gyro_noise_density ** 2 * dt
        q[_BR] = (1e-5) ** 2 * dt  # the yaw gyro's bias drift after its calibration [rad/s/√s]
        q[_B] = (2e-3) ** 2 * dt  # the accelerometer's offset walk [m/s²/√s]
        x = self.x
        for i in (_EVX, _EVY, _EG):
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

    def _past_at(self, time: float) -> _Past:
        past = self._past
        for entry in reversed(past):
            if entry.time <= time + 1e-9:
                return entry
        return past[0]

    def _fuse(self, gnss: Sequence[float], straight: bool) -> None:
        g = self.gains
        x = self.x
        then = self._past_at(self.time - g.latency_s)
        p_rate, q_rate, r_rate = then.rates
        xa, ya, za = g.antenna_position_x_m, g.antenna_position_y_m, g.antenna_position_z_m
        vx_f = then.vx * (1.0 + x[_S]) + x[_EVX]
        vy_f = then.vy + x[_EVY]
        vxa = vx_f + q_rate * za - r_rate * ya
        vya = vy_f + r_rate * xa - p_rate * za
        gamma = then.grade - (x[_B] - then.accel_bias) / GRAVITY_M_S2 - x[_EG]
        cos_g, sin_g = math.cos(gamma), math.sin(gamma)
        lever_var = (g.antenna_position_std_m ** 2) * (p_rate * p_rate + q_rate * q_rate + r_rate * r_rate)
        accuracy = gnss[GNSS_SPEED_ACCURACY]
        # correlated errors: the solutions within a correlation time count as 1 + 2 τ / T of them
        inflation = math.sqrt(1.0 + 2.0 * g.velocity_error_correlation_s / max(self._interval_s, 1e-3))
        speed_std = (accuracy if accuracy > 0.0 else g.speed_std_m_s) * inflation
        horizontal = math.hypot(vxa, vya)
        accepted = False
        # speed over ground: V = |v_a| cos γ, ∂V/∂γ = −|v_a| sin γ with ∂γ/∂e_γ = −1, ∂γ/∂B = −1/g
        # (a standing car's speed is noise about 0, which v̂_x knows already)
        if horizontal > _MOVING_M_S:
            H: dict[int, float] = {}
            ux, uy = vxa / horizontal * cos_g, vya / horizontal * cos_g
            H[_S], H[_EVX], H[_EVY] = ux * then.vx, ux, uy
            H[_EG] = horizontal * sin_g
            H[_B] = H[_EG] / GRAVITY_M_S2
            accepted |= self._update(GNSS_SPEED, gnss[GNSS_SPEED] - horizontal * cos_g, H,
                                     speed_std ** 2 + lever_var, (_S, _EVX))
        # vertical velocity: v_z = v_xa sin γ + p y_a − q x_a
        H = {}
        H[_S], H[_EVX] = sin_g * then.vx, sin_g
        H[_EG] = -vxa * cos_g
        H[_B] = H[_EG] / GRAVITY_M_S2
        predicted = vxa * sin_g + p_rate * ya - q_rate * xa
        vertical_std = g.vertical_velocity_std_m_s * inflation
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
                H[_EVX] = -vya / h2
                H[_S] = -vya / h2 * then.vx
                accepted |= self._update(GNSS_COURSE, wrap_angle(measured - then.heading - x[_H] - beta), H,
                                         course_var, (_EVY, _H))
        if accepted:
            self.since_fused_s = 0.0
            self.fused += 1

    def _set_heading(self, offset: float, variance: float) -> None:
        self.x[_H] = wrap_angle(offset)
        self._set_variance(_H, variance)
        self.heading_known = True

    def _update(self, which: int, innovation: float, H: dict[int, float], variance: float,
                reopens: tuple[int, ...]) -> bool:
        """One scalar update with the sparse row ``H`` (state → ∂h/∂x), gated; a quantity rejected
        for ``reanchor_s`` on end re-opens the error states it measures (``reopens``) to their
        priors and is then fused."""
        P = self.P
        terms = [(j, h) for j, h in H.items() if h != 0.0]
        PH = [sum(P[i][j] * h for j, h in terms) for i in range(_N)]
        S = sum(PH[j] * h for j, h in terms) + variance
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
            PH = [sum(P[i][j] * h for j, h in terms) for i in range(_N)]
            S = sum(PH[j] * h for j, h in terms) + variance
        self._rejected_s[which] = 0.0
        self._gated &= ~bit
        K = [v / S for v in PH]
        x = self.x
        for i in range(_N):
            x[i] += K[i] * innovation
        for i in range(_N):  # P ← P − K (PH)ᵀ, kept symmetric
            row, k = P[i], K[i]
            for j in range(i, _N):
                row[j] -= k * PH[j]
                P[j][i] = row[j]
        return True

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
