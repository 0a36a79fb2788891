"""Speed of the full SSP rig M3 (driver, plant and estimator FMUs) through our fmpy master.

All figures come from one run on one machine, so their ratios are what to compare:

- each FMU's doStep wall time inside the rig (median and p99 over M3 extended to 30 s; the car
  stands held after 17 s);
- the whole rig's time per communication step (exchange, the three doSteps, every connector
  recorded), and the whole run's real-time factor (instantiation included);
- the plant library alone (no FMI) per step, for the FMI overhead;
- the plant's JIT warm-up, measured in fresh processes: importing the packed plant library and
  running its first step with the machine code the FMU ships (numba's cache), and the same with
  the cache removed (a compile from scratch, what a host on another CPU type pays once).

Targets: plant doStep ≤ 0.5× the estimator's doStep; rig step ≤ 2× the estimator's
doStep; estimator doStep ≤ 120 µs median; rig ≥ 10× real time. Run after
`python -m vehicle_rigs build`:

    python benchmarks/bench_rig.py [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import replace
from pathlib import Path

from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.cli import RIG_DIR
from vehicle_rigs.fmu_runner import DEFAULT_FMU_DIR
from vehicle_rigs.ssp_master import STEP_TIMING_KEY, load_rig, run_rig

_FIRST_STEP = """
import sys, time
start = time.perf_counter()
sys.path.insert(0, {resources!r})
import importlib
lib = importlib.import_module({package!r})
vehicle = importlib.import_module({package!r} + ".vehicle")
model = vehicle.VehicleModel(lib.SUV_EQUINOX)
model.step(vehicle.VehicleInputs(), 0.005)
print(time.perf_counter() - start)
"""


def _warm_up_s(fmu: Path, keep_cache: bool) -> float:
    """Seconds from a fresh interpreter to the first plant step, from the FMU's packed library."""
    with tempfile.TemporaryDirectory() as tmp:
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(tmp)
        resources = Path(tmp) / "resources"
        package = next(p.name for p in resources.iterdir() if p.is_dir() and p.name.startswith("vehicle_plant"))
        if not keep_cache:
            for f in (resources / package / "__pycache__").glob("*.nb?"):
                f.unlink()
        env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
        code = _FIRST_STEP.format(resources=str(resources), package=package)
        out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True)
        return float(out.stdout.split()[-1])


def _summary(samples: list[float]) -> tuple[float, float]:
    ordered = sorted(samples)
    return statistics.median(ordered), ordered[int(0.99 * (len(ordered) - 1))]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"machine: {platform.node()} {platform.machine()} {platform.processor()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}")
    m = replace(MANEUVERS["M3"], duration_s=30.0)
    runs, per_fmu = [], {}
    for _ in range(args.repeat):
        rig = load_rig(RIG_DIR / "M3.ssp")
        rig.stop_time = 30.0
        timing: dict[str, list[float]] = {}
        start = time.perf_counter()
        run_rig(rig, step_timing=timing)
        runs.append(time.perf_counter() - start)
        for name, samples in timing.items():
            per_fmu.setdefault(name, []).extend(samples)
    steps = int(round(30.0 / rig.step_size))
    medians = {}
    print(f"SSP rig M3, 30 s at {rig.step_size * 1e3:g} ms, {steps} steps x {args.repeat} runs")
    for name, samples in per_fmu.items():
        median, p99 = _summary(samples)
        medians[name] = median
        label = "whole step" if name == STEP_TIMING_KEY else f"{name} doStep"
        print(f"  {label:18s}: median {median * 1e6:6.1f} us, p99 {p99 * 1e6:6.1f} us")
    rig_step = medians[STEP_TIMING_KEY]
    library = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        run_maneuver(m)
        library.append(time.perf_counter() - start)
    print(f"  plant library (driver + plant + sensors, no FMI): {min(library) / steps * 1e6:.1f} us/step")
    print(f"  whole run (instantiation and initialisation included): best {min(runs):.2f} s = "
          f"{30.0 / min(runs):.1f}x real time (median run {statistics.median(runs):.2f} s)")
    est = medians["estimator"]
    print(f"ratios: plant doStep / estimator doStep = {medians['plant'] / est:.2f} (target <= 0.5); "
          f"rig step / estimator doStep = {rig_step / est:.2f} (target <= 2)")
    fmu = Path(DEFAULT_FMU_DIR) / "VehiclePlant.fmu"
    cached = min(_warm_up_s(fmu, True) for _ in range(2))
    cold = _warm_up_s(fmu, False)
    print(f"plant JIT warm-up (fresh process to first step): {cached:.2f} s with the FMU's compiled cache, "
          f"{cold:.2f} s compiling from scratch")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
