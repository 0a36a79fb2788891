"""Each estimate's RMS error at several sample times, the catalogue's maneuvers (not a test).

For each maneuver the plant (library) records its sensors at each ``--dt`` and the estimator runs
on that recording at the same step; the RMS error against the truth after the first 2 s is printed
per output and step, with the inputs flagged (``input_fault`` or ``input_implausible``) as a count
of samples. An estimator whose windows, memories and thresholds are in seconds is as accurate at
every step; the gains were chosen at 5 ms. The sensor model draws its noise per sample, so each
step is another noise realisation; ``--ideal-sensors`` (noise-free, unbiased, untoothed) leaves only
the estimator's own dependence on the step.

    python benchmarks/bench_sample_rates.py [--maneuvers M2 M3] [--dt 0.002 0.005 0.01] [--ideal-sensors]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from vehicle_estimator import EstimatorParameters, IntegratedEstimator, SensorSample
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver

SIGNALS = ("vx", "vy", "roll", "pitch", "fx_fl", "fx_rl", "fy_fl", "fy_rr", "fz_fl", "fz_rr", "mass",
           "road_bank", "road_grade")
SETTLE_S = 2.0


def errors(name: str, dt: float, ideal_sensors: bool = False) -> dict[str, float]:
    """RMS error of each of ``SIGNALS`` after ``SETTLE_S`` and the flagged samples, at step ``dt``."""
    m = MANEUVERS[name]
    if ideal_sensors:
        m = replace(m, sensors=replace(m.sensors, enabled=False))
    r = run_maneuver(m, dt)
    estimator = IntegratedEstimator(EstimatorParameters())
    estimates = {s: [] for s in SIGNALS}
    flagged = 0
    for k in range(len(r["time"])):
        out = estimator.step(SensorSample.from_list([float(r[f"meas_{n}"][k]) for n in INPUT_NAMES]), dt).values()
        for s in SIGNALS:
            estimates[s].append(out[s])
        flagged += bool(out["input_fault"] or out["input_implausible"])
    late = r["time"] > SETTLE_S
    result = {s: float(np.sqrt(np.mean((np.asarray(estimates[s]) - r[s])[late] ** 2))) for s in SIGNALS}
    result["flagged samples"] = flagged
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maneuvers", nargs="+", default=["M2", "M3"])
    parser.add_argument("--dt", nargs="+", type=float, default=[0.002, 0.005, 0.01])
    parser.add_argument("--ideal-sensors", action="store_true", help="the plant's sensor model switched off")
    args = parser.parse_args(argv)
    sensors = "ideal sensors" if args.ideal_sensors else "the catalogue's sensors"
    print(f"RMS error after {SETTLE_S:g} s (SI units: m/s, rad, N, kg), catalogue maneuvers with {sensors}, library")
    print(f"{'rig':<4} {'output':<16}" + "".join(f"{f'{dt * 1e3:g} ms':>12}" for dt in args.dt))
    for name in args.maneuvers:
        rows = {dt: errors(name, dt, args.ideal_sensors) for dt in args.dt}
        for key in rows[args.dt[0]]:
            print(f"{name:<4} {key:<16}" + "".join(f"{rows[dt][key]:12.4g}" for dt in args.dt))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
