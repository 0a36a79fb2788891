"""Longitudinal velocity: Kalman filter with a bias state, wheel speeds transferred to the COG,
and rule-based slip detection (thesis section 3.3.1, Eqs. 3-51…3-60, rules 1–4, Table 5.3,
Appendix II).

Model (Eqs. 3-51, 3-52, in the conventions of docs/conventions.md, with the road-plane specific force f_x that the
accelerometer gives once turned by the estimated pitch):

    v̇_x = f_x + ψ̇ v_y − g sin θ_r + b,      ḃ = 0

Prediction (Eq. 3-53 with its erratum fixed: the bias enters through the sample time):

    [v̂_x; b̂](k|k−1) = [[1, ΔT], [0, 1]] [v̂_x; b̂](k−1) + [(f_x + ψ̇ v̂_y − g sin θ̂_r) ΔT; 0]

Measurements (Eqs. 3-54…3-58): each wheel's speed turned into a COG speed. With ISO axes (y to
the left) a left wheel moves at v_x − ψ̇ e/2, so the transfer adds ψ̇ e/2 on the left and
subtracts it on the right (the thesis's signs assume y to the right); the front wheels also
carry the lateral velocity through the steering: R_e ω = v_cx cos δ + (v_y + ψ̇ L_f) sin δ.

Update (Eq. 3-60): only the wheels the slip detector trusts (diagonal N, Eq. 3-59) are used; with
R diagonal this is done as one scalar update per trusted wheel, which equals the batch update
with the trusted rows of H = [1 0]. No wheel trusted: pure integration of Eq. 3-51.

Slip rules (the thresholds are the thesis's α1, α1', α2, α2' and window M, chosen from plant runs):
 1. accelerating: the faster axle is not used; braking: the slower axle is not used.
 2. |ω − ω̄_M| > α1 (α1' braking): a fast change of the wheel speed. Added relative form: the
    wheel's acceleration, R_e (ω − ω̄_M) / ((M − 1) ΔT / 2), differs from the vehicle's (the
    accelerometer's) by more than α3 — a wheel spinning up slowly on ice never jumps by α1, but it
    accelerates faster than the car can.
 3. |V_x,COG,i − v̂_x(k−1)| > α2 (α2' braking): a wheel far from the vehicle speed.
 4. accelerating and ω below its average, or braking and ω above it: a slipping wheel returning.
"Accelerating" and "braking" mean |v̇_x| above ``accel_threshold`` — and the wheel
torques driving (braking) the car by as much beyond the data sheet's rolling and air resistance,
Σ T / (R_e m) − (γ m g + ½ ρ C_d A v̂_x²) / m (``drive_state_from_torque``): v̇_x carries the grade
estimate, and a grade 4° wrong made a steady cruise "accelerating" — rule 1 then rejected the
axle that rolls faster on its radius, no grade correction came, and v̂_x drifted on the wrong grade
(the crest of a hill).
The torques alone would not do: a car climbing at constant speed is driven without slipping, and
slaloms need drive torque against the tires' cornering drag. The gripping test (the mass
identification's) keeps v̇_x's verdict: it would rather lose samples than take doubtful ones.
Additions for robustness
(thesis section 6.2: estimators must survive wrong inputs): a flagged wheel stays out for
``release_delay_s``; if no wheel has been trusted for ``recovery_s`` while the usable wheels agree
among themselves within the RSS of α2 and the rolling radii's spread (``recovery_spread_per_speed``
of the speed), they are taken back (the estimate, not the wheels, has drifted);
wheels with invalid inputs are never used. The bias state starts with the accelerometer's offset
σ (``SensorSpec.accel_offset_std_m_s2``, 0.1 m/s² by default) rather than the thesis's P_0 = p0 I:
with σ 1 m/s² the first slipping wheel that slips through the rules at a launch sets it to
0.1 m/s², which the filter then integrates for as long as every wheel spins (0.6 m/s after 5 s of
an ice launch).

Noise-aware thresholds: the relative form differentiates over the M-window's delay
λ = (M − 1) ΔT / 2, which turns wheel-speed noise σ_ω into σ_a ≈ R_e σ_ω / λ of apparent
acceleration — at 80 km/h the toothed wheels' timing noise makes that 5–7 m/s², and with a fixed
α3 every sound wheel would be rejected on almost every step, and the grade would then run
open-loop. The threshold is therefore
α3' = max(α3, n_σ R_e σ̂ / λ), with σ̂² the exponentially weighted variance of ω − ω̄_M about its
own slow mean (noise passes; a steady spin-up makes ω − ω̄_M a constant and does not), the
smallest of the usable wheels' (a spinning wheel does not raise its own threshold); it does not
depend on the sample rate (held inputs at 1 ms steps read as less noisy successive differences).
Beyond the noise a spin-up is still caught by rule 3 and the absolute rule 2. Rule 4's deadband
is raised the same way (to n_σ σ̂): with a wrong grade, v̇_x reads "accelerating" on a steady cruise, and noise alone then
put a wheel "on the wrong side". Both only above ``noise_min_speed_m_s`` (pulling away, the
quantised wheels' noise is large and the slips that matter are small). Rule 1's deadband stays
fixed: raised too, it lets a slipping driven axle in under hard acceleration at 12 m/s.

Gripping wheels (for the mass identification): the relative form of rule 2 differentiates one
M-window, which turns the wheel-speed sensor's tooth-timing noise (σ ≈ 0.1 m/s at 50 km/h) into
σ ≈ 5 m/s² of apparent acceleration: it rejects a sound wheel about half of the time. For the
filter that is cheap (it integrates a little longer, and a missed spin-up would cost far more),
but the mass RLS would get almost no samples. ``gripping`` is therefore a slower, noise-robust
test: rules 1, 2 (absolute form) and 3, and the windowed relative form — the wheel's COG speed
has not gained (or lost) on the vehicle's integrated acceleration more than ``alpha3_slow_m_s2`` T
over the last T = ``slow_window_s``, nor more than ``long_excess_m_s`` over ``long_window_s`` (a
slow creep on ice); both ends are M-sample means of d = V_x,COG,i − ∫ v̇_x dt.
``windowed_rule2`` makes the filter use the windowed form as well; it is off because it costs
more than it gains: it is slower to reject a slipping wheel, and it still rejects standing wheels
that the drifting integral disagrees with.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from vehicle_common.checks import check_ranges

from .filters import MovingAverage
from .sensor_specification import SensorSpec, integrated_white_noise_variance, wheel_speed_lag_s, wheel_speed_std
from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["LongitudinalVelocityGains", "VelocityFilterNoise", "SlipDetector", "SlipReason", "LongitudinalVelocityKF",
           "wheel_speeds_at_cog",
           "speed_spread", "rule1_suspects"]


@dataclass(frozen=True)
class LongitudinalVelocityGains:
    # Q and R come from the sensors' data sheets (``VelocityFilterNoise``); these are the models'
    # own errors, which the data sheets do not give:
    # the road-plane specific force's error beyond the IMU's own (the pitch and grade estimates it
    # is corrected with), as white noise on v̇_x [m/s²/√Hz]
    model_accel_density_m_s2_per_sqrt_hz: float = 0.02
    # ... and its slowly varying part (the grade estimate wandering over seconds), which the
    # bias state follows as a random walk [m/s²/√s]
    model_accel_drift_m_s2_per_sqrt_s: float = 0.02
    # ... and its part proportional to the specific force (the pitch the body dives and squats by,
    # which the road-plane turn takes from the 1-DOF model of Eq. 3-5), relative; a consider
    # parameter beside the accelerometer's scale error
    model_accel_relative_std: float = 0.05
    # ... and the part of it that changes as the body pitches (the 1-DOF pitch model's lag behind
    # a dive or squat and their rebound), white, relative to the specific force [1/√Hz]
    model_accel_relative_density_per_sqrt_hz: float = 0.1
    # rule 3's threshold α2 widened to this many σ of v̂_x: a filter that had to integrate takes
    # the wheels back once they are within its own uncertainty
    rule3_sigmas: float = 3.0
    # A wheel that grips still slips: it rolls faster (slower) than the road by κ = F_x / (C_κ F_z)
    # with C_κ the tire's slip stiffness per unit load. Each wheel's COG speed is divided by 1 + κ̂,
    # κ̂ from its torque T / R_e over its static load; the relative spread of C_κ stays in R.
    # Without torques κ̂ is |v̇_x| / (g C_κ) on every wheel, all of it in R. The value is the slip
    # of the wheel speed against R_e ω (not the tire's own slip of its unloaded radius: car tires
    # 14–27 there), fitted on the tuning set's braking and launches, where it leaves no mean error.
    tire_slip_stiffness_per_load: float = 40.0
    tire_slip_stiffness_relative_std: float = 0.3
    # each wheel's rolling radius moves with its load: relative, per m/s² of the load transfer's
    # acceleration (|v̇_x| + |ψ̇ v̂_x|), a third of the tire's deflection (fitted on the tuning set's
    # steady circle: its wheel-speed NIS)
    load_radius_per_accel_s2_per_m: float = 0.001
    # Every wheel below its least resolved speed, while |v̇_x| is below ``accel_threshold_m_s2`` (a
    # car pulling away before its first tooth edge is left to its accelerometer), says
    # |v_x| < ω_min R_e (uniform: mean 0, σ b / √3), but repeats the same reading until a tooth
    # passes: taken once per this time [s], so that the estimate does not drift with the
    # accelerometer's offset between the stop and the standstill update
    slow_reading_correlation_s: float = 0.1
    initial_covariance_m2_s2: float = 1.0  # P_0 of v_x, (m/s)²
    accel_threshold_m_s2: float = 0.3  # |v̇_x| above which the car accelerates or brakes
    rule1_deadband_rad_s: float = 0.3  # axle-speed sum difference below which rule 1 does not fire
    alpha1_rad_s: float = 1.5  # rule 2, accelerating
    alpha1_brake_rad_s: float = 1.5  # rule 2, braking (α1')
    alpha2_m_s: float = 0.6  # rule 3, accelerating
    alpha2_brake_m_s: float = 0.6  # rule 3, braking (α2')
    window_s: float = 0.05  # rule 2's moving-average window (M = window / ΔT samples)
    alpha3_m_s2: float = 1.5  # rule 2, relative form: wheel acceleration minus vehicle acceleration
    # α3 and rule 4's deadband raised to this many σ of the wheel-speed noise (module docstring,
    # "Noise-aware thresholds"); 0 leaves them fixed
    rule2_noise_sigmas: float = 4.0
    noise_time_constant_s: float = 0.5  # of the wheel-speed noise estimate
    noise_min_speed_m_s: float = 10.0  # below it the thresholds stay fixed
    alpha3_slow_m_s2: float = 0.6  # gripping test: the same over ``slow_window_s``
    slow_window_s: float = 0.25
    long_window_s: float = 1.0  # windowed form, long window: a slow creep on ice
    long_excess_m_s: float = 0.3  # its limit on the speed gained beyond the vehicle's
    windowed_rule2: bool = False  # the filter uses the windowed (noise-robust) relative form too
    # "accelerating"/"braking" of rules 1, 2, 4 need the wheel torques to agree with v̇_x (docstring)
    drive_state_from_torque: bool = True
    rule4_deadband_rad_s: float = 0.05  # ω must be this far on the wrong side of its average
    release_delay_s: float = 0.05
    recovery_s: float = 0.3
    # The recovery's agreement: within the RSS of α2 and this share of the speed (two tires' rolling
    # radii differ by up to 3 % — ±1.5 % each — which at 22 m/s alone is beyond α2)
    recovery_spread_per_speed: float = 0.03
    bias_limit_m_s2: float = 1.0
    speed_limit_m_s: float = 90.0

    RANGES = (
        ("model_accel_density_m_s2_per_sqrt_hz", 0.0, 10.0), ("model_accel_drift_m_s2_per_sqrt_s", 0.0, 10.0),
        ("model_accel_relative_std", 0.0, 1.0), ("slow_reading_correlation_s", 0.005, 10.0),
        ("model_accel_relative_density_per_sqrt_hz", 0.0, 10.0),
        ("rule3_sigmas", 0.0, 100.0), ("tire_slip_stiffness_per_load", 1.0, 1e3),
        ("tire_slip_stiffness_relative_std", 0.0, 10.0), ("load_radius_per_accel_s2_per_m", 0.0, 1.0),
        ("initial_covariance_m2_s2", 1e-9, 1e6),
        ("accel_threshold_m_s2", 0.0, 20.0), ("rule1_deadband_rad_s", 0.0, 100.0),
        ("alpha1_rad_s", 0.0, 1e3), ("alpha1_brake_rad_s", 0.0, 1e3), ("alpha2_m_s", 0.0, 100.0),
        ("alpha2_brake_m_s", 0.0, 100.0), ("window_s", 0.002, 5.0), ("alpha3_m_s2", 0.0, 100.0),
        ("rule2_noise_sigmas", 0.0, 100.0), ("noise_time_constant_s", 0.005, 100.0),
        ("noise_min_speed_m_s", 0.0, 100.0),
        ("alpha3_slow_m_s2", 0.0, 100.0), ("slow_window_s", 0.01, 10.0),
        ("long_window_s", 0.01, 10.0), ("long_excess_m_s", 0.0, 100.0),
        ("rule4_deadband_rad_s", 0.0, 100.0),
        ("release_delay_s", 0.0, 10.0), ("recovery_s", 0.0, 100.0), ("recovery_spread_per_speed", 0.0, 1.0),
        ("bias_limit_m_s2", 0.0, 20.0),
        ("speed_limit_m_s", 1.0, 200.0),
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "longitudinal-velocity gain")


def wheel_speeds_at_cog(vehicle: VehicleModelParameters, omega: Sequence[float], yaw_rate: float, delta: float,
                        vy: float) -> list[float]:
    """V_x,COG of each wheel [m/s] (Eqs. 3-54…3-57 in ISO axes, see the module docstring)."""
    v = vehicle
    radius = v.effective_radius_m
    c, s = math.cos(delta), math.sin(delta)
    front_lateral = vy + yaw_rate * v.cog_to_front_axle_m
    half_f, half_r = 0.5 * v.track_front_m, 0.5 * v.track_rear_m
    fl = (radius * omega[0] - front_lateral * s) / c + yaw_rate * half_f
    fr = (radius * omega[1] - front_lateral * s) / c - yaw_rate * half_f
    rl = radius * omega[2] + yaw_rate * half_r
    rr = radius * omega[3] - yaw_rate * half_r
    return [fl, fr, rl, rr]


class SlipReason(enum.IntFlag):
    """Why the slip detector left a wheel out (``SlipDetector.reasons``, one mask per wheel)."""

    RULE1_AXLE = 1  # rule 1: the faster (accelerating) or slower (braking) axle
    RULE2_SPEED_CHANGE = 2  # rule 2: a fast change of the wheel speed, absolute or relative form
    RULE3_FAR_FROM_ESTIMATE = 4  # rule 3: the wheel's COG speed far from v̂_x(k−1)
    RULE4_RETURNING = 8  # rule 4: a slipping wheel on its way back
    INVALID_INPUT = 16  # the wheel's speed or torque input is invalid or frozen


_RULE1, _RULE2, _RULE3, _RULE4, _INVALID = (int(r) for r in SlipReason)  # plain ints for the per-step path
# The usable wheels agree (the road observer's condition for v̇_x) within α2 plus this fraction of
# the speed: rolling radii differ by percents (data sheet, wear, load), i.e. 0.7 m/s at 80 km/h.
_WHEELS_AGREE_PER_SPEED = 0.05


def speed_spread(v_cog: Sequence[float], among: Sequence[bool]) -> float:
    """max − min of the COG speeds of the wheels marked in ``among`` [m/s]; ∞ for fewer than two."""
    count, fastest, slowest = 0, -math.inf, math.inf
    for i in range(4):
        if among[i]:
            count += 1
            speed = v_cog[i]
            fastest = speed if speed > fastest else fastest
            slowest = speed if speed < slowest else slowest
    return fastest - slowest if count >= 2 else math.inf


def rule1_suspects(front: float, rear: float, deadband: float, accelerating: bool,
                   braking: bool) -> tuple[bool, bool]:
    """Rule 1 (front, rear): accelerating, the axle whose speed sum ``front``/``rear`` [rad/s]
    exceeds the other's by the deadband spins; braking, the one below the other's by it locks."""
    if accelerating:
        return front >= rear + deadband, rear >= front + deadband
    if braking:
        return front <= rear - deadband, rear <= front - deadband
    return False, False


class SlipDetector:
    """Rules 1–4 of section 3.3.1: which wheels the Kalman filter may use (matrix N, Eq. 3-59)."""

    def __init__(self, gains: LongitudinalVelocityGains, radius: float) -> None:
        self.gains = gains
        self.radius = radius
        self.window_samples = 0
        self.relative_samples = 1
        self.long_samples = 1
        self.averages: list[MovingAverage] = []
        self.relative_averages: list[MovingAverage] = []
        self.reset()

    def reset(self) -> None:
        for a in self.averages + self.relative_averages:
            a.reset()
        self.integrated_accel = 0.0  # ∫ v̇_x dt [m/s]: the vehicle's own speed change
        self.noise_variance = [0.0] * 4  # σ̂² of ω − ω̄_M per wheel [rad²/s²]
        self._noise_dt = math.nan  # the step size the noise estimate's weight is for
        self.noise_sigma = 0.0  # n_σ σ̂ of the last step [rad/s]
        self.change_mean = [0.0] * 4  # slow mean of ω − ω̄_M per wheel [rad/s]
        self.relative_history: list[deque[float]] = [deque(maxlen=self.long_samples + 1) for _ in range(4)]
        self.out_timer = [0.0] * 4  # time left out
        self.recovery_time = 0.0
        self.estimate_std = 0.0  # σ of v̂_x(k−1), set by the filter each step (rule 3's threshold)
        self.valid = [True] * 4
        self.gripping = [True] * 4
        self.reasons = [0] * 4

    def step(self, omega: Sequence[float], v_cog: Sequence[float], vx_previous: float, accel: float, dt: float,
             usable: Sequence[bool], drive_accel: float | None = None) -> list[bool]:
        """The wheels the filter may use (``valid``), from the wheel speeds [rad/s], their COG speeds
        [m/s], the previous v̂_x, the vehicle's acceleration [m/s²] and which wheels have valid inputs.
        ``drive_accel``: the acceleration the wheel torques drive beyond the resistances [m/s²]; when
        given (and ``drive_state_from_torque``) the car accelerates (brakes) for rules 1, 2 and 4 only
        if both it and ``accel`` say so (module docstring). Also updates ``gripping`` (on ``accel``'s
        verdict alone) and ``reasons`` (``SlipReason`` bits per wheel)."""
        g = self.gains
        samples = max(2, round(g.window_s / dt))
        if samples != self.window_samples:  # the window M follows the step size
            self._resize_windows(samples, dt)
        threshold = g.accel_threshold_m_s2
        accelerating = accel > threshold
        braking = accel < -threshold
        # the gripping test (the mass identification's) keeps v̇_x's verdict: it would rather lose
        # samples than take doubtful ones
        front, rear = omega[0] + omega[1], omega[2] + omega[3]
        deadband = g.rule1_deadband_rad_s
        grip_front, grip_rear = rule1_suspects(front, rear, deadband, accelerating, braking)
        if drive_accel is not None and g.drive_state_from_torque:
            # and the torques must drive (brake) the car: v̇_x carries the grade estimate
            accelerating = accelerating and drive_accel > threshold
            braking = braking and drive_accel < -threshold
        alpha1 = g.alpha1_brake_rad_s if braking else g.alpha1_rad_s
        alpha2 = g.alpha2_brake_m_s if braking else g.alpha2_m_s
        alpha2_estimate = max(alpha2, g.rule3_sigmas * self.estimate_std)
        lag = 0.5 * (samples - 1) * dt  # the average's delay behind the current sample
        self.integrated_accel += accel * dt
        averages = self.averages
        changes = [omega[i] - averages[i].step(omega[i]) if usable[i] else 0.0 for i in range(4)]  # ω − ω̄_M
        front_suspect, rear_suspect = rule1_suspects(front, rear, deadband, accelerating, braking)  # rule 1
        # Noise-aware thresholds (module docstring): rule 4 compares a wheel with its average,
        # rule 2's relative form an acceleration.
        sigma = self._noise_sigma(changes, usable, dt) * g.rule2_noise_sigmas
        if vx_previous < g.noise_min_speed_m_s:  # pulling away: quantised wheels, and the slips that matter
            sigma = 0.0
        self.noise_sigma = sigma
        windowed = self._windowed_excess(v_cog, usable, dt)
        alpha3 = max(g.alpha3_m_s2, self.radius * sigma / lag)
        rule4_deadband = max(g.rule4_deadband_rad_s, sigma)
        windowed_rule2, radius = g.windowed_rule2, self.radius
        reasons = [0] * 4
        gripping = [False] * 4
        for i in range(4):
            u = usable[i]
            reason = 0 if u else _INVALID
            if (front_suspect if i < 2 else rear_suspect):
                reason |= _RULE1
            change = changes[i]
            fast = abs(change) > alpha1  # rule 2: |ω − ω̄_M| above α1 (α1' braking)
            # rule 2, relative form: the wheel's acceleration R_e (ω − ω̄_M) / lag differs from the
            # car's by more than α3 (or the windowed form)
            relative = windowed[i] if windowed_rule2 else abs(radius * change / lag - accel) > alpha3
            far = abs(v_cog[i] - vx_previous) > alpha2_estimate  # rule 3: farther than α2 from v̂_x(k−1)
            # rule 4: accelerating with ω below its average (braking: above it) by the deadband —
            # a slipping wheel on its way back, not yet a sound one
            returning = (change < -rule4_deadband) if accelerating else (change > rule4_deadband) if braking else False
            gripping[i] = u and not (grip_front if i < 2 else grip_rear) and not (fast or windowed[i] or far)
            if fast or relative:
                reason |= _RULE2
            if far:
                reason |= _RULE3
            if returning:
                reason |= _RULE4
            reasons[i] = reason
        self.gripping = gripping
        self.reasons = reasons
        self._release(reasons, v_cog, usable, alpha2, dt)
        return self.valid

    def _noise_sigma(self, changes: Sequence[float], usable: Sequence[bool], dt: float) -> float:
        """σ̂ [rad/s] of ω − ω̄_M: the smallest usable wheel's (module docstring)."""
        if dt != self._noise_dt:
            self._noise_dt = dt
            self._noise_weight = min(1.0, dt / self.gains.noise_time_constant_s)
        weight = self._noise_weight
        mean, variance = self.change_mean, self.noise_variance
        smallest = math.inf
        for i in range(4):
            if usable[i]:
                c = changes[i]
                m = mean[i] = mean[i] + weight * (c - mean[i])
                var = variance[i] = variance[i] + weight * ((c - m) ** 2 - variance[i])
                if var < smallest:
                    smallest = var
        return math.sqrt(smallest) if smallest < math.inf else 0.0

    def _resize_windows(self, samples: int, dt: float) -> None:
        g = self.gains
        self.window_samples = samples
        self.averages = [MovingAverage(samples) for _ in range(4)]
        self.relative_averages = [MovingAverage(samples) for _ in range(4)]
        self.relative_samples = max(1, round(g.slow_window_s / dt))
        self.long_samples = max(self.relative_samples, round(g.long_window_s / dt))
        self.relative_history = [deque(maxlen=self.long_samples + 1) for _ in range(4)]

    def _windowed_excess(self, v_cog: Sequence[float], usable: Sequence[bool], dt: float) -> list[bool]:
        """The windowed relative test (module docstring, "Gripping wheels"), per wheel: its COG
        speed has gained on (or lost to) the vehicle's integrated acceleration more than
        ``alpha3_slow_m_s2`` T over T = ``slow_window_s``, or ``long_excess_m_s`` over ``long_window_s``."""
        g = self.gains
        slow_limit = g.alpha3_slow_m_s2 * self.relative_samples * dt
        out = [False] * 4
        for i in range(4):
            history = self.relative_history[i]
            if usable[i]:
                history.append(self.relative_averages[i].step(v_cog[i] - self.integrated_accel))
            n = len(history)
            excess = history[-1] - history[-1 - self.relative_samples] if n > self.relative_samples else 0.0
            long_excess = history[-1] - history[0] if n == history.maxlen else 0.0
            out[i] = abs(excess) > slow_limit or abs(long_excess) > g.long_excess_m_s
        return out

    def _release(self, reasons: list[int], v_cog: Sequence[float], usable: Sequence[bool], alpha2: float,
                 dt: float) -> None:
        """``valid`` from this step's reasons, the release delay and the recovery rule."""
        g = self.gains
        # Recovery: no wheel trusted, but the usable wheels outside rule 1's suspect axle agree with
        # each other within α2 for ``recovery_s``: the estimate has drifted, not the wheels
        # (spinning or locked wheels disagree). They are taken back whatever rules 2–4 say.
        # The agreement is judged on the wheels' speeds, whose noise and the rule-1 verdict (which
        # lets the faster axle in and out) break it for single steps: while nobody is trusted the
        # time agreed is leaky (a step's disagreement takes a step's agreement back), not reset.
        steady = [usable[i] and not reasons[i] & _RULE1 for i in range(4)]
        speed = sum(abs(v_cog[i]) for i in range(4) if steady[i]) / max(1, sum(steady))
        allowed = math.hypot(alpha2, g.recovery_spread_per_speed * speed)  # independent: their RSS
        agree = speed_spread(v_cog, steady) < allowed
        nobody = not any(self.valid)
        if not nobody:
            self.recovery_time = 0.0
        else:
            self.recovery_time = self.recovery_time + dt if agree else max(0.0, self.recovery_time - dt)
        recovering = self.recovery_time >= g.recovery_s
        for i in range(4):
            if recovering and steady[i]:
                self.out_timer[i] = 0.0
                self.valid[i] = True
                continue
            out = reasons[i] != 0
            if out:
                self.out_timer[i] = g.release_delay_s
            elif self.out_timer[i] > 0.0:
                self.out_timer[i] -= dt
            self.valid[i] = usable[i] and not out and self.out_timer[i] <= 0.0

    @property
    def gripping_count(self) -> int:
        """How many wheels pass the noise-robust gripping test (the mass identification's input)."""
        return sum(self.gripping)


