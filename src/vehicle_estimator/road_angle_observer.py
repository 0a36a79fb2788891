"""Road bank and grade observers (thesis section 4.1, Eqs. 4-1…4-21).

Angles: bank φ_r positive when the road's left edge is higher (roll sense), grade θ_r
positive uphill. The road (frame) orientation is Rz(ψ) Ry(−θ_r) Rx(φ_r); the body sits on it
rotated by pitch θ_v (nose down positive) and roll φ_v.

Frame rates (Eq. 4-5, re-derived): the gyro measures the body's rate in body axes; removing the
body's own roll and pitch rates (from the roll/pitch observer) and turning back to the frame:

    ω_f = Ry(θ_v) Rx(φ_v) (ω_m − [φ̇_v, 0, 0]) − [0, θ̇_v, 0]

Road-angle rates (Eqs. 4-8…4-11, re-derived for this frame with ZYX Euler angles ψ, −θ_r, φ_r):

    φ̇_r = ω_fx − (ω_fy sin φ_r + ω_fz cos φ_r) tan θ_r
    θ̇_r = −(ω_fy cos φ_r − ω_fz sin φ_r)

Quasi-static angles (Eqs. 4-13, 4-18 in these conventions: a_y,m = v̇_y + ψ̇ v_x + g sin(φ_v + φ_r),
a_x,m = v̇_x − ψ̇ v_y + g sin(θ_r − θ_v)):

    φ_r,s = asin((a_y,m − ψ̇ v_x) / g) − φ̂_v              (v̇_y ≈ 0)
    θ_r,s = asin((a_x,m − v̇_x + ψ̇ v_y) / g) + θ̂_v        (v̇_x from the velocity estimate)

Observer (Eqs. 4-14…4-16, the same for grade with Eqs. 4-19…4-21):

    φ̂̇_r = φ̇_r + K_p e + K_i ∫e + K_D ė,      φ̂̇_r,f = a φ̂_r,f + b φ̂_r + K_1 e,    e = φ_r,s,f − φ̂_r,f

Deviations in the grade's quasi-static angle (no grade from a maneuver on a flat road).
v̇_x is the filtered derivative of v̂_x, i.e. v̇_x through a first-order lag of τ; the measured side
(a_x + ψ̇ v_y and the body pitch) goes through the same lag, and the lagged angle is led by τ times
the kinematic grade rate (the gyros' rate has no lag):

    θ_r,s = asin((LP_τ(a_x,m + ψ̇ v_y) − v̇_x) / g) + LP_τ(θ̂_v) + τ θ̇_r

— without the lag every change of the acceleration is a grade for a few τ (a 4 m/s² throttle
release in 0.2 s would put 2.6° into the estimate). Its corrections are weighted by
1 / (1 + (v̇_x / a_0)²): the reference's errors (wheel slip, rolling radii a few percent apart, the
body-pitch model) grow with the car's acceleration, and v̂_x also jumps when the velocity filter
changes the wheels it trusts. Two more guards keep the reference honest: the velocity filter's
torque-based drive state (``longitudinal_velocity_kf``) and the wheels' agreement before v̇_x is
used (``integrated``).

The excitation switch (Figure 4.3) turns every correction off (and freezes the integral) while
the yaw rate or its derivative is large: then φ_r,s is wrong and the kinematic rate alone carries
the estimate. Deviation: it turns them back on only after ``quiet_hold_s`` below both thresholds —
a slalom passes through zero yaw rate twice a period, and each pass would feed the bank a
quasi-static angle that still carries v̇_y (the price: a slow slide is held in the bank longer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehicle_common.checks import check_ranges

from .filters import FilteredDerivative, LowPass
from .vehicle_data_sheet import GRAVITY_M_S2

__all__ = ["RoadAngleGains", "RoadExcitationGains", "RoadAngleInputs", "RoadAngleObserver", "frame_rates",
           "road_angle_rates"]


@dataclass(frozen=True)
class RoadAngleGains:
    """One channel's observer (bank: ``bank_*``, grade: ``grade_*``; Eqs. 4-14…4-16, 4-19…4-21)."""

    kp_per_s: float = 1.5  # K_p (K_p' for grade)
    ki_per_s2: float = 0.05  # K_i (small: the integral only removes a slow kinematic-rate bias)
    kd: float = 0.0  # K_D
    k1_per_s: float = 0.05  # K_1 (small)
    filter_cutoff_hz: float = 2.0  # a, b of the low-pass filters
    error_rate_filter_s: float = 0.05  # time constant of ė's filtered derivative (K_D's input)
    angle_limit_rad: float = 0.6  # |angle| bound (34°)
    integral_limit_rad_s: float = 0.2
    # Below it this angle is not changing: the body-angle observer may learn the gyro bias of the
    # same axis (bank: roll gyro, grade: pitch gyro).
    road_rate_quiet_rad_s: float = 0.01

    RANGES = (
        ("kp_per_s", 0.0, 100.0), ("ki_per_s2", 0.0, 100.0), ("kd", 0.0, 10.0), ("k1_per_s", 0.0, 100.0),
        ("filter_cutoff_hz", 0.01, 50.0), ("error_rate_filter_s", 1e-3, 1.0), ("angle_limit_rad", 0.01, 1.5),
        ("integral_limit_rad_s", 0.0, 10.0), ("road_rate_quiet_rad_s", 0.0, 1.0),
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "road-angle gain")


