"""How far a small fault stands out from the plausibility tests' own error (not a test).

The fault campaign's bias steps (0.5 m/s², 0.02 rad/s, ...) are not flagged. This measures why,
per plausibility test of ``vehicle_estimator.sensor_health``: on library runs of the fault
campaign's maneuvers and vehicles (M1, M2, M3 × SUV, compact car, the set's first noise seed), the
test's signed normalised deviation d = (e − ē) / σ (``ResidualTestBank.z`` with the sign of e − ē) is
low-passed over τ, and

- clean: the largest |d̄| of the clean run, anywhere in it (what a detector on d̄ must stay below);
- fault: the largest |d̄| from the fault's start (8 s) to 0.8 s into it (what it must reach in time).

A detector can flag the fault within 1 s without false flags on these runs only where "fault"
exceeds "clean" by a margin; 0.00 under "fault" means the test was not judging then (the car
stopping, the test's steady-cornering or gripping-wheel gate closed). Each row: one channel and τ,
six runs in the order M1 SUV, M1 compact, M2 SUV, M2 compact, M3 SUV, M3 compact.

    python benchmarks/bench_fault_separability.py [--set tuning] [--kind bias] [--taus 0.1 0.25 0.5]
"""

from __future__ import annotations

import argparse

import numpy as np
from bench_fault_library import recording, run_grid  # the same recordings and grid (run from benchmarks/)

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_rigs.evaluation_sets import SET_NAMES
from vehicle_rigs.fault_injection import Fault, FaultInjector

# the channels with a residual test (sensor_health), and the test's index
CHANNELS = ("ax", "ay", "az", "roll_rate", "pitch_rate", "yaw_rate", "omega_fl", "omega_rr", "steering_wheel_angle")
START_S, DURATION_S, WITHIN_S = 8.0, 1.0, 0.8


def signed_deviations(run: dict, params: EstimatorParameters, fault: Fault | None) -> np.ndarray:
    """Per step and input, the residual test's signed normalised deviation (0 while not judged)."""
    estimator = IntegratedEstimator(params)
    injector = FaultInjector((fault,)) if fault else None
    columns = [run[f"meas_{n}"] for n in INPUT_NAMES]
    out = np.zeros((len(run["time"]), len(INPUT_NAMES)))
    for k, t in enumerate(run["time"]):
        values = [float(c[k]) for c in columns]
        if injector:
            values = injector.apply(float(t), values)
        estimator.step(SensorSample.from_list(values), 0.005)
        tests = estimator.health.tests
        for i in range(len(INPUT_NAMES)):
            out[k, i] = tests.z[i] if tests.residual[i] >= tests.offset[i] else -tests.z[i]
    return out


def low_pass(x: np.ndarray, tau_s: float, dt: float = 0.005) -> np.ndarray:
    y = np.zeros_like(x)
    weight = dt / tau_s
    for k in range(1, len(x)):
        y[k] = y[k - 1] + weight * (x[k] - y[k - 1])
    return y


def one_run(job: tuple) -> dict:
    rig, vehicle, seed, kind, taus = job
    run, params = recording(rig, vehicle, seed)
    clean = signed_deviations(run, params, None)
    t = run["time"]
    early = (t >= START_S) & (t < START_S + WITHIN_S)
    out = {}
    for channel in CHANNELS:
        i = INPUT_NAMES.index(channel)
        faulted = signed_deviations(run, params, Fault(channel, kind, START_S, DURATION_S))
        for tau in taus:
            out[(channel, tau)] = (float(np.max(np.abs(low_pass(clean[:, i], tau)))),
                                   float(np.max(np.abs(low_pass(faulted[:, i], tau)[early]))))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=SET_NAMES, default="tuning")
    parser.add_argument("--kind", default="bias", help="a fault_injection.FAULT_KINDS entry")
    parser.add_argument("--taus", type=float, nargs="+", default=[0.1, 0.25, 0.5])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    seed, rows = run_grid(one_run, args.set, (args.kind, args.taus), args.workers)
    print(f"{args.kind} faults, {args.set} set (noise seed {seed}): max |low-passed signed deviation| [σ]")
    print(f"{'channel':<22} {'tau s':>5}  {'clean (6 runs)':<36} {'fault, first 0.8 s (6 runs)'}")
    for channel in CHANNELS:
        for tau in args.taus:
            clean = " ".join(f"{r[(channel, tau)][0]:5.2f}" for r in rows)
            fault = " ".join(f"{r[(channel, tau)][1]:5.2f}" for r in rows)
            print(f"{channel:<22} {tau:5.2f}  {clean:<36} {fault}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