@dataclass(frozen=True)
class VelocityFilterNoise:
    """What the filter's Q and R are made of (``from_specification``: the sensors' and the
    vehicle's data sheets), all 1σ."""

    accel_noise_density_m_s2_per_sqrt_hz: float = 0.005
    accel_offset_std_m_s2: float = 0.1  # P_0 of the bias state
    accel_offset_walk_m_s2_per_sqrt_s: float = 0.002
    accel_scale_relative_std: float = 0.006
    radius_relative_std: float = 0.013  # R_e's error common to the four wheels
    wheel_radius_spread_relative_std: float = 0.0075  # each wheel's about their mean
    wheel_sensor: SensorSpec = SensorSpec()
    wheel_teeth: int = 48
    imu_position_std_m: float = 0.25  # each lever-arm coordinate's

    @classmethod
    def from_specification(cls, sensors: SensorSpec, radius_relative_std: float,
                           wheel_radius_spread_relative_std: float, wheel_teeth: int,
                           imu_position_std_m: float) -> VelocityFilterNoise:
        return cls(sensors.accel_noise_density_m_s2_per_sqrt_hz, sensors.accel_offset_std_m_s2,
                   sensors.accel_offset_walk_m_s2_per_sqrt_s, sensors.accel_scale_relative_std,
                   radius_relative_std, wheel_radius_spread_relative_std, sensors, wheel_teeth, imu_position_std_m)