@dataclass(frozen=True)
class RoadExcitationGains:
    """What both channels share (``road_*``): the excitation switch of Figure 4.3 and the v̇_x of
    the grade's quasi-static angle (Eq. 4-18)."""

    yaw_rate_threshold_rad_s: float = 0.08  # lateral excitation switch
    yaw_accel_threshold_rad_s2: float = 0.3
    yaw_accel_filter_s: float = 0.05
    quiet_hold_s: float = 0.6  # the excitation switch closes only after this long below its thresholds
    accel_derivative_filter_s: float = 0.1  # v̇_x from the velocity estimate
    anchor_s: float = 0.3  # wheels trusted this long before v̇_x is used (3 filter time constants)
    min_grade_speed_m_s: float = 2.0  # below it, unless every wheel stands still, no grade correction
    # the grade's corrections weighted by 1 / (1 + (v̇_x / this)²): the quasi-static grade's errors
    # (wheel slip, rolling radius, the body-pitch model) grow with the car's acceleration;
    # 0 = always full weight
    grade_reference_accel_m_s2: float = 1.0

    RANGES = (
        ("yaw_rate_threshold_rad_s", 0.0, 10.0), ("yaw_accel_threshold_rad_s2", 0.0, 100.0),
        ("yaw_accel_filter_s", 1e-3, 1.0), ("quiet_hold_s", 0.0, 10.0), ("accel_derivative_filter_s", 1e-3, 2.0),
        ("anchor_s", 0.0, 10.0), ("min_grade_speed_m_s", 0.0, 20.0), ("grade_reference_accel_m_s2", 0.0, 100.0),
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "road excitation gain")


def frame_rates(rates: tuple[float, float, float], roll: float, pitch: float, roll_rate_body: float,
                pitch_rate_body: float) -> tuple[float, float, float]:
    """ω_f of Eq. 4-5 (re-derived, see the module docstring)."""
    p, q, r = rates
    p -= roll_rate_body
    cph, sph = math.cos(roll), math.sin(roll)
    cth, sth = math.cos(pitch), math.sin(pitch)
    y1 = cph * q - sph * r  # Rx(φ) ω
    z1 = sph * q + cph * r
    wx = cth * p + sth * z1  # Ry(θ) (...)
    wz = -sth * p + cth * z1
    return wx, y1 - pitch_rate_body, wz


def road_angle_rates(frame: tuple[float, float, float], bank: float, grade: float) -> tuple[float, float]:
    """(φ̇_r, θ̇_r) of Eqs. 4-8…4-11 (re-derived)."""
    wx, wy, wz = frame
    cb, sb = math.cos(bank), math.sin(bank)
    bank_rate = wx - (wy * sb + wz * cb) * math.tan(grade)
    grade_rate = -(wy * cb - wz * sb)
    return bank_rate, grade_rate


