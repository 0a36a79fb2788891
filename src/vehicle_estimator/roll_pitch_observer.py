"""Body roll and pitch observers (thesis section 3.1, Eqs. 3-1…3-12).

Each angle has two paths (thesis Figure 3.1): the integral of the measured body rate, exact in
transients but drifting with gyro bias, and a model-based angle from the measured specific force,
right on average but wrong in fast transients. The observer blends them:

    φ̂̇   = (φ̇_m − φ̇_frame − b̂) + K1 (φ_s,f − φ̂_f)                       (Eq. 3-6)
    ż1  = a z1 + b φ̂ + K2 (φ_s,f − φ̂_f),   φ̂_f = z1                      (Eqs. 3-7, 3-8)

with φ_s,f the low-passed model angle (a = −ω_c, b = ω_c) and K1 scheduled on the excitation:
large when |d a_y/dt| is below ``jerk_threshold`` (slow excitation: trust the model), small above
it (Section 3.1.2's rules). The pitch channel is the same with a_x (Eqs. 3-9…3-12).

Deviations from the thesis, each to reduce error (documented here and tested):

1. Sign conventions: roll positive right side down, pitch positive nose down. A positive
   a_y (left turn) rolls the body right side down, so φ_s has the sign of a_y; a positive a_x
   (acceleration) pitches the nose up, so θ_s has the sign of −a_x.
2. Model angle: instead of the static relation φ_s = m H_RC a_y / K_φ (Eq. 3-5), the 1-DOF roll
   model of Eq. 3-3 itself is integrated, with the gravity term m g H_RC φ that Eq. 3-3 omits:
       (Ixx + m H²) φ̈ = −C_φ φ̇ − (K_φ − m g H) φ + m H a_y
   In steady state it equals Eq. 3-5 (with K_φ − m g H); in transients it has the body's lag, so
   the correction term is right more often. ``reference="static"`` selects Eq. 3-5.
3. Gyro bias: the thesis's observer leaves a steady error b / K1 for a gyro bias b. A bias state
   b̂̇ = −k_b (φ_s,f − φ̂_f), adapted only in slow excitation and bounded, removes it.
4. Frame rate: Eq. 3-1 says the gyro measures frame rate plus body rate; the yaw rate is turned
   into body axes and subtracted, and the remainder converted into Euler-angle rates
   (``RollPitchObserver.step``).
5. Road rate: what of the (debiased) gyro rate the body model cannot explain, low-passed
   (``road_rate_filter_s``) and beyond a dead band (``road_rate_deadband_rad_s``), is the road
   turning the car (a ramp, a bank transition) and is not integrated into the body angle. The
   thesis's observer integrates it and lets the model correction pull it out: on a 9° ramp taken
   in 2 s that is a 4° body-pitch error (rate / K1) and a grade estimate lagging by as much. The
   model rate is driven by the accelerometer only, so this closes no loop through the road
   observer; the dead band keeps the body model's own transient errors out of it. In roll the
   filter is 1 s: a slalom's roll-model errors alternate within a second and average out below the
   dead band (over 0.2 s they would pass it and the roll error would double), while a bank
   transition turns the frame for seconds (a 1.5°→15° bank taken in 4 s put 3° into the body roll
   when integrated: 1.4° RMS roll error, 0.8° with the 1 s filter on the tuning set's 17 runs).
6. Gyro substitution (not in the thesis): while the gyro is faulty the angle follows the
   model's, led by its lag, φ_m + τ φ̇_m, pulled towards it at ``substitute_gain_per_s`` (the 1-DOF
   model lags the body by ~40 ms in roll: in M3 its error is 0.52° RMS, 0.27° led), and no gyro bias
   is learnt; integrating the model's rate instead left roll 1.5° off in a 1 s outage in a slalom.
   The scale and lead are fitted online to the sound observer's angle, φ̂ ≈ a φ_m + b φ̇_m
   (``substitute_fit_forgetting``): the model's stiffness, COG height and damping are the data
   sheet's, and its structure is one degree of freedom (fitted scales come out a few percent
   below 1, leads 0.03–0.06 s).
7. Model scale (not in the thesis): the data sheet's stiffness is known to ±15 %, and the model's
   angle with it, while the gyro measures the body's rate exactly (up to its noise). The model is
   run twice at unit scale, driven by the positive and by the negative part of the moment
   m H a (linear: their sum is the model), and the gyro's body rate (debiased, less the road rate),
   integrated and high-passed over ``scale_highpass_s`` (its bias drift removed), is fitted by least
   squares with forgetting, HP(∫φ̇_gyro) ≈ s⁺ HP(φ⁺) + s⁻ HP(φ⁻), on quasi-static samples (the jerk
   below its threshold: in a transient the 1-DOF model's dynamics are not the body's) where the models
   move (``scale_min_angle_rad``), the road is steady and the other axis's specific force is small
   (``scale_max_cross_accel_m_s2``: in a slalom the pitch gyro reads the lateral dynamics' pitching);
   the reference is s⁺ φ⁺ + s⁻ φ⁻. Two
   scales because a suspension's anti-dive (braking) and anti-squat (driving) geometry take
   different shares of the longitudinal load transfer past the springs: one pitch arm describes
   neither. Over a few seconds the gyro's integral is the body's angle, whatever the model says.
   Off by default (``scale_prior_std = 0``): it corrects a data sheet's roll or pitch stiffness
   that is off, but with an exact data sheet the brake/drive geometry of the suspension alone pulls
   a scale off its true 1, and in roll a slalom throws the fit to its bounds (the measured trade is
   in the evaluation documentation).
8. Static trim from a load changed at a stop (not in the thesis, whose model knows one load): a
   payload of weight W at x_p ahead of and y_p left of the COG tilts the body by a static
   θ₀ = W x_p / K_θ (nose down) and φ₀ = −W y_p / K_φ (right side down), which the 1-DOF model,
   driven by the specific force, never predicts: three passengers and luggage behind the COG pitch
   an SUV 0.45° nose up, the observer pulls the estimate back to the model's 0 within a second
   and keeps it 0.5° off for the rest of the journey. While the wheels stand the road cannot turn,
   so every change of the accelerometer's tilt is the body's: θ₀ changes by −Δa_x / g and φ₀ by
   Δa_y / g (body-axis specific force, ``StandstillTrim``: a 1 s mean, ending 0.25 s before the
   sample so that a launch's first motion is not in it, against the stop's first such mean;
   changes below ``trim_deadband_rad`` are the accelerometer's noise and drift, not a load). The
   reference is the model's angle plus the trim, and while the wheels stand no gyro rate is taken
   for the road's (deviation 5 would take the loading's rate for a ramp). The trim is also the
   payload's moment K θ₀ that moves load between the axles (``vertical_force``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from vehicle_common.checks import check_ranges
from vehicle_common.units import SAMPLE_TIME_S

from .filters import FilteredDerivative, HighPass, LowPass, RecursiveLeastSquares2
from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["BodyAngleGains", "AxisInputs", "BodyAngleObserver", "BodyAngleInputs", "RollPitchObserver", "ROLL_GAINS"]


@dataclass(frozen=True)
class BodyAngleGains:
    """Gains of one body-angle channel (thesis leaves the numbers open; defaults from plant runs)."""

    gain_slow_per_s: float = 1.0  # K1 when the excitation is slow
    gain_fast_per_s: float = 0.05  # K1 when the excitation is fast
    gain_filter_per_s: float = 0.05  # K2 (small, fixed)
    jerk_threshold_m_s3: float = 4.0  # |d a/dt| above which the excitation is "fast"
    jerk_filter_s: float = 0.05  # time constant of the filtered derivative of the acceleration
    filter_cutoff_hz: float = 1.0  # ω_c / 2π of the low-pass filters (a, b)
    bias_gain_per_s2: float = 0.25  # k_b of the gyro-bias state (0 = thesis observer); K1² / 4: critically damped
    bias_limit_rad_s: float = 0.03  # |b̂| bound
    angle_limit_rad: float = 0.35  # |φ̂| bound (20°: beyond any body roll of a road car)
    reference: str = "dynamic"  # "dynamic" (Eq. 3-3) or "static" (Eq. 3-5) model angle
    separate_road_rate: bool = True  # deviation 5
    road_rate_filter_s: float = 0.2  # low-pass of the rate the body model cannot explain
    road_rate_deadband_rad_s: float = 0.02  # below it that rate is the body model's error, not the road
    recovery_s: float = 1.0  # after a substituted gyro rate: K1 stays at its slow-excitation value this long
    # While the gyro is substituted (``substitute_model_angle``): the angle follows the 1-DOF
    # model's angle led by ``substitute_lead_s``, φ_m + τ φ̇_m (the model lags the body by about that
    # much), pulled towards it at ``substitute_gain_per_s``, and no gyro bias is learnt; false keeps
    # the older behaviour (the model rate integrated, K1 towards the low-passed model angle).
    substitute_model_angle: bool = True
    substitute_lead_s: float = 0.02
    substitute_gain_per_s: float = 5.0
    # The substitute's scale and lead are fitted to the sound observer's angle, φ̂ ≈ a φ_m + b φ̇_m,
    # by least squares forgetting with this factor per 5 ms (0.999: ~5 s at any sample rate), while
    # |φ_m| exceeds ``substitute_fit_min_angle_rad``; 1 keeps (1, ``substitute_lead_s``)
    substitute_fit_forgetting: float = 0.999
    substitute_fit_min_angle_rad: float = 0.004
    # The model's moment scales, learnt from the gyro (deviation 7): 1σ of the prior (0, the default,
    # keeps the data sheet's model; 0.15 for a data sheet known to ±15 %), the forgetting factor per
    # 5 ms of their least squares, and their bounds.
    scale_prior_std: float = 0.0
    scale_forgetting: float = 0.9995
    scale_min_angle_rad: float = 0.002  # |high-passed model angle| below which a sample says nothing
    scale_angle_noise_rad: float = 0.02  # a 5 ms sample's error (the high-passed angles' samples are not independent)
    scale_highpass_s: float = 2.0  # high-pass of the gyro's integral and of the models' angles
    scale_min: float = 0.6
    scale_max: float = 1.6
    # the other axis's specific force above which no sample is fitted: in a slalom the pitch gyro
    # reads the lateral dynamics' pitching too, which the pitch model does not explain
    scale_max_cross_accel_m_s2: float = 1.0
    # the static trim from a load changed at a stop (deviation 8); False keeps the model's zero
    standstill_trim: bool = True
    # a change of the standing tilt below this is not a load: 4σ of the difference of two 1 s means
    # of a 0.05 m/s²-noise accelerometer at 200 Hz (0.02 m/s²)
    trim_deadband_rad: float = 0.002
    trim_max_rad: float = 0.035  # a change beyond this is no load (2°: 500 kg 1.5 m behind an SUV's COG is 1.5°)

    RANGES = (
        ("gain_slow_per_s", 0.0, 50.0), ("gain_fast_per_s", 0.0, 50.0), ("gain_filter_per_s", 0.0, 50.0),
        ("jerk_threshold_m_s3", 0.0, 1e3), ("jerk_filter_s", 1e-3, 1.0), ("filter_cutoff_hz", 0.01, 50.0),
        ("bias_gain_per_s2", 0.0, 10.0), ("bias_limit_rad_s", 0.0, 1.0), ("angle_limit_rad", 0.01, 1.5),
        ("road_rate_filter_s", 1e-3, 10.0), ("road_rate_deadband_rad_s", 0.0, 10.0), ("recovery_s", 0.0, 100.0),
        ("substitute_lead_s", 0.0, 1.0), ("substitute_gain_per_s", 0.0, 100.0),
        ("substitute_fit_forgetting", 0.9, 1.0), ("substitute_fit_min_angle_rad", 0.0, 1.0),
        ("scale_prior_std", 0.0, 1.0), ("scale_forgetting", 0.9, 1.0), ("scale_min_angle_rad", 0.0, 1.0),
        ("scale_angle_noise_rad", 1e-6, 1.0), ("scale_highpass_s", 0.05, 100.0), ("scale_min", 0.1, 1.0),
        ("scale_max", 1.0, 10.0), ("scale_max_cross_accel_m_s2", 0.0, 100.0), ("trim_deadband_rad", 0.0, 0.1),
        ("trim_max_rad", 0.0, 0.5),
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "body-angle gain")
        if self.gain_fast_per_s > self.gain_slow_per_s:
            raise ValueError("body-angle gain gain_fast_per_s must not exceed gain_slow_per_s (thesis 3.1.2 rules)")
        if self.reference not in ("dynamic", "static"):
            raise ValueError(f"body-angle gain reference={self.reference!r} must be 'dynamic' or 'static'")


# A standing body turning faster than this is a load changing (5σ of a 0.002 rad/s gyro's noise);
# the trim's mean needs its window and delay (1.25 s) after it to see the new load.
TURNING_RATE_RAD_S = 0.01
TURNING_HOLD_S = 2.0

_HISTORY_SAMPLES = 100  # the angles of the last sound samples kept (0.5 s at 200 Hz) for a late-found fault

# The roll channel's defaults: deviation 5 over a longer filter (deviation 7 is off in both channels
# by default, see the module docstring).
ROLL_GAINS = BodyAngleGains(road_rate_filter_s=1.0, substitute_lead_s=0.04)


class StandstillTrim:
    """The body's static angle from a load changed while the wheels stand (deviation 8).

    ``step`` takes the body-axis specific force that tilts with the angle (a_y for roll, a_x for
    pitch; ``sign`` +1/−1 as the observer's) on every sample; while the car stands its mean over
    ``WINDOW_S``, ending ``DELAY_S`` before the sample, is compared with the stop's first such mean,
    and the trim is the angle it had when the stop began plus sign × the change / g (changes below
    the dead band dropped; one beyond ``max_rad`` restarts from the new level: no load tilts a car
    that far, the first mean was not a standing car's). Between stops, and while the body rocks (the
    standstill test fails), the trim holds."""

    WINDOW_S = 1.0  # the mean's length: 200 samples of a 0.05 m/s²-noise accelerometer, 0.02° of noise
    DELAY_S = 0.25  # the last samples before the standstill test fails may hold a launch's first pitch

    def __init__(self, sign: float, deadband_rad: float, max_rad: float) -> None:
        self.sign, self.deadband_rad, self.max_rad = sign, deadband_rad, max_rad
        self.reset()

    def reset(self) -> None:
        self.angle = 0.0  # θ₀ (φ₀) [rad]
        self.stop_angle = 0.0  # the trim when this stop's first mean was taken
        self.reference: float | None = None  # that mean [m/s²]
        self._clear()

    def _clear(self) -> None:
        self.recent: deque[tuple[float, float]] = deque()  # (specific force, dt), the last DELAY_S
        self.window: deque[tuple[float, float]] = deque()  # the WINDOW_S before them
        self.recent_s = self.window_s = self.window_sum = 0.0

    def step(self, accel: float, wheels_stopped: bool, standing: bool, dt: float) -> float:
        if not (wheels_stopped and standing):  # rolling, or the body rocking: the means need it steady
            if not wheels_stopped:
                self.reference = None
            if self.recent or self.window:
                self._clear()
            return self.angle
        self.recent.append((accel, dt))
        self.recent_s += dt
        while self.recent_s > self.DELAY_S + 1e-9:
            a, h = self.recent.popleft()
            self.recent_s -= h
            self.window.append((a, h))
            self.window_s += h
            self.window_sum += a * h
        while self.window_s > self.WINDOW_S + 1e-9:
            a, h = self.window.popleft()
            self.window_s -= h
            self.window_sum -= a * h
        if self.window_s < self.WINDOW_S - 1e-9:
            return self.angle
        level = self.window_sum / self.window_s
        if self.reference is None:
            self.reference, self.stop_angle = level, self.angle
            return self.angle
        change = self.sign * (level - self.reference) / GRAVITY_M_S2
        if abs(change) > self.max_rad:  # no load tilts a car so far: the reference was no standing car's
            self.reference, self.stop_angle = level, self.angle  # (a slide on four locked wheels)
            return self.angle
        self.angle = self.stop_angle + (change if abs(change) > self.deadband_rad else 0.0)
        return self.angle


@dataclass(slots=True)
class AxisInputs:
    """What ``BodyAngleObserver.step`` reads of a step: one axis's (roll's or pitch's) share of
    ``BodyAngleInputs``."""

    rate: float = 0.0  # the measured body-axis rate, the frame's rate removed [rad/s]
    accel: float = 0.0  # the specific force driving the angle [m/s²]
    mass: float = 0.0  # the identified mass [kg]
    adapt_bias: bool = True  # false freezes the gyro-bias state (the road is turning the frame)
    rate_substituted: bool = False  # the gyro is faulty and ``rate`` stands in for it
    faulty_for_s: float = 0.0  # how long before it was found the gyro already read wrong [s]
    cross_accel: float = 0.0  # the other axis's specific force [m/s²]
    body_accel: float = 0.0  # the body-axis specific force of the angle's axis [m/s²]
    wheels_stopped: bool = False
    standing: bool = False


class BodyAngleObserver:
    """One channel (roll or pitch) of the observer of Eqs. 3-6…3-8 / 3-10…3-12.

    ``stiffness`` [N m/rad], ``damping`` [N m s/rad], ``inertia`` [kg m²] and ``arm`` [m] describe
    the 1-DOF model; ``sign`` is +1 for roll (φ follows a_y) and −1 for pitch (θ follows −a_x).
    """

    def __init__(self, gains: BodyAngleGains, stiffness: float, damping: float, inertia: float, arm: float,
                 sign: float) -> None:
        self.gains = gains
        self.stiffness, self.damping, self.inertia, self.arm, self.sign = stiffness, damping, inertia, arm, sign
        self.model_filter = LowPass(gains.filter_cutoff_hz)
        self.jerk = FilteredDerivative(gains.jerk_filter_s)
        self.unexplained_rate = LowPass(1.0 / (2.0 * math.pi * gains.road_rate_filter_s))
        # scale within ±50 % (the data sheet's roll stiffness is ±15 %), lead within 0–0.15 s
        self.substitute_fit = RecursiveLeastSquares2((1.0, gains.substitute_lead_s), 0.1,
                                                     gains.substitute_fit_forgetting, p_max=1.0,
                                                     theta_min=(0.5, 0.0), theta_max=(1.5, 0.15))
        # The moment scales (s⁺, s⁻) of the model driven by a positive and a negative moment
        # (deviation 7); the RLS covariance is for unit noise: the prior's variance over a sample's
        p0 = (gains.scale_prior_std / gains.scale_angle_noise_rad) ** 2 if gains.scale_prior_std > 0.0 else 1.0
        self.scale_fit = RecursiveLeastSquares2((1.0, 1.0), p0, gains.scale_forgetting, p_max=2.0 * p0,
                                                theta_min=(gains.scale_min, gains.scale_min),
                                                theta_max=(gains.scale_max, gains.scale_max))
        self.gyro_angle_highpass = HighPass(gains.scale_highpass_s)
        self.unit_angle_highpass = (HighPass(gains.scale_highpass_s), HighPass(gains.scale_highpass_s))
        self.trim = StandstillTrim(sign, gains.trim_deadband_rad, gains.trim_max_rad)
        self.reset()

    def reset(self) -> None:
        self.angle = 0.0  # φ̂
        self.filtered = 0.0  # z1 = φ̂_f
        self.bias = 0.0  # b̂
        self.model_angle = 0.0
        self.model_rate = 0.0
        self.model_accel = 0.0
        # the unit-scale model driven by the positive and by the negative part of the moment:
        # (angle, rate, acceleration) each; the model is s⁺ × the first plus s⁻ × the second
        self.unit_models = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        self.scale_fit.reset()
        self.gyro_angle = 0.0
        self.gyro_angle_highpass.reset()
        for f in self.unit_angle_highpass:
            f.reset()
        self.model_filter.reset()
        self.jerk.reset()
        self.slow = True
        self.last_rate = 0.0
        self.rate_for_road = 0.0  # the body rate the road observer removes from the gyro (``body_rates``)
        self.road_rate = 0.0
        self.unexplained_rate.reset()
        self.recovery_time = 0.0
        self.substituting = False
        self.substitute_fit.reset()
        self.trim.reset()
        self.turning_hold = 0.0  # [s] the bias state is held this long after the body turned at a stop
        self.history: deque[tuple[float, float]] = deque(maxlen=_HISTORY_SAMPLES)  # (angle, model angle)

    def reference_angle(self, accel: float, mass: float, dt: float) -> float:
        """Model angle from the specific force: Eq. 3-5, or Eq. 3-3 integrated (semi-implicit),
        its moment scaled by the learnt (s⁺, s⁻) (deviation 7)."""
        g = GRAVITY_M_S2
        k_eff = self.stiffness - mass * g * self.arm
        moment = self.sign * mass * self.arm * accel
        scale_pos, scale_neg = self.scale_fit.theta
        if self.gains.reference == "static":
            self.model_angle = (scale_pos if moment > 0.0 else scale_neg) * moment / k_eff  # Eq. 3-5 / 3-9
            return self.model_angle
        inertia = self.inertia + mass * self.arm * self.arm
        for unit, part in zip(self.unit_models, (max(moment, 0.0), min(moment, 0.0))):
            unit[2] = (part - self.damping * unit[1] - k_eff * unit[0]) / inertia  # Eq. 3-3
            unit[1] += dt * unit[2]
            unit[0] += dt * unit[1]
        positive, negative = self.unit_models
        self.model_accel = scale_pos * positive[2] + scale_neg * negative[2]
        self.model_rate = scale_pos * positive[1] + scale_neg * negative[1]
        self.model_angle = scale_pos * positive[0] + scale_neg * negative[0]
        return self.model_angle

    def _fit_scale(self, body_rate: float, dt: float) -> None:
        """One least-squares step of the gyro's integrated body rate on the unit models' angles,
        both high-passed (deviation 7)."""
        gns = self.gains
        self.gyro_angle += dt * body_rate
        measured = self.gyro_angle_highpass.step(self.gyro_angle, dt)
        phi_pos = self.unit_angle_highpass[0].step(self.unit_models[0][0], dt)
        phi_neg = self.unit_angle_highpass[1].step(self.unit_models[1][0], dt)
        # Quasi-static samples only: in a transient the body's and the 1-DOF model's dynamics differ
        # (overshoot, damping), and fitting those would bias the scale by their mismatch.
        if self.slow and abs(phi_pos) + abs(phi_neg) >= gns.scale_min_angle_rad:
            # ``scale_angle_noise_rad`` is per 5 ms sample: weighted by the step over 5 ms, a second
            # of samples carries the same information at any sample rate
            w = math.sqrt(dt / SAMPLE_TIME_S)
            self.scale_fit.step(w * measured, w * phi_pos, w * phi_neg, dt)

    def step(self, inputs: AxisInputs, dt: float) -> float:
        """Advance with ``inputs`` (``AxisInputs``): the measured body-axis rate [rad/s], the
        specific force [m/s²] driving the angle, the identified mass [kg]; return the angle
        estimate [rad]. ``adapt_bias`` false
        freezes the gyro-bias state (the road is turning the frame: its rate is not a bias).
        ``rate_substituted``: the gyro is faulty and ``rate`` stands in for it; the integral has
        then drifted from the body, so for ``recovery_s`` afterwards K1 keeps its slow-excitation
        value and the model pulls the estimate back faster (a 0.5 s roll-gyro dropout in a slalom
        left 0.83° one second later with the fast-excitation K1, 0.58° with this).
        ``faulty_for_s``: how long before it was found the gyro already read wrong (a frozen
        channel: since it froze); on the first substituted step the angle is taken back to that
        time and carried by the model's change since (the wrong rate integrated meanwhile is dropped).
        ``body_accel``: the body-axis specific force of the angle's axis (a_y, a_x) for the static
        trim while the wheels stand (``wheels_stopped``; ``standing``: the composition's standstill
        test; deviation 8)."""
        rate, accel, mass, adapt_bias = inputs.rate, inputs.accel, inputs.mass, inputs.adapt_bias
        rate_substituted, faulty_for_s, cross_accel = inputs.rate_substituted, inputs.faulty_for_s, inputs.cross_accel
        body_accel, wheels_stopped, standing = inputs.body_accel, inputs.wheels_stopped, inputs.standing
        gns = self.gains
        trim = self.trim.step(body_accel, wheels_stopped, standing, dt) if gns.standstill_trim else 0.0
        history = self.history
        if rate_substituted and not self.substituting and faulty_for_s > 0.0 and history:
            back = min(len(history), int(round(faulty_for_s / dt)) + 1)
            angle_then, model_then = history[-back]
            self.angle = angle_then + (self.model_angle - model_then)
        self.substituting = rate_substituted
        reference = self.model_filter.step(self.reference_angle(accel, mass, dt) + trim, dt)  # φ_s,f
        self.slow = abs(self.jerk.step(accel, dt)) < gns.jerk_threshold_m_s3
        error = reference - self.filtered
        if rate_substituted:
            self.recovery_time = gns.recovery_s
        elif self.recovery_time > 0.0:
            self.recovery_time -= dt
        k1 = gns.gain_slow_per_s if (self.slow or self.recovery_time > 0.0) else gns.gain_fast_per_s
        unexplained = self.unexplained_rate.step(rate - self.bias - self.model_rate, dt)
        band = gns.road_rate_deadband_rad_s
        # (not while the gyro is substituted or the estimate re-converges after it: that rate is
        # the estimate's own)
        # (nor while the wheels stand: the road cannot turn, a load changing tilts the body)
        if (gns.separate_road_rate and abs(unexplained) > band and not rate_substituted and self.recovery_time <= 0.0
                and not wheels_stopped):
            self.road_rate = unexplained - math.copysign(band, unexplained)
        else:
            self.road_rate = 0.0
        fit = self.substitute_fit
        if rate_substituted and gns.substitute_model_angle:  # the led model angle stands in for the gyro's integral
            scale, lead = fit.theta
            target = scale * self.model_angle + lead * self.model_rate + trim
            self.last_rate = self.rate_for_road = (scale * self.model_rate + lead * self.model_accel
                                                   + gns.substitute_gain_per_s * (target - self.angle))
        else:
            correction = k1 * error
            self.last_rate = rate - self.road_rate - self.bias + correction  # φ̂̇ (deviation 5)
            # After a substituted gyro the estimate re-converges on the model: that correction is the
            # estimate's own, not the body turning against the road, and the road observer (frame =
            # gyro − body rate) would take it as a road rate (a 1 s roll-gyro NaN in a slalom would
            # move the bank by 0.5° in the second after it).
            self.rate_for_road = self.last_rate - correction if self.recovery_time > 0.0 else self.last_rate
        angle = self.angle + dt * self.last_rate  # Eq. 3-6
        limit = gns.angle_limit_rad
        self.angle = limit if angle > limit else (-limit if angle < -limit else angle)
        alpha = self.model_filter.coefficient(dt)
        self.filtered += alpha * (self.angle - self.filtered) + dt * gns.gain_filter_per_s * error  # Eq. 3-7
        if not rate_substituted:
            history.append((self.angle, self.model_angle))
            # the substitute's fit, on the sound estimate (not while it re-converges after a fault)
            if (gns.substitute_fit_forgetting < 1.0 and self.recovery_time <= 0.0
                    and abs(self.model_angle) > gns.substitute_fit_min_angle_rad):
                fit.step(self.angle - trim, self.model_angle, self.model_rate, dt)
        if (adapt_bias and not rate_substituted and self.recovery_time <= 0.0 and gns.scale_prior_std > 0.0
                and gns.reference == "dynamic" and abs(cross_accel) <= gns.scale_max_cross_accel_m_s2):
            self._fit_scale(rate - self.bias - self.road_rate, dt)
        # (not while the body turns on its springs at a stop, nor for ``TURNING_HOLD_S`` after: until
        # the trim has the new load the model's reference is the old one, and the difference would
        # be learnt as a bias)
        if wheels_stopped and gns.standstill_trim and abs(rate - self.bias) > TURNING_RATE_RAD_S:
            self.turning_hold = TURNING_HOLD_S
        elif not wheels_stopped:
            self.turning_hold = 0.0
        elif self.turning_hold > 0.0:
            self.turning_hold -= dt
        if (self.slow and adapt_bias and not rate_substituted and gns.bias_gain_per_s2 > 0.0
                and self.turning_hold <= 0.0):  # a gyro's bias
            bias = self.bias - dt * gns.bias_gain_per_s2 * error
            bl = gns.bias_limit_rad_s
            self.bias = bl if bias > bl else (-bl if bias < -bl else bias)
        return self.angle


@dataclass(slots=True)
class BodyAngleInputs:
    """What ``RollPitchObserver.step`` reads of a step (the composition refills one each step)."""

    roll_rate: float = 0.0  # gyro rates, the standstill biases removed [rad/s]
    pitch_rate: float = 0.0
    yaw_rate: float = 0.0
    ax: float = 0.0  # road-plane specific force [m/s²]
    ay: float = 0.0
    mass: float = 0.0  # the identified mass [kg]
    adapt_roll_bias: bool = True  # false freezes a gyro-bias state: the road is turning the frame
    adapt_pitch_bias: bool = True
    roll_rate_substituted: bool = False  # that gyro is faulty and its stand-in is given
    pitch_rate_substituted: bool = False
    roll_faulty_for_s: float = 0.0  # how long that gyro has been frozen [s]
    pitch_faulty_for_s: float = 0.0
    body_accel: tuple[float, float] = (0.0, 0.0)  # a_x, a_y in body axes [m/s²]
    wheels_stopped: bool = False
    standing: bool = False  # standing still with a sound accelerometer


class RollPitchObserver:
    """Roll (Eqs. 3-5…3-8) and pitch (Eqs. 3-9…3-12) of the body relative to the road."""

    def __init__(self, vehicle: VehicleModelParameters, roll_gains: BodyAngleGains | None = None,
                 pitch_gains: BodyAngleGains | None = None) -> None:
        v = vehicle
        self.roll = BodyAngleObserver(roll_gains or ROLL_GAINS,
                                      v.roll_stiffness_n_m_per_rad, v.roll_damping_n_m_s_per_rad,
                                      v.roll_inertia_kg_m2, v.roll_arm_m, +1.0)
        self.pitch = BodyAngleObserver(pitch_gains or BodyAngleGains(), v.pitch_stiffness_n_m_per_rad,
                                       v.pitch_damping_n_m_s_per_rad, v.pitch_inertia_kg_m2, v.pitch_arm_m, -1.0)
        self._roll_inputs, self._pitch_inputs = AxisInputs(), AxisInputs()  # refilled each step

    def reset(self) -> None:
        self.roll.reset()
        self.pitch.reset()

    def step(self, inputs: BodyAngleInputs, dt: float) -> tuple[float, float]:
        """(roll, pitch) [rad] from ``inputs`` (``BodyAngleInputs``): the gyro rates [rad/s], the
        road-plane specific forces [m/s²] and the mass [kg]; ``body_accel`` (a_x, a_y in body
        axes), ``wheels_stopped`` and ``standing`` for the static trim of a load changed at a stop
        (deviation 8).

        Eqs. 3-1 and 3-2 treat the gyro's x and y rates as the body's roll and pitch rates. With
        the body rolled, the yaw rate leaks into the pitch gyro (q = θ̇ cos φ + ψ̇ sin φ ...), which
        in a slalom is several degrees per second; so the frame's yaw rate ψ̇ is turned into body
        axes and removed, and the rest converted exactly into Euler-angle rates:
            φ̇ = p',   θ̇ = q' cos φ − r' sin φ.
        The road's own roll and pitch rates (Eq. 3-1's φ̇_f) are not removed here: feeding the road
        observer's rate back would close a loop (that rate is itself gyro minus body rate) with no
        anchor on the split; the model correction and deviation 5 take them out.
        """
        yaw_rate, ax, ay, mass = inputs.yaw_rate, inputs.ax, inputs.ay, inputs.mass
        body_accel, wheels_stopped, standing = inputs.body_accel, inputs.wheels_stopped, inputs.standing
        phi, theta = self.roll.angle, self.pitch.angle
        cph, sph, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
        z1 = cth * yaw_rate  # the frame's rate (0, 0, ψ̇) turned into body axes
        p_frame = -sth * yaw_rate
        q_frame = sph * z1
        r_frame = cph * z1
        q_rel, r_rel = inputs.pitch_rate - q_frame, yaw_rate - r_frame
        roll, pitch = self._roll_inputs, self._pitch_inputs
        roll.rate, roll.accel, roll.mass, roll.adapt_bias = inputs.roll_rate - p_frame, ay, mass, inputs.adapt_roll_bias
        roll.rate_substituted, roll.faulty_for_s = inputs.roll_rate_substituted, inputs.roll_faulty_for_s
        roll.cross_accel, roll.body_accel = ax, body_accel[1]
        roll.wheels_stopped, roll.standing = wheels_stopped, standing
        phi = self.roll.step(roll, dt)
        pitch.rate, pitch.accel, pitch.mass = q_rel * cph - r_rel * sph, ax, mass
        pitch.adapt_bias, pitch.rate_substituted = inputs.adapt_pitch_bias, inputs.pitch_rate_substituted
        pitch.faulty_for_s, pitch.cross_accel, pitch.body_accel = inputs.pitch_faulty_for_s, ay, body_accel[0]
        pitch.wheels_stopped, pitch.standing = wheels_stopped, standing
        theta = self.pitch.step(pitch, dt)
        return phi, theta

    @property
    def body_rates(self) -> tuple[float, float]:
        """Body roll and pitch rates implied by the last step (gyro minus frame rate and bias) [rad/s],
        for the road observer: without the re-convergence after a substituted gyro."""
        return self.roll.rate_for_road, self.pitch.rate_for_road

    @property
    def model_rates(self) -> tuple[float, float]:
        """Roll and pitch rates of the 1-DOF models (Eqs. 3-3, 3-4) [rad/s]: a faulty gyro's stand-in."""
        return self.roll.model_rate, self.pitch.model_rate

    @property
    def unexplained_rates(self) -> tuple[float, float]:
        """The roll and pitch gyro rates the 1-DOF models cannot explain, low-passed over
        ``road_rate_filter_s`` [rad/s]: a road turning the body (a bank transition, a ramp),
        sustained, where the models' own lag alternates in a slalom and averages out."""
        return self.roll.unexplained_rate.y, self.pitch.unexplained_rate.y

    @property
    def trim_moments(self) -> tuple[float, float]:
        """The static roll and pitch moments [N m] a load changed at a stop put on the body,
        K φ₀ and K θ₀ (deviation 8): the load they move across and between the axles."""
        return self.roll.stiffness * self.roll.trim.angle, self.pitch.stiffness * self.pitch.trim.angle

    @property
    def gyro_biases(self) -> tuple[float, float]:
        """The roll and pitch gyro biases the observer has found [rad/s]."""
        return self.roll.bias, self.pitch.bias
