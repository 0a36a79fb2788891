"""The gnss_faults campaign's runs on the estimator library (not a test): a_y, yaw-rate and roll-rate
faults of every kind at 8 s for 1 s in the slalom (M3, 14 s), on a set's first six worlds, with
each world's drawn receiver or none; prints per channel the runs recovered within 1 s (every
output back within the clean run's error band plus its tolerance, ``fault_injection``).

The same specs as ``ssp/campaigns/gnss_faults.toml`` without the FMUs and the SSP master (a
minute on two cores rather than six), for comparing variants on the tuning set; the campaign is
the figure of record.

    python benchmarks/gnss_faults_library.py --set tuning --gnss drawn [--workers 2] [--per-run]
"""

from __future__ import annotations

import argparse
import collections
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from vehicle_estimator.integrated import IntegratedEstimator
from vehicle_estimator.interface import GNSS_INPUT_NAMES, INPUT_NAMES
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.evaluation_sets import evaluation_set
from vehicle_rigs.fault_injection import FAULT_KINDS, Fault, FaultInjector, fault_metrics
from vehicle_rigs.worlds import draw_world, with_gnss

DT = 0.005
CHANNELS = ("ay", "yaw_rate", "roll_rate")
SCORED = ("vx", "vy", "roll", "pitch", "road_bank", "road_grade")
FLAGS = ("input_fault", "input_implausible")


def _outputs(run: dict, params, seed: int, faults: tuple, with_receiver: bool) -> dict[str, np.ndarray]:
    estimator = IntegratedEstimator(params)
    injector = FaultInjector(faults, seed=seed) if faults else None
    columns = [run[f"meas_{n}"] for n in INPUT_NAMES + (GNSS_INPUT_NAMES if with_receiver else ())]
    time = run["time"]
    out = {f"estimator.{name}": np.zeros(len(time)) for name in SCORED + FLAGS}
    for k in range(len(time)):
        values = [float(c[k]) for c in columns]
        if injector is not None:
            values[:len(INPUT_NAMES)] = injector.apply(float(time[k]), values[:len(INPUT_NAMES)])
        o = estimator.step_values(values, DT)
        for name in SCORED + FLAGS:
            out[f"estimator.{name}"][k] = getattr(o, name)
    out["time"] = time
    out.update({f"plant.true_{name}": run[name] for name in SCORED})
    return out


def one_world(args: tuple[int, str]) -> list[tuple]:
    seed, receiver = args
    world = draw_world(replace(MANEUVERS["M3"], duration_s=14.0), seed)
    maneuver, params, _ = with_gnss(world.maneuver, world.estimator, seed, receiver)
    run = run_maneuver(maneuver)
    with_receiver = receiver != "none"
    clean = _outputs(run, params, maneuver.sensors.seed, (), with_receiver)
    rows = []
    for channel in CHANNELS:
        for kind in FAULT_KINDS:
            faults = (Fault(channel, kind, 8.0, 1.0),)
            recovery = fault_metrics(clean, _outputs(run, params, maneuver.sensors.seed, faults, with_receiver),
                                     faults)["recovery_s"]
            late = {k: v for k, v in recovery.items() if v is None or v > 1.0}
            rows.append((seed, channel, kind, not late, late))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="tuning", choices=("tuning", "validation", "report"))
    parser.add_argument("--gnss", default="drawn", choices=("none", "drawn", "dual_antenna"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--per-run", action="store_true", help="list the runs not recovered")
    args = parser.parse_args()
    seeds = evaluation_set(args.set).world_seeds[:6]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = [r for rs in pool.map(one_world, [(s, args.gnss) for s in seeds]) for r in rs]
    recovered, runs = collections.Counter(), collections.Counter()
    for seed, channel, kind, ok, late in rows:
        runs[channel] += 1
        recovered[channel] += ok
        if not ok and args.per_run:
            print(f"  world {seed} {channel} {kind}: not recovered within 1 s: {late}")
    cells = ", ".join(f"{c} {recovered[c]} of {runs[c]}" for c in CHANNELS)
    print(f"{args.set} set, worlds {list(seeds)}, receiver {args.gnss}: recovered within 1 s {cells}; "
          f"{sum(recovered.values())} of {sum(runs.values())}")


if __name__ == "__main__":
    main()
