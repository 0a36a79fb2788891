"""The integrated estimator: every block of thesis Figure 1.2 in its parallel scheme, with the
input checks and the fault layer in front of it.

In step k each block uses the other blocks' outputs of step k−1 (thesis section 1.3): the roll
and pitch observer the mass; the force blocks the body angles, mass and each other's forces; the
velocity blocks each other's velocities, the forces and the road angles; the road observer the
body angles and velocities; the mass identification the forces and velocity. One ``step`` per
sample; ``reset`` returns to the initial state.

A step, in order (``IntegratedEstimator._step``):

1. the input guard (``input_guard``) holds invalid inputs and flags invalid and frozen ones;
2. standstill: the gyros' biases are calibrated (``gyro_calibration``), and a long stop reopens
   the mass identification (a load change);
3. the plausibility tests (``sensor_health``) flag inputs the other sensors contradict;
4. the single-track model (``single_track_reference``) follows the sound sensors, and every bad
   input is replaced by its stand-in (``fault_substitution``);
5. the blocks of Figure 1.2: body angles, the three force blocks, the two velocity blocks, road
   angles, mass, then the cornering stiffness and the road friction;
6. every output is checked to be finite; a block that produced a non-finite value is reset (it
   has then lost its history, never the estimator its outputs);
7. the 1σ of every output and the validity flags derived from it (``uncertainty``).
"""

from __future__ import annotations

import math

