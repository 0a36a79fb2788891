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
among themselves within α2, they are taken back (the estimate, not the wheels, has drifted);
wheels with invalid inputs are never used. The bias state starts with σ 0.1 m/s²
(``initial_covariance_bias_m2_s4``) rather than the thesis's P_0 = p0 I: with σ 1 m/s² the first
slipping wheel that slips through the rules at a launch sets it to 0.1 m/s², which the filter then
integrates for as long as every wheel spins (0.6 m/s after 5 s of an ice launch).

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
from vehicle_common.units import SAMPLE_TIME_S

from .filters import MovingAverage
from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["LongitudinalVelocityGains", "SlipDetector", "SlipReason", "LongitudinalVelocityKF", "wheel_speeds_at_cog",
           "speed_spread", "rule1_suspects"]


@dataclass(frozen=True)
class LongitudinalVelocityGains:
    # Q per 5 ms step (SAMPLE_TIME_S; Q ΔT / 5 ms per step at another sample time)
    process_noise_velocity_m2_s2: float = 0.01**2  # Q_vx (Table 5.3), (m/s)²
    process_noise_bias_m2_s4: float = 1e-4**2  # (m/s²)²: the accelerometer bias wanders slowly
    measurement_noise_m2_s2: float = 0.001**2  # R_vx (Table 5.3), (m/s)²
    initial_covariance_m2_s2: float = 1.0  # P_0 of v_x, (m/s)²
    initial_covariance_bias_m2_s4: float = 0.01  # P_0 of the bias: σ 0.1 m/s² (thesis: P_0 = p0 I; docstring)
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
    bias_limit_m_s2: float = 1.0
    speed_limit_m_s: float = 90.0

    RANGES = (
        ("process_noise_velocity_m2_s2", 1e-12, 1e3), ("process_noise_bias_m2_s4", 0.0, 1e3),
        ("measurement_noise_m2_s2", 1e-12, 1e3), ("initial_covariance_m2_s2", 1e-9, 1e6),
        ("initial_covariance_bias_m2_s4", 0.0, 1e6),
        ("accel_threshold_m_s2", 0.0, 20.0), ("rule1_deadband_rad_s", 0.0, 100.0),
        ("alpha1_rad_s", 0.0, 1e3), ("alpha1_brake_rad_s", 0.0, 1e3), ("alpha2_m_s", 0.0, 100.0),
        ("alpha2_brake_m_s", 0.0, 100.0), ("window_s", 0.002, 5.0), ("alpha3_m_s2", 0.0, 100.0),
        ("rule2_noise_sigmas", 0.0, 100.0), ("noise_time_constant_s", 0.005, 100.0),
        ("noise_min_speed_m_s", 0.0, 100.0),
        ("alpha3_slow_m_s2", 0.0, 100.0), ("slow_window_s", 0.01, 10.0),
        ("long_window_s", 0.01, 10.0), ("long_excess_m_s", 0.0, 100.0),
        ("rule4_deadband_rad_s", 0.0, 100.0),
        ("release_delay_s", 0.0, 10.0), ("recovery_s", 0.0, 100.0), ("bias_limit_m_s2", 0.0, 20.0),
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
            far = abs(v_cog[i] - vx_previous) > alpha2  # rule 3: farther than α2 from the previous v̂_x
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
        steady = [usable[i] and not reasons[i] & _RULE1 for i in range(4)]
        agree = speed_spread(v_cog, steady) < alpha2
        nobody = not any(self.valid)
        self.recovery_time = self.recovery_time + dt if (agree and nobody) else 0.0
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


class LongitudinalVelocityKF:
    """Kalman filter of Eqs. 3-53, 3-60 (Appendix II) with the slip detector."""

    def __init__(self, vehicle: VehicleModelParameters, gains: LongitudinalVelocityGains | None = None) -> None:
        self.vehicle = vehicle
        self.gains = gains or LongitudinalVelocityGains()
        self.slip = SlipDetector(self.gains, vehicle.effective_radius_m)
        # the data sheet's constants of the drive state (``step``)
        self._per_torque = 1.0 / (vehicle.effective_radius_m * vehicle.mass_kg)  # [m/s² per N m]
        self._rolling_accel = vehicle.rolling_resistance_coefficient * GRAVITY_M_S2  # [m/s²]
        self._drag_per_speed2 = 0.5 * vehicle.air_density_kg_m3 * vehicle.drag_area_m2 / vehicle.mass_kg  # [1/m]
        self.reset()

    def reset(self, vx: float = 0.0) -> None:
        p0 = self.gains.initial_covariance_m2_s2
        self.vx, self.bias = vx, 0.0
        self.p11, self.p12, self.p22 = p0, 0.0, self.gains.initial_covariance_bias_m2_s4
        self.slip.reset()
        self.started = False
        self.wheel_cog = [0.0] * 4
        self.accel = 0.0
        self.drive_accel: float | None = None  # what the wheel torques drive beyond the resistances [m/s²]
        self.wheels_agree = False  # the usable wheels' COG speeds agree with each other (``step``)
        self._q_dt = math.nan  # the step the process noise per step is for

    def predict(self, accel: float, dt: float) -> None:
        """Eq. 3-53 (with ΔT in the transition) and Eq. AII-5."""
        g = self.gains
        if dt != self._q_dt:  # Q is given per 5 ms step: the random walks' variances grow with time
            self._q_dt = dt
            scale = dt / SAMPLE_TIME_S
            self._q_velocity = g.process_noise_velocity_m2_s2 * scale
            self._q_bias = g.process_noise_bias_m2_s4 * scale
        self.vx = self.vx + dt * (accel + self.bias)
        p11, p12, p22 = self.p11, self.p12, self.p22
        self.p11 = p11 + 2.0 * dt * p12 + dt * dt * p22 + self._q_velocity
        self.p12 = p12 + dt * p22
        self.p22 = p22 + self._q_bias

    def update(self, measurement: float) -> None:
        """One scalar update with H = [1 0] (Eqs. AII-7…AII-9)."""
        s = self.p11 + self.gains.measurement_noise_m2_s2
        k1, k2 = self.p11 / s, self.p12 / s
        innovation = measurement - self.vx
        self.vx += k1 * innovation
        self.bias += k2 * innovation
        p11, p12, p22 = self.p11, self.p12, self.p22
        self.p11 = (1.0 - k1) * p11
        self.p12 = (1.0 - k1) * p12
        self.p22 = p22 - k2 * p12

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
        drive_accel = None
        if torque is not None:
            # Σ T / (R_e m) − (γ g + ½ ρ C_d A v̂_x² / m): what the torques drive beyond the resistances
            speed = self.vx
            drive = 0.0
            for i in range(4):
                if usable[i]:
                    drive += torque[i]
            drive_accel = (drive * self._per_torque - (self._rolling_accel if speed > 0.5 else 0.0)
                           - self._drag_per_speed2 * speed * abs(speed))
        self.drive_accel = drive_accel
        valid = self.slip.step(omega, v_cog, self.vx, accel, dt, usable, drive_accel)
        self.predict(accel, dt)
        for i in range(4):
            if valid[i]:
                self.update(v_cog[i])
        bl = g.bias_limit_m_s2
        self.bias = min(max(self.bias, -bl), bl)
        self.vx = min(max(self.vx, -g.speed_limit_m_s), g.speed_limit_m_s)
        return self.vx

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
