"""Input checks and fault flags: values a sensor cannot deliver.

Every input has a bit in ``input_fault`` (the FMU's Integer output), in the interface's order (the
``fault_bit`` of its row in ``interface.INPUTS``); ``InputFault`` names them:

    bit  0..5   ax, ay, az, roll_rate, pitch_rate, yaw_rate   invalid this sample
    bit  6..9   omega_fl … omega_rr
    bit 10..13  torque_fl … torque_rr
    bit 14      steering_wheel_angle
    bit 16..30  the same inputs, frozen

*Invalid* is decided on the sample itself, so it is flagged on the step it arrives and never used:

- not finite, or outside the sensor's measuring range (``*_limit_*``: the defaults are the ranges
  of common automotive sensors — an ESC inertial cluster's ±5 g and ±300 °/s, a wheel-speed
  sensor's 350 rad/s, 10 kN·m at the wheel, ±800° at the steering wheel);
- for a_x and a_y, beyond what tires on a road can produce (``plausible_accel_m_s2``, 2 g: a car
  at 1.2 g with a margin for a jolt; a value inside the sensor's range but beyond this is not the
  car's motion);
- a *spike*: a change from the last valid sample faster than the channel's physical rate limit
  (``*_rate_limit_*``: jerk 3000 m/s³, angular acceleration 200 rad/s², a locking wheel's
  6000 rad/s², 500 rad/s at the steering wheel, where scripted maneuvers jump by 2 rad), unless
  the samples that follow confirm the new level (three mutually consistent
  samples: a real step, e.g. a bias step, which the plausibility checks of ``sensor_health``
  judge instead).

*Frozen* needs a few samples and a channel known to be noisy — one whose samples have differed
from their predecessor in nearly every sample (fewer than 2 % repeats in a block of
``noisy_window_s``):
real sensors are, ideal simulated ones need not be, and an exactly constant ideal signal is not a
fault. Such a channel is frozen when it reads bit-identical for ``frozen_s`` — an IMU channel while
the car rolls at all (a wheel above 2 rad/s), a moving wheel or a non-zero torque while it moves
(a wheel above 10 rad/s); a wheel too slow for an edge in every sample once it has also turned two
teeth (at its own reading) without a new one — or when it is *stale* — more than ``stale_fraction`` of the last
``stale_window_s`` samples repeat their predecessor (a bus dropping updates, an intermittent
connector). A channel found frozen stays frozen while it keeps its value, whatever the speed: an
accelerometer frozen as the car brakes to a stop is not taken back when it stands. The steering
angle is quantised and legitimately constant for seconds; a frozen steering sensor is found by
``sensor_health``'s steering/yaw cross-check instead.

An invalid value is replaced by the last valid one (hold); a wheel whose speed or torque is invalid
or frozen is marked unusable, so the velocity filter and the force observer leave it out. Each bit
clears on the first valid sample.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

from vehicle_common.checks import check_ranges

from .interface import FROZEN_SHIFT, INPUT_AZ, INPUT_NAMES, INPUT_OMEGA, INPUT_STEERING, INPUT_TORQUE, INPUTS
from .vehicle_data_sheet import GRAVITY_M_S2, WHEELS

__all__ = ["INPUT_NAMES", "InputGuardParameters", "InputGuard", "FROZEN_SHIFT", "InputFault", "ACCELEROMETER",
           "GYROSCOPE", "edge_every_sample_rad_s"]


class InputFault(enum.IntFlag):
    """The bits of ``input_fault``: an input invalid (NaN/Inf/out of range/spike), bit ``fault_bit`` of
    its interface row, or frozen, that bit shifted by ``FROZEN_SHIFT`` (a test checks both against the
    interface table)."""

    AX = 1 << 0
    AY = 1 << 1
    AZ = 1 << 2
    ROLL_RATE = 1 << 3
    PITCH_RATE = 1 << 4
    YAW_RATE = 1 << 5
    OMEGA_FL = 1 << 6
    OMEGA_FR = 1 << 7
    OMEGA_RL = 1 << 8
    OMEGA_RR = 1 << 9
    TORQUE_FL = 1 << 10
    TORQUE_FR = 1 << 11
    TORQUE_RL = 1 << 12
    TORQUE_RR = 1 << 13
    STEERING_WHEEL_ANGLE = 1 << 14
    AX_FROZEN = 1 << (0 + FROZEN_SHIFT)
    AY_FROZEN = 1 << (1 + FROZEN_SHIFT)
    AZ_FROZEN = 1 << (2 + FROZEN_SHIFT)
    ROLL_RATE_FROZEN = 1 << (3 + FROZEN_SHIFT)
    PITCH_RATE_FROZEN = 1 << (4 + FROZEN_SHIFT)
    YAW_RATE_FROZEN = 1 << (5 + FROZEN_SHIFT)
    OMEGA_FL_FROZEN = 1 << (6 + FROZEN_SHIFT)
    OMEGA_FR_FROZEN = 1 << (7 + FROZEN_SHIFT)
    OMEGA_RL_FROZEN = 1 << (8 + FROZEN_SHIFT)
    OMEGA_RR_FROZEN = 1 << (9 + FROZEN_SHIFT)
    TORQUE_FL_FROZEN = 1 << (10 + FROZEN_SHIFT)
    TORQUE_FR_FROZEN = 1 << (11 + FROZEN_SHIFT)
    TORQUE_RL_FROZEN = 1 << (12 + FROZEN_SHIFT)
    TORQUE_RR_FROZEN = 1 << (13 + FROZEN_SHIFT)
    STEERING_WHEEL_ANGLE_FROZEN = 1 << (14 + FROZEN_SHIFT)


# Channel groups (invalid bits) the composition substitutes as a whole.
ACCELEROMETER = InputFault.AX | InputFault.AY | InputFault.AZ
GYROSCOPE = InputFault.ROLL_RATE | InputFault.PITCH_RATE | InputFault.YAW_RATE
_SPIKE_CONFIRM_SAMPLES = 3  # a new level held this long is a step, not a spike
# Inputs in the interface's order: the IMU, the wheel speeds, the wheel torques, the steering.
_FIRST_WHEEL_SPEED, _FIRST_TORQUE, _STEERING = INPUT_OMEGA[0], INPUT_TORQUE[0], INPUT_STEERING
_MOVING_WHEEL_RAD_S = 10.0  # the car moves: frozen wheel and torque channels can be told
_ROLLING_WHEEL_RAD_S = 2.0  # the car rolls at all (0.8 m/s): a frozen IMU channel can be told


def edge_every_sample_rad_s(wheel_teeth: int, dt: float) -> float:
    """The wheel speed above which a toothed wheel of ``wheel_teeth`` has a new edge in every sample
    of ``dt`` seconds, 2π / (teeth ΔT) [rad/s]; slower, its reading repeats between edges."""
    return 2.0 * math.pi / (wheel_teeth * dt)


@dataclass(frozen=True)
class InputGuardParameters:
    accel_limit_m_s2: float = 50.0
    plausible_accel_m_s2: float = 20.0  # |a_x|, |a_y| a car on a road can reach (tires ≤ ~1.2 g)
    rate_limit_rad_s: float = 5.0
    wheel_speed_limit_rad_s: float = 600.0
    torque_limit_n_m: float = 10000.0
    steering_limit_rad: float = 14.0
    accel_rate_limit_m_s3: float = 3000.0
    gyro_rate_limit_rad_s2: float = 200.0
    wheel_rate_limit_rad_s2: float = 6000.0
    # 2500 N·m within a 5 ms sample: hydraulic brakes build ~3 kN·m in 0.1 s and dump it about as
    # fast under ABS (a locking wheel's torque steps by about 1.1 kN·m in a sample), so a larger
    # step is a spike, not a brake.
    torque_rate_limit_n_m_per_s: float = 5.0e5
    steering_rate_limit_rad_s: float = 500.0  # scripted maneuvers step the steering wheel by 2 rad
    frozen_s: float = 0.1
    stale_window_s: float = 0.2
    stale_fraction: float = 0.3
    noisy_window_s: float = 0.25
    wheel_teeth: int = 48  # a toothed wheel has a new edge in every sample above 2π / (teeth ΔT)

    RANGES = (("accel_limit_m_s2", 1.0, 1e4), ("plausible_accel_m_s2", 1.0, 1e4), ("rate_limit_rad_s", 0.1, 1e3),
              ("wheel_speed_limit_rad_s", 1.0, 1e5),
              ("torque_limit_n_m", 1.0, 1e6), ("steering_limit_rad", 0.1, 100.0),
              ("accel_rate_limit_m_s3", 1.0, 1e8), ("gyro_rate_limit_rad_s2", 0.1, 1e7),
              ("wheel_rate_limit_rad_s2", 1.0, 1e8), ("torque_rate_limit_n_m_per_s", 1.0, 1e10),
              ("steering_rate_limit_rad_s", 0.1, 1e6), ("frozen_s", 0.01, 1e3),
              ("stale_window_s", 0.01, 10.0), ("stale_fraction", 0.0, 1.0), ("noisy_window_s", 0.05, 100.0),
              ("wheel_teeth", 1, 10000))

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "input-guard parameter")

    def limits(self) -> tuple[float, ...]:
        """|value| bound of each input, in the interface's order: the ``limit`` field of its interface row
        (the measuring range), for a_x and a_y no more than the physical limit."""
        ranges = [getattr(self, s.limit or '') for s in INPUTS]
        ranges[0] = min(ranges[0], self.plausible_accel_m_s2)
        ranges[1] = min(ranges[1], self.plausible_accel_m_s2)
        return tuple(ranges)

    def rate_limits(self) -> tuple[float, ...]:
        """|d value / dt| bound of each input, in the interface's order."""
        return ((self.accel_rate_limit_m_s3,) * 3 + (self.gyro_rate_limit_rad_s2,) * 3
                + (self.wheel_rate_limit_rad_s2,) * 4 + (self.torque_rate_limit_n_m_per_s,) * 4
                + (self.steering_rate_limit_rad_s,))


