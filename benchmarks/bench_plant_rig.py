"""Speed of the plant rig: M3 over 30 s through fmpy with the driver and plant FMUs at 5 ms.

M3's slalom and braking last 17 s; the run is extended to 30 s (the car then stands held), as
the issue asks for 30 s. Prints the real-time factor of the whole rig, the time per communication step (driver + plant +
FMI calls), and, for comparison in the same run, the library alone (no FMI). Target:
at least 10x faster than real time on one core. Run after `vehicle-rigs build`:

    python benchmarks/bench_plant_rig.py [--repeat N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.fmu_runner import DEFAULT_FMU_DIR, run_plant_rig


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--fmu-dir", default=str(DEFAULT_FMU_DIR))
    args = parser.parse_args()
    m = replace(MANEUVERS["M3"], duration_s=30.0)
    dt = 0.005
    steps = int(round(m.duration_s / dt))
    rig, lib = [], []
    for _ in range(args.repeat):
        start = time.perf_counter()
        run_plant_rig(m, args.fmu_dir, dt, record=["true_vx", "meas_ay"])
        rig.append(time.perf_counter() - start)
        start = time.perf_counter()
        run_maneuver(m, dt)
        lib.append(time.perf_counter() - start)
    best_rig, best_lib = min(rig), min(lib)
    print(f"M3, {m.duration_s:.0f} s simulated at {dt * 1e3:.0f} ms, {steps} steps, best of {args.repeat}")
    print(f"fmpy rig (driver + plant FMUs): {best_rig:.2f} s  real-time factor {m.duration_s / best_rig:.1f}x  "
          f"{best_rig / steps * 1e6:.0f} us/step  (median run {statistics.median(rig):.2f} s)")
    print(f"library only (no FMI):          {best_lib:.2f} s  real-time factor {m.duration_s / best_lib:.1f}x  "
          f"{best_lib / steps * 1e6:.0f} us/step")
    print(f"FMI + driver overhead: {(best_rig - best_lib) / steps * 1e6:.0f} us/step; target: rig >= 10x real time")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
