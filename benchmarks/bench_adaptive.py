"""The adaptive blocks (road friction, cornering stiffness, v_y) on an evaluation set (library runs; not a test).

- Cornering stiffness: for M2, M3, M5 and M10 on the set's noise seeds and first four worlds, the
  identified front/rear stiffness against the plant's (both tires' K_y at the static load) at the
  end of the run, and the worst error while ``cornering_stiffness_valid`` was true.
- Rear-axle v_y path (``vy_axle_path``): v_y RMS per rig with the path off and on, median and worst
  over the runs, and the count of runs above the protocol's 0.10 m/s.
- Road friction: per run the share of time ``road_friction_valid`` was true, the worst error while
  it was (the target: never above 0.2), and the error 3 s after the true utilisation of some
  tire (|F| / (F_z μ_peak), plant truth) first exceeded 50 % (target ±0.1; "-" if it never did).

    python benchmarks/bench_adaptive.py --set tuning|validation [--worlds 4] [--per-run]
        [--only stiffness|vy|friction]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.parameter_names import flat_parameters, parameters_from_flat
from vehicle_plant.maneuvers import maneuver
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.evaluation_sets import evaluation_set
from vehicle_rigs.worlds import draw_world

STIFFNESS_RIGS = ("M2", "M3", "M5", "M10")
VY_RIGS = ("M2", "M3", "M5", "M6", "M7", "M8", "M10", "M11")
FRICTION_RIGS = ("M1", "M2", "M3", "M4", "M5", "M6", "M7", "M10")
WHEELS = ("fl", "fr", "rl", "rr")


def _runs(rig: str, seeds, worlds):
    """(label, recorded plant run, sensor samples, estimator parameters) per seed and world."""
    for label, kind, value in [(f"s{s}", "seed", s) for s in seeds] + [(f"w{w}", "world", w) for w in worlds]:
        if kind == "seed":
            base = maneuver(rig)
            m, params = replace(base, sensors=replace(base.sensors, seed=value)), EstimatorParameters()
        else:
            world = draw_world(maneuver(rig), value)
            m, params = world.maneuver, world.estimator
        r = run_maneuver(m)
        samples = [SensorSample.from_mapping({n: float(r[f"meas_{n}"][k]) for n in INPUT_NAMES})
                   for k in range(len(r["time"]))]
        yield label, r, samples, params


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="validation", choices=("tuning", "validation", "report"))
    parser.add_argument("--worlds", type=int, default=4)
    parser.add_argument("--per-run", action="store_true", help="also each run's v_y RMS, off and on")
    parser.add_argument("--only", choices=("stiffness", "vy", "friction"))
    args = parser.parse_args()
    chosen = evaluation_set(args.set)
    seeds, worlds = chosen.sensor_seeds, chosen.world_seeds[:args.worlds]
    print(f"{args.set} set: noise seeds {list(seeds)}, worlds {list(worlds)}")
    if args.only in (None, "stiffness"):
        _stiffness(seeds, worlds)
    if args.only in (None, "vy"):
        _lateral_velocity(seeds, worlds, args.per_run)
    if args.only in (None, "friction"):
        _friction(seeds, worlds)
    return 0


def _friction(seeds, worlds) -> None:
    print("road friction: valid [% of time], worst |error| while valid, |error| 3 s after utilisation > 50 %")
    worst_all, late, met, counted = 0.0, [], 0, 0
    for rig in FRICTION_RIGS:
        cells = []
        for label, r, samples, params in _runs(rig, seeds, worlds):
            est = IntegratedEstimator(params)
            out = [est.step(s, 0.005) for s in samples]
            mu = np.array([o.road_friction for o in out])
            valid = np.array([o.road_friction_valid for o in out])
            truth = r["peak_friction"]
            error = np.abs(mu - truth)
            worst = float(error[valid].max()) if valid.any() else float("nan")
            if valid.any():
                worst_all = max(worst_all, worst)
            use = np.max([np.hypot(r[f"fx_{w}"], r[f"fy_{w}"]) / np.maximum(r[f"fz_{w}"], 1.0) for w in WHEELS],
                         axis=0) / truth
            above = np.flatnonzero(use > 0.5)
            cell = f"{label}: {100 * valid.mean():3.0f}% {worst:.2f}"
            if above.size and above[0] + 600 < len(mu):
                e3 = float(error[above[0] + 600])
                late.append(e3)
                counted += 1
                met += e3 <= 0.1
                cell += f" {e3:.2f}"
            else:
                cell += " -"
            cells.append(cell)
        print(f"  {rig:<4} " + "  ".join(cells))
    print(f"  all: worst error while valid {worst_all:.2f}; within 0.1 three seconds after utilisation > 50 %: "
          f"{met} of {counted} runs (median error {np.median(late) if late else float('nan'):.2f})")


def _stiffness(seeds, worlds) -> None:
    print("cornering stiffness: final error front/rear [%], V = valid at some point (worst error while valid)")
    for rig in STIFFNESS_RIGS:
        cells = []
        for label, r, samples, params in _runs(rig, seeds, worlds):
            truth = (r["cornering_stiffness_front"][0], r["cornering_stiffness_rear"][0])
            est, worst, valid = IntegratedEstimator(params), 0.0, False
            for s in samples:
                out = est.step(s, 0.005)
                if out.cornering_stiffness_valid:
                    valid = True
                    worst = max(worst, *(abs(e / t - 1.0) for e, t in zip(out.cornering_stiffness, truth)))
            final = [100.0 * (e / t - 1.0) for e, t in zip(out.cornering_stiffness, truth)]
            cells.append(f"{label}:{final[0]:+.0f}/{final[1]:+.0f}" + (f" V{100 * worst:.0f}" if valid else ""))
        print(f"  {rig:<4} " + "  ".join(cells))


def _lateral_velocity(seeds, worlds, per_run: bool) -> None:
    print("v_y RMS [m/s] with the rear-axle path off | on: median / worst over the runs")
    all_runs = {False: [], True: []}
    for rig in VY_RIGS:
        per = {False: [], True: []}
        labels = []
        for label, r, samples, params in _runs(rig, seeds, worlds):
            labels.append(label)
            for on in (False, True):
                flat = flat_parameters(params)
                flat["vy_axle_path"] = on
                est = IntegratedEstimator(parameters_from_flat(flat))
                vy = np.array([est.step(s, 0.005).vy for s in samples])
                per[on].append(float(np.sqrt(np.mean((vy - r["vy"]) ** 2))))
        for on in (False, True):
            all_runs[on] += per[on]
        print(f"  {rig:<4} off {np.median(per[False]):.3f} / {max(per[False]):.3f}   "
              f"on {np.median(per[True]):.3f} / {max(per[True]):.3f}")
        if per_run:
            cells = (f"{label}: {a:.3f}|{b:.3f}" for label, a, b in zip(labels, per[False], per[True]))
            print("       " + "  ".join(cells))
    for on in (False, True):
        v = all_runs[on]
        print(f"  all  {'on ' if on else 'off'}: median {np.median(v):.3f}, worst {max(v):.3f}, "
              f"{sum(x > 0.10 for x in v)} of {len(v)} runs above 0.10 m/s")


if __name__ == "__main__":
    raise SystemExit(main())
