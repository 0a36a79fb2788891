"""Speed of the full SSP rig M3 (driver, plant and estimator FMUs) through our fmpy master.

Prints the estimator FMU's doStep time through fmpy (median, p99) and the whole rig's real-time
factor, M3 extended to 30 s (the issue asks for 30 s; the car stands held after 17 s). Targets
(issue 4): estimator doStep ≤ 120 µs median; whole rig ≥ 10× real time. Run after
`python -m vehicle_rigs build`:

    python benchmarks/bench_rig.py [--repeat N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace
from pathlib import Path

from vehicle_plant.maneuvers import MANEUVERS
from vehicle_rigs.fmu_runner import DEFAULT_FMU_DIR, run_estimator_rig
from vehicle_rigs.ssp_master import load_rig, run_rig
from vehicle_rigs.ssp_sources import SSP_DIR


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    m = replace(MANEUVERS["M3"], duration_s=30.0)
    timing: list[float] = []
    run_estimator_rig(m, DEFAULT_FMU_DIR, timing=timing)
    timing.sort()
    print(f"estimator doStep through fmpy ({len(timing)} steps): median {statistics.median(timing) * 1e6:.0f} us, "
          f"p99 {timing[int(0.99 * len(timing))] * 1e6:.0f} us, max {timing[-1] * 1e6:.0f} us (target median <= 120)")
    runs = []
    for _ in range(args.repeat):
        rig = load_rig(Path(SSP_DIR) / "M3.ssp")
        rig.stop_time = 30.0
        start = time.perf_counter()
        run_rig(rig)
        runs.append(time.perf_counter() - start)
    best = min(runs)
    steps = int(round(30.0 / rig.step_size))
    print(f"SSP rig M3, 30 s, 3 FMUs, every connector recorded: best {best:.2f} s = {30.0 / best:.1f}x real time, "
          f"{best / steps * 1e6:.0f} us/step (median run {statistics.median(runs):.2f} s; target >= 10x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
