"""Stand-ins for faulty inputs, and the lateral state taken back to where a fault found late began
(graceful degradation; not in the thesis).

The input guard (``input_guard``) and the plausibility tests (``sensor_health``) say which inputs
are bad in a step. Rather than hold a bad IMU channel at its last value, which every block would
integrate, the composition replaces it by what the sound sensors and the last estimates say:

    yaw rate ψ̇    the last sound rate plus the single-track model's change since the fault began
                  (above the model's least speed); else the rear wheels' rate, R_e (ω_rr − ω_rl) / e_r,
                  less the offset learnt against the sound gyro; else the steering's neutral-steer
                  rate v̂_x δ / L
    steering δ    the neutral-steer angle L ψ̇ / v̂_x
    a_y           a quasi-steady turn, ψ̇ v̂_x + g sin(φ̂ + β̂)                (β̂ the road bank)
    a_z           the road's normal specific force g cos β̂ cos γ̂ turned into the rolled and
                  pitched body with the lateral and longitudinal ones a_y, a_x read
                  (``vertical_specific_force``)
    a_x           the tire forces' specific force turned into the pitched body
                  (``specific_force_from_tires`` cos θ̂ − g sin θ̂) with every wheel sound above
                  2 m/s; else the gripping wheels' acceleration + g sin(γ̂ − θ̂) − ψ̇ v̂_y
    p, q          the 1-DOF roll and pitch models' rates (Eq. 3-3, 3-4)

A frozen channel or a plausibility alarm is found after the fault began (the channel has read one
value for ``frozen_s``; a CUSUM needs ~0.1 s). For the yaw rate and a_y, whose loss removes a term
of v̇_y = a_y − ψ̇ v_x, the lateral state is then taken back: ``LateralFaultRecovery`` keeps the last
``LATERAL_HISTORY_S`` of (v̂_y, ψ̇, model v_y, model ψ̇) and restarts v̂_y and the model's onset
from the sample the fault began at. Through the fault v̂_y is predicted by the single-track model's
change and still corrected by the lateral-velocity block's rear-axle path (``kinematic_rate``).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

from .input_guard import InputFault, InputGuard
from .interface import FROZEN_SHIFT
from .longitudinal_force_observer import specific_force_from_tires
from .single_track_reference import SingleTrackReference
from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["LATERAL_HISTORY_S", "IMPLAUSIBLE_LOOKBACK_S", "FORCE_SUBSTITUTE_MIN_SPEED_M_S", "LateralFaultRecovery",
           "detection_lookback_s", "substitute_inputs", "vertical_specific_force"]

LATERAL_HISTORY_S = 0.3  # how far back a fault found late can be taken [s]
IMPLAUSIBLE_LOOKBACK_S = 0.1  # how long before its alarm a plausibility test's fault began, typically [s]
# A faulty a_x is replaced by the tire forces' specific force above this speed (below it a held
# brake torque is no ground force), by the wheels' acceleration below it [m/s].
FORCE_SUBSTITUTE_MIN_SPEED_M_S = 2.0
NEUTRAL_STEER_MIN_SPEED_M_S = 1.0  # below it a faulty steering angle is held, not taken from ψ̇ / v̂_x

# Input-guard bits (plain ints: checked every step).
AX, AY, AZ = int(InputFault.AX), int(InputFault.AY), int(InputFault.AZ)
ROLL_RATE, PITCH_RATE, YAW_RATE = int(InputFault.ROLL_RATE), int(InputFault.PITCH_RATE), int(InputFault.YAW_RATE)
STEERING = int(InputFault.STEERING_WHEEL_ANGLE)
LATERAL = YAW_RATE | AY  # the channels whose loss removes a term of v̇_y


def detection_lookback_s(guard: InputGuard, bad: int, dt: float) -> float:
    """How long ago the newest lateral-channel fault (yaw rate or a_y) began [s]: 0 for an invalid
    sample (found on the step it arrived), the guard's onset for a frozen one, else the
    plausibility tests' typical latency ``IMPLAUSIBLE_LOOKBACK_S``."""
    fault = guard.fault
    lookback = 0.0
    for bit in (YAW_RATE, AY):
        if not bad & bit or fault & bit:
            continue
        if fault & (bit << FROZEN_SHIFT):
            lookback = max(lookback, guard.frozen_onset_s(bit.bit_length() - 1, dt))
        else:
            lookback = max(lookback, IMPLAUSIBLE_LOOKBACK_S)
    return lookback


def vertical_specific_force(ax: float, ay: float, roll: float, pitch: float, bank: float, grade: float) -> float:
    """a_z [m/s²] of a body rolled by φ and pitched by θ relative to a road banked by β and graded by
    γ, whose accelerometer reads a_x and a_y. In the road plane the specific force is (f_x, f_y,
    f_z) with f_z = g cos β cos γ; the body reads a_y = f_y cos φ + f_z sin φ, so
    f_y = (a_y − f_z sin φ) / cos φ, and a_z = cos θ (f_z cos φ − f_y sin φ) + sin θ a_x
    = cos θ (f_z − a_y sin φ) / cos φ + sin θ a_x. In a turn the lateral force tilts a_z from the
    g cos φ of gravity alone by a_y sin φ (0.45 m/s² at 7 m/s² and 3.7° of roll)."""
    fz = GRAVITY_M_S2 * math.cos(bank) * math.cos(grade)
    return math.cos(pitch) * (fz - ay * math.sin(roll)) / math.cos(roll) + math.sin(pitch) * ax


