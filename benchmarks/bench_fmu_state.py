"""FMU state through fmpy: the size of a serialised state and the time to get, serialise,
deserialise and set it, per FMU, after a few seconds of rig M3.

A master that checkpoints every step (rollback, HIL replay) pays these per step; a state is JSON of
numbers and names (the FMU runtime's state codec), so its size is what the slaves hold.
Absolute times depend on the machine (name it beside any figure you quote).

    python benchmarks/bench_fmu_state.py [--fmu-dir plant_fmus] [--repeats 50]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from vehicle_estimator.interface import INPUT_NAMES
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.fmu_runner import DEFAULT_FMU_DIR, FmuInstance

DT = 0.005


def _measure(slave, repeats: int) -> tuple[int, tuple[float, ...]]:
    """(bytes of the serialised state, median ms of get, serialise, deserialise, set). Each
    serialisation is of a state just taken (the runtime keeps a state's bytes once serialised)."""
    times: dict[str, list[float]] = {"get": [], "serialise": [], "deserialise": [], "set": []}
    data = b""
    for _ in range(repeats):
        start = time.perf_counter()
        state = slave.getFMUstate()
        times["get"].append(time.perf_counter() - start)
        start = time.perf_counter()
        data = slave.serializeFMUstate(state)
        times["serialise"].append(time.perf_counter() - start)
        start = time.perf_counter()
        restored = slave.deSerializeFMUstate(data)
        times["deserialise"].append(time.perf_counter() - start)
        start = time.perf_counter()
        slave.setFMUstate(restored)
        times["set"].append(time.perf_counter() - start)
        slave.freeFMUstate(state)
        slave.freeFMUstate(restored)
    return len(data), tuple(statistics.median(v) * 1e3 for v in times.values())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    recording = run_maneuver(replace(MANEUVERS["M3"], duration_s=5.0), dt=DT)
    rows = np.column_stack([recording[f"meas_{n}"] for n in INPUT_NAMES])
    print(f"machine: {platform.node()} {platform.machine()}, Python {platform.python_version()}; "
          f"median of {args.repeats} calls after 5 s of M3")
    print(f"{'FMU':<24} {'bytes':>8} {'get ms':>8} {'serialise ms':>13} {'deserialise ms':>15} {'set ms':>8}")
    for model in ("IntegratedEstimatorFmu", "VehiclePlant", "ManeuverDriverFmu"):
        fmu = FmuInstance(args.fmu_dir / f"{model}.fmu", f"bench_{model}")
        try:
            fmu.initialize(MANEUVERS["M3"].plant_parameters() if model == "VehiclePlant" else {})
            inputs = fmu.vr(list(INPUT_NAMES)) if model == "IntegratedEstimatorFmu" else None
            for k, row in enumerate(rows):
                if inputs is not None:
                    fmu.slave.setReal(inputs, [float(x) for x in row])
                fmu.slave.doStep(k * DT, DT)
            size, times = _measure(fmu.slave, args.repeats)
            print(f"{model:<24} {size:>8} " + " ".join(f"{t:>{w}.2f}" for t, w in zip(times, (8, 13, 15, 8))))
        finally:
            fmu.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
