"""Per-step time of ``IntegratedEstimator.step`` over 60 s of 200 Hz sensor data.

The data is the plant's sensor output for M3 (slalom with acceleration and braking) repeated to
60 s; the timing covers only the estimator. Prints median, p99 and maximum in µs. Targets
(issue 3): median ≤ 100 µs, p99 ≤ 300 µs on one core.

    python benchmarks/bench_estimator_step.py [--seconds 60] [--method ukf|ekf]
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

from vehicle_estimator import EstimatorParameters, IntegratedEstimator, SensorSample
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.lateral_force_ukf import LateralForceGains
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--method", choices=("ukf", "ekf"), default="ukf")
    args = parser.parse_args()
    dt = 0.005
    r = run_maneuver(MANEUVERS["M3"], dt)
    base = [SensorSample.from_mapping({n: float(r[f"meas_{n}"][k]) for n in INPUT_NAMES})
            for k in range(len(r["time"]))]
    n = int(args.seconds / dt)
    samples = [base[k % len(base)] for k in range(n)]
    params = replace(EstimatorParameters(), lateral_force=LateralForceGains(method=args.method))
    est = IntegratedEstimator(params)
    times = []
    clock = time.perf_counter_ns
    for s in samples:
        t0 = clock()
        est.step(s, dt)
        times.append((clock() - t0) / 1000.0)
    times.sort()
    p99 = times[int(0.99 * len(times))]
    print(f"IntegratedEstimator.step ({args.method}), {n} steps of {dt * 1e3:.0f} ms ({args.seconds:.0f} s of data)")
    print(f"median {statistics.median(times):.1f} us   p99 {p99:.1f} us   max {times[-1]:.1f} us   "
          f"mean {statistics.fmean(times):.1f} us")
    print("targets: median <= 100 us, p99 <= 300 us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
