"""How good each stand-in for a faulty input is, on clean runs (not a test).

While an input is faulty the composition (``vehicle_estimator.integrated``) runs every block on a
substitute built from the other sensors and the last estimates. This measures each candidate
against the plant's truth on clean library runs of drawn worlds — what the substitute would be if
the channel failed at any moment of the run — while the car moves (v_x > 5 m/s):

- a_x (the specific force): the tire forces' ``specific_force_from_tires`` (the stand-in above
  2 m/s), with the estimated and with the true mass, and the gripping wheels' acceleration plus
  gravity of the estimated grade (the stand-in below 2 m/s, and before this session everywhere);
- yaw rate: the rear wheels' speed difference, with and without the offset the yaw test learnt
  (the stand-in below the single-track model's speed), and the single-track model's own yaw rate
  while the gyro is sound (a lower bound of its open-loop prediction through a fault);
- a_y: ψ̇ v̂_x plus gravity of the estimated roll and bank (the quasi-steady stand-in).

Each row: bias and RMS of (substitute − truth) on one run; the summary the median and worst RMS.

    python benchmarks/bench_substitutes.py [--set tuning] [--worlds 2] [--rigs M1 M2 M3 M5 M6 M11]
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.longitudinal_force_observer import specific_force_from_tires
from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2
from vehicle_plant.maneuvers import maneuver
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.evaluation_sets import SET_NAMES, evaluation_set
from vehicle_rigs.worlds import draw_world

MIN_SPEED_M_S = 5.0
WHEELS = ("fl", "fr", "rl", "rr")
SUBSTITUTES = ("ax: tire forces", "ax: tire forces, true mass", "ax: wheels' acceleration",
               "yaw rate: rear wheels", "yaw rate: rear wheels less offset", "yaw rate: single-track model",
               "ay: yaw rate x v_x + gravity")


def one_run(job: tuple[str, int]) -> tuple[str, str, dict[str, tuple[float, float]]]:
    rig, seed = job
    world = draw_world(maneuver(rig), seed)
    run = run_maneuver(world.maneuver)
    vehicle = world.estimator.vehicle
    estimator = IntegratedEstimator(world.estimator)
    columns = [run[f"meas_{n}"] for n in INPUT_NAMES]
    errors: dict[str, list[float]] = {name: [] for name in SUBSTITUTES}
    previous = None
    for k in range(len(run["time"])):
        values = [float(c[k]) for c in columns]
        out = estimator.step(SensorSample.from_list(values), 0.005).values()
        if previous is not None and previous["vx"] > MIN_SPEED_M_S:
            delta = values[INPUT_NAMES.index("steering_wheel_angle")] / vehicle.steering_ratio
            fx = [previous[f"fx_{w}"] for w in WHEELS]
            fy = [previous[f"fy_{w}"] for w in WHEELS]
            true_fx = float(run["specific_force_x"][k])
            health = estimator.health
            candidates = {
                "ax: tire forces": specific_force_from_tires(vehicle, fx, fy, delta, previous["vx"], previous["mass"]),
                "ax: tire forces, true mass": specific_force_from_tires(vehicle, fx, fy, delta, previous["vx"],
                                                                        float(run["mass"][k])),
                "ax: wheels' acceleration": health.wheel_acceleration
                + GRAVITY_M_S2 * math.sin(previous["road_grade"]),
            }
            for name, value in candidates.items():
                errors[name].append(value - true_fx)
            true_r = float(run["yaw_rate"][k])
            errors["yaw rate: rear wheels"].append(health.rear_yaw_rate - true_r)
            errors["yaw rate: rear wheels less offset"].append(health.yaw_rate_substitute - true_r)
            errors["yaw rate: single-track model"].append(estimator.single_track.yaw_rate - true_r)
            tilt = previous["roll"] + previous["road_bank"]
            ay_sub = values[INPUT_NAMES.index("yaw_rate")] * previous["vx"] + GRAVITY_M_S2 * math.sin(tilt)
            errors["ay: yaw rate x v_x + gravity"].append(ay_sub - float(run["specific_force_y"][k]))
        previous = out
    stats = {name: (float(np.mean(e)), float(np.sqrt(np.mean(np.square(e))))) for name, e in errors.items() if e}
    return world.maneuver.id, str(world.drawn["vehicle"]), stats


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=SET_NAMES, default="tuning")
    parser.add_argument("--worlds", type=int, default=2, help="the set's first N world draws")
    parser.add_argument("--rigs", nargs="+", default=["M1", "M2", "M3", "M5", "M6", "M11"])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    chosen = evaluation_set(args.set)
    jobs = [(rig, seed) for seed in chosen.world_seeds[: args.worlds] for rig in args.rigs]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one_run, jobs))
    print(f"{chosen.describe()}; substitute − truth while v_x > {MIN_SPEED_M_S:g} m/s, bias / RMS "
          "(m/s² for a_x and a_y, rad/s for the yaw rate)")
    width = max(len(s) for s in SUBSTITUTES)
    for run_id, vehicle, stats in rows:
        print(f"{run_id} ({vehicle})")
        for name in SUBSTITUTES:
            if name in stats:
                bias, rms = stats[name]
                print(f"  {name:<{width}}  {bias:+8.3f} / {rms:7.3f}")
    print("summary: RMS median / worst over the runs")
    for name in SUBSTITUTES:
        values = [stats[name][1] for _, _, stats in rows if name in stats]
        if values:
            print(f"  {name:<{width}}  {np.median(values):7.3f} / {max(values):7.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
