"""The cornering stiffness's model-error coefficients against what its flag promises, on an
evaluation set's runs (library runs; not a test).

Per axle the relative variance is linear in the squared coefficients of ``ErrorModelGains``
(``uncertainty.OutputUncertainty.cornering_relative_std``):

    (σ / C)² = sheet + (k_cov r)² + (k_att a)² + (k_u u)² + k_floor² + (k_young / t)² + k_seg² / t

with r the RLS covariance's relative σ, a the errors-in-variables attenuation, u the unexplained
share, t the excitation the RLS remembers and ``sheet`` the data sheet's part. Each run records
every sample's terms (``OutputUncertainty.record_terms``) and the block's own gates; the script checks
that the defaults recompose the σ the estimator reported, then scores a grid of (k_young, k_seg,
k_u, k_floor) by

- coverage: the share of the in-use samples with the axle within 2.576 σ of the truth (each
  axle's tires' K_y at the static load, as the plant reports it);
- off: the share of the valid samples (the gates, and 2.576 σ within the declared bound on both
  axles) with an axle more than 15 % off, and the runs with more than 1 % of theirs;
- the valid share on M2 and M11 from 5 s after cornering starts (true |a_y| > 1 m/s²).

The defaults' row is printed first; then the settings that keep the coverage ≥ 0.99, by their M11
valid share; then those that keep "off" ≤ 1 %. Together they show what the flag can promise with
this identification.

    python benchmarks/fit_cornering_sigma.py --set tuning [--worlds 10] [--rigs M1 ... M12] [--workers 2]
"""

from __future__ import annotations

import argparse
import itertools
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from bench_adaptive import run_setup  # the same runs as the benchmark (run from benchmarks/)

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.uncertainty import CONFIDENCE_99, ErrorModelGains
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.evaluation_sets import SET_NAMES, evaluation_set

RIGS = tuple(f"M{i}" for i in range(1, 13))
OFF_BOUND = 0.15  # "more than 15 % off"
CORNERING_AY_M_S2 = 1.0
LATE_SAMPLES = 1000  # 5 s at 5 ms after cornering starts
# the coefficients in the order of the recorded features (uncertainty's ``_terms``)
NAMES = ("cornering_covariance_scale", "cornering_attenuation_scale", "cornering_unexplained_scale",
         "cornering_floor_relative", "cornering_young_relative_s", "cornering_segment_relative_sqrt_s")
GRID = {
    "cornering_young_relative_s": (0.1, 0.2, 0.3, 0.5),
    "cornering_segment_relative_sqrt_s": (0.05, 0.1, 0.15, 0.2),
    "cornering_unexplained_scale": (0.2, 0.5, 1.0),
    "cornering_floor_relative": (0.03, 0.05, 0.07),
}


def one_run(job: tuple[str, str, int]) -> dict:
    """Per sample: each axle's relative error, the relative terms, the reported relative σ and the
    block's gates (in-use samples only)."""
    rig, kind, value = job
    m, params = run_setup(rig, kind, value)
    run = run_maneuver(m)
    truth = np.array([run["cornering_stiffness_front"][0], run["cornering_stiffness_rear"][0]])
    estimator = IntegratedEstimator(params)
    estimator.uncertainty.record_terms = True
    columns = [run[f"meas_{n}"] for n in INPUT_NAMES]
    index, error, sheet, features, reported, gates = [], [], [], [], [], []
    for k in range(len(run["time"])):
        out = estimator.step(SensorSample.from_list([float(c[k]) for c in columns]), 0.005)
        terms = [estimator.uncertainty.terms.get(f"cornering_stiffness_{axle}") for axle in ("front", "rear")]
        if terms[0] is None or terms[1] is None:
            continue
        stiffness = np.array(out.cornering_stiffness)
        index.append(k)
        error.append(stiffness / truth - 1.0)
        # the terms are in N/rad (× C); relative to the estimate they are the formula's
        sheet.append([t[0] / (c * c) for t, c in zip(terms, stiffness)])
        features.append([[f / c for f in t[1]] for t, c in zip(terms, stiffness)])
        reported.append(np.array(out.cornering_stiffness_std) / stiffness)
        gates.append(estimator.cornering_stiffness.valid)
    above = np.flatnonzero(np.abs(run["ay"]) > CORNERING_AY_M_S2)
    return {"run": f"{rig}_{kind[0]}{value}", "rig": rig, "n": len(run["time"]),
            "late_from": int(above[0]) + LATE_SAMPLES if above.size else None,
            "index": np.array(index, dtype=int), "error": np.array(error).reshape(-1, 2),
            "sheet": np.array(sheet).reshape(-1, 2), "features": np.array(features).reshape(-1, 2, len(NAMES)),
            "reported": np.array(reported).reshape(-1, 2), "gates": np.array(gates, dtype=bool),
            "bound": params.validity.cornering_stiffness_relative_error}


