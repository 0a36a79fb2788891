"""What a car's sensor set costs the estimator (not a test): catalogue rigs on an evaluation set's
worlds, each run once with every input, once without wheel torques, once CAN-only (wheel speeds,
steering, yaw rate and a_y) and once without roll and pitch rates, through the library (the FMU
campaign ``sensor_sets`` runs the same through the FMUs). Prints per rig and sensor set the v_y RMS
error, the total F_x NRMS (RMS error over max |truth|), the per-wheel F_x 2σ coverage, whether the
mass's 2σ covers its error, the grade's 2σ coverage, and the non-finite outputs and ``input_fault``
samples (both must be 0).

    python benchmarks/bench_sensor_sets.py [--set validation] [--rigs M2 M3 M4 M5] [--worlds 2]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from vehicle_estimator import IntegratedEstimator
from vehicle_estimator.interface import INPUT_NAMES, WHEELS
from vehicle_estimator.parameter_names import parameters_from_flat
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.campaign_runs import RunSpec, run_setup
from vehicle_rigs.evaluation_sets import evaluation_set
from vehicle_rigs.sensor_sets import SENSOR_SETS

DT = 0.005


def run(record: dict, flat: dict) -> dict[str, np.ndarray]:
    estimator = IntegratedEstimator(parameters_from_flat(flat))
    measured = np.column_stack([record[f"meas_{name}"] for name in INPUT_NAMES])
    names = ("vx", "vy", "mass", "mass_std", "road_grade", "road_grade_std", "input_fault")
    rows: dict[str, list] = {name: [] for name in names + ("fx", "fx_std", "finite")}
    for values in measured:
        out = estimator.step_values(values.tolist(), DT)
        for name in names:
            rows[name].append(getattr(out, name))
        rows["fx"].append(out.fx)
        rows["fx_std"].append(out.fx_std)
        rows["finite"].append(all(math.isfinite(float(v)) for v in out.values().values()))
    return {k: np.asarray(v) for k, v in rows.items()}


def figures(record: dict, est: dict[str, np.ndarray], skip: int) -> dict[str, float]:
    truth_fx = np.column_stack([record[f"fx_{w}"] for w in WHEELS])[skip:]
    fx, fx_std = est["fx"][skip:], est["fx_std"][skip:]
    total_error = fx.sum(axis=1) - truth_fx.sum(axis=1)
    mass_error = abs(est["mass"][-1] - record["mass"][-1])
    grade_error = np.abs(est["road_grade"][skip:] - record["road_grade"][skip:])
    return {
        "vy_rms": float(np.sqrt(np.mean((est["vy"][skip:] - record["vy"][skip:]) ** 2))),
        "fx_total_nrms": float(np.sqrt(np.mean(total_error ** 2)) / max(np.max(np.abs(truth_fx.sum(axis=1))), 1.0)),
        "fx_cov": float(np.mean(np.abs(fx - truth_fx) <= 2.0 * fx_std)),
        "mass_cov": float(mass_error <= 2.0 * est["mass_std"][-1]),
        "grade_cov": float(np.mean(grade_error <= 2.0 * est["road_grade_std"][skip:])),
        "nonfinite": float(np.sum(~est["finite"])),
        "faults": float(np.sum(est["input_fault"] != 0)),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="validation")
    parser.add_argument("--rigs", nargs="+", default=["M2", "M3", "M4", "M5"])
    parser.add_argument("--worlds", type=int, default=2)
    parser.add_argument("--sensor-sets", nargs="+", default=list(SENSOR_SETS))
    args = parser.parse_args()
    chosen = evaluation_set(args.set)
    specs = [RunSpec(rig, noise_seed=seed) for rig in args.rigs for seed in chosen.sensor_seeds[:1]]
    specs += [RunSpec(rig, world_seed=seed) for rig in args.rigs for seed in chosen.world_seeds[:args.worlds]]
    keys = ("vy_rms", "fx_total_nrms", "fx_cov", "mass_cov", "grade_cov", "nonfinite", "faults")
    print(f"{chosen.describe()}; the first second left out (the filters start)")
    print(f"{'run':<24} {'sensor set':<12} " + " ".join(f"{k:>13}" for k in keys))
    pooled: dict[str, list[dict[str, float]]] = {name: [] for name in args.sensor_sets}
    for spec in specs:
        maneuver, flat, _ = run_setup(spec)
        record = run_maneuver(maneuver)
        for name in args.sensor_sets:
            est = run(record, {**flat, **SENSOR_SETS[name]})
            f = figures(record, est, int(round(1.0 / DT)))
            pooled[name].append(f)
            print(f"{spec.label():<24} {name:<12} " + " ".join(f"{f[k]:13.3f}" for k in keys), flush=True)
    print("pooled (mean over runs; nonfinite and faults: sums)")
    for name, rows in pooled.items():
        line = " ".join(f"{(np.sum if k in ('nonfinite', 'faults') else np.mean)([r[k] for r in rows]):13.3f}"
                        for k in keys)
        print(f"{'':<24} {name:<12} {line}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
