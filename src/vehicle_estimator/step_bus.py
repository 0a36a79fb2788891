"""The data bus of the integrated step: every value a stage of ``IntegratedEstimator`` publishes.

Each field has one writing stage (``integrated.COMPOSITION`` names it); a stage reads the fields
it declares, either of the previous step (``last``: the thesis's parallel scheme, section 1.3,
where block k uses the others' outputs of step k−1) or of the current step (``now``: where the
thesis's order has a block use another's output of the same step, as the road observer uses this
step's body angles). Two buses are kept and swapped after each step, so every stage writes every
field it owns on every step, also when its block skips the step.

Estimates keep the interface's names (``vx``, ``fz``, ``road_bank`` …; wheel tuples in fl, fr, rl,
rr order); the blocks' states are named after what they hold. SI units throughout, ISO 8855 axes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields

from .estimator_io import ImuSample

# CorneringStiffnessIdentification's σ terms: the covariance's and the attenuation's relative σ, the
# unexplained share, the data-sheet sensitivities and the remembered excitation time [s]
CorneringTerms = tuple[tuple[float, float], tuple[float, ...], float, tuple[tuple[float, float], tuple[float, float]],
                       float]

__all__ = ["StepBus", "BUS_FIELDS"]

_WHEELS4 = (0.0, 0.0, 0.0, 0.0)
_TRUE4 = (True, True, True, True)


@dataclass(slots=True)
class StepBus:
    """One step's published values (module docstring); the defaults are a car at rest, never used
    before a stage has written them (``IntegratedEstimator.reset`` publishes every block)."""

    # the step's input: the sensor sample's numbers in the interface's order
    sample: Sequence[float] = ()
    # input guard: the cleaned inputs (invalid ones held) in the interface's order, the wheel
    # speeds [rad/s] and torques [N m] among them, the ``input_fault`` bits, the inputs invalid or
    # frozen (one bit per input), wheels with a valid speed and torque, how long the roll and pitch
    # gyros have been frozen [s]
    inputs: list[float] = field(default_factory=list)
    wheel_speeds: list[float] = field(default_factory=lambda: [0.0] * 4)
    wheel_torques: list[float] = field(default_factory=lambda: [0.0] * 4)
    input_fault: int = 0
    invalid_inputs: int = 0
    guard_wheel_usable: list[bool] | tuple[bool, ...] = _TRUE4
    roll_rate_frozen_s: float = 0.0
    pitch_rate_frozen_s: float = 0.0
    # standstill: the car stands (gyros calibrate), how long the wheels have stood [s], a stop long
    # enough for a load change has just ended (the mass identification reopens), the wheels have
    # stood that long (a load may be changing)
    standing: bool = False
    wheels_stopped_s: float = 0.0
    mass_reopens: bool = False
    load_may_change: bool = False
    # the IMU with the identified a_x offset and the standstill gyro biases removed, moved to the
    # COG; the standstill gyro biases (roll, pitch, yaw) [rad/s]; calibrated at least once
    imu: ImuSample = ImuSample()
    accel_body: Sequence[float] = (0.0, 0.0, 0.0)  # the accelerometer turned into body axes, at the IMU
    # the online alignment: the learnt mounting angles about the told ones, roll, pitch, yaw, and their σ [rad]
    mounting_angles: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mounting_std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gyro_biases: Sequence[float] = (0.0, 0.0, 0.0)
    gyros_calibrated: bool = False
    # plausibility tests: inputs the others contradict, noisy inputs, every input to substitute
    # (invalid, frozen or implausible), usable wheels, the rear wheels' yaw rate and the gripping
    # wheels' acceleration as stand-ins
    implausible: int = 0
    health_implausible: int = 0
    noisy: int = 0
    bad: int = 0
    wheel_usable: tuple[bool, ...] = _TRUE4  # neither speed nor torque bad
    rear_wheel_yaw_rate: float = 0.0
    wheel_acceleration: float = 0.0
    # fault substitution: the IMU and road-wheel angle δ [rad] with every bad channel's stand-in,
    # the road-plane a_x, a_y [m/s²] of that IMU, the single-track model's Δv_y since a lateral
    # fault began [m/s]
    imu_used: ImuSample = ImuSample()
    delta: float = 0.0
    ax_road: float = 0.0
    ay_road: float = 0.0
    model_vy_change: float = 0.0
    # body angles (thesis 3.1) and the roll/pitch observer's states: the static trim's moments
    # [N m], the 1-DOF models' rates, the gyro biases it learnt, the rates the models cannot
    # explain (low-passed), the body's own rates [rad/s]
    roll: float = 0.0
    pitch: float = 0.0
    trim_moments: tuple[float, float] = (0.0, 0.0)
    model_rates: tuple[float, float] = (0.0, 0.0)
    body_gyro_biases: tuple[float, float] = (0.0, 0.0)
    unexplained_rates: tuple[float, float] = (0.0, 0.0)
    body_rates: tuple[float, float] = (0.0, 0.0)
    # tire forces (thesis 3.2) [N] and the lateral-force filter's axle σ and yaw-moment force [N]
    fx: tuple[float, ...] = _WHEELS4
    fz: tuple[float, ...] = _WHEELS4
    fy: tuple[float, ...] = _WHEELS4
    # without wheel torques: each wheel's share of the total F_x and that share's 1σ (None: from torques)
    fx_split: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    axle_force_std: tuple[float, float] = (0.0, 0.0)
    yaw_moment_force: float = 0.0
    # longitudinal velocity (thesis 3.3.1) and its filter's wheel verdicts: valid wheels, each
    # wheel's speed at the COG [m/s], gripping wheels and their count, usable wheels agreeing,
    # the filter's v_x variance [(m/s)²]
    vx: float = 0.0
    wheel_valid: tuple[bool, ...] = _TRUE4
    wheel_cog: list[float] | tuple[float, ...] = _WHEELS4
    wheel_gripping: list[bool] | tuple[bool, ...] = _TRUE4
    gripping_count: int = 4
    wheels_agree: bool = False
    vx_variance: float = 0.0
    vx_blind_s: float = 0.0
    # lateral velocity (thesis 3.3.2)
    vy: float = 0.0
    # road angles (thesis 4.1), the road observer's verdicts, and how long the wheels have
    # anchored v_x and agreed [s]
    road_bank: float = 0.0
    road_grade: float = 0.0
    bank_steady: bool = True
    grade_steady: bool = True
    road_quiet: bool = True
    anchored_s: float = 0.0
    wheels_agree_s: float = 0.0
    # mass (thesis 4.2.2), its convergence, the accelerometer's x offset it identified [m/s²], and
    # its identification's state
    mass: float = 0.0
    mass_converged: bool = False
    accel_bias: float = 0.0
    mass_identified: bool = False
    bias_identified: bool = False
    bias_identified_s: float = 0.0  # how long it has been identified [s]
    mass_covariance_std: tuple[float, float] = (0.0, 0.0)
    # cornering stiffness and road friction (identified once v_x has settled on the wheels)
    velocity_settled: bool = False
    cornering_stiffness: tuple[float, float] = (0.0, 0.0)
    cornering_stiffness_valid: bool = False
    cornering_identified: tuple[float, float] | None = None
    rear_stiffness_for_use: tuple[float, float] = (0.0, 1.0)
    cornering_prior_std: tuple[float, float] = (0.0, 0.0)
    # CorneringStiffnessIdentification's σ terms: covariance, attenuation, unexplained share, data-sheet
    # sensitivities, remembered time (``BlockStates.cornering_terms``)
    cornering_terms: CorneringTerms | None = None
    road_friction: float = 1.0
    road_friction_valid: bool = False
    friction_mu: float = 1.0
    friction_identified: bool = False
    friction_spread: float = 0.0
    friction_model_std: float = 0.0
    friction_age_s: float = math.inf
    # the uncertainty layer: the 1σ the next step's blocks read [N], [-], and the estimator's own σ of
    # v_x, v_y [m/s] and the grade beyond the a_x offset [rad] before a GNSS is fused (its error
    # states' priors)
    fy_std: tuple[float, ...] = _WHEELS4
    road_friction_std: float = 0.0
    cornering_stiffness_std: tuple[float, float] = (math.inf, math.inf)
    estimate_std: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)  # and the a_x offset's [m/s²]
    # the GNSS reference: a solution has arrived (its corrections apply), its fault bits
    # (``gnss_reference.GnssFault``) and whether the current solution is invalid
    gnss_active: bool = False
    gnss_implausible: int = 0
    gnss_invalid: bool = False
    grade_offset_shed: float = 0.0  # the share of the identified a_x offset the grade observer has shed [m/s²]


BUS_FIELDS = tuple(f.name for f in fields(StepBus))
