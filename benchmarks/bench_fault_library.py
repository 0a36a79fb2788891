"""The fault campaign's grid as library runs, for tuning (not a test).

The fault campaign (the shipped ``faults`` campaign) runs through the FMUs on the validation or the
report set. Changes are tuned before that on the tuning set with this: the estimator library on
the plant library's recordings of M1, M2, M3 × the SUV and the compact car (the set's first noise
seed, 14 s), each input in ``--channels`` faulted with ``--kind`` at 8 s for 1 s
(``vehicle_rigs.fault_injection``), judged as the campaign judges (``fault_metrics``: latency,
the largest deviation from the clean run during the fault, recovery to the clean run's error band).

Per run: the latency (``-``: not flagged), v_x / v_y deviation and the slowest recovery; then per
channel the runs flagged within 1 s, recovered within 1 s and within every deviation limit, and
the clean runs with any flag.

    python benchmarks/bench_fault_library.py nan [--channels ay yaw_rate roll_rate] [--set tuning]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.interface import INPUT_NAMES, OUTPUT_NAMES
from vehicle_plant.maneuvers import maneuver
from vehicle_plant.parameters import VEHICLES
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.evaluation_sets import SET_NAMES, evaluation_set
from vehicle_rigs.fault_injection import DEVIATION_LIMITS, FAULT_KINDS, Fault, FaultInjector, fault_metrics
from vehicle_rigs.worlds import datasheet

RIGS = ("M1", "M2", "M3")
VEHICLE_NAMES = ("suv_equinox", "compact_corsa")
START_S, DURATION_S, RUN_S = 8.0, 1.0, 14.0


def estimate(run: dict, params: EstimatorParameters, faults: tuple[Fault, ...] = ()) -> dict[str, np.ndarray]:
    """The estimator's outputs on ``run`` (faults injected), keyed as the campaign's results."""
    estimator = IntegratedEstimator(params)
    injector = FaultInjector(faults) if faults else None
    n = len(run["time"])
    out = {f"estimator.{name}": np.zeros(n) for name in OUTPUT_NAMES}
    columns = [run[f"meas_{name}"] for name in INPUT_NAMES]
    for k in range(n):
        values = [float(c[k]) for c in columns]
        if injector:
            values = injector.apply(float(run["time"][k]), values)
        for name, value in estimator.step(SensorSample.from_list(values), 0.005).values().items():
            out[f"estimator.{name}"][k] = value
    out["time"] = run["time"]
    for name in DEVIATION_LIMITS:
        out[f"plant.true_{name}"] = run[name]
    return out


def recording(rig: str, vehicle: str, seed: int) -> tuple[dict, EstimatorParameters]:
    """The plant library's run of ``rig`` on ``vehicle`` (noise seed ``seed``, ``RUN_S`` long) and
    the estimator parameters the fault campaign gives that car (its data sheet)."""
    m = maneuver(rig).on_vehicle(vehicle)
    m = replace(m, duration_s=RUN_S, sensors=replace(m.sensors, seed=seed))
    params = EstimatorParameters()
    if vehicle != "suv_equinox":
        params = replace(params, vehicle=datasheet(VEHICLES[vehicle]))
    return run_maneuver(m), params


def run_grid(function, set_name: str, extra: tuple, workers: int) -> tuple[int, list]:
    """``function((rig, vehicle, seed, *extra))`` over RIGS × VEHICLE_NAMES on the set's first
    noise seed, in ``workers`` processes → (seed, results in grid order)."""
    seed = evaluation_set(set_name).sensor_seeds[0]
    jobs = [(rig, vehicle, seed, *extra) for rig in RIGS for vehicle in VEHICLE_NAMES]
    with ProcessPoolExecutor(workers) as pool:
        return seed, list(pool.map(function, jobs))


def one_run(job: tuple) -> tuple[str, str, int, list]:
    rig, vehicle, seed, kind, channels = job
    run, params = recording(rig, vehicle, seed)
    clean = estimate(run, params)
    flags = int(np.count_nonzero(clean["estimator.input_fault"].astype(int)
                                 | clean["estimator.input_implausible"].astype(int)))
    results = []
    for channel in channels:
        fault = Fault(channel, kind, START_S, DURATION_S)
        metrics = fault_metrics(clean, estimate(run, params, (fault,)), (fault,))
        recovery = list(metrics["recovery_s"].values())
        results.append((channel, metrics["latency_s"][fault.label()], metrics["deviation"],
                        None if any(v is None for v in recovery) else max(recovery)))
    return rig, vehicle, flags, results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("kind", choices=FAULT_KINDS)
    parser.add_argument("--channels", nargs="+", default=["ax", "ay", "roll_rate", "pitch_rate", "yaw_rate",
                                                          "omega_fl", "omega_rr", "steering_wheel_angle"])
    parser.add_argument("--set", choices=SET_NAMES, default="tuning")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    seed, rows = run_grid(one_run, args.set, (args.kind, args.channels), args.workers)
    print(f"{args.kind} faults at {START_S:g} s for {DURATION_S:g} s, {args.set} set (noise seed {seed}), library runs")
    flagged = {c: 0 for c in args.channels}
    recovered = {c: 0 for c in args.channels}
    within = {c: 0 for c in args.channels}
    for rig, vehicle, flags, results in rows:
        line = f"{rig} {vehicle:<14} clean flags {flags:4d} |"
        for channel, latency, deviation, recovery in results:
            flagged[channel] += latency is not None and latency <= 1.0
            recovered[channel] += recovery is not None and recovery <= 1.0
            within[channel] += all(deviation[k] <= limit for k, limit in DEVIATION_LIMITS.items())
            lat = "-" if latency is None else f"{latency:.2f}"
            rec = "never" if recovery is None else f"{recovery:.2f}"
            line += f" {channel} {lat} (vx {deviation['vx']:.2f} vy {deviation['vy']:.2f} rec {rec})"
        print(line)
    print(f"{'channel':<22} {'flagged in 1 s':>14} {'recovered in 1 s':>16} {'within limits':>13}  of {len(rows)}")
    for channel in args.channels:
        print(f"{channel:<22} {flagged[channel]:>14} {recovered[channel]:>16} {within[channel]:>13}")
    print(f"clean runs with a flag: {sum(r[2] > 0 for r in rows)} of {len(rows)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
