"""Per-step time of ``IntegratedEstimator.step`` over 60 s of 200 Hz sensor data.

The data is the plant's sensor output for M3 (slalom with acceleration and braking) repeated to
60 s; the timing covers only the estimator. Prints median, p99 and maximum in µs. Targets:
median ≤ 100 µs, p99 ≤ 300 µs on one core.

``--against REF`` also times the estimator of an earlier commit (checked out with ``git worktree``
into a temporary directory) on the same samples, alternating the two in separate processes
(``--rounds`` each), and prints the ratio of the medians (a release may cost at most 1.2× the
previous one, measured in one run). A machine's absolute figures vary by
2× from one to the next; the ratio of interleaved runs does not.

    python benchmarks/bench_estimator_step.py [--seconds 60] [--method ukf|ekf] [--against 1ef7d7a]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DT = 0.005


def _samples(seconds: float) -> list[dict[str, float]]:
    from vehicle_estimator.interface import INPUT_NAMES
    from vehicle_plant.maneuvers import MANEUVERS
    from vehicle_plant.simulation import run_maneuver

    r = run_maneuver(MANEUVERS["M3"], DT)
    base = [{n: float(r[f"meas_{n}"][k]) for n in INPUT_NAMES} for k in range(len(r["time"]))]
    return [base[k % len(base)] for k in range(int(seconds / DT))]


def time_steps(samples: list[dict[str, float]], method: str) -> list[float]:
    """Per-step wall time [µs] of the ``vehicle_estimator`` found on ``sys.path``."""
    from dataclasses import replace

    from vehicle_estimator import EstimatorParameters, IntegratedEstimator, SensorSample
    from vehicle_estimator.lateral_force_ukf import LateralForceGains

    params = replace(EstimatorParameters(), lateral_force=LateralForceGains(method=method))
    est = IntegratedEstimator(params)
    prepared = [SensorSample.from_mapping(s) for s in samples]
    times = []
    clock = time.perf_counter_ns
    for s in prepared:
        t0 = clock()
        est.step(s, DT)
        times.append((clock() - t0) / 1000.0)
    return times


def _summary(times: list[float]) -> tuple[float, float, float, float]:
    ordered = sorted(times)
    return (statistics.median(ordered), ordered[int(0.99 * len(ordered))], ordered[-1], statistics.fmean(ordered))


def _child(samples_file: str, method: str, out_file: str) -> None:
    samples = json.loads(Path(samples_file).read_text())
    Path(out_file).write_text(json.dumps(time_steps(samples, method)))


def _timed_in_process(src: Path, samples_file: Path, method: str, workdir: Path) -> list[float]:
    out = workdir / "times.json"
    env = dict(os.environ, PYTHONPATH=str(src))
    code = (f"import sys; sys.path.insert(0, {str(src)!r}); sys.path.insert(1, {str(REPO / 'benchmarks')!r}); "
            f"import bench_estimator_step as b; b._child({str(samples_file)!r}, {method!r}, {str(out)!r})")
    subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=workdir)
    return json.loads(out.read_text())


def compare(ref: str, seconds: float, method: str, rounds: int) -> None:
    samples = _samples(seconds)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        samples_file = work / "samples.json"
        samples_file.write_text(json.dumps(samples))
        worktree = work / "ref"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(worktree), ref],
                       check=True, capture_output=True)
        try:
            medians: dict[str, list[float]] = {"this tree": [], ref: []}
            for _ in range(rounds):
                for label, src in (("this tree", REPO / "src"), (ref, worktree / "src")):
                    times = _timed_in_process(src, samples_file, method, work)
                    medians[label].append(statistics.median(times))
                    med, p99, worst, mean = _summary(times)
                    print(f"  {label:>10}: median {med:6.1f} us  p99 {p99:6.1f} us  max {worst:7.1f} us  "
                          f"mean {mean:6.1f} us")
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(worktree)],
                           check=False, capture_output=True)
    ours, theirs = statistics.median(medians["this tree"]), statistics.median(medians[ref])
    print(f"median of {rounds} rounds: this tree {ours:.1f} us, {ref} {theirs:.1f} us, ratio {ours / theirs:.2f} "
          f"(the target: <= 1.2)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--method", choices=("ukf", "ekf"), default="ukf")
    parser.add_argument("--against", metavar="REF", help="also time this git commit's estimator and print the ratio")
    parser.add_argument("--rounds", type=int, default=3, help="alternating runs of each tree with --against")
    args = parser.parse_args()
    if args.against:
        print(f"IntegratedEstimator.step ({args.method}), {args.seconds:.0f} s of M3 data, this tree vs {args.against}")
        compare(args.against, args.seconds, args.method, args.rounds)
        return 0
    times = time_steps(_samples(args.seconds), args.method)
    med, p99, worst, mean = _summary(times)
    print(f"IntegratedEstimator.step ({args.method}), {len(times)} steps of {DT * 1e3:.0f} ms "
          f"({args.seconds:.0f} s of data)")
    print(f"median {med:.1f} us   p99 {p99:.1f} us   max {worst:.1f} us   mean {mean:.1f} us")
    print("targets: median <= 100 us, p99 <= 300 us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
