"""Sensor plausibility by analytic redundancy (not in the thesis).

The input guard (``input_guard``) rejects what a sensor cannot deliver: non-finite, out-of-range,
spiking and frozen samples. What remains are plausible-looking wrong values — a bias step, a drift,
a scale error, a noise burst, a value inside the range but not what the car is doing. They are
found by comparing each channel with what the *other* sensors say it should read, the residual
``e = y − ŷ(other sensors)``:

    yaw rate      ŷ = R_e (ω_rr − ω_rl) / e_r                       rear (unsteered) wheels
    a_x           ŷ = middle(d/dt v_wheel at the COG) − ψ̇ v_y        gripping wheels (their middle:
                                                                   the mean without the extremes)
    a_y           ŷ = ψ̇ v_x                                         steady cornering only
    a_z           ŷ = g cos φ cos θ                                 body angles of the last step
    roll rate     ŷ = φ̇ of the 1-DOF roll model (Eq. 3-3, from a_y)
    pitch rate    ŷ = θ̇ of the 1-DOF pitch model (Eq. 3-4, from a_x), as θ̇ = q cos φ − r sin φ
    wheel i       ŷ = median of the other wheels' speeds at the COG
    steering      ŷ: δ = L ψ̇ / v_x + (understeer: within the band)  the yaw rate's steering

Each residual is judged by a channel of the ``ResidualTestBank``: a slow offset ``ē`` (time constant
``offset_time_constant_s``, learnt only while the channel is sound) absorbs what the references
cannot know — road grade and bank, rolling-radius mismatch, a steering offset, a sensor's
constant bias; where the gyros say how the road turns the gravity term (a_x: −g θ̇; a_y: +g φ̇,
Euler rates from p, q, r), the offset is carried along with them, so a ramp or a bank transition
is not a fault — and a CUSUM on the normalised deviation ``z = |e − ē| / σ`` with a
drift ``κ`` and a threshold ``h``

    S ← max(0, S + (min(z, z_max) − κ) ΔT / T_ref),    alarm when S > h    (T_ref = 5 ms)

flags a large fault within h / (z_max − κ) reference samples and a small one in h / (z − κ), the
same time at any sample rate (the gains are per 5 ms sample, the thesis's 200 Hz). The yaw
test's offset is learnt per metre travelled (a rear-wheel radius mismatch is then one constant at
any speed) and only with little lateral excitation: in a curve the load transfer changes the rear
wheels' rolling radii by a term that grows with a_y and is not an offset. σ is a
floor plus terms that grow with the excitation (load transfer, slip under torque, transients), so
the test is strict on a straight road and lenient in a slalom, where the references are worse. The
alarm clears once ``z`` has stayed below ``κ`` for ``clear_s``.

A *noise burst* is found by each channel's second difference y_k − 2 y_{k−1} + y_{k−2} (which a
signal's own dynamics barely reach at 200 Hz): its short-window mean square against the level
learnt while the channel is sound (``NoiseBurstBank``), each sample's square clipped at
``noise_clip`` × that level so that a jolt from the road (a few samples) is not a burst.

Torque channels have no cross-check here (a wheel's torque is only related to the other sensors
through the tire force it causes, which the force observer estimates from that same torque); the
input guard's range, spike and frozen checks are theirs.

``SensorHealthMonitor.step`` returns the bit mask of implausible inputs (bit i = input i, the
interface's order), which the composition substitutes, and keeps ``noisy``, the inputs with a noise burst,
which it reports but keeps using (every substitute is worse than an unbiased noisy sensor: on a
slalom a yaw-rate noise burst moved v_y by 0.02 m/s used, by 1.4 m/s substituted). The FMU's
``input_implausible`` is the union. The references' learnt offsets serve the substitutes
(``yaw_rate_substitute``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from vehicle_common.checks import check_ranges
from vehicle_common.units import SAMPLE_TIME_S

from .filters import FilteredDerivative, LowPass
from .input_guard import InputGuardParameters, edge_every_sample_rad_s
from .interface import (
    INPUT_AX,
    INPUT_AY,
    INPUT_AZ,
    INPUT_NAMES,
    INPUT_OMEGA,
    INPUT_PITCH_RATE,
    INPUT_ROLL_RATE,
    INPUT_STEERING,
    INPUT_TORQUE,
    INPUT_YAW_RATE,
)
from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["SensorHealthGains", "PlausibilityInputs", "ResidualTestBank", "ResidualTest", "NoiseBurstBank",
           "NoiseBurstTest",
           "SensorHealthMonitor", "middle_mean"]


@dataclass(frozen=True)
class SensorHealthGains:
    """Thresholds of the plausibility tests (σ terms in each channel's unit)."""

    enabled: bool = True
    cusum_drift: float = 3.0  # κ [σ]
    cusum_threshold: float = 50.0  # h [σ·samples of 5 ms]: a CUSUM adds ΔT / 5 ms of z − κ per sample
    cusum_max_step: float = 13.0  # z is clipped here: a gross fault alarms in 5 samples of 5 ms (25 ms)
    clear_s: float = 0.3
    offset_time_constant_s: float = 3.0
    min_speed_m_s: float = 5.0  # below it the toothed wheels' quantisation makes their references too coarse
    yaw_sigma_rad_s: float = 0.015  # toothed-wheel timing noise through the 0.25 s filter
    yaw_sigma_per_ay_speed: float = 2.0e-3  # rad/s per (m/s² · m/s): load transfer changes the rolling radii
    ax_sigma_m_s2: float = 0.3
    ay_sigma_m_s2: float = 0.35
    az_sigma_m_s2: float = 0.4
    body_rate_sigma_rad_s: float = 0.03  # the road's own roll and pitch rates (a ramp, a crest) are in the gyro
    body_rate_sigma_per_model: float = 0.4  # fraction of the model's own rate
    body_rate_sigma_per_ay_s: float = 0.05  # rad/s per m/s²: the 1-DOF models are poor in transients
    wheel_sigma_m_s: float = 0.3
    wheel_sigma_per_speed: float = 0.01
    wheel_sigma_per_torque_m_s_per_n_m: float = 2.5e-4  # slip under drive or brake torque
    steering_sigma_rad_s: float = 0.03
    steering_sigma_per_yaw: float = 0.5  # understeer and saturation (low mu): the yaw per steering is uncertain
    excitation_hold_s: float = 1.0  # the |a_y| envelope the σ terms grow with decays over this
    noise_ratio: float = 20.0  # short/learnt mean square of the second difference that is a burst
    noise_clip: float = 40.0  # each sample adds at most this × the learnt level (a jolt is not a burst)
    noise_window_s: float = 0.05
    noise_learn_time_constant_s: float = 5.0

    RANGES = (
        ("cusum_drift", 0.0, 100.0), ("cusum_threshold", 0.0, 1e6), ("cusum_max_step", 0.0, 1e6),
        ("clear_s", 0.0, 100.0),
        ("offset_time_constant_s", 0.01, 1e4), ("min_speed_m_s", 0.0, 100.0),
        ("yaw_sigma_rad_s", 1e-5, 10.0), ("yaw_sigma_per_ay_speed", 0.0, 10.0),
        ("ax_sigma_m_s2", 1e-4, 100.0),
("ay_sigma_m_s2", 1e-4, 100.0),
("body_rate_sigma_per_ay_s", 0.0, 10.0), ("excitation_hold_s", 1e-3, 100.0),
("az_sigma_m_s2", 1e-4, 100.0),
        ("body_rate_sigma_rad_s", 1e-5, 10.0), ("body_rate_sigma_per_model", 0.0, 100.0),
        ("wheel_sigma_m_s", 1e-4, 100.0), ("wheel_sigma_per_speed", 0.0, 10.0),
        ("wheel_sigma_per_torque_m_s_per_n_m", 0.0, 1.0),
        ("steering_sigma_rad_s", 1e-5, 10.0),
        ("steering_sigma_per_yaw", 0.0, 100.0), ("noise_ratio", 1.0, 1e8), ("noise_clip", 1.0, 1e8),
        ("noise_window_s", 1e-3, 10.0),
        ("noise_learn_time_constant_s", 0.01, 1e4),
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "sensor-health gain")


class ResidualTestBank:
    """Learnt offset + CUSUM on each channel's residual (module docstring), every channel's state in
    one list per quantity, indexed by the channel (the input's index in the interface table).

    ``step(rows, dt)`` judges the channels of ``rows``, each ``(channel, residual, σ, active, learn,
    offset_rate)``: ``active`` false leaves the channel unjudged (its CUSUM restarts); ``learn``: the
    offset may be seeded and learnt now (judging goes on either way); ``offset_rate``: how fast the
    other sensors say the offset moves (the road's angle turning the gravity component, from the
    gyros) [residual unit / s]. A channel with a ``filter_s`` is low-passed first, whether judged
    or not (a flickering gate must not restart it). ``alarm[channel]`` holds the verdicts."""

    def __init__(self, gains: SensorHealthGains, filter_s: tuple[float, ...], seed_limits: tuple[float, ...]) -> None:
        if len(filter_s) != len(seed_limits):
            raise ValueError(f"residual bank: {len(filter_s)} filter times for {len(seed_limits)} seed limits")
        self.gains = gains
        self.filter_s = tuple(filter_s)  # low-pass of the residual (the wheel-based references are noisy)
        # the offset is seeded only from a residual within this bound: a larger one is no sensor
        # offset but a reference not yet settled (it would never be unlearnt: see step)
        self.seed_limits = tuple(seed_limits)
        self.reset()

    def reset(self) -> None:
        n = len(self.filter_s)
        self.filtered = [math.nan] * n
        self.residual = [0.0] * n
        self.offset = [0.0] * n
        self.learnt_s = [0.0] * n  # how long each offset has been learnt (it starts from the first residual)
        self.cusum = [0.0] * n
        self.alarm = [False] * n
        self.quiet_s = [0.0] * n
        self.z = [0.0] * n
        self._dt = math.nan  # the step the cached weights are for

    def step(self, rows, dt: float) -> None:
        if dt != self._dt:
            g = self.gains
            self._dt = dt
            self._filter_weight = [min(1.0, dt / f) if f > 0.0 else 1.0 for f in self.filter_s]
            self._offset_weight = dt / g.offset_time_constant_s
            self._cusum_scale = dt / SAMPLE_TIME_S  # the CUSUM's gains are per 5 ms sample
            # beyond this, ΔT / (2 t_learnt) < ΔT/τ (with a margin far above rounding)
            self._mean_until_s = 0.5 * g.offset_time_constant_s * (1.0 + 1e-9)
        g = self.gains
        max_step, drift, threshold, clear_s = g.cusum_max_step, g.cusum_drift, g.cusum_threshold, g.clear_s
        offset_weight, mean_until_s, filter_weight = self._offset_weight, self._mean_until_s, self._filter_weight
        scale = self._cusum_scale
        filter_s, filtered_values, seed_limits = self.filter_s, self.filtered, self.seed_limits
        offsets, learnt, cusums, alarms, quiet, zs = (self.offset, self.learnt_s, self.cusum, self.alarm, self.quiet_s,
                                                      self.z)
        residuals = self.residual
        for i, residual, sigma, active, learn, offset_rate in rows:
            if offset_rate:
                offsets[i] += offset_rate * dt
            if filter_s[i] > 0.0:
                filtered = filtered_values[i]
                finite = residual - residual == 0.0  # false for ±Inf and NaN (math.isfinite without a call)
                if filtered != filtered or not finite:
                    filtered_values[i] = residual if finite else math.nan
                else:
                    filtered_values[i] = filtered + filter_weight[i] * (residual - filtered)
                residual = filtered_values[i]
            residuals[i] = residual
            if not active or residual != residual:
                cusums[i] = zs[i] = 0.0
                continue
            if learnt[i] == 0.0:
                if not learn or not -seed_limits[i] <= residual <= seed_limits[i]:
                    cusums[i] = zs[i] = 0.0
                    continue  # nothing to judge against before the first offset
                offsets[i] = residual
            deviation = residual - offsets[i]
            z = zs[i] = (deviation if deviation >= 0.0 else -deviation) / sigma
            # z is clipped so that a road's jolt (a sample or two far out) cannot alarm alone; a
            # gross fault still alarms within h / (z_max − κ) samples.
            cusum = cusums[i] + (max_step if max_step < z else z) * scale - drift * scale
            cusum = cusums[i] = cusum if cusum > 0.0 else 0.0
            alarm = alarms[i]
            if not alarm and cusum > threshold:
                alarm = alarms[i] = True
                quiet[i] = 0.0
            elif alarm:
                quiet[i] = quiet[i] + dt if z < drift else 0.0
                if quiet[i] >= clear_s:
                    alarm = alarms[i] = False
                    cusums[i] = 0.0
            if not alarm and z < drift and learn:
                learnt_s = learnt[i] = learnt[i] + dt
                # weight max(ΔT/τ, ΔT / (2 t_learnt)), at most 1: the mean of what was learnt, then
                # a low-pass of τ once 2 t_learnt > τ (the common case, taken without the divisions)
                if learnt_s > mean_until_s:
                    weight = offset_weight
                else:
                    weight = max(offset_weight, dt / max(learnt_s, dt) * 0.5)
                offsets[i] += (weight if weight < 1.0 else 1.0) * deviation


class ResidualTest:
    """One channel of ``ResidualTestBank``: ``reset()``, ``step(residual, σ, active, dt)`` → alarm."""

    def __init__(self, gains: SensorHealthGains, filter_s: float = 0.0, seed_limit: float = math.inf) -> None:
        self.bank = ResidualTestBank(gains, (filter_s,), (seed_limit,))

    def reset(self) -> None:
        self.bank.reset()

    def step(self, residual: float, sigma: float, active: bool, dt: float, offset_rate: float = 0.0,
             learn: bool = True) -> bool:
        self.bank.step(((0, residual, sigma, active, learn, offset_rate),), dt)
        return self.bank.alarm[0]

    @property
    def alarm(self) -> bool:
        return self.bank.alarm[0]

    @property
    def offset(self) -> float:
        return self.bank.offset[0]

    @property
    def learnt_s(self) -> float:
        return self.bank.learnt_s[0]


class NoiseBurstBank:
    """Short-window mean square of each channel's second difference against its learnt level.

    Per channel, with d = Δ²y / scale (scale = 1, or max(|y|, 1)² for a channel whose noise grows
    as its value squared — the toothed wheels' timing noise):

        short ← short + min(1, ΔT/T_w) (min(d², clip·level) − short),   level = max(learnt, floor)
        lag   ← lag + min(1, ΔT/T_w) (d_k d_{k−1} − lag)                  (d clipped as its square)
        alarm when short > ratio · level and lag < −ρ · short after the channel's first second;
        otherwise learnt ← learnt + max(ΔT/τ, 1/n) (min(d², 10 level) − learnt)    (n: samples learnt)

The second condition asks the burst to be broadband: white noise added to y has
E[d_k d_{k−1}] / E[d²] = −4/6, whereas a signal's own oscillation at ω (below a quarter of the
sample rate) has cos(ωT) > 0 — a 20 Hz driveline shudder of ±1 m/s² under traction control on a
low-friction road reaches 30 × a_x's learnt level and would be flagged without it. ρ = 0.2
(``_NOISE_MIN_ANTICORRELATION``) lets a burst through once it carries most of the window's power.

    A channel whose ``valid`` is false, or whose |y| is below its ``min_magnitude`` (a toothed wheel
    too slow for an edge in every sample), restarts its difference. All channels are stepped in one
    loop over per-channel lists: it runs every sample."""

    def __init__(self, gains: SensorHealthGains, floors: tuple[float, ...],
                 relative: tuple[bool, ...] | None = None, min_magnitude: float = 0.0,
                 channels: tuple[int, ...] | None = None) -> None:
        self.gains = gains
        self.floors = tuple(floors)  # mean-square floors: a quantised or ideal channel's learnt level is ~0
        n = len(self.floors)
        # where each channel is in the lists ``step`` is given (default: in order)
        self.channels = tuple(channels) if channels is not None else tuple(range(n))
        if len(self.channels) != n:
            raise ValueError(f"noise bank: {len(self.channels)} channel indices for {n} channels")
        self.relative = tuple(relative) if relative is not None else (False,) * n
        if len(self.relative) != n:
            raise ValueError(f"noise bank: {len(self.relative)} relative flags for {n} channels")
        self.min_magnitude = min_magnitude  # for the relative channels only
        self._table = tuple(zip(range(n), self.channels, self.floors, self.relative))
        self.reset()

    def reset(self) -> None:
        n = len(self.floors)
        self.x1 = [math.nan] * n
        self.x2 = [math.nan] * n
        self.short = [0.0] * n
        self.lag = [0.0] * n
        self.d1 = [math.nan] * n  # the last (clipped) second difference
        self.learnt = [0.0] * n
        self.samples = [0] * n
        self.alarm = [False] * n
        self._dt = math.nan  # the step the cached filter weights are for

    def step(self, values: Sequence[float], valid: Sequence[bool], dt: float) -> list[bool]:
        """One sample of every channel (channel k at ``values[channels[k]]``) → alarms, in the bank's
        channel order."""
        if dt != self._dt:
            g = self.gains
            self._dt = dt
            self._short_weight = min(1.0, dt / g.noise_window_s)
            self._learn_weight = dt / g.noise_learn_time_constant_s
        short_weight, learn_weight = self._short_weight, self._learn_weight
        clip_factor, ratio, min_magnitude = self.gains.noise_clip, self.gains.noise_ratio, self.min_magnitude
        x1s, x2s, shorts, learnts, counts, alarms = self.x1, self.x2, self.short, self.learnt, self.samples, self.alarm
        lags, d1s = self.lag, self.d1
        for i, channel, floor, relative in self._table:
            x = values[channel]
            if relative:
                w = x if x >= 0.0 else -x
                if not (valid[channel] and w > min_magnitude):
                    x1s[i] = x2s[i] = d1s[i] = math.nan
                    continue
                x1 = x1s[i]
                d2 = (x - 2.0 * x1 + x2s[i]) / (w * w if w > 1.0 else 1.0)
            elif valid[channel]:
                x1 = x1s[i]
                d2 = x - 2.0 * x1 + x2s[i]
            else:
                x1s[i] = x2s[i] = d1s[i] = math.nan
                continue
            x2s[i] = x1
            x1s[i] = x
            if d2 != d2:
                continue
            learnt = learnts[i]
            level = floor if floor > learnt else learnt
            square = d2 * d2
            clip = clip_factor * level
            if clip < square:  # d clipped to the square's clip, its sign kept
                d2 *= math.sqrt(clip / square)
                clipped = clip
            else:
                clipped = square
            short = shorts[i]
            short += short_weight * (clipped - short)
            shorts[i] = short
            d1 = d1s[i]
            d1s[i] = d2
            lag = lags[i]
            if d1 == d1:
                lag = lags[i] = lag + short_weight * (d2 * d1 - lag)
            samples = counts[i]
            alarm = alarms[i] = (samples * dt > 1.0  # warm after a second
                                 and short > ratio * level and lag < -_NOISE_MIN_ANTICORRELATION * short)
            if not alarm:
                samples = counts[i] = samples + 1
                count_weight = 1.0 / samples
                weight = count_weight if count_weight > learn_weight else learn_weight
                limit = 10.0 * level if samples * dt > 1.0 else square
                learnts[i] = learnt + weight * ((limit if limit < square else square) - learnt)
        return alarms


class NoiseBurstTest:
    """One channel of ``NoiseBurstBank``: ``reset()``, ``step(x, valid, dt)`` → alarm."""

    def __init__(self, gains: SensorHealthGains, floor: float) -> None:
        self.bank = NoiseBurstBank(gains, (floor,))

    def reset(self) -> None:
        self.bank.reset()

    def step(self, x: float, valid: bool, dt: float) -> bool:
        return self.bank.step([x], [valid], dt)[0]


# The inputs' positions in the interface table.
_AX, _AY, _AZ, _P, _Q, _R = INPUT_AX, INPUT_AY, INPUT_AZ, INPUT_ROLL_RATE, INPUT_PITCH_RATE, INPUT_YAW_RATE
_OMEGA, _TORQUE, _STEER = INPUT_OMEGA, INPUT_TORQUE, INPUT_STEERING
_N_INPUTS = len(INPUT_NAMES)
_FL, _FR, _RL, _RR = _WHEEL_POSITIONS = range(4)  # wheel positions in the wheel tuples

# Mean-square floors of the second difference per channel (well below real sensors' noise; the
# wheels' is of ω / |ω|; the steering's is a driver's fastest kink, 8 rad/s within a sample).
_NOISE_FLOORS = {_AX: 1e-4, _AY: 1e-4, _AZ: 1e-4, _P: 1e-7, _Q: 1e-7, _R: 1e-7,
                 **dict.fromkeys(_OMEGA, 1e-8), _STEER: 1.6e-3}
_NOISE_CHANNELS = tuple(_NOISE_FLOORS)  # every input but the torques
# A noise burst's second differences must be anticorrelated by at least this (white noise: 2/3; a
# signal's own oscillation below a quarter of the sample rate: correlated): NoiseBurstBank.
_NOISE_MIN_ANTICORRELATION = 0.2
# Low-pass time constants of the residuals [s]: the wheel-based references are noisy (the yaw
# rate from the rear wheels' difference most), the body-rate models and the steering less so.
_RESIDUAL_FILTER_S = {_R: 0.25, **dict.fromkeys(_OMEGA, 0.1), _P: 0.05, _Q: 0.05, _STEER: 0.05}
_DERIVATIVE_FILTER_S = 0.1  # the wheels' accelerations and the yaw acceleration [s]
_AX_FILTER_TIME_CONSTANT_S = 0.1  # a_x is low-passed like the wheels' derivative it is compared with [s]
# a_y is judged only in steady cornering, |ψ̈| below this (then v̇_y ≈ 0), its σ growing by this
# fraction of ψ̇ v_x (roll and load transfer); constants rather than gains: one steady circle is too
# little to tune them on.
_AY_STEADY_YAW_ACCEL_RAD_S2 = 0.03
_AX_SIGMA_PER_ACCEL = 0.1  # a_x's σ grows by this fraction of the wheels' acceleration (slip under it)
_AY_SIGMA_PER_LATERAL = 0.12
# The a_x test's offset (accelerometer bias, grade, the wheels' radius error as an acceleration) is
# seeded only below this: a 15 % grade and the largest bias are 1.7 m/s². Its residual carries
# −ψ̇ v̂_y, which on a mid-drive start in a circle is off by metres per second until v̂_y settles:
# seeded there (+2.9 m/s² in a circle entered at speed) the offset would never leave and a_x be flagged.
_SEED_LIMITS = {_AX: 2.0}
_FREE_WHEEL_BRAKE_N_M = 50.0  # with less brake torque than this a rolling wheel cannot lock
# Beyond ~0.6 g the inner wheels unload: no rear-wheel yaw check (|a_y| held), and the yaw rate
# per steering is the tires' saturation, not the car's geometry: no steering check (|a_y| now).
_YAW_CHECK_MAX_AY_M_S2 = 6.0
# The yaw test's offset is learnt only below this (held) |a_y|: in a curve the load transfer changes
# the rear wheels' rolling radii, a term that grows with a_y and is not an offset (learnt through a
# long curve and carried onto the straight, it would raise a false alarm there).
_YAW_LEARN_MAX_AY_M_S2 = 1.0
_WHEELS_AGREE = 0.1  # without gripping wheels, the others' spread within this fraction of their median
_MIN_REFERENCE_WHEELS = 2  # a_x and the wheels are judged against at least this many gripping wheels
_FAR_SLOWER_FRACTION = 0.5  # a wheel below this fraction of the others' median reads far slower
_MIN_NORMALISING_SPEED_M_S = 1.0  # per-metre residuals and slip σ are normalised by at least this speed
# A toothed wheel's reading is quantised below an edge in every sample (``edge_every_sample_rad_s``,
# 2π / (teeth ΔT)): its references are judged above this multiple of that speed, the one that puts
# the default sensor set (``InputGuardParameters.wheel_teeth`` at ``SAMPLE_TIME_S``: 26 rad/s) at
# 30 rad/s; the judged speed then follows the wheel's teeth and the step given.
_JUDGED_SPEED_DEFAULT_SENSORS_RAD_S = 30.0
_EDGE_EVERY_SAMPLE_MARGIN = (_JUDGED_SPEED_DEFAULT_SENSORS_RAD_S * InputGuardParameters.wheel_teeth * SAMPLE_TIME_S
                             / (2.0 * math.pi))
# The wheels' σ under torque is given per N·m at this wheel load; a heavier car slips less.
_TORQUE_SIGMA_REFERENCE_LOAD_N = 2000.0
_ALL_SOUND = (True,) * _N_INPUTS  # ``ok`` and ``ref`` when no input is bad or implausible (the usual step)
_JUDGED = (_AX, _AY, _AZ, _P, _Q, _R, *_OMEGA, _STEER)


def middle_mean(values: Sequence[float]) -> float:
    """Mean of the values without the largest and the smallest once there are three or more (the
    median of three, the mean of the middle two of four); 0 for none."""
    n = len(values)
    if n < 3:
        return sum(values) / n if n else 0.0
    ordered = sorted(values)
    middle = ordered[1:-1]
    return sum(middle) / len(middle)


@dataclass(slots=True)
class PlausibilityInputs:
    """What ``SensorHealthMonitor.step`` reads of a step (the composition refills one each step)."""

    values: list[float] = field(default_factory=lambda: [0.0] * _N_INPUTS)  # the guard's cleaned
    # inputs in the interface's order, the gyro biases removed
    bad: int = 0  # this step's invalid or frozen inputs (bit per input)
    usable: list[bool] | tuple[bool, ...] = (True, True, True, True)  # wheels with a valid speed and torque
    wheel_cog: list[float] | tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)  # the velocity filter's wheel speeds
    # at the COG, last step [m/s]
    wheel_gripping: list[bool] | tuple[bool, ...] = (True, True, True, True)  # its slip verdicts, last step
    yaw_rate: float = 0.0  # [rad/s], the bias removed
    vx: float = 0.0  # the last step's estimates [m/s], [rad]
    vy: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    model_rates: tuple[float, float] = (0.0, 0.0)  # the 1-DOF roll and pitch models' rates [rad/s]
    settled: bool = False  # v̂_x has been anchored on the wheels (a mid-drive start begins at 0)


