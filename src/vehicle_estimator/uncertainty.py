"""The 1σ of every estimate, and the validity flags derived from it.

Every output of the estimator gets a standard deviation in its own unit (``<output>_std``):

- from a block's own covariance where it has one: the velocity Kalman filter's P11, the
  lateral-force UKF's P of the axle forces, the mass RLS's P scaled by its residual σ_e, the
  cornering-stiffness RLS's with its errors-in-variables attenuation (``cornering_stiffness``);
- from an error model propagated through the block where it has none: the body angles (the 1-DOF
  roll and pitch model's steady gain, Eq. 3-5, times what the data sheet and the accelerometer
  leave open), the vertical forces (Eqs. 3-21…3-27 differentiated by the COG height, the mass and
  the accelerometer offsets), the longitudinal forces (the effective radius and the torque gain,
  F_x = (T − I_ω ω̇) / R_e), the road angles (the offsets over g, and the body angle they are
  taken relative to);
- always including what the sensors and the data sheet leave open (``SensorSpec``,
  ``DatasheetSpread``): with an IMU and wheel speeds only, a constant a_y offset and a constant bank
  give the same readings, so σ_bank never falls below σ_ay-offset / g; the a_x offset is separated
  from the grade only once the mass identification has found it as its intercept.

Each model is a sum of independent terms in quadrature, σ² = Σ (c_i f_i)²: the f_i are the
physical terms above, signals the estimator has, and each empirical c_i (``ErrorModelGains``: what
the physics leaves unexplained — the observers' transient lag, the tire models' error) was fitted
once on the tuning set by ``benchmarks/fit_uncertainty.py`` (non-negative least squares of the
squared errors on the squared terms, one parameter set for every car and world).

Validity flags. ``ValidityBounds`` declares, per flag, the error a user accepts; the flag is true
exactly when the estimate's 99 % interval (±2.576 σ) lies within it and the block's own gates
(converged, excited, a recent saturation) hold: a valid estimate has an error beyond its bound in
at most 1 % of the samples, if the σ is honest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import ClassVar, Protocol

from vehicle_common.checks import check_ranges

from .estimator_io import EstimatorOutput
from .interface import INPUT_AX, INPUT_AY
from .sensor_specification import SensorSpec
from .step_bus import CorneringTerms
from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["SensorSpec", "DatasheetSpread", "ValidityBounds", "ErrorModelGains", "OutputUncertainty", "BlockStates",
           "CONFIDENCE_99", "body_angle_gain", "quadrature"]

CONFIDENCE_99 = 2.576  # two-sided 99 % quantile of the normal distribution
# 1σ of the gripping wheels' acceleration as the stand-in of a missing a_x: the 0.1 s derivative's
# lag behind the body's jerk and the toothed wheels' timing noise (chosen on the tuning set: CAN-only
# runs' F_x 2σ coverage 0.90, ``benchmarks/bench_sensor_sets.py --set tuning``)
WHEEL_ACCELERATION_AS_AX_STD_M_S2 = 0.3
# How fast the grade settles once the a_x offset it held is identified and taken out: the grade
# observer's correction acts on quiet road only (chosen on the tuning set's logger-mounted M1
# worlds, whose grade took 15–25 s to shed a 0.05 rad offset)
GRADE_SETTLE_S = 15.0
# The heading a maneuver turns the car through between quiet stretches of road, over which the
# bank observer integrates the frame's roll rate (chosen on the tuning set's logger-mounted slaloms)
HEADING_SWING_RAD = 0.5


@dataclass(frozen=True)
class DatasheetSpread:
    """What the vehicle data sheet leaves open, 1σ relative to its value (defaults: a careful
    data sheet — the payload unknown, a K&C rig's stiffnesses), and the road-friction prior's
    spread (dry asphalt to snow)."""

    mass_relative_std: float = 0.10  # the unknown payload
    cog_height_relative_std: float = 0.03
    # of l_f (the wheelbase kept): the static axle loads' split, m g δl_f / L
    cog_position_relative_std: float = 0.03
    inertia_relative_std: float = 0.06
    roll_stiffness_relative_std: float = 0.09
    pitch_stiffness_relative_std: float = 0.09
    effective_radius_relative_std: float = 0.013  # of R_e, common to the four wheels
    # each wheel's rolling radius about their mean: tire wear, pressure, load (relative)
    wheel_radius_spread_relative_std: float = 0.0075
    road_friction_std: float = 0.3  # of the friction prior, before a tire has shown its peak
    # Where the payload sits about the data sheet's COG [m], along and across: the seats and the
    # boot of a passenger car lie from +0.3 m (front seats) to −1.5 m (boot) along, ±0.4 m across;
    # Eqs. 3-21…3-27 put the payload at the sheet's COG, so its moment goes into the wheels' split
    payload_position_x_std_m: float = 0.6
    payload_position_y_std_m: float = 0.35
    # the payload comes in items of about this mass [kg] (an occupant), each at its own place: their
    # moments add in quadrature, so n items of m each move the COG by σ √n m, not σ n m
    payload_item_mass_kg: float = 75.0
    # The road's own spread, for a car whose sensors cannot see it (no a_x: the grade; no a_y: the bank)
    road_grade_std_rad: float = 0.04
    road_bank_std_rad: float = 0.04

    RANGES = (("mass_relative_std", 0.0, 2.0), ("cog_height_relative_std", 0.0, 1.0),
              ("cog_position_relative_std", 0.0, 1.0),
              ("inertia_relative_std", 0.0, 1.0), ("roll_stiffness_relative_std", 0.0, 1.0),
              ("pitch_stiffness_relative_std", 0.0, 1.0), ("effective_radius_relative_std", 0.0, 0.5),
              ("wheel_radius_spread_relative_std", 0.0, 0.5),
              ("road_friction_std", 0.0, 2.0), ("road_grade_std_rad", 0.0, 0.5), ("road_bank_std_rad", 0.0, 0.5),
              ("payload_position_x_std_m", 0.0, 5.0), ("payload_position_y_std_m", 0.0, 2.0),
              ("payload_item_mass_kg", 1.0, 100000.0))

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "data-sheet uncertainty")


@dataclass(frozen=True)
class ValidityBounds:
    """The error each validity flag vouches for: true when ±2.576 σ lies within it."""

    mass_relative_error: float = 0.08  # mass_converged: |m̂ − m| within 8 % of m̂
    cornering_stiffness_relative_error: float = 0.3  # cornering_stiffness_valid: both axles within 30 %
    road_friction_error: float = 0.15  # road_friction_valid: |μ̂ − μ| within 0.15

    RANGES = (("mass_relative_error", 1e-4, 10.0), ("cornering_stiffness_relative_error", 1e-4, 10.0),
              ("road_friction_error", 1e-4, 10.0))

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "validity bound")


@dataclass(frozen=True)
class ErrorModelGains:
    """The error models' empirical coefficients (module docstring), fitted on the tuning set's world
    draws (``python benchmarks/fit_uncertainty.py --set tuning --worlds 2``: 24 runs, every rig);
    0 where a term explained nothing there."""

    # the error of v̇_x's model while the velocity filter trusts no wheel (every wheel slips: an
    # ice launch, locked wheels), which no Gaussian input model holds, integrated over that time [m/s²]
    vx_blind_accel_m_s2: float = 1.1
    vy_floor_m_s: float = 0.0074
    vy_per_accel_s: float = 0.14  # [m/s per m/s²] of |a_y|
    vy_per_sideslip_accel_s: float = 0.15  # [m/s per m/s²] of |a_y − ψ̇ v̂_x| (= |v̇_y|): transients
    # the body angles' static error is the data sheet's (the offsets, the stiffness, the payload's
    # moment: ``OutputUncertainty._body_angle_variances``); what the fit leaves is the road's rate
    roll_floor_rad: float = 0.0
    roll_per_unexplained_rate_s: float = 0.42  # [rad per rad/s] of the gyro rate the body model cannot explain
    pitch_floor_rad: float = 0.0
    pitch_per_unexplained_rate_s: float = 0.38
    fx_floor_n: float = 23.0
    fx_relative: float = 0.054  # the wheel-dynamics model's error, relative to |F_x|
    fy_floor_n: float = 0.0
    fy_relative: float = 0.19  # relative to the axle's |F_y|
    fy_per_yaw_moment: float = 0.29  # on I_zz |ψ̈| / L: the yaw-acceleration derivative's lag and noise
    # F_z's static error is the data sheet's (the COG's position, the payload's mass and place:
    # ``DatasheetSpread``); what the fit leaves is the suspension's dynamics
    fz_floor_n: float = 0.0
    fz_per_accel_kg: float = 45.0  # suspension dynamics [N per m/s²] of |a_x| + |a_y|
    # relative error of each axle's share of the lateral load transfer m H |a_y| / e: Eqs. 3-24…3-27
    # split it by the static load, a car by its axles' roll stiffness (anti-roll bars), not on the sheet
    fz_lateral_transfer_relative: float = 0.0
    # relative error of the load a static trim's moment moves (K θ₀ / L; the suspension's elastic
    # centre is not on the data sheet: a payload at the COG pitches a car whose axles differ)
    fz_per_trim_moment: float = 0.4
    # the mass's σ: the force's constant errors (the rolling radius, the torque gain; data sheet)
    # and the RLS's σ_e √P scaled for the regressor's errors, which are not white
    mass_covariance_scale: float = 2.6
    mass_floor_relative: float = 0.0  # while identifying
    mass_converged_floor_relative: float = 0.0  # once the stop rule has ended the identification
    road_floor_rad: float = 0.0061
    road_per_accel_rad_s2_per_m: float = 0.0  # [rad per m/s²] of the road-plane specific force
    friction_floor: float = 0.011  # a saturation sample's own error
    friction_per_s: float = 0.002  # growth [1/s] since the last saturation sample
    gyro_calibrated_std_rad_s: float = 3e-4  # a gyro bias found at standstill
    cornering_covariance_scale: float = 1.0  # on the RLS's relative σ
    cornering_attenuation_scale: float = 1.0  # on the errors-in-variables attenuation
    cornering_unexplained_scale: float = 0.2  # on the share of the slip difference the regression leaves
    cornering_floor_relative: float = 0.03  # the linear single-track model's own error (the tire's curvature)
    # A maneuver segment's own model error (the relaxation, the load transfer, the secant stiffness),
    # relative: k / t for the first seconds t of excitation the RLS remembers (an entry into a curve
    # can throw it 40 % off) and k / √t for the independent segments it averages after that
    cornering_young_relative_s: float = 0.2
    cornering_segment_relative_sqrt_s: float = 0.1

    RANGES: ClassVar[tuple[tuple[str, float, float], ...]] = ()  # every coefficient in [0, 1e6] (set below)

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "error-model gain")


ErrorModelGains.RANGES = tuple((f.name, 0.0, 1e6) for f in fields(ErrorModelGains))


def quadrature(*terms: float) -> float:
    """√(Σ t²): independent error terms combined."""
    return math.sqrt(sum(t * t for t in terms))


def body_angle_gain(mass_kg: float, arm_m: float, stiffness_n_m_per_rad: float) -> float:
    """The steady body angle per specific force [rad per m/s²] of the 1-DOF model of Eq. 3-3 with
    its gravity term, m H / (K − m g H) (Eq. 3-5): how an accelerometer offset enters roll or
    pitch."""
    return mass_kg * arm_m / (stiffness_n_m_per_rad - mass_kg * GRAVITY_M_S2 * arm_m)


class BlockStates(Protocol):
    """What the error models read of the blocks each step, by the names the composition's data bus
    (``step_bus.StepBus``) gives them, each published by its block."""

    vx_variance: float  # LongitudinalVelocityKF.vx_variance [(m/s)²]
    vx_blind_s: float  # LongitudinalVelocityKF.blind_s [s]
    axle_force_std: tuple[float, float]  # LateralForceEstimator.axle_force_std [N]
    yaw_moment_force: float  # LateralForceEstimator.yaw_moment_force [N]
    mass_identified: bool  # MassIdentification.identified
    load_may_change: bool  # stood long enough for a load change (the composition's standstill)
    mass_covariance_std: tuple[float, float]  # MassIdentification.covariance_std() [kg, m/s²]
    bias_identified: bool  # MassIdentification.bias_identified
    bias_identified_s: float  # for how long [s]
    cornering_prior_std: tuple[float, float]  # CorneringStiffnessIdentification.prior_std() [N/rad]
    # (covariance_relative_std(), attenuation, unexplained_share) once ``in_use``, else None
    cornering_terms: CorneringTerms | None
    friction_identified: bool  # RoadFrictionEstimator.identified
    friction_spread: float  # RoadFrictionEstimator.sample_spread
    friction_model_std: float  # RoadFrictionEstimator.brush_model_std
    friction_age_s: float  # RoadFrictionEstimator.since_evidence [s]
    gyros_calibrated: bool  # StandstillGyroCalibration.calibrated
    trim_moments: tuple[float, float]  # RollPitchObserver.trim_moments [N m]
    # LongitudinalForceFromAcceleration's (shares, share σ) for a car without torques, else None
    fx_split: tuple[tuple[float, ...], tuple[float, ...]] | None
    mounting_std: tuple[float, float, float]  # ImuAlignment.angle_std [rad]


class OutputUncertainty:
    """``reset()``, then ``step(...)`` once per estimator step after every block: fills the
    ``*_std`` fields of the step's ``EstimatorOutput`` and derives its validity flags.

    With ``record_terms`` set, ``terms`` keeps per output the last step's
    (fixed variance, features, ``ErrorModelGains`` names) with σ² = fixed + Σ (c_i f_i)²: what the
    fitting script fits the coefficients on."""

    def __init__(self, vehicle: VehicleModelParameters, sensors: SensorSpec, sheet: DatasheetSpread,
                 bounds: ValidityBounds, gains: ErrorModelGains, unavailable: int = 0) -> None:
        self.vehicle, self.sensors, self.sheet, self.bounds, self.gains = vehicle, sensors, sheet, bounds, gains
        # a car without a_x cannot see the grade, without a_y the bank: their σ is the road's own
        self._grade_unseen = bool(unavailable & 1 << INPUT_AX)
        # without a_x its stand-in is the wheels' acceleration: its error enters the forces it gives
        self._ax_substitute_std = WHEEL_ACCELERATION_AS_AX_STD_M_S2 if self._grade_unseen else 0.0
        self._bank_unseen = bool(unavailable & 1 << INPUT_AY)
        v = vehicle
        self._roll_gain = body_angle_gain(v.mass_kg, v.roll_arm_m, v.roll_stiffness_n_m_per_rad)
        self._pitch_gain = body_angle_gain(v.mass_kg, abs(v.pitch_arm_m), v.pitch_stiffness_n_m_per_rad)
        # the body's static angle per N m of a moment at rest (Eq. 3-5 with no acceleration)
        self._roll_compliance = 1.0 / (v.roll_stiffness_n_m_per_rad - v.mass_kg * GRAVITY_M_S2 * v.roll_arm_m)
        self._pitch_compliance = 1.0 / (v.pitch_stiffness_n_m_per_rad
                                        - v.mass_kg * GRAVITY_M_S2 * abs(v.pitch_arm_m))
        self._roll_relative = math.hypot(sheet.roll_stiffness_relative_std, sheet.cog_height_relative_std)
        self._pitch_relative = math.hypot(sheet.pitch_stiffness_relative_std, sheet.cog_height_relative_std)
        self._fx_sheet = math.hypot(sheet.effective_radius_relative_std, sensors.torque_gain_relative_std)
        # The mass regression's force F_x = (T − I_ω ω̇) / R_e (Eq. 4-29) carries the rolling radius's
        # error and the torque gain's, constant over a drive: 1/m̂ takes them whole, whatever the
        # samples. The gain's share is the driven axle's two wheels' mean (braking's four average more).
        self._force_relative = math.hypot(sheet.effective_radius_relative_std,
                                          sensors.torque_gain_relative_std / math.sqrt(2.0))
        wheelbase = v.wheelbase_m
        self._axle_share = v.static_axle_shares
        self._tracks = (v.track_front_m, v.track_rear_m)
        self._half_height_per_wheelbase = v.cog_height_m / (2.0 * wheelbase)
        self.record_terms = False
        self.grade_std_beyond_offset = 0.0  # the grade's σ without the a_x offset's term (set by ``step``)
        # the a_y channel's and the road-plane a_x's total offsets, set each step
        self._accel_y_std = self._road_accel_x_std = sensors.accel_offset_std_m_s2
        self._yaw_rate = 0.0  # this step's (``step``)
        self._payload_weight = 0.0  # this step's (``step``) [N]
        self._mounting_std = vehicle.imu_mounting_angle_std_rad
        # the a_x channel's whole offset before the mass identification finds it [m/s²]
        self._unidentified_x_std = math.hypot(sensors.accel_offset_std_m_s2, GRAVITY_M_S2 * self._mounting_std)
        # a roll gyro pitched by θ_m reads −θ_m ψ̇: the bank integrates θ_m times the heading turned
        # between quiet stretches of road
        self._bank_gyro_std = self._mounting_std * HEADING_SWING_RAD
        self.reset()

    def reset(self) -> None:
        self.terms: dict[str, tuple | None] = {}

    def step(self, out: EstimatorOutput, ax_road: float, ay_road: float, rates: tuple[float, float, float],
             blocks: BlockStates) -> EstimatorOutput:
        """Fill ``out``'s σ fields and validity flags from this step's road-plane specific forces,
        ``rates`` (the roll and pitch rates the 1-DOF body models cannot explain, low-passed: a
        road turning the body — and the yaw rate) and the blocks' states; ``out``'s flags
        enter as the blocks' own gates and can only be made stricter."""
        s, g = self.sensors, self.gains
        grav = GRAVITY_M_S2
        # The a_x channel's total offset: the accelerometer's and g times the mounting pitch — a_x
        # reads f_x − θ_m g, so a_x − v̇_x sees the sum g(γ + θ_m) and cannot split it — until the
        # mass RLS has identified the two together as its intercept. Likewise a_y's: its offset
        # and g φ_m, which a constant bank reads alike, and the cross-couplings ψ_m a_x, ψ_m a_y.
        # The mounting angles the data sheet leaves open, σ_m each (``imu_mounting_angle_std_rad``;
        # the online alignment reports what it learns, but the readings are not turned by it and
        # the road angles are not split by it: ``integrated._imu_alignment``).
        mount_std = self._mounting_std
        offset_x_std = s.accel_offset_std_m_s2
        if blocks.bias_identified:  # the intercept holds g θ_m too
            offset_x_std = min(offset_x_std, g.mass_covariance_scale * blocks.mass_covariance_std[1])
            # the grade the offset had moved settles on the identified one at the grade observer's pace
            settling = self._unidentified_x_std * math.exp(-blocks.bias_identified_s / GRADE_SETTLE_S)
            accel_x_std = quadrature(offset_x_std, ay_road * mount_std, settling)
        else:
            accel_x_std = quadrature(offset_x_std, grav * mount_std, ay_road * mount_std)
        self._road_accel_x_std = accel_x_std
        self._accel_y_std = quadrature(s.accel_offset_std_m_s2, grav * mount_std, ax_road * mount_std)
        out.imu_mounting_std = blocks.mounting_std
        self._yaw_rate = rates[2]
        self._identified(out, blocks)  # first: the body angles' and the forces' σ read the mass's
        # the payload's weight whose moment about the sheet's COG the body angles and F_z carry
        self._payload_weight = GRAVITY_M_S2 * self.payload_moment_mass(out)
        self._motion(out, ax_road, ay_road, rates, blocks, accel_x_std)
        self._forces(out, ax_road, ay_road, blocks, accel_x_std)
        # road angles: the offsets over g (a constant offset and a constant road angle give the
        # same readings), the body angle they are taken relative to, and the observers' own error
        road_floor2 = g.road_floor_rad ** 2
        out.road_bank_std = math.sqrt((self._accel_y_std / grav) ** 2 + out.roll_std ** 2 + road_floor2
                                      + self._bank_gyro_std ** 2
                                      + (g.road_per_accel_rad_s2_per_m * ay_road) ** 2)
        # the grade's σ beyond the a_x channel's offset (what a GNSS flight path leaves to the grade)
        grade_rest2 = out.pitch_std ** 2 + road_floor2 + (g.road_per_accel_rad_s2_per_m * ax_road) ** 2
        self.grade_std_beyond_offset = math.sqrt(grade_rest2)
        out.road_grade_std = math.sqrt((accel_x_std / grav) ** 2 + out.pitch_std ** 2 + road_floor2
                                       + (g.road_per_accel_rad_s2_per_m * ax_road) ** 2)
        if self._grade_unseen:
            out.road_grade_std = math.hypot(out.road_grade_std, self.sheet.road_grade_std_rad)
        if self._bank_unseen:
            out.road_bank_std = math.hypot(out.road_bank_std, self.sheet.road_bank_std_rad)
        gyro_std = min(g.gyro_calibrated_std_rad_s if blocks.gyros_calibrated else s.gyro_offset_std_rad_s,
                       s.gyro_offset_std_rad_s)
        out.sensor_bias_std = (offset_x_std, gyro_std, gyro_std, gyro_std)
        if self.record_terms:
            self.terms = self._terms(out, ax_road, ay_road, rates, blocks, accel_x_std)
        self._flags(out)
        return out

    def _motion(self, out: EstimatorOutput, ax_road: float, ay_road: float, rates: tuple[float, float, float],
                blocks: BlockStates, accel_x_std: float) -> None:
        """σ of v_x, v_y, roll and pitch."""
        g = self.gains
        # v_x: the consider filter's P11, which carries the wheels' radii and the accelerometer's
        # scale error (``LongitudinalVelocityKF``)
        out.vx_std = math.sqrt(blocks.vx_variance + (g.vx_blind_accel_m_s2 * blocks.vx_blind_s) ** 2)
        # v_y: an observer without a covariance; its error grows with the lateral excitation
        sideslip_accel = ay_road - rates[2] * out.vx  # v̇_y of the kinematics (Eq. 3-61)
        out.vy_std = math.sqrt(g.vy_floor_m_s ** 2 + (g.vy_per_accel_s * ay_road) ** 2
                               + (g.vy_per_sideslip_accel_s * sideslip_accel) ** 2)
        # roll and pitch: the model's steady gain (Eq. 3-5) times the offsets, the data sheet's
        # stiffness and COG height on the angle, and the gyro rate the body model cannot explain
        # (a road turning the body, which the observer follows only through its correction)
        roll_fixed, pitch_fixed = self._body_angle_variances(out, accel_x_std)
        out.roll_std = math.sqrt(roll_fixed + g.roll_floor_rad ** 2 + (g.roll_per_unexplained_rate_s * rates[0]) ** 2)
        out.pitch_std = math.sqrt(pitch_fixed + g.pitch_floor_rad ** 2
                                  + (g.pitch_per_unexplained_rate_s * rates[1]) ** 2)

    def _body_angle_variances(self, out: EstimatorOutput, accel_x_std: float) -> tuple[float, float]:
        """The roll and pitch variances the data sheet and the sensors set: the offsets through the
        model's steady gain (Eq. 3-5), the stiffness's and COG height's spread on the angle, and the
        payload's static moment about the sheet's COG (Δm g σ_y, Δm g σ_x), which leans the body by
        the moment over the stiffness: the model, which knows one load at the COG, never sees it."""
        roll_offset = self._accel_y_std * self._roll_gain
        roll_sheet = self._roll_relative * out.roll
        payload_weight = self._payload_weight
        roll_payload = payload_weight * self.sheet.payload_position_y_std_m * self._roll_compliance
        pitch_offset = accel_x_std * self._pitch_gain
        pitch_sheet = self._pitch_relative * out.pitch
        pitch_payload = payload_weight * self.sheet.payload_position_x_std_m * self._pitch_compliance
        return (roll_offset ** 2 + roll_sheet ** 2 + roll_payload ** 2,
                pitch_offset ** 2 + pitch_sheet ** 2 + pitch_payload ** 2)

    def _identified(self, out: EstimatorOutput, blocks: BlockStates) -> None:
        """σ of the mass, the cornering stiffnesses and the road friction."""
        d, g = self.sheet, self.gains
        mass = out.mass
        # mass: the prior's spread (the unknown payload) until the RLS has its own estimate, and
        # again from a stop long enough for a load change until the RLS has re-identified it
        nominal_std = d.mass_relative_std * self.vehicle.mass_kg
        if blocks.mass_identified and not blocks.load_may_change:
            rls_std = g.mass_covariance_scale * blocks.mass_covariance_std[0]
            floor = (g.mass_converged_floor_relative if out.mass_converged else g.mass_floor_relative) * mass
            force = self._force_relative * mass
            out.mass_std = min(nominal_std, math.sqrt(rls_std * rls_std + force * force + floor * floor))
        else:
            out.mass_std = nominal_std
        # cornering stiffness: the prior's until the identification is in use, then its RLS
        # covariance, its errors-in-variables attenuation, the share of y it leaves unexplained, the
        # model error of the excitation it remembers, and the data sheet's errors in the axle forces'
        # split (``CorneringStiffnessIdentification.datasheet_sensitivity``) and the mass's
        if blocks.cornering_terms is None:
            out.cornering_stiffness_std = blocks.cornering_prior_std
        else:
            relative = self.cornering_relative_std(blocks.cornering_terms, out.mass_std / mass if mass > 0.0 else 1.0,
                                                   self.payload_moment_mass(out) / mass if mass > 0.0 else 0.0)
            out.cornering_stiffness_std = (out.cornering_stiffness[0] * relative[0],
                                           out.cornering_stiffness[1] * relative[1])
        # road friction: the prior's spread until a tire has shown its peak
        if blocks.friction_identified:
            age = g.friction_per_s * blocks.friction_age_s if g.friction_per_s > 0.0 else 0.0  # (0 · ∞)
            out.road_friction_std = min(d.road_friction_std, quadrature(g.friction_floor, blocks.friction_model_std,
                                                                        blocks.friction_spread, age))
        else:
            out.road_friction_std = d.road_friction_std

    def _forces(self, out: EstimatorOutput, ax_road: float, ay_road: float, blocks: BlockStates,
                accel_x_std: float) -> None:
        """σ of the tire forces: F_z from Eqs. 3-21…3-27 differentiated by H, m and the offsets;
        F_y from the UKF's covariance, the model's error, the mass and the a_y offset, split as
        the force (Eqs. 3-47…3-50); F_x from the radius, the torque gain and the wheel model."""
        g = self.gains
        mass = out.mass
        mass_relative = out.mass_std / mass if mass > 0.0 else 1.0
        accel_y_std = self._accel_y_std
        lateral_accel_std = self.lateral_accel_std(self._yaw_rate, blocks.yaw_moment_force)
        abs_ax, abs_ay = abs(ax_road), abs(ay_road)
        longitudinal = mass * abs_ax * self._half_height_per_wheelbase  # load transfer per wheel
        longitudinal_offset = mass * accel_x_std * self._half_height_per_wheelbase
        dynamic = g.fz_per_accel_kg * (abs_ax + abs_ay)
        fz_floor2 = g.fz_floor_n ** 2 + dynamic * dynamic
        fx_relative2 = self._fx_sheet ** 2 + g.fx_relative ** 2
        fx_floor2 = g.fx_floor_n ** 2
        # I_zz ψ̈ / L splits the axle forces (Eq. 3-41 row 3): the yaw inertia's spread and the
        # derivative's error
        yaw_moment2 = (g.fy_per_yaw_moment ** 2 + self.sheet.inertia_relative_std ** 2) * blocks.yaw_moment_force ** 2
        h_rel = self.sheet.cog_height_relative_std
        roll_moment, pitch_moment = blocks.trim_moments
        trim_pitch = g.fz_per_trim_moment * abs(pitch_moment) / (2.0 * self.vehicle.wheelbase_m)  # per wheel
        payload_weight = self._payload_weight
        # the payload's moment about the sheet's COG (``DatasheetSpread.payload_position_*``), per wheel
        payload_pitch = payload_weight * self.sheet.payload_position_x_std_m / (2.0 * self.vehicle.wheelbase_m)
        # the empty car's COG along: the axles' static split
        cog_split = (GRAVITY_M_S2 * mass * self.sheet.cog_position_relative_std * self.vehicle.cog_to_front_axle_m
                     / (2.0 * self.vehicle.wheelbase_m))
        fz, fy, fx = out.fz, out.fy, out.fx
        fz_std, fy_std, fx_std = [0.0] * 4, [0.0] * 4, [0.0] * 4
        for axle in (0, 1):
            axle_mass = mass * self._axle_share[axle]
            track = self._tracks[axle]
            lateral = axle_mass * self.vehicle.cog_height_m / track
            transfer = h_rel * (longitudinal + lateral * abs_ay)
            trim_roll = g.fz_per_trim_moment * self._axle_share[axle] * abs(roll_moment) / track
            payload_roll = payload_weight * self._axle_share[axle] * self.sheet.payload_position_y_std_m / track
            distribution = g.fz_lateral_transfer_relative * mass * self.vehicle.cog_height_m * abs_ay / track
            offsets2 = (longitudinal_offset ** 2 + (lateral * accel_y_std) ** 2 + trim_pitch ** 2 + trim_roll ** 2
                        + payload_pitch ** 2 + payload_roll ** 2 + distribution ** 2 + cog_split ** 2)
            axle_fy = fy[2 * axle] + fy[2 * axle + 1]
            ukf = blocks.axle_force_std[axle]  # the filter's own: its noise is the sensors' (lateral_force_ukf)
            relative = math.hypot(g.fy_relative, mass_relative) * axle_fy
            axle_fy_std = math.sqrt(ukf * ukf + relative * relative + (axle_mass * lateral_accel_std) ** 2
                                    + yaw_moment2)
            axle_load = fz[2 * axle] + fz[2 * axle + 1]
            for w in (2 * axle, 2 * axle + 1):
                load = fz[w]
                weight = mass_relative * load
                fz_std[w] = math.sqrt(transfer * transfer + weight * weight + offsets2 + fz_floor2)
                share = load / axle_load if axle_load > 1.0 else 0.5
                fy_std[w] = math.hypot(share * axle_fy_std, g.fy_floor_n)
                fx_std[w] = math.sqrt(fx_floor2 + fx_relative2 * fx[w] * fx[w])
        if blocks.fx_split is not None:  # no torques: the acceleration's total, split by slip or layout
            fx_std = self._split_force_std(out, ax_road, accel_x_std, blocks.fx_split)
        out.fx_std, out.fy_std, out.fz_std = tuple(fx_std), tuple(fy_std), tuple(fz_std)

    def _split_force_std(self, out: EstimatorOutput, ax_road: float, accel_x_std: float,
                         split: tuple[tuple[float, ...], tuple[float, ...]]) -> list[float]:
        """σ of F_x,i = s_i T for a car without wheel torques, T = m f_x + drag + …: the total's σ
        (the mass's spread times f_x, the mass times the a_x offset and the wheel model's error)
        carried by the wheel's share, and the share's own σ carried by the total."""
        g = self.gains
        total = sum(out.fx)
        accel_std = math.hypot(accel_x_std, self._ax_substitute_std)
        total_std = math.sqrt((out.mass_std * ax_road) ** 2 + (out.mass * accel_std) ** 2
                              + (g.fx_relative * total) ** 2 + (2.0 * g.fx_floor_n) ** 2)
        shares, share_std = split
        return [math.hypot(share * total_std, std * total) for share, std in zip(shares, share_std)]

    def payload_moment_mass(self, out: EstimatorOutput) -> float:
        """The mass [kg] whose moment a payload at an unknown place exerts, per metre of the place's
        σ: the payload above the data sheet's mass, Δm = √E[Δm²] (the identified m̂ − m_sheet and the
        mass's own σ in quadrature), in items of m_item each at its own place (their moments add in
        quadrature: √(Δm m_item) for more than one item)."""
        payload = math.hypot(out.mass - self.vehicle.mass_kg, out.mass_std)
        item = self.sheet.payload_item_mass_kg
        return payload if payload <= item else math.sqrt(payload * item)

    def cornering_sheet_variance(self, terms, mass_relative: float, payload_share: float) -> tuple[float, float]:
        """The cornering stiffnesses' relative variance, front and rear, from the data sheet: its
        yaw inertia's and COG position's errors through the regression (their sensitivities in
        ``terms``), the COG moved by a payload at an unknown place (``payload_share`` of the mass
        per metre of the place's σ, ``payload_moment_mass``), and the mass's relative σ."""
        d = self.sheet
        (inertia_f, inertia_r), (cog_f, cog_r) = terms[3]
        cog_std = math.hypot(d.cog_position_relative_std * self.vehicle.cog_to_front_axle_m,
                             d.payload_position_x_std_m * payload_share)
        inertia = d.inertia_relative_std
        mass2 = mass_relative * mass_relative
        return ((inertia * inertia_f) ** 2 + (cog_std * cog_f) ** 2 + mass2,
                (inertia * inertia_r) ** 2 + (cog_std * cog_r) ** 2 + mass2)

    def cornering_relative_std(self, terms, mass_relative: float, payload_share: float) -> tuple[float, float]:
        """The cornering stiffnesses' relative 1σ, front and rear, from the identification's
        ``BlockStates.cornering_terms`` (the terms of ``ErrorModelGains``) and the data sheet's."""
        g = self.gains
        (rls_f, rls_r), (att_f, att_r), unexplained, _, remembered = terms
        t = max(remembered, 1e-3)
        model2 = ((g.cornering_unexplained_scale * unexplained) ** 2 + g.cornering_floor_relative ** 2
                  + (g.cornering_young_relative_s / t) ** 2 + g.cornering_segment_relative_sqrt_s ** 2 / t)
        sheet_f, sheet_r = self.cornering_sheet_variance(terms, mass_relative, payload_share)
        cov, att = g.cornering_covariance_scale, g.cornering_attenuation_scale
        return (math.sqrt((cov * rls_f) ** 2 + (att * att_f) ** 2 + model2 + sheet_f),
                math.sqrt((cov * rls_r) ** 2 + (att * att_r) ** 2 + model2 + sheet_r))

    def lateral_accel_std(self, yaw_rate: float, yaw_moment_force: float) -> float:
        """1σ [m/s²] of the road-plane a_y the blocks use, beyond its noise: the channel's offset
        (and mounting roll) and the IMU lever arm's error δ, which reads ψ̈ δ_x − ψ̇² δ_y
        (ψ̈ = L ``yaw_moment_force`` / I_zz); constant over a drive, the same in every sample."""
        v = self.vehicle
        yaw_accel = yaw_moment_force * v.wheelbase_m / v.yaw_inertia_kg_m2
        lever = v.imu_position_std_m * math.hypot(yaw_accel, yaw_rate * yaw_rate)
        return math.hypot(self._accel_y_std, lever)

    def _flags(self, out: EstimatorOutput) -> None:
        """Each flag: the block's gates, and the 99 % interval within the declared bound."""
        b = self.bounds
        out.mass_converged = out.mass_converged and CONFIDENCE_99 * out.mass_std <= b.mass_relative_error * out.mass
        front, rear = out.cornering_stiffness
        std_front, std_rear = out.cornering_stiffness_std
        bound = b.cornering_stiffness_relative_error / CONFIDENCE_99
        out.cornering_stiffness_valid = (out.cornering_stiffness_valid and std_front <= bound * front
                                         and std_rear <= bound * rear)
        out.road_friction_valid = (out.road_friction_valid
                                   and CONFIDENCE_99 * out.road_friction_std <= b.road_friction_error)

    def _terms(self, out: EstimatorOutput, ax_road: float, ay_road: float, rates: tuple[float, float, float],
               blocks: BlockStates, accel_x_std: float) -> dict[str, tuple | None]:
        """Per output (fixed variance, features, their ``ErrorModelGains`` names): the models above
        with the empirical coefficients taken out."""
        d, g = self.sheet, self.gains
        grav, mass = GRAVITY_M_S2, out.mass
        abs_ax, abs_ay = abs(ax_road), abs(ay_road)
        accel_y_std = self._accel_y_std
        lateral_accel_std = self.lateral_accel_std(self._yaw_rate, blocks.yaw_moment_force)
        roll_fixed, pitch_fixed = self._body_angle_variances(out, accel_x_std)
        mass_rls = blocks.mass_covariance_std[0]
        # the mass only where the RLS's σ is reported (not the prior's); the stop rule picks the floor
        rls_reported = (blocks.mass_identified and not blocks.load_may_change
                        and out.mass_std < d.mass_relative_std * self.vehicle.mass_kg)
        converged = out.mass_converged  # the block's own gate (``_flags`` runs after)
        terms: dict[str, tuple | None] = {
            "vx": (blocks.vx_variance, (blocks.vx_blind_s,), ("vx_blind_accel_m_s2",)),
            "vy": (0.0, (1.0, abs_ay, abs(ay_road - rates[2] * out.vx)),
                   ("vy_floor_m_s", "vy_per_accel_s", "vy_per_sideslip_accel_s")),
            "roll": (roll_fixed, (1.0, rates[0]), ("roll_floor_rad", "roll_per_unexplained_rate_s")),
            "pitch": (pitch_fixed, (1.0, rates[1]), ("pitch_floor_rad", "pitch_per_unexplained_rate_s")),
            "mass": ((self._force_relative * mass) ** 2,
                     (mass_rls, 0.0 if converged else mass, mass if converged else 0.0),
                     ("mass_covariance_scale", "mass_floor_relative", "mass_converged_floor_relative"))
            if rls_reported else None,
            "road_bank": ((accel_y_std / grav) ** 2 + out.roll_std ** 2, (1.0, abs_ay),
                          ("road_floor_rad", "road_per_accel_rad_s2_per_m")),
            "road_grade": ((self._road_accel_x_std / grav) ** 2 + out.pitch_std ** 2, (1.0, abs_ax),
                           ("road_floor_rad", "road_per_accel_rad_s2_per_m")),
            "road_friction": (blocks.friction_spread ** 2 + blocks.friction_model_std ** 2,
                              (1.0, min(blocks.friction_age_s, 1e3)), ("friction_floor", "friction_per_s"))
            if blocks.friction_identified else None,
        }
        if blocks.cornering_terms is not None:
            names = ("cornering_covariance_scale", "cornering_attenuation_scale", "cornering_unexplained_scale",
                     "cornering_floor_relative", "cornering_young_relative_s", "cornering_segment_relative_sqrt_s")
            (rls_f, rls_r), (att_f, att_r), unexplained, _, remembered = blocks.cornering_terms
            t = max(remembered, 1e-3)
            sheet = self.cornering_sheet_variance(blocks.cornering_terms, out.mass_std / mass if mass > 0.0 else 1.0,
                                                  self.payload_moment_mass(out) / mass if mass > 0.0 else 0.0)
            for name, c, rls, att, fixed in (("front", out.cornering_stiffness[0], rls_f, att_f, sheet[0]),
                                             ("rear", out.cornering_stiffness[1], rls_r, att_r, sheet[1])):
                terms[f"cornering_stiffness_{name}"] = (c * c * fixed, (c * rls, c * att, c * unexplained, c, c / t,
                                                                       c / math.sqrt(t)), names)
        mass_relative = out.mass_std / mass if mass > 0.0 else 1.0
        fz_floor2 = g.fz_floor_n ** 2 + (g.fz_per_accel_kg * (abs_ax + abs_ay)) ** 2
        for w in range(4):
            axle = w // 2
            axle_load = out.fz[2 * axle] + out.fz[2 * axle + 1]
            share = out.fz[w] / axle_load if axle_load > 1.0 else 0.5
            axle_fy = out.fy[2 * axle] + out.fy[2 * axle + 1]
            axle_mass = mass * self._axle_share[axle]
            terms[f"fx_{w}"] = ((self._fx_sheet * out.fx[w]) ** 2, (1.0, abs(out.fx[w])), ("fx_floor_n", "fx_relative"))
            terms[f"fy_{w}"] = (share ** 2 * ((mass_relative * axle_fy) ** 2 + (axle_mass * lateral_accel_std) ** 2
                                              + (d.inertia_relative_std * blocks.yaw_moment_force) ** 2
                                              + blocks.axle_force_std[axle] ** 2),
                                (share * abs(axle_fy), 1.0, share * abs(blocks.yaw_moment_force)),
                                ("fy_relative", "fy_floor_n", "fy_per_yaw_moment"))
            transfer = mass * self.vehicle.cog_height_m * abs_ay / self._tracks[axle]
            terms[f"fz_{w}"] = (out.fz_std[w] ** 2 - fz_floor2 - (g.fz_lateral_transfer_relative * transfer) ** 2,
                                (1.0, abs_ax + abs_ay, transfer),
                                ("fz_floor_n", "fz_per_accel_kg", "fz_lateral_transfer_relative"))
        return terms