class _Channel:
    """One PID observer with its filters and excitation switch (Eqs. 4-14…4-16)."""

    def __init__(self, gains: RoadAngleGains) -> None:
        self.gains = gains
        self.reference = LowPass(gains.filter_cutoff_hz)
        self.error_rate = FilteredDerivative(gains.error_rate_filter_s)
        self.reset()

    def reset(self) -> None:
        self.angle = 0.0
        self.filtered = 0.0
        self.integral = 0.0
        self.reference.reset()
        self.error_rate.reset()
        self.started = False

    def step(self, kinematic_rate: float, static_angle: float, quiet: bool, dt: float, weight: float = 1.0) -> float:
        """``weight`` (0…1) scales the corrections: how far the quasi-static angle is trusted now."""
        g = self.gains
        if not self.started:  # start from the quasi-static angle (a parked car knows its road)
            self.started = True
            self.angle = self.filtered = static_angle
            self.reference.reset(static_angle)
        reference = self.reference.step(static_angle, dt)
        error = reference - self.filtered  # Eq. 4-16
        d_error = self.error_rate.step(error, dt)
        correction = 0.0
        if quiet:
            il = g.integral_limit_rad_s
            self.integral = max(-il, min(il, self.integral + weight * g.ki_per_s2 * error * dt))
            correction = weight * (g.kp_per_s * error + g.kd * d_error) + self.integral
        limit = g.angle_limit_rad
        self.angle = max(-limit, min(limit, self.angle + dt * (kinematic_rate + correction)))  # Eq. 4-14
        alpha = self.reference.coefficient(dt)
        k1_term = dt * weight * g.k1_per_s * error if quiet else 0.0
        self.filtered += alpha * (self.angle - self.filtered) + k1_term  # Eq. 4-15
        return self.angle


@dataclass(slots=True)
class RoadAngleInputs:
    """What ``RoadAngleObserver.step`` reads of a step (the composition refills one each step)."""

    rates: tuple[float, float, float] = (0.0, 0.0, 0.0)  # gyro rates, every identified bias removed [rad/s]
    ax: float = 0.0  # the measured specific force [m/s²]
    ay: float = 0.0
    roll: float = 0.0  # the body angles of the previous step [rad]
    pitch: float = 0.0
    body_rates: tuple[float, float] = (0.0, 0.0)  # the body's own roll and pitch rates [rad/s]
    vx: float = 0.0  # the velocity estimates of the previous step [m/s]
    vy: float = 0.0
    anchored_s: float = 0.0  # how long v̂_x has trusted a wheel with the usable wheels agreeing [s]
    wheels_stopped: bool = False
    roll_rate_substituted: bool = False
    pitch_rate_substituted: bool = False