def relative_std(run: dict, gains: dict[str, float]) -> np.ndarray:
    """(samples, 2) relative σ with the coefficients ``gains``."""
    k = np.array([gains[name] for name in NAMES])
    return np.sqrt(run["sheet"] + np.sum((run["features"] * k) ** 2, axis=2))


def score(runs: list[dict], gains: dict[str, float]) -> dict:
    in_use = covered = valid_total = off_total = runs_off = 0
    shares: dict[str, list[float]] = {"M2": [], "M11": []}
    for run in runs:
        if run["index"].size == 0:
            if run["rig"] in shares and run["late_from"] is not None and run["late_from"] < run["n"]:
                shares[run["rig"]].append(0.0)
            continue
        rel = relative_std(run, gains)
        z = np.abs(run["error"]) / np.maximum(rel, 1e-12)
        in_use += z.size
        covered += int(np.count_nonzero(z <= CONFIDENCE_99))
        valid = run["gates"] & np.all(CONFIDENCE_99 * rel <= run["bound"], axis=1)
        off = np.max(np.abs(run["error"]), axis=1) > OFF_BOUND
        valid_total += int(valid.sum())
        off_total += int(np.count_nonzero(valid & off))
        runs_off += bool(valid.any() and np.count_nonzero(valid & off) > 0.01 * valid.sum())
        if run["rig"] in shares and run["late_from"] is not None and run["late_from"] < run["n"]:
            late = run["index"] >= run["late_from"]
            shares[run["rig"]].append(float(np.count_nonzero(valid & late)) / (run["n"] - run["late_from"]))
    return {"coverage": covered / max(in_use, 1), "off": off_total / max(valid_total, 1), "runs_off": runs_off,
            "valid": valid_total, "M2": float(np.mean(shares["M2"])) if shares["M2"] else float("nan"),
            "M11": float(np.mean(shares["M11"])) if shares["M11"] else float("nan")}


def _row(gains: dict[str, float], s: dict) -> str:
    return (f"young {gains['cornering_young_relative_s']:<4g} segment {gains['cornering_segment_relative_sqrt_s']:<4g} "
            f"unexplained {gains['cornering_unexplained_scale']:<4g} floor {gains['cornering_floor_relative']:<4g} | "
            f"coverage {s['coverage']:.3f}  off {100 * s['off']:5.2f} % ({s['runs_off']} runs > 1 %)  "
            f"valid share M2 {100 * s['M2']:3.0f} %  M11 {100 * s['M11']:3.0f} %")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="tuning", choices=SET_NAMES)
    parser.add_argument("--worlds", type=int, default=10)
    parser.add_argument("--rigs", nargs="+", default=list(RIGS))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    chosen = evaluation_set(args.set)
    jobs = [(rig, "seed", s) for rig in args.rigs for s in chosen.sensor_seeds]
    jobs += [(rig, "world", w) for rig in args.rigs for w in chosen.world_seeds[:args.worlds]]
    with ProcessPoolExecutor(args.workers) as pool:
        runs = list(pool.map(one_run, jobs))
    defaults = {name: getattr(ErrorModelGains(), name) for name in NAMES}
    worst = max((float(np.max(np.abs(relative_std(r, defaults) - r["reported"]))) for r in runs if r["index"].size),
                default=0.0)
    print(f"{args.set} set: sensor seeds {list(chosen.sensor_seeds)}, worlds {list(chosen.world_seeds[:args.worlds])}, "
          f"{len(runs)} runs; the defaults recompose the reported σ within {worst:.1e} (relative)")
    print("defaults:  " + _row(defaults, score(runs, defaults)))
    rows = []
    for values in itertools.product(*GRID.values()):
        gains = {**defaults, **dict(zip(GRID, values))}
        rows.append((gains, score(runs, gains)))
    covered = sorted((r for r in rows if r[1]["coverage"] >= 0.99),
                     key=lambda r: (-r[1]["M11"], -r[1]["M2"], r[1]["off"]))
    print("coverage ≥ 0.99, by the M11 valid share:")
    for gains, s in covered[:5]:
        print("  " + _row(gains, s))
    sharp = sorted((r for r in rows if r[1]["off"] <= 0.01 and r[1]["runs_off"] == 0),
                   key=lambda r: (-r[1]["M11"], -r[1]["M2"], -r[1]["coverage"]))
    print("valid samples more than 15 % off ≤ 1 % in every run, by the M11 valid share:")
    for gains, s in sharp[:5]:
        print("  " + _row(gains, s))
    return 0 if math.isfinite(worst) and worst < 1e-6 else 1


if __name__ == "__main__":
    raise SystemExit(main())
