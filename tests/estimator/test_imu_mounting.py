"""The IMU mounting correction: the rigid-body terms of an IMU away from the COG taken out
(analytic cases, and the plant's own mounted accelerometer in a slalom)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator import EstimatorParameters, IntegratedEstimator, SensorSample
from vehicle_estimator.imu_mounting import ImuMountCorrection, mounting_rotation, specific_force_at_cog
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver

DT = 0.005
POSITION = (0.5, 0.25, 0.25)  # the spec's largest lever arm along, near its largest across and up


@pytest.mark.parametrize("seed", range(5))
def test_the_rigid_body_terms_are_inverted(seed):
    """f_IMU = f + ω̇ × r + ω × (ω × r) (numpy's cross products) gives back f."""
    rng = np.random.default_rng(seed)
    f, w, wd, r = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * 3, rng.normal(size=3) * 0.5
    f_imu = f + np.cross(wd, r) + np.cross(w, np.cross(w, r))
    assert specific_force_at_cog(tuple(f_imu), tuple(w), tuple(wd), tuple(r)) == pytest.approx(tuple(f), abs=1e-12)


def test_a_centred_imu_is_left_alone():
    correction = ImuMountCorrection((0.0, 0.0, 0.0))
    accel = (1.0, 2.0, 9.8)
    assert not correction.active
    assert correction.step(accel, (0.1, 0.2, 0.5), (True, True, True), DT) is accel
    assert not IntegratedEstimator().imu_mount.active


def test_the_centripetal_term_in_a_steady_turn():
    """0.5 m ahead of the COG in a steady 0.5 rad/s turn the accelerometer reads a_x − x ψ̇²."""
    correction = ImuMountCorrection((0.5, 0.0, 0.0))
    for _ in range(200):
        ax, ay, _ = correction.step((-0.125, 5.0, 9.8), (0.0, 0.0, 0.5), (True, True, True), DT)
    assert ax == pytest.approx(0.0, abs=1e-9) and ay == pytest.approx(5.0, abs=1e-9)


def test_a_bad_gyro_is_not_differentiated():
    """A held or substituted rate contributes no ω̇; its derivative restarts without a step."""
    correction = ImuMountCorrection((0.5, 0.0, 0.0))
    for k in range(100):
        correction.step((0.0, 0.0, 9.8), (0.0, 0.0, 0.01 * k), (True, True, True), DT)
    assert correction.rate_derivatives[2] == pytest.approx(2.0, rel=0.05)  # 0.01 rad/s per 5 ms
    correction.step((0.0, 0.0, 9.8), (0.0, 0.0, 5.0), (True, True, False), DT)  # a spike, flagged
    assert correction.rate_derivatives[2] == 0.0
    correction.step((0.0, 0.0, 9.8), (0.0, 0.0, 1.0), (True, True, True), DT)  # sound again: restarts
    assert correction.rate_derivatives[2] == 0.0


@pytest.fixture(scope="module")
def mounted_slalom():
    """The catalogue's slalom (M3) with the IMU at ``POSITION``, and the same slalom with the IMU
    at the COG (the accelerometers' own error)."""
    base = replace(MANEUVERS["M3"], duration_s=10.0)
    sensors = replace(base.sensors, imu_position_x_m=POSITION[0], imu_position_y_m=POSITION[1],
                      imu_position_z_m=POSITION[2])
    return run_maneuver(replace(base, sensors=sensors)), run_maneuver(base)


def test_the_mounted_accelerometer_reads_the_cog_again(mounted_slalom):
    """Within about twice the accelerometer's own error of the COG's specific force, where the raw
    reading is off by 0.25–0.6 m/s² RMS."""
    mounted, centred = mounted_slalom
    correction = ImuMountCorrection(POSITION)
    accel = np.array([mounted[f"meas_a{a}"] for a in "xyz"]).T
    rates = np.array([mounted[f"meas_{a}_rate"] for a in ("roll", "pitch", "yaw")]).T
    corrected = np.array([correction.step(tuple(a), tuple(w), (True, True, True), DT) for a, w in zip(accel, rates)])
    for i, axis in enumerate("xyz"):
        truth = mounted[f"specific_force_{axis}"]
        own_error = np.std(centred[f"meas_a{axis}"] - centred[f"specific_force_{axis}"])
        assert np.std(accel[:, i] - truth) > 4.0 * own_error
        assert np.std(corrected[:, i] - truth) < 2.5 * own_error


def _vy_rms(run: dict, params: EstimatorParameters) -> float:
    estimator = IntegratedEstimator(params)
    vy = [estimator.step(SensorSample.from_mapping({n: run[f"meas_{n}"][k] for n in INPUT_NAMES}), DT).vy
          for k in range(len(run["time"]))]
    return float(np.sqrt(np.mean((np.array(vy) - run["vy"]) ** 2)))


def test_the_mounting_on_the_data_sheet_restores_v_y(mounted_slalom):
    """The slalom's v_y (0.3 m/s RMS) with the IMU 0.5 m ahead: 0.19 m/s RMS error when the
    estimator does not know it; 0.02 m/s when its data sheet does, within 0.01 m/s of a centred
    IMU's (the rest is ω̇'s lag and noise)."""
    mounted, centred = mounted_slalom
    defaults = EstimatorParameters()
    known = replace(defaults, vehicle=replace(defaults.vehicle, imu_position_x_m=POSITION[0],
                                              imu_position_y_m=POSITION[1], imu_position_z_m=POSITION[2]))
    unknown_error, known_error = _vy_rms(mounted, defaults), _vy_rms(mounted, known)
    centred_error = _vy_rms(centred, defaults)
    assert unknown_error > 0.1
    assert known_error < 0.25 * unknown_error
    assert known_error < centred_error + 0.012


# -- the mounting angles ---------------------------------------------------------------------------

ANGLES = (0.04, -0.06, 0.08)  # roll, pitch, yaw of a bracket a few degrees off [rad]


@pytest.mark.parametrize("angles", [ANGLES, (0.5, -0.4, 1.2), (0.0, 0.0, -math.pi / 2)])
def test_the_mounting_angles_turn_the_plants_sensor_axes_back(angles):
    """The plant's IMU reads a body vector in axes turned by yaw, then pitch, then roll; the
    estimator's rotation for the same angles gives the body vector back."""
    from vehicle_plant.sensors import SensorParameters, _mounting, _rotate

    roll, pitch, yaw = angles
    body_to_sensor = _plant_rotation(roll, pitch, yaw)
    if max(abs(a) for a in angles) <= 0.1:  # within the plant's range: its own rotation
        plant = _mounting(SensorParameters(imu_misalignment_x_rad=roll, imu_misalignment_y_rad=pitch,
                                           imu_misalignment_z_rad=yaw))[1]
        assert np.array(plant) == pytest.approx(np.array(body_to_sensor), abs=1e-15)
    correction = ImuMountCorrection((0.0, 0.0, 0.0), angles)
    for vector in ((0.3, -1.2, 9.81), (1.0, 0.0, 0.0), (0.0, 0.0, 0.5)):
        assert correction.to_body(_rotate(body_to_sensor, vector)) == pytest.approx(vector, abs=1e-12)
    rotation = np.array(mounting_rotation(roll, pitch, yaw))
    assert rotation @ rotation.T == pytest.approx(np.eye(3), abs=1e-12) and np.linalg.det(rotation) == pytest.approx(1)


def _plant_rotation(roll: float, pitch: float, yaw: float):
    """The plant's body → sensor rotation, R_x(roll)ᵀ R_y(pitch)ᵀ R_z(yaw)ᵀ, for any angle (the
    plant's parameters allow only small ones)."""
    cx, sx, cy, sy, cz, sz = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw),
                              math.sin(yaw))
    return ((cy * cz, cy * sz, -sy), (sx * sy * cz - cx * sz, sx * sy * sz + cx * cz, sx * cy),
            (cx * sy * cz + sx * sz, cx * sy * sz - sx * cz, cx * cy))


