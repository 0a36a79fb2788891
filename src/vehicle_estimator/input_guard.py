"""Input checks and fault flags (SPEC section 9): NaN/Inf or out-of-range inputs, frozen sensors.

Every input has a bit in ``input_fault`` (the FMU's Integer output), in SPEC 5's order:

    bit  0..5   ax, ay, az, roll_rate, pitch_rate, yaw_rate   not finite or outside their range
    bit  6..9   omega_fl … omega_rr
    bit 10..13  torque_fl … torque_rr
    bit 14      steering_wheel_angle
    bit 16..30  the same inputs, frozen: bit-identical for ``frozen_s`` while the IMU is alive
                (wheel speed, torque and steering only when not 0: a wheel at rest reads 0)

An invalid value is replaced by the last valid one (hold); a wheel whose speed or torque is invalid
or frozen is marked unusable, so the velocity filter and the force observer leave it out. Each bit
clears on the first valid sample (recovery is immediate; the blocks then re-converge).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .checks import check_ranges

__all__ = ["INPUT_NAMES", "InputGuardParameters", "InputGuard", "FROZEN_SHIFT"]

INPUT_NAMES = (
    "ax", "ay", "az", "roll_rate", "pitch_rate", "yaw_rate",
    "omega_fl", "omega_fr", "omega_rl", "omega_rr",
    "torque_fl", "torque_fr", "torque_rl", "torque_rr",
    "steering_wheel_angle",
)
FROZEN_SHIFT = 16


@dataclass(frozen=True)
class InputGuardParameters:
    accel_limit_m_s2: float = 100.0
    rate_limit_rad_s: float = 10.0
    wheel_speed_limit_rad_s: float = 600.0
    torque_limit_n_m: float = 20000.0
    steering_limit_rad: float = 20.0
    frozen_s: float = 0.5

    def __post_init__(self) -> None:
        check_ranges(self, (("accel_limit_m_s2", 1.0, 1e4), ("rate_limit_rad_s", 0.1, 1e3),
                            ("wheel_speed_limit_rad_s", 1.0, 1e5), ("torque_limit_n_m", 1.0, 1e6),
                            ("steering_limit_rad", 0.1, 100.0), ("frozen_s", 0.01, 1e3)), "input-guard parameter")

    def limits(self) -> tuple[float, ...]:
        return ((self.accel_limit_m_s2,) * 3 + (self.rate_limit_rad_s,) * 3 + (self.wheel_speed_limit_rad_s,) * 4
                + (self.torque_limit_n_m,) * 4 + (self.steering_limit_rad,))


class InputGuard:
    def __init__(self, params: InputGuardParameters | None = None) -> None:
        self.params = params or InputGuardParameters()
        self.limit = self.params.limits()
        self.reset()

    def reset(self) -> None:
        n = len(INPUT_NAMES)
        self.held = [0.0] * n
        self.held[2] = 9.80665  # a parked car's az until the first valid sample
        self.previous = [math.nan] * n
        self.unchanged_s = [0.0] * n
        self.fault = 0
        self.wheel_usable = [True] * 4

    def step(self, values: list[float], dt: float) -> list[float]:
        """The cleaned inputs (invalid ones held); updates ``fault`` and ``wheel_usable``."""
        fault = 0
        held, previous, unchanged, limit = self.held, self.previous, self.unchanged_s, self.limit
        imu_alive = False
        for i, value in enumerate(values):
            if value != value or value in (math.inf, -math.inf) or abs(value) > limit[i]:
                fault |= 1 << i
                unchanged[i] = 0.0
                continue
            if value == previous[i]:
                unchanged[i] += dt
            else:
                unchanged[i] = 0.0
                if i < 6:
                    imu_alive = True
            previous[i] = value
            held[i] = value
        if imu_alive or self.fault & 0x3F:
            frozen_s = self.params.frozen_s
            for i in range(len(values)):
                # A wheel at rest, no torque or a centred wheel legitimately read a constant 0.
                if unchanged[i] >= frozen_s and (i < 6 or previous[i] != 0.0):
                    fault |= 1 << (FROZEN_SHIFT + i)
        self.fault = fault
        for w in range(4):
            bad = (1 << (6 + w)) | (1 << (10 + w))
            self.wheel_usable[w] = not (fault & (bad | (bad << FROZEN_SHIFT)))
        return held