def substitute_inputs(vehicle: VehicleModelParameters, bad: int, imu: Sequence[float], delta: float, prev,
                      yaw_from_model: float | None, rear_wheel_yaw_rate: float | None, wheel_acceleration: float,
                      model_rates: tuple[float, float], all_wheels_usable: bool) -> tuple[list[float], float]:
    """The IMU channels ``[a_x, a_y, a_z, p, q, r]`` and the road-wheel angle δ [rad] with every
    channel in ``bad`` (input bits) replaced by its stand-in (module docstring).

    ``prev``: the last step's ``EstimatorOutput``; ``yaw_from_model``: the last sound yaw rate plus
    the single-track model's change, or None below the model's speed; ``rear_wheel_yaw_rate``: the
    rear wheels' rate, or None when either rear wheel is unusable; ``wheel_acceleration``: the
    gripping wheels' acceleration [m/s²]; ``model_rates``: the 1-DOF roll and pitch models' (p, q)."""
    ax, ay, az, p_rate, q_rate, r_rate = imu
    g = GRAVITY_M_S2
    v = vehicle
    if bad & YAW_RATE:
        if yaw_from_model is not None:
            r_rate = yaw_from_model
        elif rear_wheel_yaw_rate is not None:
            r_rate = rear_wheel_yaw_rate
        else:
            r_rate = prev.vx * delta / v.wheelbase_m
    if bad & STEERING and prev.vx > NEUTRAL_STEER_MIN_SPEED_M_S:
        delta = v.wheelbase_m * r_rate / prev.vx
    if bad & AY:
        ay = r_rate * prev.vx + g * math.sin(prev.roll + prev.road_bank)
    if bad & AX:
        if prev.vx > FORCE_SUBSTITUTE_MIN_SPEED_M_S and all_wheels_usable:
            # the tire forces' specific force: its error is a quarter of the wheels' acceleration's
            ax = (specific_force_from_tires(v, prev.fx, prev.fy, delta, prev.vx, prev.mass) * math.cos(prev.pitch)
                  - g * math.sin(prev.pitch))
        else:  # not from v̂_x's own trend: fed back into the velocity filter, that loop is unstable
            ax = wheel_acceleration + g * math.sin(prev.road_grade - prev.pitch) - r_rate * prev.vy
    if bad & AZ:
        az = vertical_specific_force(ax, ay, prev.roll, prev.pitch, prev.road_bank, prev.road_grade)
    if bad & ROLL_RATE:
        p_rate = model_rates[0]
    if bad & PITCH_RATE:
        q_rate = model_rates[1]
    return [ax, ay, az, p_rate, q_rate, r_rate], delta


class LateralFaultRecovery:
    """The lateral state before a yaw-rate or a_y fault, and v̂_y's prediction through it.

    ``reset()``; each step ``restart(...)`` (the model's change since the fault began),
    ``kinematic_rate(...)`` (what v̂_y integrates through the fault) and, on sound steps,
    ``record(...)``."""

    def __init__(self, min_model_speed_m_s: float) -> None:
        self.min_model_speed_m_s = min_model_speed_m_s  # the single-track model's least speed
        self.reset()

    def reset(self) -> None:
        self.sound = (0.0, 0.0)  # (v̂_y, ψ̇) of the sound sample a lateral fault restarts from
        self.model_change: float | None = None  # the model's Δv_y since the fault's onset, at the last step
        self.history: deque = deque(maxlen=1)  # (v̂_y, ψ̇, model v_y, model ψ̇) of the last LATERAL_HISTORY_S
        self._dt = math.nan

    def restart(self, lateral_bad: bool, guard: InputGuard, bad: int, model: SingleTrackReference,
                dt: float) -> tuple[float, float]:
        """On a new lateral fault, take the sound state and the model's onset from the sample the
        fault began at; return the model's (Δv_y, Δψ̇) since then ((0, 0) while no fault is)."""
        if lateral_bad and not model.fault_onset_known and self.history:
            back = min(len(self.history), int(round(detection_lookback_s(guard, bad, dt) / dt)) + 1)
            vy_then, r_then, model_vy_then, model_r_then = self.history[-back]
            self.sound = (vy_then, r_then)
            model.mark_onset(model_vy_then, model_r_then)
        return model.delta_since_onset(lateral_bad)

    def yaw_rate(self, model_yaw_change: float, vx: float) -> float | None:
        """The last sound yaw rate plus the model's change, above the model's speed [rad/s]."""
        return self.sound[1] + model_yaw_change if vx > self.min_model_speed_m_s else None

    def kinematic_rate(self, lateral_bad: bool, vx: float, model_vy_change: float,
                       dt: float) -> tuple[float | None, float | None]:
        """(v̂_y to restart from or None, v̇_y to integrate or None for the block's own kinematics).

        v̇_y = a_y − ψ̇ v_x has lost a term: v̂_y follows the single-track model's change from the
        sound state the fault began at, and the block's rear-axle path still corrects it where the
        tire is linear (overwriting v̂_y with the model's change alone would discard that)."""
        if not (lateral_bad and vx > self.min_model_speed_m_s):
            self.model_change = None
            return None, None
        if self.model_change is None:  # the fault's first step: restart from then
            restart, rate = self.sound[0] + model_vy_change, 0.0
        else:
            restart, rate = None, (model_vy_change - self.model_change) / dt
        self.model_change = model_vy_change
        return restart, rate

    def record(self, vy: float, yaw_rate: float, model: SingleTrackReference, dt: float) -> None:
        """Keep a sound sample's (v̂_y, ψ̇) and the model's state; the history spans
        ``LATERAL_HISTORY_S`` at any step size."""
        if dt != self._dt:
            self._dt = dt
            self.history = deque(self.history, maxlen=max(1, int(round(LATERAL_HISTORY_S / dt))))
        self.history.append((vy, yaw_rate, model.vy, model.yaw_rate))
