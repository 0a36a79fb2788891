"""Where an estimator step's time goes: the median wall time of each row of the composition
(``vehicle_estimator.integrated.COMPOSITION``) over M3's sensor data (not a test).

Each stage is timed with ``time.perf_counter_ns`` around it (about 0.1 µs of the figure is the
timing itself); the sum of the medians is close to the step's median. Absolute figures move by 2×
between machines; the shares do not.

    python benchmarks/bench_step_stages.py [--seconds 20]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_estimator_step import _samples  # noqa: E402

from vehicle_estimator import IntegratedEstimator, SensorSample  # noqa: E402
from vehicle_estimator.integrated import COMPOSITION  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    args = parser.parse_args()
    samples = [SensorSample.from_mapping(s) for s in _samples(args.seconds)]
    estimator = IntegratedEstimator()
    times: dict[str, list[int]] = {stage.name: [] for stage in COMPOSITION}
    clock = time.perf_counter_ns

    def timed(name, run):
        def stage(self, now, last, dt):
            start = clock()
            run(self, now, last, dt)
            times[name].append(clock() - start)
        return stage

    estimator._runs = tuple(timed(stage.name, run) for stage, run in zip(COMPOSITION, IntegratedEstimator._runs))
    for sample in samples:
        estimator.step(sample, 0.005)
    medians = {name: statistics.median(v) / 1000.0 for name, v in times.items()}
    total = sum(medians.values())
    print(f"IntegratedEstimator.step by stage, {len(samples)} steps of M3")
    for name, median in medians.items():
        print(f"  {name:<24} {median:6.1f} us  {100.0 * median / total:4.1f} %")
    print(f"  {'sum of medians':<24} {total:6.1f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