# a standing car's speed, as the zero-velocity update takes it: the body's rocking on its springs
STANDING_STD_M_S = 0.005
# the consider parameters' order: the accelerometer's scale error, each wheel's radius error, the
# IMU lever arm's errors along and across the car
_SCALE, _WHEEL_RADIUS, _LEVER_X, _LEVER_Y = 0, (1, 2, 3, 4), 5, 6
_CONSIDERED = 7
YAW_ACCEL_TIME_CONSTANT_S = 0.05  # of the yaw acceleration the lever arm's error is scaled by


class LongitudinalVelocityKF:
    """Kalman filter of Eqs. 3-53, 3-60 (Appendix II) with the slip detector, its noises from the
    sensors' data sheets and its known model errors carried as consider parameters.

    Deviation from the thesis's Q and R (Table 5.3: tuning constants, whose P says nothing about
    the error): Q is the accelerometer's integrated noise density plus the model's
    (``model_accel_density_m_s2_per_sqrt_hz``) and the offset's drift; R is each wheel's
    tone-wheel timing noise (``sensor_specification.wheel_speed_std``) times R_e, once the
    reading is moved forward by its age (``wheel_speed_lag_s`` times v̇_x), and what is
    left of the slip a gripping tire still has once it is taken out (``tire_slip_stiffness_*``).
    Three errors are constant over a drive and cannot be averaged away: each wheel's rolling radius
    (the data sheet's common error ⊕ the spread between wheels), the accelerometer's scale factor
    and the IMU's lever arm (a_x reads −ψ̇² δ_x − ψ̈ δ_y). A
    Schmidt–Kalman ("consider") filter carries them as parameters p with a fixed covariance
    P_pp: the measurement is z_i = v_x (1 + s_i), the prediction v̇_x = f_x (1 − k) + …, the
    cross-covariance P_xp is propagated and updated with the states', and P_pp never shrinks
    (an IMU and wheel speeds cannot tell a radius error from a speed error). P11 is then the
    variance of v̂_x's error: the output's σ.

    Consider-filter equations, with H = [1 0], J_i = v̂_x e_i, Γ = −ΔT f_x e_k (ΔT the step):

        P⁻ = F P Fᵀ + Q + F P_xp Γᵀ + Γ P_xpᵀ Fᵀ + Γ P_pp Γᵀ,   P_xp⁻ = F P_xp + Γ P_pp
        S = H P⁻ Hᵀ + 2 H P_xp⁻ J_iᵀ + J_i P_pp J_iᵀ + R_i,    K = (P⁻ Hᵀ + P_xp⁻ J_iᵀ) / S
        P = P⁻ − K S Kᵀ,                                    P_xp = P_xp⁻ − K (H P_xp⁻ + J_i P_pp)

    (Simon, *Optimal State Estimation*, 2006, section 7.4). Each scalar update's normalised
    innovation squared ν² / S is kept (``normalized_innovations``) for the consistency tests.
    """

    def __init__(self, vehicle: VehicleModelParameters, gains: LongitudinalVelocityGains | None = None,
                 noise: VelocityFilterNoise | None = None) -> None:
        self.vehicle = vehicle
        self.gains = gains or LongitudinalVelocityGains()
        self.noise = noise or VelocityFilterNoise()
        self.slip = SlipDetector(self.gains, vehicle.effective_radius_m)
        # the data sheet's constants of the drive state (``step``)
        self._per_torque = 1.0 / (vehicle.effective_radius_m * vehicle.mass_kg)  # [m/s² per N m]
        self._rolling_accel = vehicle.rolling_resistance_coefficient * GRAVITY_M_S2  # [m/s²]
        self._drag_per_speed2 = 0.5 * vehicle.air_density_kg_m3 * vehicle.drag_area_m2 / vehicle.mass_kg  # [1/m]
        # κ per N m of wheel torque: 1 / (R_e C_κ F_z,static) per wheel
        front, rear = vehicle.static_axle_shares
        half_weight = 0.5 * vehicle.mass_kg * GRAVITY_M_S2
        self._slip_per_torque = [1.0 / (vehicle.effective_radius_m * self.gains.tire_slip_stiffness_per_load
                                        * half_weight * share) for share in (front, front, rear, rear)]
        n = self.noise
        common, spread = n.radius_relative_std ** 2, n.wheel_radius_spread_relative_std ** 2
        # P_pp: the scale error alone; the wheels' radii share the data sheet's common error
        self._p_pp = [[0.0] * _CONSIDERED for _ in range(_CONSIDERED)]
        self._p_pp[_SCALE][_SCALE] = n.accel_scale_relative_std ** 2 + self.gains.model_accel_relative_std ** 2
        self._p_pp[_LEVER_X][_LEVER_X] = self._p_pp[_LEVER_Y][_LEVER_Y] = n.imu_position_std_m ** 2
        for i in _WHEEL_RADIUS:
            for j in _WHEEL_RADIUS:
                self._p_pp[i][j] = common + (spread if i == j else 0.0)
        self.reset()

    def reset(self, vx: float = 0.0) -> None:
        p0 = self.gains.initial_covariance_m2_s2
        self.vx, self.bias = vx, 0.0
        self.p11, self.p12, self.p22 = p0, 0.0, self.noise.accel_offset_std_m_s2 ** 2
        self.cross_v = [0.0] * _CONSIDERED  # P_xp's rows: v_x and the bias against the consider parameters
        self.cross_b = [0.0] * _CONSIDERED
        self._yaw_rate: float | None = None
        self.yaw_accel = 0.0  # low-passed ψ̈ [rad/s²]
        self.slip.reset()
        self.started = False
        self.wheel_cog = [0.0] * 4
        self.accel = 0.0
        self.drive_accel: float | None = None  # what the wheel torques drive beyond the resistances [m/s²]
        self.wheels_agree = False  # the usable wheels' COG speeds agree with each other (``step``)
        self.normalized_innovations: list[float] = []  # this step's ν² / S, one per wheel update
        self.blind_s = 0.0  # for how long no wheel (nor a standstill) has updated v̂_x [s]
        self._q_dt = math.nan  # the step the process noise per step is for

    def predict(self, accel: float, dt: float, specific_force: float = 0.0, yaw_rate: float = 0.0,
                yaw_accel: float = 0.0) -> None:
        """Eq. 3-53 (with ΔT in the transition) and Eq. AII-5, with the consider parameters (class
        docstring): ``specific_force`` is the accelerometer's part of ``accel`` (its scale error),
        ``yaw_rate`` and ``yaw_accel`` scale the lever arm's errors (a_x reads −ψ̇² δ_x − ψ̈ δ_y)."""
        if dt != self._q_dt:
            n, g = self.noise, self.gains
            self._q_dt = dt
            self._q_velocity = (integrated_white_noise_variance(n.accel_noise_density_m_s2_per_sqrt_hz, dt)
                                + integrated_white_noise_variance(g.model_accel_density_m_s2_per_sqrt_hz, dt))
            self._q_bias = (n.accel_offset_walk_m_s2_per_sqrt_s ** 2 + g.model_accel_drift_m_s2_per_sqrt_s ** 2) * dt
        self.vx = self.vx + dt * (accel + self.bias)
        p11, p12, p22 = self.p11, self.p12, self.p22
        pitching = integrated_white_noise_variance(self.gains.model_accel_relative_density_per_sqrt_hz
                                                   * specific_force, dt)
        p11, p12 = p11 + 2.0 * dt * p12 + dt * dt * p22 + self._q_velocity + pitching, p12 + dt * p22  # F P Fᵀ + Q
        cv, cb = self.cross_v, self.cross_b
        for j in range(_CONSIDERED):  # F P_xp
            cv[j] += dt * cb[j]
        # Γ's non-zero entries (row v_x): the scale error and the lever arm's; each of these
        # parameters is independent of every other (P_pp diagonal there)
        p_pp = self._p_pp
        for j, gamma in ((_SCALE, -dt * specific_force), (_LEVER_X, -dt * yaw_rate * yaw_rate),
                         (_LEVER_Y, -dt * yaw_accel)):
            var = p_pp[j][j]
            p11 += 2.0 * gamma * cv[j] + gamma * gamma * var
            p12 += gamma * cb[j]
            cv[j] += gamma * var
        self.p11, self.p12, self.p22 = p11, p12, p22 + self._q_bias

    def update(self, measurement: float, wheel: int = 0, variance: float = 0.0) -> None:
        """One scalar update of wheel ``wheel``'s COG speed (Eqs. AII-7…AII-9 with H = [1 0]),
        its own error ``variance`` [(m/s)²] and its radius a consider parameter (class docstring)."""
        j = _WHEEL_RADIUS[wheel]
        v = self.vx
        cv, cb = self.cross_v, self.cross_b
        p_pp_j = self._p_pp[j]
        ph_v, ph_b = self.p11 + v * cv[j], self.p12 + v * cb[j]
        s = self.p11 + 2.0 * v * cv[j] + v * v * p_pp_j[j] + variance
        k1, k2 = ph_v / s, ph_b / s
        innovation = measurement - v
        self.normalized_innovations.append(innovation * innovation / s)
        self.vx += k1 * innovation
        self.bias += k2 * innovation
        self.p11 -= k1 * ph_v
        self.p12 -= k1 * ph_b
        self.p22 -= k2 * ph_b
        for m in range(_CONSIDERED):
            row = cv[m] + v * p_pp_j[m]
            cv[m] -= k1 * row
            cb[m] -= k2 * row

    def stand_still(self) -> float:
        """A zero-velocity update, for a car known to stand (every wheel stopped, the accelerometer
        steady): the measurement v_x = 0 with the σ of ``STANDING_STD_M_S``; no radius enters
        (J = 0). Returns v̂_x."""
        return self._zero_velocity(STANDING_STD_M_S ** 2)

    def _zero_velocity(self, variance: float) -> float:
        """The measurement v_x = 0 of ``variance`` [(m/s)²], no radius in it (J = 0)."""
        cv, cb = self.cross_v, self.cross_b
        s = self.p11 + variance
        k1, k2 = self.p11 / s, self.p12 / s
        innovation = -self.vx
        self.blind_s = 0.0
        self.vx += k1 * innovation
        self.bias += k2 * innovation
        p11, p12 = self.p11, self.p12
        self.p11 -= k1 * p11
        self.p12 -= k1 * p12
        self.p22 -= k2 * p12
        for m in range(_CONSIDERED):
            row = cv[m]
            cv[m] -= k1 * row
            cb[m] -= k2 * row
        return self.vx

    def step(self, ax_road: float, yaw_rate: float, vy: float, grade: float,
             wheels: tuple[Sequence[float], Sequence[float] | None], delta: float, dt: float,
             usable: Sequence[bool] | None = None) -> float:
        """v̂_x [m/s] from the road-plane specific force ``ax_road`` [m/s²], the yaw rate, the
        previous v̂_y and grade, the wheels' speeds [rad/s] and torques [N m] (None: not known),
        the road-wheel angle; ``usable`` marks wheels with valid inputs."""
        omega, torque = wheels
        g = self.gains
        usable = usable or [True] * 4
        v_cog = wheel_speeds_at_cog(self.vehicle, omega, yaw_rate, delta, vy)
        self.wheel_cog = v_cog
        # Evidence that needs no estimate (the road observer takes v̇_x only while it holds): four
        # wheels spinning up on ice pass the fast rules one at a time and v̂_x follows them, but they
        # do not agree with each other (four wheels spinning up on ice would run the grade to its limit).
        self.wheels_agree = speed_spread(v_cog, usable) < g.alpha2_m_s + _WHEELS_AGREE_PER_SPEED * abs(self.vx)
        if not self.started:
            self.started = True
            trusted = [v_cog[i] for i in range(4) if usable[i]]
            self.vx = min(trusted) if trusted else 0.0
        accel = ax_road + yaw_rate * vy - GRAVITY_M_S2 * math.sin(grade)  # Eq. 3-51 without b
        self.accel = accel
        self.drive_accel = self._drive_accel(torque, usable)
        self.slip.estimate_std = math.sqrt(self.p11)
        valid = self.slip.step(omega, v_cog, self.vx, accel, dt, usable, self.drive_accel)
        if self._yaw_rate is not None:  # ψ̈, low-passed (it only scales the lever arm's variance)
            weight = dt / (YAW_ACCEL_TIME_CONSTANT_S + dt)
            self.yaw_accel += weight * ((yaw_rate - self._yaw_rate) / dt - self.yaw_accel)
        self._yaw_rate = yaw_rate
        self.predict(accel, dt, ax_road, yaw_rate, self.yaw_accel)
        self.normalized_innovations = []
        radius = self.vehicle.effective_radius_m
        vx_rate = accel + self.bias
        wheel_accel = vx_rate / radius
        speed = abs(self.vx)
        n = self.noise
        load = g.load_radius_per_accel_s2_per_m * (abs(accel) + abs(yaw_rate * self.vx)) * speed
        least = n.wheel_sensor.wheel_speed_min_rad_s
        bound = least * radius
        accepted = [i for i in range(4) if valid[i]]
        if (accepted and all(abs(omega[i]) < least for i in accepted) and abs(self.vx) <= bound
                and abs(accel) < g.accel_threshold_m_s2):
            # stopped, neither pulling away nor braking: |v_x| < b, uniform (variance b² / 3), one
            # reading per correlation time
            self._zero_velocity(bound * bound / 3.0 * max(g.slow_reading_correlation_s / dt, 1.0))
        for i in range(4):
            if not valid[i]:
                continue
            # below the least resolved speed a reading is a bound, not a measurement: pulling away it
            # stays 0 while the car creeps, stopping it decays as one tooth over the time since the
            # last edge. It says |v| < ω_min R_e: an estimate beyond that is pulled back to the
            # bound's uniform interval (mean b / 2, σ b / √12); one within it learns nothing.
            if abs(omega[i]) < least:
                if abs(self.vx) > bound:
                    self.update(math.copysign(0.5 * bound, self.vx), i, bound * bound / 12.0)
                continue
            timing = radius * wheel_speed_std(omega[i], wheel_accel, n.wheel_sensor, n.wheel_teeth, dt)
            lag = vx_rate * wheel_speed_lag_s(omega[i], n.wheel_teeth, dt)
            if torque is None:
                slip, slip_std = 0.0, abs(accel) / (GRAVITY_M_S2 * g.tire_slip_stiffness_per_load)
            else:
                slip = torque[i] * self._slip_per_torque[i]
                slip_std = g.tire_slip_stiffness_relative_std * abs(slip)
            slip_std *= speed
            self.update(v_cog[i] / (1.0 + slip) + lag, i, timing * timing + slip_std * slip_std + load * load)
        self.blind_s = 0.0 if self.normalized_innovations else self.blind_s + dt
        bl = g.bias_limit_m_s2
        self.bias = min(max(self.bias, -bl), bl)
        self.vx = min(max(self.vx, -g.speed_limit_m_s), g.speed_limit_m_s)
        return self.vx

    def _drive_accel(self, torque: Sequence[float] | None, usable: Sequence[bool]) -> float | None:
        """Σ T / (R_e m) − (γ g + ½ ρ C_d A v̂_x² / m): what the torques drive beyond the
        resistances [m/s²], None without torques."""
        if torque is None:
            return None
        speed = self.vx
        drive = 0.0
        for i in range(4):
            if usable[i]:
                drive += torque[i]
        return (drive * self._per_torque - (self._rolling_accel if speed > 0.5 else 0.0)
                - self._drag_per_speed2 * speed * abs(speed))

    @property
    def vx_variance(self) -> float:
        """P11 [(m/s)²]: the filter's variance of v̂_x."""
        return self.p11

    @property
    def wheel_valid(self) -> tuple[bool, ...]:
        """The wheels the last update used (the slip-detection matrix N, Eq. 3-59)."""
        return tuple(self.slip.valid)

    @property
    def gripping(self) -> list[bool]:
        """Per wheel: the slower, noise-robust gripping verdict of the last step (``SlipDetector``)."""
        return self.slip.gripping

    @property
    def gripping_count(self) -> int:
        """Wheels passing the slip detector's noise-robust gripping test."""
        return sum(self.slip.gripping)
