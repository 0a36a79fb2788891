"""The integrated estimator: every block of thesis Figure 1.2 in its parallel scheme.

In step k each block uses the other blocks' outputs of step k−1 (thesis section 1.3): the roll
and pitch observer the mass; the force blocks the body angles, mass and each other's forces; the
velocity blocks each other's velocities, the forces and the road angles; the road observer the
body angles and velocities; the mass identification the forces and velocity. One ``step`` per
sample; ``reset`` returns to the initial state. Inputs and outputs follow SPEC 3 and 5.

Before the blocks, the input guard (SPEC 9) replaces invalid inputs by their last valid values
and flags them; every output is checked to be finite, and a block that produced a non-finite
value is reset (it has then lost its history, never the estimator its outputs).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field, fields

from .cornering_stiffness import CorneringStiffnessGains, CorneringStiffnessIdentification
from .filters import LowPass
from .gyro_calibration import GyroCalibrationGains, StandstillGyroCalibration
from .input_guard import ACCELEROMETER, GYROSCOPE, InputFault, InputGuard, InputGuardParameters
from .interface import FROZEN_SHIFT, INPUT_NAMES, OUTPUTS
from .lateral_force_ukf import LateralForceEstimator, LateralForceGains
from .lateral_velocity import LateralVelocityEstimator, LateralVelocityGains, LuGreParameters
from .longitudinal_force_observer import LongitudinalForceGains, LongitudinalForceObserver, specific_force_from_tires
from .longitudinal_velocity_kf import LongitudinalVelocityGains, LongitudinalVelocityKF
from .mass_identification import MassIdentification, MassIdentificationGains
from .parameters import GRAVITY_M_S2, WHEELS, VehicleModelParameters
from .road_angle_observer import RoadAngleGains, RoadAngleObserver, RoadExcitationGains
from .road_friction import RoadFrictionEstimator, RoadFrictionGains
from .roll_pitch_observer import ROLL_GAINS, BodyAngleGains, RollPitchObserver
from .sensor_health import SensorHealthGains, SensorHealthMonitor
from .single_track_reference import SingleTrackGains, SingleTrackReference
from .vertical_force import VerticalForceEstimator, road_plane_specific_force

__all__ = ["EstimatorParameters", "SensorSample", "EstimatorOutput", "IntegratedEstimator", "GROUP_PREFIXES",
           "flat_parameters", "parameters_from_flat", "flat_parameter_groups", "flat_parameter_ranges"]

# Filter constants of the composition (not block gains: they only condition substitute signals).
STANDSTILL_AX_CUTOFF_HZ = 0.5  # the a_x level a standing car's reading is compared with
CORNERING_ANCHORED_S = 1.0  # wheel-anchored v̂_x for this long before the cornering stiffness learns


@dataclass(frozen=True)
class EstimatorParameters:
    """The vehicle and the gains of every block (defaults: thesis Tables 5.1–5.4 where it gives
    numbers, values chosen from plant runs where it does not)."""

    vehicle: VehicleModelParameters = field(default_factory=VehicleModelParameters)
    roll: BodyAngleGains = ROLL_GAINS
    pitch: BodyAngleGains = field(default_factory=BodyAngleGains)
    longitudinal_force: LongitudinalForceGains = field(default_factory=LongitudinalForceGains)
    lateral_force: LateralForceGains = field(default_factory=LateralForceGains)
    longitudinal_velocity: LongitudinalVelocityGains = field(default_factory=LongitudinalVelocityGains)
    lugre: LuGreParameters = field(default_factory=LuGreParameters)
    lateral_velocity: LateralVelocityGains = field(default_factory=LateralVelocityGains)
    bank: RoadAngleGains = field(default_factory=RoadAngleGains)
    grade: RoadAngleGains = field(default_factory=RoadAngleGains)
    road: RoadExcitationGains = field(default_factory=RoadExcitationGains)
    mass: MassIdentificationGains = field(default_factory=MassIdentificationGains)
    guard: InputGuardParameters = field(default_factory=InputGuardParameters)
    gyro_calibration: GyroCalibrationGains = field(default_factory=GyroCalibrationGains)
    cornering: CorneringStiffnessGains = field(default_factory=CorneringStiffnessGains)
    friction: RoadFrictionGains = field(default_factory=RoadFrictionGains)
    health: SensorHealthGains = field(default_factory=SensorHealthGains)
    single_track: SingleTrackGains = field(default_factory=SingleTrackGains)


# Flat parameter names (the FMU's and the rigs' .ssv): vehicle fields as they are, each block's
# gains as "<prefix>_<field>".
GROUP_PREFIXES = {
    "roll": "roll", "pitch": "pitch", "longitudinal_force": "fx", "lateral_force": "fy",
    "longitudinal_velocity": "vx", "lugre": "lugre", "lateral_velocity": "vy", "bank": "bank", "grade": "grade",
    "road": "road", "mass": "mass_id", "guard": "guard",
    "gyro_calibration": "gyro_cal", "cornering": "cornering", "friction": "friction", "health": "health",
    "single_track": "st",
}


def flat_parameter_groups() -> dict[str, tuple[str, str]]:
    """Flat parameter name → (EstimatorParameters group, field); ``"vehicle"`` for the vehicle's
    fields. Raises if two fields flatten to one name (a vehicle field ``fx_...`` beside the force
    block's prefix, say), which would make one of them unreachable from the FMU."""
    defaults = EstimatorParameters()
    names: dict[str, tuple[str, str]] = {f.name: ("vehicle", f.name) for f in fields(defaults.vehicle)}
    for group, prefix in GROUP_PREFIXES.items():
        for f in fields(getattr(defaults, group)):
            flat = f"{prefix}_{f.name}"
            if flat in names:
                raise ValueError(f"flat parameter name {flat!r} of {group}.{f.name} collides with "
                                 f"{'.'.join(names[flat])}")
            names[flat] = (group, f.name)
    return names


_FLAT_NAMES = flat_parameter_groups()  # checked once, at import


def flat_parameters(params: EstimatorParameters) -> dict[str, float | int | bool | str]:
    """``params`` as flat name → value (the estimator FMU's parameter names)."""
    return {flat: getattr(getattr(params, group), name) for flat, (group, name) in _FLAT_NAMES.items()}


def flat_parameter_ranges() -> dict[str, tuple[float, float]]:
    """Flat parameter name → (low, high) of its dataclass's ``RANGES`` check (the FMU's min/max);
    parameters without a range check are absent."""
    defaults = EstimatorParameters()
    ranges = {name: (low, high) for name, low, high in getattr(defaults.vehicle, "RANGES", ())}
    for group, prefix in GROUP_PREFIXES.items():
        for name, low, high in getattr(getattr(defaults, group), "RANGES", ()):
            ranges[f"{prefix}_{name}"] = (low, high)
    return ranges


def parameters_from_flat(values: Mapping[str, float | int | bool | str]) -> EstimatorParameters:
    """The inverse of ``flat_parameters``; a ValueError names the flat parameter at fault."""
    defaults = EstimatorParameters()
    vehicle = type(defaults.vehicle)(**{f.name: values[f.name] for f in fields(defaults.vehicle)})
    groups = {}
    for group, prefix in GROUP_PREFIXES.items():
        cls = type(getattr(defaults, group))
        try:
            groups[group] = cls(**{f.name: values[f"{prefix}_{f.name}"] for f in fields(cls)})
        except ValueError as error:  # name the flat parameter, not the library field
            message = str(error)
            for f in fields(cls):
                message = message.replace(f" {f.name}=", f" {prefix}_{f.name}=").replace(
                    f" {f.name} ", f" {prefix}_{f.name} ")
            raise ValueError(message) from None
    return EstimatorParameters(vehicle=vehicle, **groups)


@dataclass
class SensorSample:
    """One sample of the sensor set (SPEC 5 inputs), SI units, ISO 8855 axes."""

    ax: float = 0.0
    ay: float = 0.0
    az: float = GRAVITY_M_S2
    roll_rate: float = 0.0
    pitch_rate: float = 0.0
    yaw_rate: float = 0.0
    omega: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    torque: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    steering_wheel_angle: float = 0.0

    @classmethod
    def from_mapping(cls, values: Mapping[str, float]) -> SensorSample:
        """From the interface's input names (``ax`` … ``omega_fl`` … ``steering_wheel_angle``)."""
        return cls.from_list([values[name] for name in INPUT_NAMES])

    @classmethod
    def from_list(cls, x: list[float]) -> SensorSample:
        """From the inputs in the interface's order (``as_list``'s inverse)."""
        return cls(x[0], x[1], x[2], x[3], x[4], x[5], (x[6], x[7], x[8], x[9]), (x[10], x[11], x[12], x[13]), x[14])

    def as_list(self) -> list[float]:
        """The inputs in the interface's order (``interface.INPUT_NAMES``)."""
        return [self.ax, self.ay, self.az, self.roll_rate, self.pitch_rate, self.yaw_rate, *self.omega,
                *self.torque, self.steering_wheel_angle]


@dataclass
class EstimatorOutput:
    """SPEC 5 outputs (wheel tuples in fl, fr, rl, rr order)."""

    vx: float = 0.0
    vy: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    fx: tuple[float, ...] = (0.0,) * 4
    fy: tuple[float, ...] = (0.0,) * 4
    fz: tuple[float, ...] = (0.0,) * 4
    mass: float = 0.0
    mass_converged: bool = False
    road_bank: float = 0.0
    road_grade: float = 0.0
    wheel_valid: tuple[bool, ...] = (True,) * 4
    input_fault: int = 0
    input_implausible: int = 0  # bit i: input i disagrees with the other sensors (sensor_health)
    estimate_degraded: bool = False  # some input is being substituted
    cornering_stiffness: tuple[float, float] = (0.0, 0.0)  # front, rear axle [N/rad]
    cornering_stiffness_valid: bool = False
    road_friction: float = 1.0
    road_friction_valid: bool = False
    # Identified sensor biases: a_x [m/s²], roll, pitch, yaw gyro [rad/s] (interface: accel_bias_x …).
    sensor_biases: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def values(self) -> dict[str, float | int | bool]:
        """The interface's output names (``interface.OUTPUTS``) → values, in the table's order."""
        return _output_values(self)


def _values_function():
    """``EstimatorOutput.values`` compiled from the interface table: one dict display with a field
    read per output, as ``dataclasses`` compiles ``__init__`` (the FMU calls it every step; a loop
    of getattr over the table costs twice as long)."""
    items = ", ".join(f"{s.name!r}: out.{s.field}" + ("" if s.wheel is None else f"[{s.wheel}]") for s in OUTPUTS)
    namespace: dict = {}
    exec(f"def output_values(out):\n    return {{{items}}}\n", namespace)  # noqa: S102 - text from the table
    return namespace["output_values"]


_output_values = _values_function()


# Input-guard bits the composition substitutes (plain ints: checked every step).
_AX, _AY, _ROLL_RATE, _PITCH_RATE, _YAW_RATE = (int(b) for b in (
    InputFault.AX, InputFault.AY, InputFault.ROLL_RATE, InputFault.PITCH_RATE, InputFault.YAW_RATE))
_ACCELEROMETER, _GYROSCOPE = int(ACCELEROMETER), int(GYROSCOPE)
_AZ, _STEERING = int(InputFault.AZ), int(InputFault.STEERING_WHEEL_ANGLE)
_ALL_INPUTS = (1 << len(INPUT_NAMES)) - 1
# A wheel is usable while neither its speed nor its torque is bad (the guard's rule, with the
# plausibility tests' verdicts added).
_WHEEL_INPUT_BITS = tuple((1 << INPUT_NAMES.index(f"omega_{w}")) | (1 << INPUT_NAMES.index(f"torque_{w}"))
                          for w in WHEELS)


LATERAL_HISTORY = 60  # steps (0.3 s at 200 Hz)
# a faulty a_x is replaced by the tire forces' specific force above this speed (below it a held brake
# torque is no ground force), by the wheels' acceleration below it
_FORCE_SUBSTITUTE_MIN_SPEED_M_S = 2.0
IMPLAUSIBLE_LOOKBACK_S = 0.1  # how long before its alarm a plausibility test's fault began, typically


def _detection_lookback(guard: InputGuard, bad: int, fault: int, dt: float) -> float:
    """How long ago the newest lateral-channel fault (yaw rate or a_y) began [s]: 0 for an invalid
    sample, the channel's constant time for a frozen one, else the plausibility tests' latency."""
    lookback = 0.0
    for bit in (_YAW_RATE, _AY):
        if not bad & bit:
            continue
        i = bit.bit_length() - 1
        if fault & bit:
            continue  # invalid: found on the step it arrived
        if fault & (bit << FROZEN_SHIFT):  # constant since it froze, or stale over the stale window
            frozen_for = guard.unchanged_s[i]
            stale = frozen_for < guard.params.frozen_s
            lookback = max(lookback, (guard.params.stale_window_s if stale else frozen_for) + dt)
        else:
            lookback = max(lookback, IMPLAUSIBLE_LOOKBACK_S)
    return lookback


def _frozen_for(guard: InputGuard, fault: int, bit: int) -> float:
    """How long the input ``bit`` has read one value if the guard finds it frozen now, else 0 [s]."""
    if not fault & (bit << FROZEN_SHIFT):
        return 0.0
    return guard.unchanged_s[bit.bit_length() - 1]


def static_wheel_loads(v: VehicleModelParameters) -> tuple[float, float, float, float]:
    """F_z of each wheel (fl, fr, rl, rr) [N] of the nominal car standing on a level road."""
    weight = v.mass_kg * GRAVITY_M_S2 / v.wheelbase_m / 2.0
    front, rear = weight * v.cog_to_rear_axle_m, weight * v.cog_to_front_axle_m
    return front, front, rear, rear


class IntegratedEstimator:
    """``reset()``, then ``step(sample, dt)`` once per sample (1–10 ms)."""


    STANDING_S = 0.5  # how long the car must have stood still before the gyros are calibrated
    STANDING_AX_BAND = 0.2  # m/s², a few accelerometer noise σ
    STOPPED_WHEEL_RAD_S = 0.15  # a toothed wheel reads tooth / time since its last edge: no edge for ~1 s

    def __init__(self, params: EstimatorParameters | None = None) -> None:
        self.params = p = params or EstimatorParameters()
        v = p.vehicle
        self.guard = InputGuard(p.guard)
        self.ax_lowpass = LowPass(STANDSTILL_AX_CUTOFF_HZ)
        self.roll_pitch = RollPitchObserver(v, p.roll, p.pitch)
        self.longitudinal_force = LongitudinalForceObserver(v, p.longitudinal_force)
        self.vertical_force = VerticalForceEstimator(v)
        self.lateral_force = LateralForceEstimator(v, p.lateral_force)
        self.longitudinal_velocity = LongitudinalVelocityKF(v, p.longitudinal_velocity)
        self.lateral_velocity = LateralVelocityEstimator(v, p.lugre, p.lateral_velocity)
        self.road = RoadAngleObserver(p.bank, p.grade, p.road)
        self.mass_identification = MassIdentification(v, p.mass)
        self.gyro_calibration = StandstillGyroCalibration(p.gyro_calibration)
        self.cornering_stiffness = CorneringStiffnessIdentification(v, p.cornering)
        self.road_friction = RoadFrictionEstimator(v.wheelbase_m, static_wheel_loads(v), p.friction)
        self.health = SensorHealthMonitor(v, p.health)
        self.single_track = SingleTrackReference(v, p.single_track)
        self._blocks = (self.roll_pitch, self.longitudinal_force, self.vertical_force, self.lateral_force,
                        self.longitudinal_velocity, self.lateral_velocity, self.road, self.mass_identification,
                        self.gyro_calibration, self.cornering_stiffness, self.road_friction, self.health,
                        self.single_track)
        self.reset()

    def reset(self) -> None:
        for block in self._blocks:
            block.reset()
        self.guard.reset()
        self.ax_lowpass.reset(0.0)
        self.standing_time = 0.0
        self.stopped_time = 0.0
        v = self.params.vehicle
        cs = self.cornering_stiffness
        self.output = EstimatorOutput(mass=v.mass_kg, fz=static_wheel_loads(v), cornering_stiffness=(cs.front, cs.rear),
                                      road_friction=self.road_friction.mu)
        self.time = 0.0
        self.anchored_time = 0.0
        self.wheels_agree_time = 0.0
        self.velocity_settled = False
        self.arithmetic_recoveries = 0
        self.lateral_sound = (0.0, 0.0)  # (v̂_y, ψ̇) of the sound step a lateral fault restarts from
        self.lateral_model_change = None  # the model's Δv_y since the fault's onset, at the last step
        # The last LATERAL_HISTORY steps' (v̂_y, ψ̇, model v_y, model ψ̇): a fault found late (frozen
        # for frozen_s, or by a plausibility test) is taken back to where it began.
        self.lateral_history: deque = deque(maxlen=LATERAL_HISTORY)

    def step(self, sample: SensorSample, dt: float) -> EstimatorOutput:
        """Advance every block by one sample of ``dt`` seconds; return (and keep) the outputs.

        Never raises for a finite, positive ``dt``: an arithmetic failure inside a block (a defect;
        ``arithmetic_recoveries`` counts them) resets every block and holds the last outputs, as a
        non-finite output does (SPEC 9)."""
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"step size dt={dt!r} must be finite and positive")
        try:
            return self._step(sample, dt)
        except ArithmeticError:
            held = self.output
            time, recoveries = self.time + dt, self.arithmetic_recoveries + 1
            self.reset()
            self.output, self.time, self.arithmetic_recoveries = held, time, recoveries
            return self.output

    def _step(self, sample: SensorSample, dt: float) -> EstimatorOutput:
        prev = self.output
        guard = self.guard
        x = guard.step(sample.as_list(), dt)
        ax, ay, az, p_rate, q_rate, r_rate = x[0], x[1], x[2], x[3], x[4], x[5]
        # The accelerometer's x bias, once the mass RLS has identified it (its intercept), is taken
        # out for every block but that RLS itself (which must keep seeing the raw signal). Without
        # it the grade is off by b_x / g (0.1 m/s² = 0.6°): grade and bias look alike to a_x − v̇_x.
        accel_bias = self.mass_identification.accel_bias
        ax -= accel_bias
        omega, torque = x[6:10], x[10:14]
        # Standstill: the gyros read their biases (gyro_calibration), removed for every block.
        standing = self._standing(ax, omega, dt)
        if standing:
            self.stopped_time += dt
        else:
            mass_gains = self.params.mass
            if mass_gains.reopen_after_stop and self.stopped_time >= mass_gains.reopen_stop_s:
                self.mass_identification.reopen()  # driving off after a stop long enough for a load change
            self.stopped_time = 0.0
        fault = guard.fault  # InputFault bits
        # Every input that is invalid or frozen this step, or implausible against the others: one
        # bit per input (SPEC 5 order). Each such channel is substituted below.
        bad = (fault | (fault >> FROZEN_SHIFT)) & _ALL_INPUTS
        bad_before = bad | self.health.implausible  # last step's verdict on plausibility
        gyro_ok = not bad_before & _GYROSCOPE
        p_bias, q_bias, r_bias = self.gyro_calibration.step((p_rate, q_rate, r_rate), standing and gyro_ok, dt)
        p_rate, q_rate, r_rate = p_rate - p_bias, q_rate - q_bias, r_rate - r_bias
        v = self.params.vehicle
        lv = self.longitudinal_velocity
        x_checked = x[:3] + [p_rate, q_rate, r_rate] + x[6:]
        implausible = self.health.step(x_checked, bad, guard.wheel_usable, lv.wheel_cog, lv.slip.gripping, r_rate,
                                       prev.vx, prev.vy, prev.roll, prev.pitch, self.roll_pitch.model_rates,
                                       self.velocity_settled, dt)
        bad |= implausible
        usable = [not bad & bits for bits in _WHEEL_INPUT_BITS]
        delta = x[14] / v.steering_ratio
        mass = prev.mass
        ax_road, ay_road, _, _ = road_plane_specific_force(ax, ay, az, prev.roll, prev.pitch)

        # Graceful degradation (SPEC 9): a faulty IMU channel is replaced by what the other
        # sensors and the previous estimates say, rather than by its last value.
        g = GRAVITY_M_S2
        # The single-track model follows the sound sensors and predicts through a yaw-rate or a_y fault.
        lateral_bad = bool(bad & (_YAW_RATE | _AY))
        cs = self.cornering_stiffness
        self.single_track.step(delta, prev.vx, r_rate, ay_road, not bad & _YAW_RATE, not bad & _AY, mass,
                               (cs.front, cs.rear) if cs.valid else None, self.road_friction.mu, dt)
        model = self.single_track
        if lateral_bad and model.onset is None and self.lateral_history:
            # A new fault: it began before it was found (a frozen channel: when it last changed; a
            # plausibility alarm: about its CUSUM latency). Restart from the history of then.
            lookback = _detection_lookback(guard, bad, fault, dt)
            back = min(len(self.lateral_history), int(round(lookback / dt)) + 1)
            vy_then, r_then, model_vy_then, model_r_then = self.lateral_history[-back]
            self.lateral_sound = (vy_then, r_then)
            model.onset = (model_vy_then, model_r_then)
        model_vy_change, model_yaw_change = model.delta_since_onset(lateral_bad)
        if bad & _YAW_RATE:
            if prev.vx > self.params.single_track.min_speed_m_s:  # the last sound rate plus the model's change
                r_rate = self.lateral_sound[1] + model_yaw_change
            elif usable[2] and usable[3]:  # the rear (unsteered) wheels, less the offset learnt against the gyro
                r_rate = self.health.yaw_rate_substitute
            else:  # the steering's neutral-steer yaw rate
                r_rate = prev.vx * delta / v.wheelbase_m
        if bad & _STEERING and prev.vx > 1.0:  # the steering the yaw rate needs (neutral steer)
            delta = v.wheelbase_m * r_rate / prev.vx
        if bad & _AY:  # a_y of a quasi-steady turn: ψ̇ v_x plus gravity of the tilt
            ay = r_rate * prev.vx + g * math.sin(prev.roll + prev.road_bank)
        if bad & _AZ:  # gravity in the body frame
            az = g * math.cos(prev.roll + prev.road_bank) * math.cos(prev.pitch - prev.road_grade)
        if bad & _AX:
            if prev.vx > _FORCE_SUBSTITUTE_MIN_SPEED_M_S and all(usable):
                # the tire forces' specific force, turned into the pitched body (its error is a
                # quarter of the wheels' acceleration's: ``specific_force_from_tires``)
                ax = (specific_force_from_tires(v, prev.fx, prev.fy, delta, prev.vx, mass) * math.cos(prev.pitch)
                      - g * math.sin(prev.pitch))
            else:  # the gripping wheels' acceleration plus gravity of the grade (not from v̂_x's own
                # trend: fed back into the velocity filter, that loop is unstable)
                ax = self.health.wheel_acceleration + g * math.sin(prev.road_grade - prev.pitch) - r_rate * prev.vy
        roll_rate_substituted = bool(bad & _ROLL_RATE)
        pitch_rate_substituted = bool(bad & _PITCH_RATE)
        if roll_rate_substituted:  # roll gyro: the rate of the 1-DOF roll model (Eq. 3-3) stands in
            p_rate = self.roll_pitch.model_rates[0]
        if pitch_rate_substituted:  # pitch gyro: the 1-DOF pitch model's rate (Eq. 3-4)
            q_rate = self.roll_pitch.model_rates[1]
        accelerometer_substituted = bad & _ACCELEROMETER
        if accelerometer_substituted:
            ax_road, ay_road, _, _ = road_plane_specific_force(ax, ay, az, prev.roll, prev.pitch)
        # Gyro biases are learnt only while the road observer sees the bank (roll) or grade (pitch)
        # steady: a road turning the frame would otherwise be learnt as a bias (and then
        # integrated into the road).
        roll, pitch = self.roll_pitch.step(p_rate, q_rate, r_rate, ax_road, ay_road, mass, dt,
                                           adapt_roll_bias=self.road.bank_steady,
                                           adapt_pitch_bias=self.road.grade_steady,
                                           roll_rate_substituted=roll_rate_substituted,
                                           pitch_rate_substituted=pitch_rate_substituted,
                                           roll_faulty_for_s=_frozen_for(guard, fault, _ROLL_RATE),
                                           pitch_faulty_for_s=_frozen_for(guard, fault, _PITCH_RATE))
        fx = self.longitudinal_force.step(omega, torque, prev.fz, dt, usable)
        fz = self.vertical_force.step(ax, ay, az, prev.roll, prev.pitch, mass)
        fy = self.lateral_force.step(ax_road, ay_road, r_rate, delta, prev.vx, prev.fx, prev.fz,
                                     mass, dt)
        vx = self.longitudinal_velocity.step(ax_road, r_rate, prev.vy, prev.road_grade, omega, delta, dt, usable,
                                             torque)
        cs = self.cornering_stiffness
        axle = self.params.lateral_velocity.axle_path  # the rear-axle path reads the identified stiffness
        rear_stiffness, rear_relative_std = cs.rear_for_use if axle else (0.0, 1.0)
        kinematic_rate = None
        if lateral_bad and prev.vx > self.params.single_track.min_speed_m_s:
            # v̇_y = a_y − ψ̇ v_x has lost a term: v̂_y is predicted by the single-track model's change
            # (from the sound state the fault began at), and the block's rear-axle path still corrects
            # it where the tire is linear. Overwriting v̂_y with the model's change alone discarded
            # that correction: a_y lost for 1 s in M2's double lane change left v̂_y 0.17 m/s off,
            # removed only 2.3 s after the fault, on the next straight (tuning seed 1, library).
            if self.lateral_model_change is None:  # the fault's first step: restart from then
                self.lateral_velocity.vy = self.lateral_sound[0] + model_vy_change
                kinematic_rate = 0.0
            else:
                kinematic_rate = (model_vy_change - self.lateral_model_change) / dt
            self.lateral_model_change = model_vy_change
        else:
            self.lateral_model_change = None
        vy = self.lateral_velocity.step(ay_road, r_rate, prev.vx, dt, fy=prev.fy, fz=prev.fz,
                                        omega=omega, delta=delta, bank=prev.road_bank, grade=prev.road_grade,
                                        bank_observed=self.road.quiet, rear_stiffness=rear_stiffness,
                                        rear_stiffness_relative_std=rear_relative_std,
                                        fx_rear=prev.fx[2] + prev.fx[3], kinematic_rate=kinematic_rate)
        if not lateral_bad:
            self.lateral_history.append((vy, r_rate, model.vy, model.yaw_rate))
        # The first step starts from the estimator's initial output: no trend across it.
        self.anchored_time = self.anchored_time + dt if any(prev.wheel_valid) and self.time > 0.0 else 0.0
        # The grade's v̇_x needs more: the usable wheels must also agree with each other.
        agree = self.longitudinal_velocity.wheels_agree and self.anchored_time > 0.0
        self.wheels_agree_time = self.wheels_agree_time + dt if agree else 0.0
        # The gyro biases the body-angle observer has found are sensor properties: removed here too,
        # or the road angles would integrate them whenever their correction is switched off.
        roll_gyro_bias, pitch_gyro_bias = self.roll_pitch.gyro_biases
        bank, grade = self.road.step((p_rate - roll_gyro_bias, q_rate - pitch_gyro_bias, r_rate), ax, ay, dt,
                                     roll=prev.roll, pitch=prev.pitch, body_rates=self.roll_pitch.body_rates,
                                     vx=prev.vx, vy=prev.vy, anchored_s=self.wheels_agree_time,
                                     wheels_stopped=standing,
                                     roll_rate_substituted=roll_rate_substituted,
                                     pitch_rate_substituted=pitch_rate_substituted)
        if bad:
            # No mass information while any input is substituted: a held wheel force (its speed or
            # torque faulty) left out of the force sum took the mass 115 kg and the a_x bias
            # 0.24 m/s² off in M2's 1 s fault, and the grade 0.6° with it (tuning seed 1, library).
            mass = self.mass_identification.mass
        else:
            mass = self.mass_identification.step(ax_road + accel_bias * math.cos(prev.pitch), ay_road, r_rate,
                                                 delta, prev.vx, prev.fx, dt,
                                                 gripping_wheels=self.longitudinal_velocity.gripping_count,
                                                 pitch_rate=q_rate)
        cs = self.cornering_stiffness
        # Only once v̂_x has settled on the wheels (a mid-drive start begins at v̂_x = 0).
        self.velocity_settled = self.velocity_settled or self.anchored_time >= CORNERING_ANCHORED_S
        if self.velocity_settled:
            cs.step(fy, delta, r_rate, vx, ax_road, ay_road, dt)
            friction = self.road_friction.step(fx, fy, fz, self.longitudinal_velocity.wheel_cog, vx, delta, r_rate,
                                               (cs.front, cs.rear) if cs.valid else None, usable, dt)
        else:
            friction = self.road_friction.mu

        out = EstimatorOutput(vx, vy, roll, pitch, tuple(fx), tuple(fy), tuple(fz), mass,
                              self.mass_identification.converged, bank, grade,
                              self.longitudinal_velocity.wheel_valid, fault, implausible | self.health.noisy,
                              bool(bad),
                              (cs.front, cs.rear), cs.valid, friction, self.road_friction.valid,
                              (accel_bias, p_bias + roll_gyro_bias, q_bias + pitch_gyro_bias, r_bias))
        self.output = self._finite_or_recover(out, prev)
        self.time += dt
        return self.output

    def _standing(self, ax: float, omega: list[float], dt: float) -> bool:
        """The car stands still: every wheel reads 0 and the accelerometer has been steady for
        STANDING_S. (A car creeping away reads 0 on its toothed wheels too, but its a_x moves.)"""
        settled = self.ax_lowpass.step(ax, dt)
        w = self.STOPPED_WHEEL_RAD_S
        stopped = abs(omega[0]) < w and abs(omega[1]) < w and abs(omega[2]) < w and abs(omega[3]) < w
        if stopped and abs(ax - settled) < self.STANDING_AX_BAND:
            self.standing_time += dt
        else:
            self.standing_time = 0.0
        return self.standing_time >= self.STANDING_S

    def _finite_or_recover(self, out: EstimatorOutput, prev: EstimatorOutput) -> EstimatorOutput:
        """Thesis 6.2 / SPEC 9: never a non-finite output. A block that produced one is reset."""
        # Fast path (every step): one sum is finite exactly when all its terms are (an overflow to
        # ±Inf is caught too); the block-by-block search runs only when something is not.
        total = out.vx + out.vy + out.roll + out.pitch + out.mass + out.road_bank + out.road_grade
        total += out.cornering_stiffness[0] + out.cornering_stiffness[1] + out.road_friction
        if math.isfinite(total + sum(out.fx) + sum(out.fy) + sum(out.fz)):
            return out
        checks = (
            (self.roll_pitch, ("roll", "pitch")), (self.longitudinal_force, ("fx",)),
            (self.vertical_force, ("fz",)), (self.lateral_force, ("fy",)),
            (self.longitudinal_velocity, ("vx",)), (self.lateral_velocity, ("vy",)),
            (self.road, ("road_bank", "road_grade")), (self.mass_identification, ("mass",)),
            (self.cornering_stiffness, ("cornering_stiffness",)), (self.road_friction, ("road_friction",)),
        )
        for block, names in checks:
            bad = False
            for name in names:
                value = getattr(out, name)
                values = value if isinstance(value, tuple) else (value,)
                if not all(math.isfinite(v) for v in values):
                    bad = True
                    setattr(out, name, getattr(prev, name))
            if bad:
                block.reset()
        return out