class RoadAngleObserver:
    """Bank (Eqs. 4-12…4-16) and grade (Eqs. 4-17…4-21) with the excitation switch."""

    def __init__(self, bank_gains: RoadAngleGains | None = None, grade_gains: RoadAngleGains | None = None,
                 excitation: RoadExcitationGains | None = None) -> None:
        self.bank = _Channel(bank_gains or RoadAngleGains())
        self.grade = _Channel(grade_gains or RoadAngleGains())
        self.excitation = excitation or RoadExcitationGains()
        self.yaw_accel = FilteredDerivative(self.excitation.yaw_accel_filter_s)
        self.vx_rate = FilteredDerivative(self.excitation.accel_derivative_filter_s)
        # a_x and the body pitch through the same lag as v̇_x (see ``step``)
        lag_hz = 1.0 / (2.0 * math.pi * self.excitation.accel_derivative_filter_s)
        self.lagged_accel = LowPass(lag_hz)
        self.lagged_pitch = LowPass(lag_hz)
        self.reset()

    def reset(self) -> None:
        self.bank.reset()
        self.grade.reset()
        self.yaw_accel.reset()
        self.vx_rate.reset()
        self.lagged_accel.reset()
        self.lagged_pitch.reset()
        self._lag_started = False
        self.rates = (0.0, 0.0)
        self.frame = (0.0, 0.0, 0.0)
        self.quiet = True
        self.quiet_time = 0.0

    @property
    def bank_steady(self) -> bool:
        """The bank is not changing (|φ̇_r| below ``bank_road_rate_quiet_rad_s``): a roll-gyro bias may be learnt."""
        return abs(self.rates[0]) < self.bank.gains.road_rate_quiet_rad_s

    @property
    def grade_steady(self) -> bool:
        """The grade is not changing (|θ̇_r| below ``grade_road_rate_quiet_rad_s``): a pitch-gyro bias may be learnt."""
        return abs(self.rates[1]) < self.grade.gains.road_rate_quiet_rad_s

    def step(self, inputs: RoadAngleInputs, dt: float) -> tuple[float, float]:
        """(bank, grade) [rad] from the gyro rates [rad/s], the measured a_x, a_y [m/s²], the body
        angles and rates, and the velocity estimates of the previous step.

        v̇_x of Eq. 4-18 is the filtered derivative of v̂_x, used only once the velocity filter has
        trusted a wheel, with the usable wheels agreeing, for ``anchor_s`` (``anchored_s``: for how
        long it has): when it trusts no
        wheel it integrates the grade, and differentiating it would feed the grade back into
        itself. Otherwise the grade is carried by its kinematic rate alone. Below
        ``min_grade_speed_m_s`` v̇_x is used only with every wheel standing still (``wheels_stopped``,
        v̇_x = 0 known exactly): a car pulling away has quantised, slipping wheel speeds."""
        rates, ax, ay, roll, pitch = inputs.rates, inputs.ax, inputs.ay, inputs.roll, inputs.pitch
        body_rates, vx, vy, anchored_s = inputs.body_rates, inputs.vx, inputs.vy, inputs.anchored_s
        wheels_stopped = inputs.wheels_stopped
        roll_rate_substituted, pitch_rate_substituted = inputs.roll_rate_substituted, inputs.pitch_rate_substituted
        g = self.excitation
        yaw_rate = rates[2]
        psi_dd = self.yaw_accel.step(yaw_rate, dt)
        # v̇_x is a filtered derivative, i.e. v̇_x through a first-order lag of τ: the measured side
        # of Eq. 4-18 goes through the same lag, or every change of the acceleration (a throttle
        # release, the onset of braking) appears as a grade for a few τ.
        if not self._lag_started:
            self._lag_started = True
            self.lagged_accel.reset(ax + yaw_rate * vy)
            self.lagged_pitch.reset(pitch)
        lagged_accel = self.lagged_accel.step(ax + yaw_rate * vy, dt)
        lagged_pitch = self.lagged_pitch.step(pitch, dt)
        if anchored_s > 0.0:
            vx_dot: float | None = self.vx_rate.step(vx, dt)
            if anchored_s < g.anchor_s:
                vx_dot = None  # the derivative's filter is still settling
            elif not wheels_stopped and abs(vx) < g.min_grade_speed_m_s:
                vx_dot = None  # pulling away: quantised, slipping wheels make v̇_x unreliable
        else:
            self.vx_rate.reset()  # restarts with the next trusted sample: no derivative across a gap
            vx_dot = None
        calm = abs(yaw_rate) < g.yaw_rate_threshold_rad_s and abs(psi_dd) < g.yaw_accel_threshold_rad_s2
        self.quiet_time = self.quiet_time + dt if calm else 0.0
        self.quiet = calm and self.quiet_time >= g.quiet_hold_s
        self.frame = frame_rates(rates, roll, pitch, body_rates[0], body_rates[1])
        bank_rate, grade_rate = road_angle_rates(self.frame, self.bank.angle, self.grade.angle)
        # A substituted gyro says nothing of the road: its axis is not integrated (the road's
        # angle is carried, and corrected by its quasi-static angle where the road is quiet).
        if roll_rate_substituted:
            bank_rate = 0.0
        if pitch_rate_substituted:
            grade_rate = 0.0
        self.rates = (bank_rate, grade_rate)
        gravity = GRAVITY_M_S2
        bank_static = math.asin(max(-1.0, min(1.0, (ay - yaw_rate * vx) / gravity))) - roll  # Eq. 4-13
        bank = self.bank.step(bank_rate, bank_static, self.quiet, dt)
        if vx_dot is None:
            # No trusted v̇_x: carry the grade on its kinematic rate (nothing to carry before the
            # first quasi-static angle).
            grade = self.grade.step(grade_rate, self.grade.angle, False, dt) if self.grade.started else 0.0
        else:
            # the lagged grade, led by τ times its kinematic rate (the gyros' rate has no lag): a
            # real grade change is then not followed τ late
            grade_static = (math.asin(max(-1.0, min(1.0, (lagged_accel - vx_dot) / gravity))) + lagged_pitch
                            + g.accel_derivative_filter_s * grade_rate)  # Eq. 4-18
            a0 = g.grade_reference_accel_m_s2
            # the car's acceleration, not the measured a_x: on a 9° ramp that is 1.5 m/s² of
            # gravity, which would weigh a steady grade's own corrections down;
            # v̂_x also jumps when the filter changes the wheels it trusts, and is weighted down then
            weight = 1.0 / (1.0 + (vx_dot / a0) ** 2) if a0 > 0.0 else 1.0
            grade = self.grade.step(grade_rate, grade_static, self.quiet, dt, weight)
        return bank, grade
