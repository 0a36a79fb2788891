"""The IMU mounting correction: the rigid-body terms of an IMU away from the COG taken out
(analytic cases, and the plant's own mounted accelerometer in a slalom)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator import EstimatorParameters, IntegratedEstimator, SensorSample
from vehicle_estimator.imu_mounting import ImuMountCorrection, specific_force_at_cog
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
