"""What telling the estimator the IMU's mounting angles is worth (not a test): the catalogue's
slalom M3 with the IMU turned by ``--angles`` (roll, pitch, yaw [rad]), run three times — the
estimator told the mounting, not told, and an aligned IMU — printing the RMS errors of v_y, roll,
pitch and grade. From the plant's second sample on: its first is the ideal sensors' reading,
which no mounted IMU gives.

    python benchmarks/bench_imu_mounting.py [--angles 0.04 -0.06 0.08] [--seconds 10] [--angle-std 0.05]
"""

from __future__ import annotations

import argparse
from copy import copy
from dataclasses import replace

import numpy as np

from vehicle_estimator import EstimatorParameters, IntegratedEstimator, SensorSample
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver

SIGNALS = ("vy", "roll", "pitch", "road_grade")


def errors(run: dict, params: EstimatorParameters) -> tuple[dict[str, float], tuple, tuple, float]:
    """RMS errors, the last learnt mounting angles and their σ, the grade's 2σ coverage."""
    estimator = IntegratedEstimator(params)
    out = [copy(estimator.step(SensorSample.from_mapping({n: run[f"meas_{n}"][k] for n in INPUT_NAMES}), 0.005))
           for k in range(1, len(run["time"]))]
    rms = {name: float(np.sqrt(np.mean((np.array([getattr(o, name) for o in out]) - run[name][1:]) ** 2)))
           for name in SIGNALS}
    grade_error = np.abs(np.array([o.road_grade for o in out]) - run["road_grade"][1:])
    coverage = float(np.mean(grade_error <= 2.0 * np.array([o.road_grade_std for o in out])))
    return rms, out[-1].imu_mounting, out[-1].imu_mounting_std, coverage


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--angles", type=float, nargs=3, default=[0.04, -0.06, 0.08])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--angle-std", type=float, default=None,
                        help="imu_mounting_angle_std_rad the estimator is given (default: the data sheet's)")
    args = parser.parse_args()
    roll, pitch, yaw = args.angles
    base = replace(MANEUVERS["M3"], duration_s=args.seconds)
    sensors = replace(base.sensors, imu_misalignment_x_rad=roll, imu_misalignment_y_rad=pitch,
                      imu_misalignment_z_rad=yaw)
    turned, aligned = run_maneuver(replace(base, sensors=sensors)), run_maneuver(base)
    defaults = EstimatorParameters()
    if args.angle_std is not None:
        defaults = replace(defaults, vehicle=replace(defaults.vehicle, imu_mounting_angle_std_rad=args.angle_std))
    told = replace(defaults, vehicle=replace(defaults.vehicle, imu_mounting_roll_rad=roll,
                                             imu_mounting_pitch_rad=pitch, imu_mounting_yaw_rad=yaw))
    print(f"M3, {args.seconds:g} s, IMU turned (roll, pitch, yaw) = ({roll}, {pitch}, {yaw}) rad; RMS errors")
    print(f"  {'':<14} " + " ".join(f"{s:>11}" for s in SIGNALS) + "   (m/s, rad)"
          "   grade 2σ coverage; mounting at the end (roll, pitch, yaw) ± σ [rad]")
    runs = (("untold", turned, defaults), ("told", turned, told), ("aligned IMU", aligned, defaults))
    for label, run, params in runs:
        e, angles, std, coverage = errors(run, params)
        print(f"  {label:<14} " + " ".join(f"{e[s]:11.4f}" for s in SIGNALS) + f"   {coverage:5.2f}   "
              + ", ".join(f"{a:+.4f} ± {d:.4f}" for a, d in zip(angles, std)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
