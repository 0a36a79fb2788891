"""Real-time (HIL-style) run of a rig: every communication step released at its wall-clock time.

Prints the per-step latency (release → end of the step's work: exchange, every FMU's doStep,
recording) as median, p99 and max, and the deadline misses, for the rig paced at its own step
(200 Hz for the catalogue's rigs). Default: the first 60 s of M11 (stop-and-go, country road,
hill), driver + plant + estimator FMUs through the SSP master. Run on a quiet machine and name it
beside the figures; the deadline is the step (5 ms).

    python benchmarks/bench_realtime.py [--rig M11] [--seconds 60]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from vehicle_rigs.cli import resolve_rig  # noqa: E402
from vehicle_rigs.realtime import RealtimePacer  # noqa: E402
from vehicle_rigs.ssp_master import STEP_TIMING_KEY, load_rig, run_rig  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rig", default="M11")
    parser.add_argument("--seconds", type=float, default=60.0)
    args = parser.parse_args(argv)
    rig = load_rig(resolve_rig(args.rig))
    rig.stop_time = min(rig.stop_time, rig.start_time + args.seconds)
    pacer = RealtimePacer(rig.step_size)
    timing: dict[str, list[float]] = {}
    run_rig(rig, pacer=pacer, step_timing=timing)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}")
    print(f"{rig.name}: {pacer.report().format()}")
    for name, values in timing.items():
        if name == STEP_TIMING_KEY:
            continue
        ordered = sorted(values)
        n = len(ordered)
        p99 = ordered[int(0.99 * (n - 1))]
        print(f"  {name:<10} doStep median {ordered[n // 2] * 1e3:.3f} ms, p99 {p99 * 1e3:.3f} ms, "
              f"max {ordered[-1] * 1e3:.3f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