def test_an_aligned_imu_is_not_turned():
    correction = ImuMountCorrection((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    vector = (1.0, 2.0, 3.0)
    assert correction.rotation is None and correction.to_body(vector) is vector


def _angle_errors(run: dict, params: EstimatorParameters) -> dict[str, float]:
    """RMS errors of v_y and the angles; from the plant's second sample, its first being the ideal
    sensors' (no mounting, bias or noise), which no mounted IMU reads."""
    estimator = IntegratedEstimator(params)
    out = [estimator.step(SensorSample.from_mapping({n: run[f"meas_{n}"][k] for n in INPUT_NAMES}), DT)
           for k in range(1, len(run["time"]))]
    errors = {}
    for name in ("vy", "roll", "pitch", "road_grade"):
        estimate = np.array([getattr(o, name) for o in out])
        errors[name] = float(np.sqrt(np.mean((estimate - run[name][1:]) ** 2)))
    return errors


def test_the_mounting_angles_on_the_data_sheet_restore_the_aligned_accuracy():
    """The slalom with the IMU turned a few degrees: untold, the pitch and grade take the mounting
    pitch (a 0.06 rad mounting is 3.4° of them); told, every angle and v_y is as good as an aligned
    IMU's, within 5 % or the aligned run's own noise."""
    base = replace(MANEUVERS["M3"], duration_s=10.0)
    sensors = replace(base.sensors, imu_misalignment_x_rad=ANGLES[0], imu_misalignment_y_rad=ANGLES[1],
                      imu_misalignment_z_rad=ANGLES[2])
    turned, aligned = run_maneuver(replace(base, sensors=sensors)), run_maneuver(base)
    defaults = EstimatorParameters()
    told = replace(defaults, vehicle=replace(defaults.vehicle, imu_mounting_roll_rad=ANGLES[0],
                                             imu_mounting_pitch_rad=ANGLES[1], imu_mounting_yaw_rad=ANGLES[2]))
    untold_errors, told_errors, aligned_errors = (_angle_errors(turned, defaults), _angle_errors(turned, told),
                                                  _angle_errors(aligned, defaults))
    assert untold_errors["road_grade"] > 0.02 or untold_errors["pitch"] > 0.02  # the mounting became road or body
    for name, aligned_error in aligned_errors.items():
        assert told_errors[name] <= 1.05 * aligned_error + 0.002, (name, told_errors[name], aligned_error)
