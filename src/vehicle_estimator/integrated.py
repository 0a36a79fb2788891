"""The integrated estimator: every block of thesis Figure 1.2 in its parallel scheme, with the
input checks, the fault layer and the uncertainty around it, composed as a table.

``COMPOSITION`` is the step: one row per stage, in order, naming the blocks it steps, what it reads
of the previous step (``last``), what it reads of this step (``now``) and what it writes, all on
the data bus (``step_bus.StepBus``). In step k each block uses the other blocks' outputs of step
k−1 (thesis section 1.3): the roll and pitch observer the mass; the force blocks the body angles,
mass and each other's forces; the velocity blocks each other's velocities, the forces and the road
angles; the road observer the velocities; the mass identification the forces and velocity. Where
the thesis's order has a block use another's output of the same step, the row reads it from
``now``: the vertical forces the body's static trim, the road observer this step's body rates and
the velocity filter's verdicts, the mass identification the gripping wheels, the tire and road
identification this step's forces.

The rows, in order:

1. ``input_guard`` (``input_guard``) holds invalid inputs and flags invalid and frozen ones;
2. ``standstill``: the car standing (the gyros calibrate), a stop long enough for a load change;
3. ``imu``: the identified a_x offset and the standstill gyro biases (``gyro_calibration``) taken
   out, the specific force moved to the COG (``imu_mounting``);
4. ``plausibility`` (``sensor_health``) flags inputs the other sensors contradict;
5. ``substitution``: the single-track model (``single_track_reference``) follows the sound
   sensors, and every bad input is replaced by its stand-in (``fault_substitution``);
6. the blocks of Figure 1.2: body angles, the three force blocks, the two velocity blocks, road
   angles, mass, then the cornering stiffness and the road friction;
7. ``gnss_reference`` (``gnss_reference``): with a receiver, the errors of v̂_x, v̂_y and the grade
   and what lies behind them (the rolling radius, the heading offset, the a_x total offset),
   against the receiver's delayed solutions; without one it does nothing;
8. ``outputs``: the outputs by name, every one checked to be finite (a block that produced a
   non-finite value is reset: it has then lost its history, never the estimator its outputs), then
   the 1σ of every output and the validity flags derived from it (``uncertainty``), and the
   GNSS's corrections of v_x, v_y and the grade with their σ.

A new block slots in as a row: its stage method ``_<name>`` (reads ``now``/``last``, steps the
block, writes its fields), its fields on the bus, and, when it holds state other rows read, its
``_publish_<name>`` (also run at reset and after a recovery). ``tests/estimator/test_integrated``
checks that every row reads only what it declares and that every field read is written.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .cornering_stiffness import CorneringStiffnessIdentification, LinearRangeInputs
from .estimator_io import EstimatorOutput, SensorSample, imu_sample
from .estimator_parameters import EstimatorParameters, static_wheel_loads
from .fault_substitution import (
    AX,
    AY,
    AZ,
    LATERAL,
    PITCH_RATE,
    ROLL_RATE,
    STEERING,
    YAW_RATE,
    LateralFaultRecovery,
    substitute_inputs,
)
from .filters import LowPass
from .gnss_reference import GnssReference, GnssReferenceInputs
from .gyro_calibration import StandstillGyroCalibration
from .imu_alignment import ImuAlignment
from .imu_mounting import ImuMountCorrection
from .input_guard import ACCELEROMETER, GYROSCOPE, InputGuard
from .interface import (
    FROZEN_SHIFT,
    GNSS_FAULT_BIT,
    GNSS_IMPLAUSIBLE_SHIFT,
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
from .lateral_force_ukf import LateralForceEstimator, LateralForceNoise
from .lateral_velocity import LateralVelocityEstimator, LateralVelocityInputs
from .longitudinal_force_observer import LongitudinalForceFromAcceleration, LongitudinalForceObserver
from .longitudinal_velocity_kf import LongitudinalVelocityKF, VelocityFilterNoise
from .mass_identification import MassIdentification
from .road_angle_observer import RoadAngleInputs, RoadAngleObserver
from .road_friction import RoadFrictionEstimator, TireEvidence
from .roll_pitch_observer import BodyAngleInputs, RollPitchObserver
from .sensor_health import PlausibilityInputs, SensorHealthMonitor
from .single_track_reference import SingleTrackReference
from .step_bus import BUS_FIELDS, StepBus
from .uncertainty import GRADE_SETTLE_S, OutputUncertainty, body_angle_gain
from .vehicle_data_sheet import GRAVITY_M_S2
from .vertical_force import VerticalForceEstimator, road_plane_specific_force

__all__ = ["IntegratedEstimator", "EstimatorParameters", "SensorSample", "EstimatorOutput", "Stage", "COMPOSITION",
           "StandstillDetector", "composition_problems"]

# Filter constants of the composition (not block gains: they only condition substitute signals).
STANDSTILL_AX_CUTOFF_HZ = 0.5  # the a_x level a standing car's reading is compared with
CORNERING_ANCHORED_S = 1.0  # wheel-anchored v̂_x for this long before the cornering stiffness learns

_ACCELEROMETER, _GYROSCOPE = int(ACCELEROMETER), int(GYROSCOPE)
_ALL_INPUTS = (1 << len(INPUT_NAMES)) - 1
_GNSS_START = len(INPUT_NAMES)  # the receiver's values follow the sensors' in a step's inputs
# The gyros, the wheel speeds and the torques each lie together in the interface's
# order (a test checks it): sliced rather than gathered.
_ACCELS = slice(INPUT_AX, INPUT_AZ + 1)
_GYROS = slice(INPUT_ROLL_RATE, INPUT_YAW_RATE + 1)
_WHEEL_SPEEDS = slice(INPUT_OMEGA[0], INPUT_OMEGA[-1] + 1)
_TORQUES = slice(INPUT_TORQUE[0], INPUT_TORQUE[-1] + 1)
# A wheel is usable while neither its speed nor its torque is bad (the guard's rule, with the
# plausibility tests' verdicts added).
_WHEEL_INPUT_BITS = tuple((1 << omega) | (1 << torque) for omega, torque in zip(INPUT_OMEGA, INPUT_TORQUE))
_ROLL_RATE_BIT, _PITCH_RATE_BIT, _YAW_RATE_BIT = 1 << INPUT_ROLL_RATE, 1 << INPUT_PITCH_RATE, 1 << INPUT_YAW_RATE


@dataclass(frozen=True)
class Stage:
    """One row of the composition: a stage of the step, the blocks it steps (attributes of
    ``IntegratedEstimator``), the bus fields it reads of the previous step and of this one, the
    fields it writes, and which of those are estimates checked to be finite (a non-finite one
    resets the stage's blocks)."""

    name: str
    blocks: tuple[str, ...]
    reads_last: tuple[str, ...]
    reads_now: tuple[str, ...]
    writes: tuple[str, ...]
    estimates: tuple[str, ...] = ()


COMPOSITION: tuple[Stage, ...] = (
    Stage("input_guard", ("guard",), (), ("sample",),
          ("inputs", "wheel_speeds", "wheel_torques", "input_fault", "invalid_inputs", "guard_wheel_usable",
           "roll_rate_frozen_s", "pitch_rate_frozen_s")),
    Stage("standstill", ("standstill",), ("accel_bias",), ("inputs", "wheel_speeds"),
          ("standing", "wheels_stopped_s", "mass_reopens", "load_may_change")),
    Stage("imu", ("gyro_calibration", "imu_mount"), ("accel_bias", "health_implausible"),
          ("inputs", "standing", "invalid_inputs"), ("imu", "accel_body", "gyro_biases", "gyros_calibrated")),
    Stage("plausibility", ("health",),
          ("wheel_cog", "wheel_gripping", "vx", "vy", "roll", "pitch", "model_rates", "velocity_settled", "fx"),
          ("inputs", "imu", "accel_body", "invalid_inputs", "guard_wheel_usable"),
          ("implausible", "health_implausible", "noisy", "bad", "wheel_usable", "rear_wheel_yaw_rate",
           "wheel_acceleration")),
    Stage("imu_alignment", ("imu_alignment",), ("roll", "pitch", "vx"), ("inputs", "imu", "bad", "accel_body"),
          ("mounting_angles", "mounting_std")),
    Stage("substitution", ("single_track", "lateral_recovery"),
          ("roll", "pitch", "vx", "vy", "mass", "fx", "fy", "road_bank", "road_grade", "cornering_identified",
           "friction_mu", "model_rates"),
          ("inputs", "imu", "bad", "wheel_usable", "rear_wheel_yaw_rate", "wheel_acceleration"),
          ("imu_used", "delta", "ax_road", "ay_road", "model_vy_change")),
    Stage("body_angles", ("roll_pitch",), ("mass", "bank_steady", "grade_steady"),
          ("imu_used", "ax_road", "ay_road", "bad", "roll_rate_frozen_s", "pitch_rate_frozen_s", "wheels_stopped_s",
           "standing"),
          ("roll", "pitch", "trim_moments", "model_rates", "body_gyro_biases", "unexplained_rates", "body_rates"),
          ("roll", "pitch")),
    Stage("longitudinal_force", ("longitudinal_force",), ("fz", "fy", "vx", "mass", "wheel_cog"),
          ("wheel_speeds", "wheel_torques", "wheel_usable", "ax_road", "delta"), ("fx", "fx_split"), ("fx",)),
    Stage("vertical_force", ("vertical_force",), ("roll", "pitch", "mass"), ("imu_used", "trim_moments"),
          ("fz",), ("fz",)),
    Stage("lateral_force", ("lateral_force",), ("vx", "fx", "fz", "mass"), ("imu_used", "ax_road", "ay_road", "delta"),
          ("fy", "axle_force_std", "yaw_moment_force"), ("fy",)),
    Stage("longitudinal_velocity", ("longitudinal_velocity",), ("vy", "road_grade"),
          ("imu_used", "ax_road", "wheel_speeds", "delta", "wheel_usable", "wheel_torques", "standing"),
          ("vx", "wheel_valid", "wheel_cog", "wheel_gripping", "gripping_count", "wheels_agree", "vx_variance",
           "vx_blind_s"),
          ("vx",)),
    Stage("lateral_velocity", ("lateral_velocity", "lateral_recovery"),
          ("vx", "fx", "fy", "fz", "road_bank", "road_grade", "road_quiet", "rear_stiffness_for_use", "road_friction",
           "road_friction_std", "fy_std"),
          ("imu_used", "ay_road", "delta", "wheel_speeds", "bad", "model_vy_change"),
          ("vy",), ("vy",)),
    Stage("road_angles", ("road",),
          ("wheel_valid", "anchored_s", "wheels_agree_s", "roll", "pitch", "vx", "vy"),
          ("imu_used", "standing", "bad", "wheels_agree", "body_gyro_biases", "body_rates"),
          ("road_bank", "road_grade", "bank_steady", "grade_steady", "road_quiet", "anchored_s", "wheels_agree_s"),
          ("road_bank", "road_grade")),
    Stage("mass", ("mass_identification",), ("accel_bias", "pitch", "vx", "fx", "bias_identified_s"),
          ("mass_reopens", "bad", "imu_used", "ax_road", "ay_road", "delta", "gripping_count"),
          ("mass", "mass_converged", "accel_bias", "mass_identified", "bias_identified", "bias_identified_s",
           "mass_covariance_std"),
          ("mass",)),
    Stage("tires_and_road", ("cornering_stiffness", "road_friction"),
          ("velocity_settled", "fy_std", "cornering_prior_std", "cornering_stiffness", "cornering_stiffness_std",
           "road_friction", "road_friction_std"),
          ("anchored_s", "fx", "fy", "fz", "vx", "delta", "imu_used", "ax_road", "ay_road", "wheel_cog",
           "wheel_usable", "mass"),
          ("velocity_settled", "cornering_stiffness", "cornering_stiffness_valid", "cornering_identified",
           "rear_stiffness_for_use", "cornering_prior_std", "cornering_terms", "road_friction", "road_friction_valid",
           "friction_mu", "friction_identified", "friction_spread", "friction_model_std", "friction_age_s"),
          ("cornering_stiffness", "road_friction")),
    Stage("gnss_reference", ("gnss",), ("accel_bias", "bias_identified", "bias_identified_s", "estimate_std",
                                       "grade_offset_shed"),
          ("sample", "vx", "vy", "road_grade", "imu_used", "ax_road", "ay_road"),
          ("gnss_active", "gnss_implausible", "gnss_invalid", "grade_offset_shed")),
    Stage("outputs", ("uncertainty",), ("accel_bias", "bias_identified"),
          ("vx", "vy", "roll", "pitch", "fx", "fy", "fz", "mass", "mass_converged", "road_bank", "road_grade",
           "wheel_valid", "input_fault", "implausible", "noisy", "bad", "cornering_stiffness",
           "cornering_stiffness_valid", "road_friction", "road_friction_valid", "gyro_biases", "body_gyro_biases",
           "imu_used", "ax_road", "ay_road", "unexplained_rates", "vx_variance", "vx_blind_s", "axle_force_std",
           "yaw_moment_force",
           "mass_identified", "load_may_change", "mass_covariance_std", "bias_identified", "cornering_prior_std",
           "cornering_terms", "friction_identified", "friction_spread", "friction_model_std", "friction_age_s",
           "gyros_calibrated", "trim_moments", "fx_split", "mounting_angles", "mounting_std", "bias_identified_s",
           "gnss_active", "gnss_implausible", "gnss_invalid"),
          ("fy_std", "road_friction_std", "cornering_stiffness_std", "estimate_std")),
)

STEP_INPUT = "sample"  # the one field no stage writes: the step's sensor sample


def composition_problems(table: tuple[Stage, ...] = COMPOSITION) -> list[str]:
    """What is wrong with a composition table: a field read of the last step that no stage writes,
    a field read of this step before any stage has written it, a field two stages write, a field
    no stage of the table knows on the bus, an estimate a stage does not write. Empty when sound."""
    problems: list[str] = []
    known = set(BUS_FIELDS)
    writer: dict[str, str] = {}
    for stage in table:
        for name in stage.writes:
            if name in writer:
                problems.append(f"{stage.name} writes {name}, which {writer[name]} writes too")
            writer.setdefault(name, stage.name)
    written_before: set[str] = {STEP_INPUT}
    for stage in table:
        for name in (*stage.reads_last, *stage.reads_now, *stage.writes):
            if name not in known:
                problems.append(f"{stage.name}: {name} is not a field of the bus")
        problems += [f"{stage.name} reads {name} of the last step, which no stage writes"
                     for name in stage.reads_last if name not in writer]
        problems += [f"{stage.name} reads {name} of this step before any stage writes it"
                     for name in stage.reads_now if name not in written_before]
        problems += [f"{stage.name}: its estimate {name} is not among what it writes"
                     for name in stage.estimates if name not in stage.writes]
        written_before.update(stage.writes)
    return problems


# The estimates every step starts from: what the last step's output said (also after a reset, when
# the blocks are new and the outputs are the initial ones, or held through a recovery).
_OUTPUT_ESTIMATES = ("vx", "vy", "roll", "pitch", "fx", "fy", "fz", "mass", "road_bank", "road_grade", "road_friction",
                     "road_friction_std", "fy_std", "wheel_valid")


class StandstillDetector:
    """The car stands still: every wheel reads 0 and the accelerometer has been steady for
    ``STANDING_S``. (A car creeping away reads 0 on its toothed wheels too, but its a_x moves.)"""

    STANDING_S = 0.5  # how long the car must have stood still before the gyros are calibrated
    STANDING_AX_BAND = 0.2  # m/s², a few accelerometer noise σ
    STOPPED_WHEEL_RAD_S = 0.15  # a toothed wheel reads tooth / time since its last edge: no edge for ~1 s

    def __init__(self) -> None:
        self.ax_lowpass = LowPass(STANDSTILL_AX_CUTOFF_HZ)
        self.reset()

    def reset(self) -> None:
        self.ax_lowpass.reset(0.0)
        self.standing_s = 0.0
        self.wheels_stopped_s = 0.0  # how long the wheels have stood (a load change possible)

    def step(self, ax: float, omega: Sequence[float], dt: float) -> bool:
        """Whether the car stands, from a_x [m/s²] (its offset removed) and the wheel speeds [rad/s]."""
        settled = self.ax_lowpass.step(ax, dt)
        w = self.STOPPED_WHEEL_RAD_S
        stopped = abs(omega[0]) < w and abs(omega[1]) < w and abs(omega[2]) < w and abs(omega[3]) < w
        self.wheels_stopped_s = self.wheels_stopped_s + dt if stopped else 0.0
        if stopped and abs(ax - settled) < self.STANDING_AX_BAND:
            self.standing_s += dt
        else:
            self.standing_s = 0.0
        return self.standing_s >= self.STANDING_S


class IntegratedEstimator:
    """``reset()``, then ``step(sample, dt)`` once per sample (1–10 ms)."""

    # COMPOSITION's rows as functions of the class (set below the class)
    _runs: tuple[Callable[[IntegratedEstimator, StepBus, StepBus, float], None], ...]
    _publishers: tuple[Callable[[IntegratedEstimator, StepBus], None], ...]
    _recovery: tuple[tuple[tuple[str, ...], tuple[str, ...],
                           Callable[[IntegratedEstimator, StepBus], None] | None], ...]

    def __init__(self, params: EstimatorParameters | None = None) -> None:
        self.params = p = params or EstimatorParameters()
        v = p.vehicle
        # Inputs the car does not have (``sensor_set``): never read, substituted from the first step,
        # never flagged. A wheel is usable while neither its speed nor its torque (where the car
        # measures one) is bad; without the torques, F_x comes from the acceleration and the mass
        # stays the data sheet's.
        unavailable = self._unavailable = p.sensors.unavailable
        self._torques_available = torques = p.sensors.torques_available
        self._torque_bits = sum(1 << i for i in INPUT_TORQUE)
        self._wheel_bits = tuple(b & ~unavailable for b in _WHEEL_INPUT_BITS)
        self.guard = InputGuard(p.guard, unavailable)
        self.standstill = StandstillDetector()
        self.imu_mount = ImuMountCorrection((v.imu_position_x_m, v.imu_position_y_m, v.imu_position_z_m),
                                            (v.imu_mounting_roll_rad, v.imu_mounting_pitch_rad, v.imu_mounting_yaw_rad))
        self.imu_alignment = ImuAlignment(v.imu_mounting_angle_std_rad,
                                          body_angle_gain(v.mass_kg, v.roll_arm_m, v.roll_stiffness_n_m_per_rad),
                                          body_angle_gain(v.mass_kg, abs(v.pitch_arm_m), v.pitch_stiffness_n_m_per_rad))
        self._told_mounting = (v.imu_mounting_roll_rad, v.imu_mounting_pitch_rad, v.imu_mounting_yaw_rad)
        self.roll_pitch = RollPitchObserver(v, p.roll, p.pitch)
        self.longitudinal_force = (LongitudinalForceObserver(v, p.longitudinal_force) if torques
                                   else LongitudinalForceFromAcceleration(v))
        self.vertical_force = VerticalForceEstimator(v)
        self.lateral_force = LateralForceEstimator(v, p.lateral_force, LateralForceNoise.from_specification(
            p.sensor_spec, p.datasheet_spread.effective_radius_relative_std, p.datasheet_spread.inertia_relative_std,
            v.imu_position_std_m))
        velocity_noise = VelocityFilterNoise.from_specification(
            p.sensor_spec, p.datasheet_spread.effective_radius_relative_std,
            p.datasheet_spread.wheel_radius_spread_relative_std, p.guard.wheel_teeth, v.imu_position_std_m)
        self.longitudinal_velocity = LongitudinalVelocityKF(v, p.longitudinal_velocity, velocity_noise)
        self.lateral_velocity = LateralVelocityEstimator(v, p.lugre, p.lateral_velocity)
        self.road = RoadAngleObserver(p.bank, p.grade, p.road)
        self.mass_identification = MassIdentification(v, p.mass)
        self.gyro_calibration = StandstillGyroCalibration(p.gyro_calibration)
        self.cornering_stiffness = CorneringStiffnessIdentification(v, p.cornering, p.friction.prior)
        self.road_friction = RoadFrictionEstimator(v.wheelbase_m, static_wheel_loads(v), p.friction,
                                                   p.datasheet_spread.road_friction_std)
        # a car without a_x: its stand-in from every usable wheel (``sensor_health``)
        self.health = SensorHealthMonitor(v, p.health, p.guard.wheel_teeth, bool(unavailable & AX))
        self.single_track = SingleTrackReference(v, p.single_track)
        self.lateral_recovery = LateralFaultRecovery(p.single_track.min_speed_m_s)
        self.uncertainty = OutputUncertainty(v, p.sensor_spec, p.datasheet_spread, p.validity, p.error_model,
                                             unavailable)
        spec = p.sensor_spec
        self.gnss = GnssReference(p.gnss, v.effective_radius_m, p.datasheet_spread.effective_radius_relative_std,
                                  math.hypot(spec.accel_offset_std_m_s2, GRAVITY_M_S2 * v.imu_mounting_angle_std_rad),
                                  spec.gyro_offset_std_rad_s, spec.gyro_noise_density_rad_s_per_sqrt_hz)
        # the blocks' typed inputs, refilled by their stages each step
        self._body_angle_inputs = BodyAngleInputs()
        self._plausibility_inputs = PlausibilityInputs()
        self._lateral_velocity_inputs = LateralVelocityInputs()
        self._road_inputs = RoadAngleInputs()
        self._gnss_inputs = GnssReferenceInputs()
        self.reset()

    def reset(self) -> None:
        for name in {b for stage in COMPOSITION for b in stage.blocks}:
            getattr(self, name).reset()
        self.imu_mount.reset()
        v = self.params.vehicle
        cs = self.cornering_stiffness
        self.output = EstimatorOutput(mass=v.mass_kg, fz=static_wheel_loads(v), cornering_stiffness=(cs.front, cs.rear),
                                      road_friction=self.road_friction.mu)
        self._now, self._last = StepBus(), StepBus()
        for publish in self._publishers:
            publish(self, self._last)
        _load_estimates(self._last, self.output)
        self.time = 0.0
        self.arithmetic_recoveries = 0

    def step(self, sample: SensorSample, dt: float) -> EstimatorOutput:
        """Advance every block by one sample of ``dt`` seconds; return (and keep) the outputs.

        Never raises for a finite, positive ``dt``: an arithmetic failure inside a block (a defect;
        ``arithmetic_recoveries`` counts them) resets every block and holds the last outputs, as a
        non-finite output does."""
        return self.step_values(sample.as_list(), dt)

    def step_values(self, values: Sequence[float], dt: float) -> EstimatorOutput:
        """``step`` for the inputs as numbers in the interface's order (``interface.INPUT_NAMES``),
        as an FMU or a log holds them."""
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"step size dt={dt!r} must be finite and positive")
        try:
            now, last = self._now, self._last
            now.sample = values
            for run in self._runs:
                run(self, now, last, dt)
            self._now, self._last = last, now
            self.time += dt
            return self.output
        except ArithmeticError:
            held = self.output
            time, recoveries = self.time + dt, self.arithmetic_recoveries + 1
            self.reset()
            self.output, self.time, self.arithmetic_recoveries = held, time, recoveries
            _load_estimates(self._last, held)
            return self.output

    # -- the rows of COMPOSITION, in order --------------------------------------------------------
    def _input_guard(self, now: StepBus, last: StepBus, dt: float) -> None:
        guard = self.guard
        x = now.inputs = guard.step(now.sample, dt)
        now.wheel_speeds, now.wheel_torques = x[_WHEEL_SPEEDS], x[_TORQUES]
        fault = now.input_fault = guard.fault  # InputFault bits
        # every input invalid or frozen this step (one bit per input)
        now.invalid_inputs = ((fault | (fault >> FROZEN_SHIFT)) & _ALL_INPUTS) | self._unavailable
        now.guard_wheel_usable = guard.wheel_usable
        now.roll_rate_frozen_s = guard.frozen_for_s(INPUT_ROLL_RATE)
        now.pitch_rate_frozen_s = guard.frozen_for_s(INPUT_PITCH_RATE)

    def _standstill(self, now: StepBus, last: StepBus, dt: float) -> None:
        """Whether the car stands; driving off after the wheels have stood long enough for a load
        change reopens the mass identification (whatever the accelerometer reads: people getting
        in rock the body, and the standstill test's steady a_x fails while they do)."""
        standstill = self.standstill
        stood_s = standstill.wheels_stopped_s  # until this sample
        # The accelerometer's x offset, once the mass RLS has identified it (its intercept), is
        # taken out for every block but that RLS itself (which must keep seeing the raw signal).
        # Without it the grade is off by b_x / g (0.1 m/s² = 0.6°): grade and offset look alike
        # to a_x − v̇_x.
        now.standing = standstill.step(now.inputs[INPUT_AX] - last.accel_bias, now.wheel_speeds, dt)
        stopped_s = now.wheels_stopped_s = standstill.wheels_stopped_s
        gains = self.params.mass
        now.mass_reopens = stopped_s == 0.0 and gains.reopen_after_stop and stood_s >= gains.reopen_stop_s
        now.load_may_change = stopped_s >= gains.reopen_stop_s

    def _imu(self, now: StepBus, last: StepBus, dt: float) -> None:
        """``[a_x, a_y, a_z, p, q, r]`` with the identified a_x offset and the gyro biases found at
        standstill removed (the gyros read their biases there), the specific force moved from the
        IMU's mounting position to the COG (``imu_mounting``)."""
        x = now.inputs
        # the plausibility verdict of the last step; a gyro the car lacks reads 0 and calibrates to 0
        gyro_bad = (now.invalid_inputs | last.health_implausible) & ~self._unavailable
        gyro_ok = not gyro_bad & _GYROSCOPE
        p_rate, q_rate, r_rate = x[INPUT_ROLL_RATE], x[INPUT_PITCH_RATE], x[INPUT_YAW_RATE]
        biases = now.gyro_biases = self.gyro_calibration.step((p_rate, q_rate, r_rate), now.standing and gyro_ok, dt)
        p_bias, q_bias, r_bias = biases
        rates: Sequence[float] = (p_rate - p_bias, q_rate - q_bias, r_rate - r_bias)
        accel: Sequence[float] = (x[INPUT_AX], x[INPUT_AY], x[INPUT_AZ])
        mount = self.imu_mount
        if mount.rotation is not None:  # the IMU's axes turned into the body's
            rates, accel = mount.to_body(rates), mount.to_body(accel)
        now.accel_body = accel
        if mount.active:
            accel = mount.step(accel, rates, (not gyro_bad & _ROLL_RATE_BIT, not gyro_bad & _PITCH_RATE_BIT,
                                              not gyro_bad & _YAW_RATE_BIT), dt)
        now.imu = imu_sample(accel[0] - last.accel_bias, accel[1], accel[2], rates[0], rates[1], rates[2])
        now.gyros_calibrated = self.gyro_calibration.calibrated

    def _plausibility(self, now: StepBus, last: StepBus, dt: float) -> None:
        """The inputs the other sensors contradict (``sensor_health``), judged on the guard's
        inputs with the gyro biases removed, against the last step's estimates; every input to
        substitute, and the wheels still usable."""
        checked = list(now.inputs)
        imu = now.imu
        checked[_ACCELS] = now.accel_body  # in body axes, as the other sensors see the car
        checked[_GYROS] = imu[3:]
        invalid = now.invalid_inputs
        if not self._torques_available:  # the wheels are judged on the torques the forces stand for
            radius = self.params.vehicle.effective_radius_m
            fx = last.fx
            checked[_TORQUES] = (radius * fx[0], radius * fx[1], radius * fx[2], radius * fx[3])
            invalid &= ~self._torque_bits
        view = self._plausibility_inputs
        view.values, view.bad, view.usable = checked, invalid, now.guard_wheel_usable
        view.wheel_cog, view.wheel_gripping, view.yaw_rate = last.wheel_cog, last.wheel_gripping, imu.yaw_rate
        view.vx, view.vy, view.roll, view.pitch = last.vx, last.vy, last.roll, last.pitch
        view.model_rates, view.settled = last.model_rates, last.velocity_settled
        health = self.health
        implausible = now.implausible = health.step(view, dt) & ~self._unavailable
        now.health_implausible, now.noisy = health.implausible, health.noisy & ~self._unavailable
        bad = now.bad = now.invalid_inputs | implausible
        fl, fr, rl, rr = self._wheel_bits
        now.wheel_usable = (not bad & fl, not bad & fr, not bad & rl, not bad & rr)
        now.rear_wheel_yaw_rate = health.yaw_rate_substitute
        now.wheel_acceleration = health.wheel_acceleration

    def _imu_alignment(self, now: StepBus, last: StepBus, dt: float) -> None:
        """The mounting angles the accelerometer reveals about the told ones (``imu_alignment``),
        against the last body angles: outputs, with their σ, that a user types in as
        ``imu_mounting_*_rad`` for the next drive. The estimator does not act on them:

        - turning the readings by angles that move as they are learnt moves a_x and a_y under
          observers that have absorbed their offsets (the road angles, v̂_y's bank held through
          a maneuver); on three of the tuning set's logger-mounted slaloms (M3, worlds 101–103)
          the bank's 2σ coverage fell to 0.57 from 0.84;
        - splitting the grade's sum g(γ + θ_m) by the θ̂_m from a_z misled on a real car: on the
          comma2k19 RAV4 log the a_z slope reads θ̂_m = −3.4° ± 1.5° (its 10 s windows agreeing)
          while the grade's offset against the reference says +4°; a road's vertical geometry and
          a phone holder's sway read like a mounting in a_z.

        So the σ of the body and road angles carries the data sheet's mounting σ whole."""
        bad = now.bad
        delta = 0.0 if bad & STEERING else now.inputs[INPUT_STEERING] / self.params.vehicle.steering_ratio
        now.mounting_angles = self.imu_alignment.step(now.accel_body, last.roll, last.pitch, last.vx,
                                                      now.imu.yaw_rate, delta,
                                                      (not bad & AX, not bad & AY, not bad & AZ), dt)
        self._publish_imu_alignment(now)

    def _publish_imu_alignment(self, bus: StepBus) -> None:
        alignment = self.imu_alignment
        bus.mounting_angles, bus.mounting_std = alignment.angles, alignment.angle_std

    def _substitution(self, now: StepBus, last: StepBus, dt: float) -> None:
        """The IMU and the road-wheel angle with every bad channel replaced by its stand-in
        (``fault_substitution``), the road-plane a_x and a_y (``road_plane_specific_force``) of
        that IMU, and the single-track model's Δv_y since a lateral fault began.

        The single-track model follows the sound sensors first, so that it predicts through a
        yaw-rate or a_y fault from the car's state when the fault began."""
        imu, bad = now.imu, now.bad
        delta = now.inputs[INPUT_STEERING] / self.params.vehicle.steering_ratio
        ax_road, ay_road, _, _ = road_plane_specific_force(imu[0], imu[1], imu[2], last.roll, last.pitch)
        model = self.single_track
        model.step(delta, last.vx, imu.yaw_rate, ay_road, (not bad & YAW_RATE, not bad & AY), last.mass,
                   (last.cornering_identified, last.friction_mu), dt)
        recovery = self.lateral_recovery
        model_vy_change, model_yaw_change = recovery.restart(bool(bad & LATERAL), self.guard, bad, model, dt)
        if bad:
            usable = now.wheel_usable
            rear_yaw_rate = now.rear_wheel_yaw_rate if usable[2] and usable[3] else None
            substituted, delta = substitute_inputs(self.params.vehicle, bad, imu, delta, last,
                                                   recovery.yaw_rate(model_yaw_change, last.vx), rear_yaw_rate,
                                                   now.wheel_acceleration, last.model_rates,
                                                   all(usable) and self._torques_available)
            imu = imu_sample(*substituted)
            if bad & _ACCELEROMETER:
                ax_road, ay_road, _, _ = road_plane_specific_force(imu[0], imu[1], imu[2], last.roll, last.pitch)
        now.imu_used, now.delta, now.ax_road, now.ay_road = imu, delta, ax_road, ay_road
        now.model_vy_change = model_vy_change

    def _body_angles(self, now: StepBus, last: StepBus, dt: float) -> None:
        """Roll and pitch (thesis 3.1). Gyro biases are learnt only while the road observer sees
        the bank (roll) or grade (pitch) steady: a road turning the frame would otherwise be
        learnt as a bias (and then integrated into the road). While the car stands, the change of
        its body-axis a_x, a_y is the static trim of a load changed (unless the accelerometer is
        bad or substituted)."""
        imu, bad, view = now.imu_used, now.bad, self._body_angle_inputs
        view.roll_rate, view.pitch_rate, view.yaw_rate = imu.roll_rate, imu.pitch_rate, imu.yaw_rate
        view.ax, view.ay, view.mass = now.ax_road, now.ay_road, last.mass
        view.adapt_roll_bias, view.adapt_pitch_bias = last.bank_steady, last.grade_steady
        view.roll_rate_substituted, view.pitch_rate_substituted = bool(bad & ROLL_RATE), bool(bad & PITCH_RATE)
        view.roll_faulty_for_s, view.pitch_faulty_for_s = now.roll_rate_frozen_s, now.pitch_rate_frozen_s
        view.body_accel = (imu.ax, imu.ay)
        view.wheels_stopped = now.wheels_stopped_s > 0.0
        view.standing = now.standing and not bad & _ACCELEROMETER
        now.roll, now.pitch = self.roll_pitch.step(view, dt)
        self._publish_body_angles(now)

    def _publish_body_angles(self, bus: StepBus) -> None:
        rp = self.roll_pitch
        bus.trim_moments, bus.model_rates, bus.body_gyro_biases = rp.trim_moments, rp.model_rates, rp.gyro_biases
        bus.unexplained_rates, bus.body_rates = rp.unexplained_rates, rp.body_rates

    def _longitudinal_force(self, now: StepBus, last: StepBus, dt: float) -> None:
        """F_x per wheel: from the wheel torques (thesis 3.2.1), or, for a car that measures none,
        from the measured acceleration split by slip and layout."""
        force = self.longitudinal_force
        if isinstance(force, LongitudinalForceObserver):
            now.fx = tuple(force.step(now.wheel_speeds, now.wheel_torques, last.fz, dt, now.wheel_usable))
        else:
            now.fx = tuple(force.step(now.ax_road, last.fy, now.delta, last.vx, last.mass, last.fz, last.wheel_cog,
                                      dt))
        self._publish_longitudinal_force(now)

    def _publish_longitudinal_force(self, bus: StepBus) -> None:
        force = self.longitudinal_force
        if isinstance(force, LongitudinalForceFromAcceleration):
            bus.fx_split = (force.shares, force.share_std)
        else:
            bus.fx_split = None

    def _vertical_force(self, now: StepBus, last: StepBus, dt: float) -> None:
        imu = now.imu_used
        now.fz = tuple(self.vertical_force.step(imu.ax, imu.ay, imu.az, last.roll, last.pitch, last.mass,
                                                now.trim_moments))

    def _lateral_force(self, now: StepBus, last: StepBus, dt: float) -> None:
        force = self.lateral_force
        now.fy = tuple(force.step((now.ax_road, now.ay_road), now.imu_used.yaw_rate, now.delta, last.vx, last.fx,
                                  last.fz, last.mass, dt))
        self._publish_lateral_force(now)

    def _publish_lateral_force(self, bus: StepBus) -> None:
        force = self.lateral_force
        bus.axle_force_std, bus.yaw_moment_force = force.axle_force_std, force.yaw_moment_force

    def _longitudinal_velocity(self, now: StepBus, last: StepBus, dt: float) -> None:
        now.vx = self.longitudinal_velocity.step(now.ax_road, now.imu_used.yaw_rate, last.vy, last.road_grade,
                                                 (now.wheel_speeds, now.wheel_torques if self._torques_available
                                                  else None), now.delta, dt, now.wheel_usable)
        if now.standing:  # a car standing still moves at 0: a zero-velocity update
            now.vx = self.longitudinal_velocity.stand_still()
        self._publish_longitudinal_velocity(now)

    def _publish_longitudinal_velocity(self, bus: StepBus) -> None:
        lv = self.longitudinal_velocity
        bus.wheel_valid, bus.wheel_cog, bus.wheel_gripping = lv.wheel_valid, lv.wheel_cog, lv.gripping
        bus.gripping_count, bus.wheels_agree, bus.vx_variance = lv.gripping_count, lv.wheels_agree, lv.vx_variance
        bus.vx_blind_s = lv.blind_s

    def _lateral_velocity(self, now: StepBus, last: StepBus, dt: float) -> None:
        """v̂_y (thesis 3.3.2, with the rear-axle tire path); through a lateral fault predicted by
        the single-track model's change (``LateralFaultRecovery.kinematic_rate``)."""
        yaw_rate, lateral_bad = now.imu_used.yaw_rate, bool(now.bad & LATERAL)
        recovery = self.lateral_recovery
        restart, kinematic_rate = recovery.kinematic_rate(lateral_bad, last.vx, now.model_vy_change, dt)
        if restart is not None:
            self.lateral_velocity.reseed(restart)
        view = self._lateral_velocity_inputs
        view.ay_road, view.yaw_rate, view.vx, view.fy, view.fz = now.ay_road, yaw_rate, last.vx, last.fy, last.fz
        view.omega, view.delta, view.bank, view.grade = now.wheel_speeds, now.delta, last.road_bank, last.road_grade
        view.bank_observed = last.road_quiet
        view.rear_stiffness, view.rear_stiffness_relative_std = last.rear_stiffness_for_use
        fx, fy_std = last.fx, last.fy_std
        view.fx_rear, view.fy_rear_std = fx[2] + fx[3], fy_std[2] + fy_std[3]
        view.kinematic_rate, view.mu, view.mu_std = kinematic_rate, last.road_friction, last.road_friction_std
        vy = now.vy = self.lateral_velocity.step(view, dt)
        if not lateral_bad:
            recovery.record(vy, yaw_rate, self.single_track, dt)

    def _road_angles(self, now: StepBus, last: StepBus, dt: float) -> None:
        """Bank and grade (thesis 4.1). The grade's v̇_x needs the usable wheels to agree with each
        other for a while; the gyro biases the body-angle observer has found are sensor
        properties, removed here too (or the road angles would integrate them whenever their
        correction is switched off)."""
        # The first step starts from the estimator's initial output: no trend across it.
        anchored = now.anchored_s = last.anchored_s + dt if any(last.wheel_valid) and self.time > 0.0 else 0.0
        agree = now.wheels_agree and anchored > 0.0
        now.wheels_agree_s = last.wheels_agree_s + dt if agree else 0.0
        imu, bad, view = now.imu_used, now.bad, self._road_inputs
        roll_gyro_bias, pitch_gyro_bias = now.body_gyro_biases
        view.rates = (imu.roll_rate - roll_gyro_bias, imu.pitch_rate - pitch_gyro_bias, imu.yaw_rate)
        view.ax, view.ay, view.roll, view.pitch, view.body_rates = imu.ax, imu.ay, last.roll, last.pitch, now.body_rates
        view.vx, view.vy, view.anchored_s, view.wheels_stopped = last.vx, last.vy, now.wheels_agree_s, now.standing
        view.roll_rate_substituted, view.pitch_rate_substituted = bool(bad & ROLL_RATE), bool(bad & PITCH_RATE)
        now.road_bank, now.road_grade = self.road.step(view, dt)
        self._publish_road_angles(now)

    def _publish_road_angles(self, bus: StepBus) -> None:
        road = self.road
        bus.bank_steady, bus.grade_steady, bus.road_quiet = road.bank_steady, road.grade_steady, road.quiet

    def _mass(self, now: StepBus, last: StepBus, dt: float) -> None:
        """The mass (thesis 4.2.2), on the raw a_x (its RLS identifies the offset as its
        intercept). No mass information while any input is substituted: a held wheel force left
        out of the force sum moves the mass, the a_x offset and with it the grade."""
        identification = self.mass_identification
        if now.mass_reopens:
            identification.reopen()
        if now.bad & ~self._unavailable or not self._torques_available:
            now.mass = identification.mass
        else:
            imu = now.imu_used
            now.mass = identification.step((now.ax_road + last.accel_bias * math.cos(last.pitch), now.ay_road),
                                           imu.yaw_rate, now.delta, last.vx, last.fx, dt,
                                           gripping_wheels=now.gripping_count, pitch_rate=imu.pitch_rate)
        self._publish_mass(now)
        now.bias_identified_s = last.bias_identified_s + dt if now.bias_identified else 0.0

    def _publish_mass(self, bus: StepBus) -> None:
        identification = self.mass_identification
        bus.mass_converged, bus.accel_bias = identification.converged, identification.accel_bias
        bus.mass_identified, bus.bias_identified = identification.identified, identification.bias_identified
        bus.mass_covariance_std = identification.covariance_std()

    def _tires_and_road(self, now: StepBus, last: StepBus, dt: float) -> None:
        """The axles' cornering stiffness and the road friction, once v̂_x has settled on the
        wheels (a mid-drive start begins at v̂_x = 0)."""
        settled = now.velocity_settled = last.velocity_settled or now.anchored_s >= CORNERING_ANCHORED_S
        friction = self.road_friction
        if settled:
            # the last step's σ of the lateral forces: the regressor's noise
            cs, yaw_rate, fy_std, fz = self.cornering_stiffness, now.imu_used.yaw_rate, last.fy_std, now.fz
            # the stiffnesses' relative σ as the last step reported them
            stiffness_std = tuple(std / c if c > 0.0 else math.inf
                                  for std, c in zip(last.cornering_stiffness_std, last.cornering_stiffness))
            axle_loads = (fz[0] + fz[1], fz[2] + fz[3])
            cs.step(now.fy, now.delta, yaw_rate, now.vx, now.ax_road, now.ay_road, dt,
                    LinearRangeInputs((fy_std[0] + fy_std[1], fy_std[2] + fy_std[3]), axle_loads,
                                      (last.road_friction, last.road_friction_std), now.mass,
                                      (min(stiffness_std[0], 10.0), min(stiffness_std[1], 10.0))))
            fy = now.fy
            utilisation = max(abs(fy[0] + fy[1]) / max(axle_loads[0], 1.0),
                              abs(fy[2] + fy[3]) / max(axle_loads[1], 1.0))
            curvature_mu, curvature_std = cs.curvature_friction
            tires = TireEvidence(cs.identified, max(stiffness_std), curvature_mu, curvature_std, utilisation)
            now.road_friction = friction.step((now.fx, now.fy, now.fz), now.wheel_cog, now.vx, now.delta, yaw_rate,
                                              tires, now.wheel_usable, dt)
        else:
            now.road_friction = friction.mu
        self._publish_tires_and_road(now, last)

    def _publish_tires_and_road(self, bus: StepBus, last: StepBus | None = None) -> None:
        cs, friction = self.cornering_stiffness, self.road_friction
        bus.cornering_stiffness, bus.cornering_stiffness_valid = (cs.front, cs.rear), cs.valid
        bus.cornering_identified = cs.identified
        bus.rear_stiffness_for_use = cs.rear_for_use if self.params.lateral_velocity.axle_path else (0.0, 1.0)
        if cs.in_use:
            bus.cornering_terms = (cs.covariance_relative_std(), tuple(cs.attenuation), cs.unexplained_share,
                                   cs.datasheet_sensitivity(), cs.remembered_time)
            # the prior's σ is not read while the identification is in use: carried unchanged
            bus.cornering_prior_std = last.cornering_prior_std if last is not None else cs.prior_std()
        else:
            bus.cornering_terms, bus.cornering_prior_std = None, cs.prior_std()
        bus.road_friction_valid, bus.friction_mu = friction.valid, friction.mu
        if friction.from_curvature:  # the curvature fit's σ, its age since an axle last bent
            bus.friction_identified, bus.friction_spread = True, 0.0
            bus.friction_model_std, bus.friction_age_s = friction.curvature_std, friction.curvature_age_s
        else:
            bus.friction_identified, bus.friction_spread = friction.identified, friction.sample_spread
            bus.friction_model_std, bus.friction_age_s = friction.brush_model_std, friction.since_evidence

    def _gnss_reference(self, now: StepBus, last: StepBus, dt: float) -> None:
        """The receiver's solutions against this step's v̂_x, v̂_y and grade (``gnss_reference``);
        nothing without a receiver's values."""
        sample = now.sample
        # the a_x offset the grade has shed so far: the mass RLS's intercept is taken out of a_x at
        # once, but the grade observer settles on it at its own pace (``uncertainty``)
        settled = 1.0 - math.exp(-last.bias_identified_s / GRADE_SETTLE_S) if last.bias_identified else 0.0
        now.grade_offset_shed = last.accel_bias * settled
        offset_change = now.grade_offset_shed - last.grade_offset_shed
        if len(sample) > _GNSS_START:
            gains, imu, view = self.params.gnss, now.imu_used, self._gnss_inputs
            view.gnss, view.vx, view.vy, view.grade = sample[_GNSS_START:], now.vx, now.vy, now.road_grade
            view.ay = now.ay_road
            view.yaw_rate_substituted = bool(now.bad & YAW_RATE)
            sigma = last.estimate_std
            view.rates, view.sigma = (imu.roll_rate, imu.pitch_rate, imu.yaw_rate), (sigma[0], sigma[1], sigma[2])
            view.offset_change = offset_change
            view.straight = (abs(imu.yaw_rate) < gains.straight_yaw_rate_rad_s
                             and abs(now.ay_road) < gains.straight_lateral_accel_m_s2)
            # v̇_x: the road-plane a_x less gravity's share along the grade
            view.steady = abs(now.ax_road - GRAVITY_M_S2 * math.sin(now.road_grade)) < gains.steady_accel_m_s2
            self.gnss.step(view, dt)
        self._publish_gnss_reference(now)

    def _publish_gnss_reference(self, bus: StepBus) -> None:
        gnss = self.gnss
        bus.gnss_active, bus.gnss_implausible, bus.gnss_invalid = gnss.active, gnss.implausible, gnss.invalid

    def _outputs(self, now: StepBus, last: StepBus, dt: float) -> None:
        """The outputs by name; never a non-finite one (thesis 6.2); then the 1σ of every estimate
        and the validity flags derived from it (``uncertainty``)."""
        p_bias, q_bias, r_bias = now.gyro_biases
        roll_gyro_bias, pitch_gyro_bias = now.body_gyro_biases
        out = EstimatorOutput(
            vx=now.vx, vy=now.vy, roll=now.roll, pitch=now.pitch, fx=now.fx, fy=now.fy, fz=now.fz, mass=now.mass,
            mass_converged=now.mass_converged, road_bank=now.road_bank, road_grade=now.road_grade,
            wheel_valid=now.wheel_valid, input_fault=now.input_fault, input_implausible=now.implausible | now.noisy,
            estimate_degraded=bool(now.bad & ~self._unavailable), cornering_stiffness=now.cornering_stiffness,
            cornering_stiffness_valid=now.cornering_stiffness_valid, road_friction=now.road_friction,
            road_friction_valid=now.road_friction_valid,
            sensor_biases=(last.accel_bias, p_bias + roll_gyro_bias, q_bias + pitch_gyro_bias, r_bias),
            imu_mounting=_told_plus_learnt(self._told_mounting, now.mounting_angles))
        self._finite_or_recover(out, now, last)
        roll_unexplained, pitch_unexplained = now.unexplained_rates
        out = self.output = self.uncertainty.step(out, now.ax_road, now.ay_road,
                                                  (roll_unexplained, pitch_unexplained, now.imu_used.yaw_rate), now)
        now.fy_std, now.road_friction_std = out.fy_std, out.road_friction_std
        now.cornering_stiffness_std = out.cornering_stiffness_std
        now.estimate_std = (out.vx_std, out.vy_std, out.road_grade_std, out.sensor_bias_std[0])
        self._gnss_outputs(out, now, last)

    def _gnss_outputs(self, out: EstimatorOutput, now: StepBus, last: StepBus) -> None:
        """The GNSS reference's corrections of v_x, v_y and the grade, with their σ, and what it
        learnt; its fault bits. Without a receiver: the estimator's own, the rolling radius the
        data sheet's and the a_x total offset the mass identification's intercept."""
        gnss = self.gnss
        if now.gnss_active:
            vx, vy, grade = gnss.vx(out.vx), gnss.vy(out.vy), gnss.grade(out.road_grade)
            if math.isfinite(vx + vy + grade):
                out.vx_std = gnss.vx_std(out.vx, out.vx_std)
                out.vy_std = gnss.vy_std(out.vy_std)
                out.road_grade_std = gnss.grade_std(out.road_grade_std)
                out.vx, out.vy, out.road_grade = vx, vy, grade
            else:  # a defect: the receiver's filter starts again, the estimator's outputs stand
                gnss.reset()
        out.rolling_radius, out.rolling_radius_std = gnss.rolling_radius
        out.heading_offset, out.heading_offset_std = gnss.heading_offset
        out.ax_total_offset, out.ax_total_offset_std = gnss.ax_total_offset(
            last.accel_bias if last.bias_identified else None, out.sensor_bias_std[0])
        out.rolling_radius_valid, out.heading_offset_valid = gnss.flags()
        out.ax_total_offset_valid = 2.576 * out.ax_total_offset_std <= self.params.gnss.offset_valid_error_m_s2
        out.gnss_in_use = gnss.in_use
        if now.gnss_invalid:
            out.input_fault |= 1 << GNSS_FAULT_BIT
        if now.gnss_implausible:
            out.input_implausible |= now.gnss_implausible << GNSS_IMPLAUSIBLE_SHIFT

    def _finite_or_recover(self, out: EstimatorOutput, now: StepBus, last: StepBus) -> None:
        """Thesis 6.2: never a non-finite output. The blocks of a stage that produced one are reset
        (and publish their fresh state); its estimates hold the last step's."""
        # Fast path (every step): one sum is finite exactly when all its terms are (an overflow to
        # ±Inf is caught too); the stage-by-stage search runs only when something is not.
        total = out.vx + out.vy + out.roll + out.pitch + out.mass + out.road_bank + out.road_grade
        total += out.cornering_stiffness[0] + out.cornering_stiffness[1] + out.road_friction
        if math.isfinite(total + sum(out.fx) + sum(out.fy) + sum(out.fz)):
            return
        for names, blocks, publish in self._recovery:
            bad = False
            for name in names:
                value = getattr(out, name)
                values = value if isinstance(value, tuple) else (value,)
                if not all(math.isfinite(v) for v in values):
                    bad = True
                    setattr(out, name, getattr(last, name))
                    setattr(now, name, getattr(last, name))
            if bad:
                for block in blocks:
                    getattr(self, block).reset()
                if publish is not None:
                    publish(self, now)
        now.wheel_valid = out.wheel_valid  # the next step reads the outputs' verdicts, not a reset filter's


