"""Input checks and fault flags (SPEC section 9): NaN/Inf or out-of-range inputs, frozen sensors.

Every input has a bit in ``input_fault`` (the FMU's Integer output), in SPEC 5's order (the
``fault_bit`` of its row in ``interface.INPUTS``); ``InputFault`` names them:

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

import enum
import math
from dataclasses import dataclass

from .checks import check_ranges
from .interface import FROZEN_SHIFT, INPUT_NAMES, INPUTS
from .parameters import GRAVITY_M_S2, WHEELS

__all__ = ["INPUT_NAMES", "InputGuardParameters", "InputGuard", "FROZEN_SHIFT", "InputFault", "ACCELEROMETER",
           "GYROSCOPE"]

# InputFault.AX … InputFault.STEERING_WHEEL_ANGLE (invalid) and InputFault.AX_FROZEN … (frozen).
InputFault = enum.IntFlag("InputFault", {
    **{s.name.upper(): 1 << s.fault_bit for s in INPUTS},
    **{f"{s.name.upper()}_FROZEN": 1 << (s.fault_bit + FROZEN_SHIFT) for s in INPUTS},
}, module=__name__)
InputFault.__doc__ = "The bits of ``input_fault``: an input invalid (NaN/Inf/out of range) or frozen."
# Channel groups (invalid bits) the composition substitutes as a whole.
ACCELEROMETER = InputFault.AX | InputFault.AY | InputFault.AZ
GYROSCOPE = InputFault.ROLL_RATE | InputFault.PITCH_RATE | InputFault.YAW_RATE
_IMU_CHANNELS = 6  # inputs 0–5: the IMU, whose noise proves it is alive


@dataclass(frozen=True)
class InputGuardParameters:
    accel_limit_m_s2: float = 100.0
    rate_limit_rad_s: float = 10.0
    wheel_speed_limit_rad_s: float = 600.0
    torque_limit_n_m: float = 20000.0
    steering_limit_rad: float = 20.0
    frozen_s: float = 0.5

    RANGES = (("accel_limit_m_s2", 1.0, 1e4), ("rate_limit_rad_s", 0.1, 1e3), ("wheel_speed_limit_rad_s", 1.0, 1e5),
              ("torque_limit_n_m", 1.0, 1e6), ("steering_limit_rad", 0.1, 100.0), ("frozen_s", 0.01, 1e3))

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "input-guard parameter")

    def limits(self) -> tuple[float, ...]:
        """|value| bound of each input, in SPEC 5 order (the ``limit`` field of its interface row)."""
        return tuple(getattr(self, s.limit) for s in INPUTS)


class InputGuard:
    def __init__(self, params: InputGuardParameters | None = None) -> None:
        self.params = params or InputGuardParameters()
        self.limit = self.params.limits()
        self.reset()

    def reset(self) -> None:
        n = len(INPUT_NAMES)
        self.held = [0.0] * n
        self.held[INPUT_NAMES.index("az")] = GRAVITY_M_S2  # a parked car's az until the first valid sample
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
                if i < _IMU_CHANNELS:
                    imu_alive = True
            previous[i] = value
            held[i] = value
        if imu_alive or self.fault & _IMU_BITS:
            frozen_s = self.params.frozen_s
            for i in range(len(values)):
                # A wheel at rest, no torque or a centred wheel legitimately read a constant 0.
                if unchanged[i] >= frozen_s and (i < _IMU_CHANNELS or previous[i] != 0.0):
                    fault |= 1 << (FROZEN_SHIFT + i)
        self.fault = fault
        for w in range(4):
            self.wheel_usable[w] = not fault & _WHEEL_BITS[w]
        return held

    def invalid(self, channels: int) -> bool:
        """Any of ``channels`` (InputFault bits) invalid in the last step."""
        return bool(self.fault & channels)


_IMU_BITS = int(ACCELEROMETER | GYROSCOPE)
# A wheel is unusable when its speed or its torque is invalid or frozen.
_WHEEL_BITS = tuple(
    int(InputFault[f"OMEGA_{w}"] | InputFault[f"TORQUE_{w}"] | InputFault[f"OMEGA_{w}_FROZEN"]
        | InputFault[f"TORQUE_{w}_FROZEN"]) for w in (name.upper() for name in WHEELS))
