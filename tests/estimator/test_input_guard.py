"""The input guard (``input_guard``): invalid and frozen inputs flagged by the interface's bits, within
the guard's limits."""

from __future__ import annotations

import math

from vehicle_estimator.input_guard import ACCELEROMETER, GYROSCOPE, InputFault, InputGuard, InputGuardParameters
from vehicle_estimator.interface import FROZEN_SHIFT, INPUT_NAMES, INPUTS


def test_input_fault_bits_follow_the_table():
    for s in INPUTS:
        assert InputFault[s.name.upper()] == 1 << s.fault_bit
        assert InputFault[f"{s.name.upper()}_FROZEN"] == 1 << (s.fault_bit + FROZEN_SHIFT)
    assert len(InputFault) == 2 * len(INPUTS)  # one invalid and one frozen bit per input, no other
    assert ACCELEROMETER == 0b111 and GYROSCOPE == 0b111000
    guard = InputGuard()
    x = [0.0, 0.0, 9.81, 0.0, 0.0, 0.0, 10.0, 10.0, 10.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    x[INPUT_NAMES.index("yaw_rate")] = math.nan
    x[INPUT_NAMES.index("torque_rl")] = 1e9
    guard.step(x, 0.005)
    assert InputFault(guard.fault) == InputFault.YAW_RATE | InputFault.TORQUE_RL
    assert guard.invalid(GYROSCOPE) and not guard.invalid(ACCELEROMETER)
    assert guard.wheel_usable == [True, True, False, True]


def test_input_limits_come_from_the_guard_parameters():
    params = InputGuardParameters(accel_limit_m_s2=30.0, plausible_accel_m_s2=25.0, steering_limit_rad=3.0)
    limits = params.limits()
    assert limits[INPUT_NAMES.index("az")] == 30.0 and limits[-1] == 3.0
    assert limits[INPUT_NAMES.index("ay")] == 25.0  # no more than a car on a road can reach
    assert all(hasattr(params, s.limit) for s in INPUTS)