# The table, bound to the class (not to an instance: an instance's state holds only data, which the
# FMU's state serialises): each row's stage function, the publishers of the rows that have one, and
# per row with estimates its blocks and publisher for a recovery.
IntegratedEstimator._runs = tuple(getattr(IntegratedEstimator, f"_{stage.name}") for stage in COMPOSITION)
IntegratedEstimator._publishers = tuple(getattr(IntegratedEstimator, f"_publish_{stage.name}") for stage in COMPOSITION
                                        if hasattr(IntegratedEstimator, f"_publish_{stage.name}"))
IntegratedEstimator._recovery = tuple((stage.estimates, stage.blocks,
                                       getattr(IntegratedEstimator, f"_publish_{stage.name}", None))
                                      for stage in COMPOSITION if stage.estimates)


def _load_estimates(bus: StepBus, output: EstimatorOutput) -> None:
    """The estimates ``output`` holds, as the next step reads them of its last one."""
    for name in _OUTPUT_ESTIMATES:
        setattr(bus, name, getattr(output, name))


def _told_plus_learnt(told: tuple[float, float, float],
                      learnt: tuple[float, float, float]) -> tuple[float, float, float]:
    """The mounting angles: the data sheet's plus the small ones learnt about them (to first order)."""
    return told[0] + learnt[0], told[1] + learnt[1], told[2] + learnt[2]