class SensorHealthMonitor:
    """``reset()``, then ``step(...)`` once per sample → the implausible-input bit mask.

    ``wheel_teeth``: the wheel-speed sensors' teeth per revolution (their quantisation);
    ``ax_from_usable_wheels``: the car has no a_x, and the wheels' acceleration is its stand-in
    (``wheel_acceleration`` then the middle of every usable wheel, not of the gripping ones)."""

    def __init__(self, vehicle: VehicleModelParameters, gains: SensorHealthGains | None = None,
                 wheel_teeth: int = 48, ax_from_usable_wheels: bool = False) -> None:
        self.vehicle = vehicle
        self.ax_from_usable_wheels = ax_from_usable_wheels
        self.wheel_teeth = wheel_teeth
        self.gains = g = gains or SensorHealthGains()
        self.tests = ResidualTestBank(g, tuple(_RESIDUAL_FILTER_S.get(i, 0.0) for i in range(_N_INPUTS)),
                                      tuple(_SEED_LIMITS.get(i, math.inf) for i in range(_N_INPUTS)))
        # toothed-wheel timing noise grows as ω²: the wheels' second differences are judged as Δ²ω / ω²
        self.noise = NoiseBurstBank(g, tuple(_NOISE_FLOORS.values()), tuple(i in _OMEGA for i in _NOISE_CHANNELS),
                                    channels=_NOISE_CHANNELS)
        # one derivative per wheel, the reference their middle: the derivative of the wheels' middle
        # speed steps whenever the set of gripping wheels changes (their rolling radii differ by a
        # few per cent: a 0.1 m/s step at 15 m/s is a 1 m/s² pulse through the 0.1 s filter, and
        # a locked wheel leaving the set a 20 m/s² one), which alarmed a sound a_x.
        self.wheel_accels = [FilteredDerivative(_DERIVATIVE_FILTER_S) for _ in range(4)]
        self.ax_filter = LowPass(1.0 / (2.0 * math.pi * _AX_FILTER_TIME_CONSTANT_S))
        self.yaw_accel = FilteredDerivative(_DERIVATIVE_FILTER_S)
        self.reset()

    def reset(self) -> None:
        self.tests.reset()
        self.noise.reset()
        for d in self.wheel_accels:
            d.reset()
        self._wheel_acceleration = 0.0
        self.ax_filter.reset(0.0)
        self.yaw_accel.reset()
        self.implausible = 0
        self.noisy = 0
        self.rear_yaw_rate = 0.0
        self.yaw_per_metre = 1.0  # the yaw residual's normalisation of the last step [1/m]
        self.ay_envelope = 0.0
        self.yaw_envelope = 0.0
        self._dt = math.nan  # the step size the per-step constants are for

    @property
    def wheel_acceleration(self) -> float:
        """The middle of the gripping wheels' accelerations at the COG in the last step [m/s²]."""
        return self._wheel_acceleration

    @property
    def yaw_rate_substitute(self) -> float:
        """The rear wheels' yaw rate with the offset learnt against the sound gyro removed [rad/s]
        (the offset is per metre travelled, as the yaw test's residual)."""
        return self.rear_yaw_rate + self.tests.offset[_R] / self.yaw_per_metre

    def step(self, inputs: PlausibilityInputs, dt: float) -> int:
        """The inputs the others contradict (bit per input), from ``inputs``
        (``PlausibilityInputs``)."""
        x, bad, usable, wheel_cog, wheel_gripping = (inputs.values, inputs.bad, inputs.usable, inputs.wheel_cog,
                                                     inputs.wheel_gripping)
        yaw_rate, vx, vy, roll, pitch = inputs.yaw_rate, inputs.vx, inputs.vy, inputs.roll, inputs.pitch
        model_rates, settled = inputs.model_rates, inputs.settled
        g = self.gains
        if not g.enabled:
            return 0
        if dt != self._dt:  # per-step constants, recomputed only when the step size changes
            self._dt = dt
            self._envelope_keep = 1.0 - min(1.0, dt / g.excitation_hold_s)
            self._edge_every_sample_rad_s = _EDGE_EVERY_SAMPLE_MARGIN * edge_every_sample_rad_s(self.wheel_teeth, dt)
            self.noise.min_magnitude = self._edge_every_sample_rad_s
        speed = abs(vx)
        moving = speed > g.min_speed_m_s and settled
        # ok: judged (its own test runs and can clear); ref: a reference for the others — neither
        # faulty now nor found implausible in the last step.
        ok = [not bad & (1 << i) for i in range(_N_INPUTS)] if bad else _ALL_SOUND
        excluded = bad | self.implausible
        ref = [not excluded & (1 << i) for i in range(_N_INPUTS)] if excluded else _ALL_SOUND
        # The lateral excitation the σ terms grow with: |a_y|, held and decaying over excitation_hold_s.
        decayed = self.ay_envelope * self._envelope_keep
        envelope = self.ay_envelope = max(abs(x[_AY]) if ok[_AY] else decayed, decayed)

        # Noise bursts: reported (``noisy``), not substituted — the blocks' filters average noise,
        # and every substitute is worse than a noisy but unbiased sensor.
        noisy = 0
        for i, alarm in zip(_NOISE_CHANNELS, self.noise.step(x, ok, dt)):
            if alarm:
                noisy |= 1 << i
        self.noisy = noisy

        # The wheels the a_x and wheel tests lean on: usable and not found implausible, and of
        # those the ones the slip rules find gripping.
        usable_wheels = [i for i in _WHEEL_POSITIONS if usable[i] and ref[_OMEGA[i]]]
        gripping = [i for i in usable_wheels if wheel_gripping[i]]
        # The tests in the order their verdicts are leant on: the yaw rate (every lateral test
        # needs it), then the accelerations and the wheels, then the body rates (on the
        # accelerations' verdicts) and the steering.
        tests = self.tests
        tests.step((self._yaw_row(x, ok, ref, usable, wheel_gripping, speed, moving, envelope),), dt)
        yaw_sound = ref[_R] and not tests.alarm[_R]
        tests.step(self._acceleration_rows(x, ok, ref, usable_wheels, gripping, wheel_cog, yaw_rate, vx, vy, roll,
                                           pitch, moving, yaw_sound, dt)
                   + self._wheel_rows(x, ok, usable_wheels, gripping, wheel_cog, wheel_gripping, speed, moving), dt)
        tests.step(self._body_rate_rows(x, ok, ref, roll, model_rates, envelope, yaw_sound)
                   + (self._steering_row(x, ok, yaw_rate, speed, moving, yaw_sound),), dt)

        alarms = tests.alarm
        implausible = 0
        for i in _JUDGED:
            if alarms[i]:
                implausible |= 1 << i
        self.implausible = implausible
        return implausible

    def _yaw_row(self, x, ok, ref, usable, wheel_gripping, speed: float, moving: bool, envelope: float) -> tuple:
        """Yaw rate against the rear wheels, per metre travelled (a rolling-radius mismatch between
        the wheels is a constant fraction of the speed: the learnt offset then holds at any speed)."""
        g, v = self.gains, self.vehicle
        rl, rr = x[_OMEGA[_RL]], x[_OMEGA[_RR]]
        rear_ok = usable[_RL] and usable[_RR] and ref[_OMEGA[_RL]] and ref[_OMEGA[_RR]]
        self.rear_yaw_rate = v.effective_radius_m * (rr - rl) / v.track_rear_m
        per_metre = self.yaw_per_metre = 1.0 / max(speed, g.min_speed_m_s, _MIN_NORMALISING_SPEED_M_S)
        sigma = (g.yaw_sigma_rad_s + g.yaw_sigma_per_ay_speed * envelope * speed) * per_metre
        active = (ok[_R] and rear_ok and moving and wheel_gripping[_RL] and wheel_gripping[_RR]
                  and envelope < _YAW_CHECK_MAX_AY_M_S2
                  and min(abs(rl), abs(rr)) > self._edge_every_sample_rad_s)  # not quantised
        return _R, (x[_R] - self.rear_yaw_rate) * per_metre, sigma, active, envelope < _YAW_LEARN_MAX_AY_M_S2, 0.0

    def _acceleration_rows(self, x, ok, ref, usable_wheels, gripping, wheel_cog, yaw_rate: float, vx: float,
                           vy: float, roll: float, pitch: float, moving: bool, yaw_sound: bool, dt: float) -> tuple:
        """a_x against the gripping wheels' acceleration, a_y against ψ̇ v_x in steady cornering,
        a_z against gravity in the body frame."""
        g = self.gains
        # The wheels are the reference even when the slip rules doubt them all (never v̂_x: a
        # substitute a_x from v̂_x's own trend closes an unstable loop). Their middle, not their
        # mean: a wheel that has just gone wrong (read 0, say) and is not yet found must not move
        # the reference — it would make a sound a_x implausible and then stand in for it.
        sound = gripping or usable_wheels
        accels = self.wheel_accels
        for i in range(4):
            if wheel_cog[i] == wheel_cog[i]:  # a NaN would stay in the filter for good
                accels[i].step(wheel_cog[i], dt)
        if self.ax_from_usable_wheels:
            # For a car without an accelerometer's a_x (the reference then only stands in for it):
            # the middle of every usable wheel, a set that does not change as the slip rules doubt
            # a wheel in a slalom (each change of the gripping set steps their middle by the
            # wheels' radius differences)
            sound = usable_wheels
        wheel_accel = self._wheel_acceleration = middle_mean([accels[i].value for i in sound])
        ax_filtered = self.ax_filter.step(x[_AX], dt)
        # σ grows with the reference's acceleration, not the measurement's (a faulty value must
        # not widen its own band). Judged while two wheels grip (not only all four: a faulty a_x
        # drags v̂_x away and the slip rules then doubt wheels; a gross a_x is the guard's
        # physical-limit check). The gravity term in the residual turns with the body's total
        # pitch: −g θ̇, θ̇ = q cos φ − r sin φ (the yaw rate leaks into the pitch gyro of a rolled body).
        euler_pitch_rate = x[_Q] * math.cos(roll) - x[_R] * math.sin(roll)
        ax_row = (_AX, ax_filtered - (wheel_accel - yaw_rate * vy),
                  g.ax_sigma_m_s2 + _AX_SIGMA_PER_ACCEL * abs(wheel_accel),
                  ok[_AX] and moving and len(gripping) >= _MIN_REFERENCE_WHEELS, True,
                  -GRAVITY_M_S2 * euler_pitch_rate if ref[_Q] and ref[_R] else 0.0)
        # a_y while the yaw rate is steady (v̇_y ≈ 0); its gravity term turns with g sin(φ), φ̇.
        steady = abs(self.yaw_accel.step(yaw_rate, dt)) < _AY_STEADY_YAW_ACCEL_RAD_S2
        ay_row = (_AY, x[_AY] - yaw_rate * vx, g.ay_sigma_m_s2 + _AY_SIGMA_PER_LATERAL * abs(yaw_rate * vx),
                  ok[_AY] and yaw_sound and moving and steady, True,
                  GRAVITY_M_S2 * (x[_P] + x[_R] * math.tan(pitch)) if ref[_P] else 0.0)
        az_row = (_AZ, x[_AZ] - GRAVITY_M_S2 * math.cos(roll) * math.cos(pitch), g.az_sigma_m_s2, ok[_AZ], True, 0.0)
        return ax_row, ay_row, az_row

    def _body_rate_rows(self, x, ok, ref, roll: float, model_rates: tuple[float, float], envelope: float,
                        yaw_sound: bool) -> tuple:
        """Roll and pitch rates against the 1-DOF models (Eq. 3-3, 3-4), each while the
        acceleration driving its model is sound."""
        g = self.gains
        alarms = self.tests.alarm
        roll_model, pitch_model = model_rates
        sigma = (g.body_rate_sigma_rad_s + g.body_rate_sigma_per_model * abs(roll_model)
                 + g.body_rate_sigma_per_ay_s * envelope)
        roll_row = (_P, x[_P] - roll_model, sigma, ok[_P] and ref[_AY] and not alarms[_AY], True, 0.0)
        pitch_rate = x[_Q] * math.cos(roll) - x[_R] * math.sin(roll)
        sigma = (g.body_rate_sigma_rad_s + g.body_rate_sigma_per_model * abs(pitch_model)
                 + g.body_rate_sigma_per_ay_s * envelope)
        pitch_row = (_Q, pitch_rate - pitch_model, sigma, ok[_Q] and ref[_AX] and not alarms[_AX] and yaw_sound,
                     True, 0.0)
        return roll_row, pitch_row

    def _wheel_rows(self, x, ok, usable_wheels, gripping, wheel_cog, wheel_gripping, speed: float,
                    moving: bool) -> tuple:
        """Each wheel against the median of the other gripping wheels, as a fraction of the speed (a
        radius mismatch is). A wheel is judged while it grips, or when it reads far slower than
        the others with too little torque on it to lock (a wheel reading 0 without a brake on it
        is a sensor's fault; a free wheel spinning fast on ice is not), or while it is flagged
        (so that it can clear).

        The reference wheels: the gripping ones; while fewer than two grip (the slip rules doubt
        every wheel for a while after one goes wrong, and in hard maneuvers), every usable wheel,
        and then only a wheel far slower than their median with no brake on it is judged — a
        wheel reading 0 at speed is found whatever the slip rules say."""
        g, v = self.gains, self.vehicle
        alarms = self.tests.alarm
        per_metre = self.yaw_per_metre
        wheel_load = v.mass_kg * GRAVITY_M_S2 / 4.0
        fallback = len(gripping) < _MIN_REFERENCE_WHEELS
        references = usable_wheels if fallback else gripping
        reference_speeds = sorted([wheel_cog[j] for j in references])
        rows = []
        for i in range(4):
            channel, torque_channel = _OMEGA[i], _TORQUE[i]
            if i in references:
                others = reference_speeds.copy()
                others.remove(wheel_cog[i])
            else:
                others = reference_speeds
            if len(others) < 2:
                rows.append((channel, 0.0, 1.0, False, True, 0.0))
                continue
            n = len(others)  # sorted
            median = others[n // 2] if n % 2 else 0.5 * (others[n // 2 - 1] + others[n // 2])
            free = x[torque_channel] > -_FREE_WHEEL_BRAKE_N_M  # no brake torque that could lock it
            # without gripping references, the others must agree within _WHEELS_AGREE of their
            # median (on ice the spinning wheels do not, and a slower one is not a fault)
            slower = free and wheel_cog[i] < _FAR_SLOWER_FRACTION * median and (
                not fallback or others[-1] - others[0] < _WHEELS_AGREE * abs(median))
            if not ((wheel_gripping[i] and not fallback) or slower or alarms[channel]):
                rows.append((channel, 0.0, 1.0, False, True, 0.0))
                continue
            torque = abs(x[torque_channel])
            sigma = (g.wheel_sigma_m_s + g.wheel_sigma_per_speed * speed
                     + g.wheel_sigma_per_torque_m_s_per_n_m * torque * max(speed, _MIN_NORMALISING_SPEED_M_S)
                     * _TORQUE_SIGMA_REFERENCE_LOAD_N / wheel_load)
            rows.append((channel, (wheel_cog[i] - median) * per_metre, sigma * per_metre,
                         ok[channel] and ok[torque_channel] and moving, True, 0.0))
        return tuple(rows)

    def _steering_row(self, x, ok, yaw_rate: float, speed: float, moving: bool, yaw_sound: bool) -> tuple:
        """Steering against the yaw rate (neutral steer plus an understeer band)."""
        g, v = self.gains, self.vehicle
        delta = x[_STEER] / v.steering_ratio
        steer_yaw = speed * delta / v.wheelbase_m if moving else 0.0
        yaw_decayed = self.yaw_envelope * self._envelope_keep
        self.yaw_envelope = max(abs(yaw_rate), abs(steer_yaw), yaw_decayed)
        sigma = g.steering_sigma_rad_s + g.steering_sigma_per_yaw * self.yaw_envelope
        return (_STEER, yaw_rate - steer_yaw, sigma,
                ok[_STEER] and yaw_sound and moving and abs(x[_AY]) < _YAW_CHECK_MAX_AY_M_S2, True, 0.0)