from .cornering_stiffness import CorneringStiffnessIdentification
from .estimator_io import EstimatorOutput, SensorSample
from .estimator_parameters import EstimatorParameters, static_wheel_loads
from .fault_substitution import AY, LATERAL, PITCH_RATE, ROLL_RATE, YAW_RATE, LateralFaultRecovery, substitute_inputs
from .filters import LowPass
from .gyro_calibration import StandstillGyroCalibration
from .imu_mounting import ImuMountCorrection
from .input_guard import ACCELEROMETER, GYROSCOPE, InputGuard
from .interface import (
    FROZEN_SHIFT,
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
from .lateral_force_ukf import LateralForceEstimator
from .lateral_velocity import LateralVelocityEstimator
from .longitudinal_force_observer import LongitudinalForceObserver
from .longitudinal_velocity_kf import LongitudinalVelocityKF
from .mass_identification import MassIdentification
from .road_angle_observer import RoadAngleObserver
from .road_friction import RoadFrictionEstimator
from .roll_pitch_observer import RollPitchObserver
from .sensor_health import SensorHealthMonitor
from .single_track_reference import SingleTrackReference
from .uncertainty import BlockStates, OutputUncertainty
from .vertical_force import VerticalForceEstimator, road_plane_specific_force

__all__ = ["IntegratedEstimator", "EstimatorParameters", "SensorSample", "EstimatorOutput"]

# Filter constants of the composition (not block gains: they only condition substitute signals).
STANDSTILL_AX_CUTOFF_HZ = 0.5  # the a_x level a standing car's reading is compared with
CORNERING_ANCHORED_S = 1.0  # wheel-anchored v̂_x for this long before the cornering stiffness learns

_ACCELEROMETER, _GYROSCOPE = int(ACCELEROMETER), int(GYROSCOPE)
_ALL_INPUTS = (1 << len(INPUT_NAMES)) - 1
# The gyros, the wheel speeds and the torques each lie together in the interface's
# order (a test checks it): sliced rather than gathered.
_GYROS = slice(INPUT_ROLL_RATE, INPUT_YAW_RATE + 1)
_WHEEL_SPEEDS = slice(INPUT_OMEGA[0], INPUT_OMEGA[-1] + 1)
_TORQUES = slice(INPUT_TORQUE[0], INPUT_TORQUE[-1] + 1)
# A wheel is usable while neither its speed nor its torque is bad (the guard's rule, with the
# plausibility tests' verdicts added).
_WHEEL_INPUT_BITS = tuple((1 << omega) | (1 << torque) for omega, torque in zip(INPUT_OMEGA, INPUT_TORQUE))


class IntegratedEstimator:
    """``reset()``, then ``step(sample, dt)`` once per sample (1–10 ms)."""

    STANDING_S = 0.5  # how long the car must have stood still before the gyros are calibrated
    STANDING_AX_BAND = 0.2  # m/s², a few accelerometer noise σ
    STOPPED_WHEEL_RAD_S = 0.15  # a toothed wheel reads tooth / time since its last edge: no edge for ~1 s

    def __init__(self, params: EstimatorParameters | None = None) -> None:
        self.params = p = params or EstimatorParameters()
        v = p.vehicle
        self.guard = InputGuard(p.guard)
        self.imu_mount = ImuMountCorrection((v.imu_position_x_m, v.imu_position_y_m, v.imu_position_z_m))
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
        self.health = SensorHealthMonitor(v, p.health, p.guard.wheel_teeth)
        self.single_track = SingleTrackReference(v, p.single_track)
        self.lateral_recovery = LateralFaultRecovery(p.single_track.min_speed_m_s)
        self.uncertainty = OutputUncertainty(v, p.sensor_spec, p.datasheet_spread, p.validity, p.error_model)
        self._block_states = BlockStates()  # what the uncertainty reads of the blocks, refilled each step
        self._blocks = (self.imu_mount, self.uncertainty, self.roll_pitch, self.longitudinal_force,
                        self.vertical_force, self.lateral_force,
                        self.longitudinal_velocity, self.lateral_velocity, self.road, self.mass_identification,
                        self.gyro_calibration, self.cornering_stiffness, self.road_friction, self.health,
                        self.single_track, self.lateral_recovery)
        self.reset()

    def reset(self) -> None:
        for block in self._blocks:
            block.reset()
        self.guard.reset()
        self.ax_lowpass.reset(0.0)
        self.standing_time = 0.0
        self.wheels_stopped_time = 0.0  # how long the wheels have stood (a load change possible)
        v = self.params.vehicle
        cs = self.cornering_stiffness
        self.output = EstimatorOutput(mass=v.mass_kg, fz=static_wheel_loads(v), cornering_stiffness=(cs.front, cs.rear),
                                      road_friction=self.road_friction.mu)
        self.time = 0.0
        self.anchored_time = 0.0
        self.wheels_agree_time = 0.0
        self.velocity_settled = False
        self.arithmetic_recoveries = 0

    def step(self, sample: SensorSample, dt: float) -> EstimatorOutput:
        """Advance every block by one sample of ``dt`` seconds; return (and keep) the outputs.

        Never raises for a finite, positive ``dt``: an arithmetic failure inside a block (a defect;
        ``arithmetic_recoveries`` counts them) resets every block and holds the last outputs, as a
        non-finite output does."""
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
        # 1. the input guard: invalid inputs held, invalid and frozen ones flagged
        x = self.guard.step(sample.as_list(), dt)
        fault = self.guard.fault  # InputFault bits
        # The accelerometer's x bias, once the mass RLS has identified it (its intercept), is taken
        # out for every block but that RLS itself (which must keep seeing the raw signal). Without
        # it the grade is off by b_x / g (0.1 m/s² = 0.6°): grade and bias look alike to a_x − v̇_x.
        accel_bias = self.mass_identification.accel_bias
        omega, torque = x[_WHEEL_SPEEDS], x[_TORQUES]
        # 2. standstill: the gyros' biases, a load change reopening the mass identification
        standing = self._standstill(x[INPUT_AX] - accel_bias, omega, dt)
        # Every input invalid or frozen this step (one bit per input), and below those the
        # plausibility tests contradict: each such channel is substituted.
        bad = (fault | (fault >> FROZEN_SHIFT)) & _ALL_INPUTS
        imu, gyro_biases = self._calibrated_imu(x, accel_bias, standing, bad, dt)
        # 3. the plausibility tests; 4. every bad input replaced by its stand-in
        implausible = self._plausibility(x, imu, bad, dt)
        bad |= implausible
        usable = [not bad & bits for bits in _WHEEL_INPUT_BITS]
        imu, delta, ax_road, ay_road, model_vy_change = self._substituted(
            imu, x[INPUT_STEERING] / self.params.vehicle.steering_ratio, bad, usable, dt)
        ax, ay, az, p_rate, q_rate, r_rate = imu
        prev_mass = prev.mass
        # 5. the blocks of thesis Figure 1.2, each on the others' outputs of the last step
        roll, pitch = self._body_angles(imu, ax_road, ay_road, standing, bad, dt)
        fx = self.longitudinal_force.step(omega, torque, prev.fz, dt, usable)
        fz = self.vertical_force.step(ax, ay, az, prev.roll, prev.pitch, prev_mass, self.roll_pitch.trim_moments)
        fy = self.lateral_force.step(ax_road, ay_road, r_rate, delta, prev.vx, prev.fx, prev.fz, prev_mass, dt)
        vx = self.longitudinal_velocity.step(ax_road, r_rate, prev.vy, prev.road_grade, omega, delta, dt, usable,
                                             torque)
        vy = self._lateral_velocity(ay_road, r_rate, delta, omega, bad, model_vy_change, dt)
        bank, grade = self._road_angles(imu, standing, bad, dt)
        mass = self._mass(ax_road, ay_road, r_rate, q_rate, delta, accel_bias, bad, dt)
        friction = self._tires_and_road(fx, fy, fz, vx, delta, r_rate, ax_road, ay_road, usable, dt)
        cs = self.cornering_stiffness
        roll_gyro_bias, pitch_gyro_bias = self.roll_pitch.gyro_biases
        p_bias, q_bias, r_bias = gyro_biases
        out = EstimatorOutput(vx, vy, roll, pitch, tuple(fx), tuple(fy), tuple(fz), mass,
                              self.mass_identification.converged, bank, grade,
                              self.longitudinal_velocity.wheel_valid, fault, implausible | self.health.noisy,
                              bool(bad),
                              (cs.front, cs.rear), cs.valid, friction, self.road_friction.valid,
                              (accel_bias, p_bias + roll_gyro_bias, q_bias + pitch_gyro_bias, r_bias))
        # 6. never a non-finite output; 7. the 1σ of every output and the flags derived from it
        self.output = self._with_uncertainty(self._finite_or_recover(out, prev), ax_road, ay_road, r_rate)
        self.time += dt
        return self.output

    # -- the stages of a step, in order ---------------------------------------------------------
    def _standstill(self, ax: float, omega: list[float], dt: float) -> bool:
        """Whether the car stands (``_standing``); driving off after the wheels have stood long
        enough for a load change reopens the mass identification."""
        stood_s = self.wheels_stopped_time  # until this sample
        standing = self._standing(ax, omega, dt)
        # A load changes while the wheels stand, whatever the accelerometer reads (people getting
        # in rock the body: the standstill test's steady a_x fails while they do).
        mass_gains = self.params.mass
        if (self.wheels_stopped_time == 0.0 and mass_gains.reopen_after_stop
                and stood_s >= mass_gains.reopen_stop_s):
            self.mass_identification.reopen()
        return standing

    def _calibrated_imu(self, x: list[float], accel_bias: float, standing: bool, bad: int,
                        dt: float) -> tuple[list[float], tuple[float, float, float]]:
        """``[a_x, a_y, a_z, p, q, r]`` with the identified a_x bias and the gyro biases found at
        standstill removed (the gyros read their biases there), the specific force moved from the
        IMU's mounting position to the COG (``imu_mounting``), and those gyro biases."""
        gyro_bad = bad | self.health.implausible  # the plausibility verdict of the last step
        gyro_ok = not gyro_bad & _GYROSCOPE
        p_rate, q_rate, r_rate = x[INPUT_ROLL_RATE], x[INPUT_PITCH_RATE], x[INPUT_YAW_RATE]
        biases = self.gyro_calibration.step((p_rate, q_rate, r_rate), standing and gyro_ok, dt)
        p_bias, q_bias, r_bias = biases
        rates = (p_rate - p_bias, q_rate - q_bias, r_rate - r_bias)
        accel = (x[INPUT_AX], x[INPUT_AY], x[INPUT_AZ])
        if self.imu_mount.active:
            accel = self.imu_mount.step(accel, rates, (not gyro_bad & (1 << INPUT_ROLL_RATE),
                                                       not gyro_bad & (1 << INPUT_PITCH_RATE),
                                                       not gyro_bad & (1 << INPUT_YAW_RATE)), dt)
        return [accel[0] - accel_bias, accel[1], accel[2], *rates], biases

    def _plausibility(self, x: list[float], imu: list[float], bad: int, dt: float) -> int:
        """The inputs the other sensors contradict (``sensor_health``), judged on the guard's
        inputs with the gyro biases removed, against the last step's estimates."""
        prev = self.output
        lv = self.longitudinal_velocity
        checked = list(x)
        checked[_GYROS] = imu[3:]
        return self.health.step(checked, bad, self.guard.wheel_usable, lv.wheel_cog, lv.gripping, imu[5],
                                prev.vx, prev.vy, prev.roll, prev.pitch, self.roll_pitch.model_rates,
                                self.velocity_settled, dt)

    def _substituted(self, imu: list[float], delta: float, bad: int, usable: list[bool],
                     dt: float) -> tuple[list[float], float, float, float, float]:
        """The IMU and the road-wheel angle with every bad channel replaced by its stand-in
        (``fault_substitution``), the road-plane a_x and a_y (``road_plane_specific_force``) of
        that IMU, and the single-track model's Δv_y since a lateral fault began.

        The single-track model follows the sound sensors first, so that it predicts through a
        yaw-rate or a_y fault from the car's state when the fault began."""
        prev = self.output
        ax_road, ay_road, _, _ = road_plane_specific_force(imu[0], imu[1], imu[2], prev.roll, prev.pitch)
        model = self.single_track
        model.step(delta, prev.vx, imu[5], ay_road, not bad & YAW_RATE, not bad & AY, prev.mass,
                   self.cornering_stiffness.identified, self.road_friction.mu, dt)
        recovery = self.lateral_recovery
        model_vy_change, model_yaw_change = recovery.restart(bool(bad & LATERAL), self.guard, bad, model, dt)
        if not bad:
            return imu, delta, ax_road, ay_road, model_vy_change
        rear_yaw_rate = self.health.yaw_rate_substitute if usable[2] and usable[3] else None
        imu, delta = substitute_inputs(self.params.vehicle, bad, imu, delta, prev,
                                       recovery.yaw_rate(model_yaw_change, prev.vx), rear_yaw_rate,
                                       self.health.wheel_acceleration, self.roll_pitch.model_rates, all(usable))
        if bad & _ACCELEROMETER:
            ax_road, ay_road, _, _ = road_plane_specific_force(imu[0], imu[1], imu[2], prev.roll, prev.pitch)
        return imu, delta, ax_road, ay_road, model_vy_change

    def _body_angles(self, imu: list[float], ax_road: float, ay_road: float, standing: bool, bad: int,
                     dt: float) -> tuple[float, float]:
        """Roll and pitch (thesis 3.1). Gyro biases are learnt only while the road observer sees
        the bank (roll) or grade (pitch) steady: a road turning the frame would otherwise be
        learnt as a bias (and then integrated into the road). While the car stands, the change of
        its body-axis a_x, a_y is the static trim of a load changed (unless the accelerometer is
        bad or substituted)."""
        guard = self.guard
        return self.roll_pitch.step(imu[3], imu[4], imu[5], ax_road, ay_road, self.output.mass, dt,
                                    adapt_roll_bias=self.road.bank_steady,
                                    adapt_pitch_bias=self.road.grade_steady,
                                    roll_rate_substituted=bool(bad & ROLL_RATE),
                                    pitch_rate_substituted=bool(bad & PITCH_RATE),
                                    roll_faulty_for_s=guard.frozen_for_s(INPUT_ROLL_RATE),
                                    pitch_faulty_for_s=guard.frozen_for_s(INPUT_PITCH_RATE),
                                    body_accel=(imu[0], imu[1]), wheels_stopped=self.wheels_stopped_time > 0.0,
                                    standing=standing and not bad & _ACCELEROMETER)

    def _lateral_velocity(self, ay_road: float, r_rate: float, delta: float, omega: list[float], bad: int,
                          model_vy_change: float, dt: float) -> float:
        """v̂_y (thesis 3.3.2, with the rear-axle tire path); through a lateral fault predicted by
        the single-track model's change (``LateralFaultRecovery.kinematic_rate``)."""
        prev = self.output
        lateral_bad = bool(bad & LATERAL)
        rear_stiffness, rear_relative_std = (self.cornering_stiffness.rear_for_use
                                             if self.params.lateral_velocity.axle_path else (0.0, 1.0))
        restart, kinematic_rate = self.lateral_recovery.kinematic_rate(lateral_bad, prev.vx, model_vy_change, dt)
        if restart is not None:
            self.lateral_velocity.reseed(restart)
        vy = self.lateral_velocity.step(ay_road, r_rate, prev.vx, dt, fy=prev.fy, fz=prev.fz,
                                        omega=omega, delta=delta, bank=prev.road_bank, grade=prev.road_grade,
                                        bank_observed=self.road.quiet, rear_stiffness=rear_stiffness,
                                        rear_stiffness_relative_std=rear_relative_std,
                                        fx_rear=prev.fx[2] + prev.fx[3], kinematic_rate=kinematic_rate,
                                        mu=prev.road_friction, mu_std=prev.road_friction_std,
                                        fy_rear_std=prev.fy_std[2] + prev.fy_std[3])
        if not lateral_bad:
            self.lateral_recovery.record(vy, r_rate, self.single_track, dt)
        return vy

    def _road_angles(self, imu: list[float], standing: bool, bad: int, dt: float) -> tuple[float, float]:
        """Bank and grade (thesis 4.1). The grade's v̇_x needs the usable wheels to agree with each
        other for a while; the gyro biases the body-angle observer has found are sensor
        properties, removed here too (or the road angles would integrate them whenever their
        correction is switched off)."""
        prev = self.output
        # The first step starts from the estimator's initial output: no trend across it.
        self.anchored_time = self.anchored_time + dt if any(prev.wheel_valid) and self.time > 0.0 else 0.0
        agree = self.longitudinal_velocity.wheels_agree and self.anchored_time > 0.0
        self.wheels_agree_time = self.wheels_agree_time + dt if agree else 0.0
        ax, ay, _, p_rate, q_rate, r_rate = imu
        roll_gyro_bias, pitch_gyro_bias = self.roll_pitch.gyro_biases
        return self.road.step((p_rate - roll_gyro_bias, q_rate - pitch_gyro_bias, r_rate), ax, ay, dt,
                              roll=prev.roll, pitch=prev.pitch, body_rates=self.roll_pitch.body_rates,
                              vx=prev.vx, vy=prev.vy, anchored_s=self.wheels_agree_time,
                              wheels_stopped=standing,
                              roll_rate_substituted=bool(bad & ROLL_RATE),
                              pitch_rate_substituted=bool(bad & PITCH_RATE))

    def _mass(self, ax_road: float, ay_road: float, r_rate: float, q_rate: float, delta: float, accel_bias: float,
              bad: int, dt: float) -> float:
        """The mass (thesis 4.2.2), on the raw a_x (its RLS identifies the bias as its intercept).
        No mass information while any input is substituted: a held wheel force left out of the
        force sum moves the mass, the a_x bias and with it the grade."""
        mass_identification = self.mass_identification
        if bad:
            return mass_identification.mass
        prev = self.output
        return mass_identification.step(ax_road + accel_bias * math.cos(prev.pitch), ay_road, r_rate, delta, prev.vx,
                                        prev.fx, dt, gripping_wheels=self.longitudinal_velocity.gripping_count,
                                        pitch_rate=q_rate)

    def _tires_and_road(self, fx, fy, fz, vx: float, delta: float, r_rate: float, ax_road: float, ay_road: float,
                        usable: list[bool], dt: float) -> float:
        """The axles' cornering stiffness and the road friction, once v̂_x has settled on the
        wheels (a mid-drive start begins at v̂_x = 0); returns the friction estimate."""
        self.velocity_settled = self.velocity_settled or self.anchored_time >= CORNERING_ANCHORED_S
        if not self.velocity_settled:
            return self.road_friction.mu
        cs = self.cornering_stiffness
        fy_std = self.output.fy_std  # the last step's: the regressor's noise
        cs.step(fy, delta, r_rate, vx, ax_road, ay_road, dt, (fy_std[0] + fy_std[1], fy_std[2] + fy_std[3]))
        return self.road_friction.step(fx, fy, fz, self.longitudinal_velocity.wheel_cog, vx, delta, r_rate,
                                       cs.identified, usable, dt)

    def _with_uncertainty(self, out: EstimatorOutput, ax_road: float, ay_road: float,
                          r_rate: float) -> EstimatorOutput:
        """``out`` with the 1σ of every estimate and its validity flags (``uncertainty``) from the
        blocks' covariances and states."""
        mass_identification, friction, cs = self.mass_identification, self.road_friction, self.cornering_stiffness
        states = self._block_states
        states.vx_variance = self.longitudinal_velocity.vx_variance
        states.axle_force_std = self.lateral_force.axle_force_std
        states.yaw_moment_force = self.lateral_force.yaw_moment_force
        states.mass_identified = mass_identification.identified
        states.load_may_change = self.wheels_stopped_time >= self.params.mass.reopen_stop_s
        states.mass_covariance_std = mass_identification.covariance_std()
        states.bias_identified = mass_identification.bias_identified
        if cs.in_use:
            states.cornering_terms = (cs.covariance_relative_std(), tuple(cs.attenuation), cs.unexplained_share)
        else:
            states.cornering_terms, states.cornering_prior_std = None, cs.prior_std()
        states.friction_identified = friction.identified
        states.friction_spread = friction.sample_spread
        states.friction_model_std = friction.brush_model_std
        states.friction_age_s = friction.since_evidence
        states.gyros_calibrated = self.gyro_calibration.calibrated
        states.trim_moments = self.roll_pitch.trim_moments
        roll_unexplained, pitch_unexplained = self.roll_pitch.unexplained_rates
        return self.uncertainty.step(out, ax_road, ay_road, (roll_unexplained, pitch_unexplained, r_rate), states)

    def _standing(self, ax: float, omega: list[float], dt: float) -> bool:
        """The car stands still: every wheel reads 0 and the accelerometer has been steady for
        STANDING_S. (A car creeping away reads 0 on its toothed wheels too, but its a_x moves.)"""
        settled = self.ax_lowpass.step(ax, dt)
        w = self.STOPPED_WHEEL_RAD_S
        stopped = abs(omega[0]) < w and abs(omega[1]) < w and abs(omega[2]) < w and abs(omega[3]) < w
        self.wheels_stopped_time = self.wheels_stopped_time + dt if stopped else 0.0
        if stopped and abs(ax - settled) < self.STANDING_AX_BAND:
            self.standing_time += dt
        else:
            self.standing_time = 0.0
        return self.standing_time >= self.STANDING_S

    def _finite_or_recover(self, out: EstimatorOutput, prev: EstimatorOutput) -> EstimatorOutput:
        """Thesis 6.2: never a non-finite output. A block that produced one is reset."""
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
