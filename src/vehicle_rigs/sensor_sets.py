"""Named sensor sets of real cars, as estimator parameter overrides (``<input>_available``).

- ``full``: every input (the catalogue's IMU, wheel speeds and torques, steering);
- ``no_torque``: no wheel torques (most CAN logs);
- ``can_only``: wheel speeds, steering, yaw rate and a_y (an older stability-control cluster on CAN:
  no a_x, a_z, roll or pitch rate, no torques);
- ``can_quantised``: the same, the plant's yaw rate quantised in steps of 1 deg/s and its a_y in
  steps of 0.1 m/s² as CAN signals often are (``CAN_QUANTISATION``);
- ``no_body_rates``: no roll or pitch rate.

The plant still produces every channel; the estimator is told which it lacks and must ignore the
rest whatever values arrive.
"""

from __future__ import annotations

import math
from dataclasses import fields

from vehicle_estimator.interface import INPUT_AX, INPUT_AZ, INPUT_NAMES, INPUT_PITCH_RATE, INPUT_ROLL_RATE, INPUT_TORQUE
from vehicle_estimator.sensor_set import SensorSet

__all__ = ["SENSOR_SETS", "sensor_set_overrides"]

_TORQUES = tuple(INPUT_NAMES[i] for i in INPUT_TORQUE)
_BODY_RATES = (INPUT_NAMES[INPUT_ROLL_RATE], INPUT_NAMES[INPUT_PITCH_RATE])
_CAN_ONLY = (INPUT_NAMES[INPUT_AX], INPUT_NAMES[INPUT_AZ], *_BODY_RATES, *_TORQUES)
_LACKS: dict[str, tuple[str, ...]] = {
    "full": (),
    "no_torque": _TORQUES,
    "can_only": _CAN_ONLY,
    "can_quantised": _CAN_ONLY,
    "no_body_rates": _BODY_RATES,
}


def sensor_set_overrides(lacks: tuple[str, ...]) -> dict[str, bool]:
    """The ``<input>_available`` parameters (flat names: the fields') of a car that lacks the
    inputs ``lacks`` (``SensorSet.without`` checks the names)."""
    sensors = SensorSet.without(*lacks)
    return {f.name: False for f in fields(sensors) if not getattr(sensors, f.name)}


SENSOR_SETS: dict[str, dict[str, bool]] = {name: sensor_set_overrides(lacks) for name, lacks in _LACKS.items()}
# The plant's sensors of a CAN-only car: its yaw rate and a_y quantised as CAN signals often are
CAN_QUANTISED = ("can_quantised",)
CAN_QUANTISATION = {"gyro_resolution_rad_s": math.radians(1.0), "accel_resolution_m_s2": 0.1}