class InputGuard:
    """``reset()``, then ``step(values, dt)`` → the cleaned inputs; ``fault`` holds the bits."""

    def __init__(self, params: InputGuardParameters | None = None, unavailable: int = 0) -> None:
        self.params = params or InputGuardParameters()
        self.limit = self.params.limits()
        self.rate_limit = self.params.rate_limits()
        # Inputs the car does not have (``sensor_set``, one bit per input) are never read: they keep
        # their neutral value (0, a_z = g) and raise no fault.
        self.unavailable = unavailable
        self.checked = tuple(i for i in range(len(INPUT_NAMES)) if not unavailable >> i & 1)
        self.reset()

    def reset(self) -> None:
        n = len(INPUT_NAMES)
        self.held = [0.0] * n
        self.held[INPUT_AZ] = GRAVITY_M_S2  # a parked car's az until the first valid sample
        self.has_valid = [False] * n
        self.previous = [math.nan] * n  # the last finite, in-range sample (valid or a spike candidate)
        self.candidates = [0] * n  # consecutive consistent samples away from the held value
        self.age = [0.0] * n  # time since the held value was sampled [s]
        self.unchanged_s = [0.0] * n
        self.stale = [0.0] * n  # exponentially weighted fraction of repeated samples
        self.block_samples = [0] * n  # samples and repeats in the current noisy_window_s block
        self.block_repeats = [0] * n
        self.noisy = [False] * n  # latched: the channel has shown sensor noise
        self.live_s = [0.0] * n  # how long the channel has been in its judgeable regime
        self.fault = 0
        self.wheel_usable = [True] * 4
        self._dt = math.nan  # the step size the per-step constants are for
        self._frozen = 0  # the channels frozen in the last step (bit per input)

    def step(self, values: Sequence[float], dt: float) -> list[float]:
        """The cleaned inputs (invalid ones held); updates ``fault`` and ``wheel_usable``."""
        p = self.params
        fault = 0
        held, previous, unchanged, limit, stale = self.held, self.previous, self.unchanged_s, self.limit, self.stale
        if dt != self._dt:  # the per-step constants, recomputed only when the step size changes
            self._dt = dt
            self._stale_weight = min(1.0, dt / p.stale_window_s)
            self._block = max(1, int(round(p.noisy_window_s / dt)))
            self._live_wheel_rad_s = 1.5 * edge_every_sample_rad_s(p.wheel_teeth, dt)
        stale_weight, block = self._stale_weight, self._block
        noisy = self.noisy
        age = self.age
        candidates, rate_limit, has_valid = self.candidates, self.rate_limit, self.has_valid
        block_samples, block_repeats = self.block_samples, self.block_repeats
        for i in self.checked:
            value = values[i]
            bound = limit[i]
            if not -bound <= value <= bound:  # NaN, ±Inf (every limit is finite) or out of range
                fault |= 1 << i
                unchanged[i] = 0.0
                candidates[i] = 0
                age[i] += dt
                continue
            last = previous[i]
            repeated = value == last
            stale[i] += stale_weight * ((1.0 if repeated else 0.0) - stale[i])
            if not noisy[i]:
                block_samples[i] += 1
                block_repeats[i] += repeated
                if block_samples[i] >= block:
                    noisy[i] = block_repeats[i] <= 0.02 * block
                    block_samples[i] = block_repeats[i] = 0
            unchanged[i] = unchanged[i] + dt if repeated else 0.0
            # age: the time since the held value was sampled, this sample included
            if has_valid[i] and abs(value - held[i]) > rate_limit[i] * (age[i] + dt):
                # Too fast a change from the last valid sample: a spike, unless the following
                # samples agree with it (then it was a real step and the new level is taken).
                consistent = abs(value - last) <= rate_limit[i] * dt
                candidates[i] = candidates[i] + 1 if consistent or candidates[i] == 0 else 1
                previous[i] = value
                if candidates[i] <= _SPIKE_CONFIRM_SAMPLES:
                    fault |= 1 << i  # a spike candidate is a sample: it earns the held value no allowance
                    continue
            candidates[i] = 0
            previous[i] = value
            held[i] = value
            age[i] = 0.0
            has_valid[i] = True
        w0, w1, w2, w3 = held[_FIRST_WHEEL_SPEED:_FIRST_TORQUE]
        fastest = max(w0, w1, w2, w3, -min(w0, w1, w2, w3))
        moving = fastest > _MOVING_WHEEL_RAD_S
        rolling = fastest > _ROLLING_WHEEL_RAD_S
        if rolling:
            frozen_s, stale_fraction, stale_window = p.frozen_s, p.stale_fraction, p.stale_window_s
            live_wheel, live_s = self._live_wheel_rad_s, self.live_s
            two_teeth = 4.0 * math.pi / p.wheel_teeth  # [rad]
            # the IMU channels are judged at any rolling speed, the wheels and torques while moving
            for i in range(_STEERING if moving else _FIRST_WHEEL_SPEED):
                if not noisy[i]:
                    continue
                v = previous[i]
                if i < _FIRST_WHEEL_SPEED:
                    live = True
                elif i < _FIRST_TORQUE:  # a wheel speed: an edge in every sample
                    speed = v if v >= 0.0 else -v
                    live = speed > live_wheel
                    # Slower, a toothed wheel repeats its reading only until its next edge: one
                    # unchanged while the wheel turned two teeth is frozen (just under an edge in
                    # every sample, a frozen wheel would otherwise pass for a whole fault).
                    if (not live and speed > _ROLLING_WHEEL_RAD_S and unchanged[i] >= frozen_s
                            and unchanged[i] * speed >= two_teeth):
                        fault |= 1 << (FROZEN_SHIFT + i)
                else:  # a torque: none legitimately reads a constant 0
                    live = v != 0.0
                # Repeats from before (a slow toothed wheel between edges) do not count as stale.
                live_for = live_s[i] = live_s[i] + dt if live else 0.0
                if live and (unchanged[i] >= frozen_s or (live_for >= stale_window and stale[i] > stale_fraction)):
                    fault |= 1 << (FROZEN_SHIFT + i)
        # A channel found frozen stays frozen while it keeps its value, moving or not: an
        # accelerometer frozen as the car brakes to a stop is not taken back when it stands.
        latched = self._frozen & ~fault
        if latched:
            for i in range(_STEERING):
                if latched >> i & 1 and unchanged[i] > 0.0:
                    fault |= 1 << (FROZEN_SHIFT + i)
        self._frozen = fault >> FROZEN_SHIFT
        self.fault = fault
        for w in range(4):
            self.wheel_usable[w] = not fault & _WHEEL_BITS[w]
        return held

    def frozen_for_s(self, i: int) -> float:
        """How long input ``i`` has read one value if it is flagged frozen now, else 0 [s]."""
        if not self.fault & (1 << (FROZEN_SHIFT + i)):
            return 0.0
        return self.unchanged_s[i]

    def frozen_onset_s(self, i: int, dt: float) -> float:
        """How long ago the frozen fault flagged on input ``i`` began [s]: when it last changed, or,
        for a channel found stale before it read one value for ``frozen_s``, the stale window."""
        frozen_for = self.unchanged_s[i]
        stale = frozen_for < self.params.frozen_s
        return (self.params.stale_window_s if stale else frozen_for) + dt

    def invalid(self, channels: int) -> bool:
        """Any of ``channels`` (InputFault bits) invalid in the last step."""
        return bool(self.fault & channels)


# A wheel is unusable when its speed or its torque is invalid or frozen.
_WHEEL_BITS = tuple(
    int(InputFault[f"OMEGA_{w}"] | InputFault[f"TORQUE_{w}"] | InputFault[f"OMEGA_{w}_FROZEN"]
        | InputFault[f"TORQUE_{w}_FROZEN"]) for w in (name.upper() for name in WHEELS))
