"""Fit the error models' empirical coefficients (``vehicle_estimator.uncertainty.ErrorModelGains``)
on a set's world draws, and print how well the σ of every output is calibrated.

Each run is the library plant on a drawn world with the library estimator on its measurements
(``uncertainty.OutputUncertainty.record_terms``: per output and sample, σ² = fixed + Σ (c_i f_i)²
with the fixed part and the features f_i). The coefficients c_i² are the non-negative least-squares
fit of the squared errors' excess over the fixed part on the f_i² (outputs that share a
coefficient are fitted together: the four wheels, bank and grade). Printed: the fitted values
(to put into ``ErrorModelGains``' defaults), and per output the coverage (share of samples with
|error| ≤ 2σ) and the sharpness (median σ / RMS error) with them, pooled and the median and
5th-percentile run.

    python benchmarks/fit_uncertainty.py --set tuning [--worlds 2] [--rigs M1 ... M12] [--every 5]
    python benchmarks/fit_uncertainty.py --set validation --check   # no fit: the defaults' calibration

``--cache FILE`` keeps the runs (the estimator's terms depend on the code: delete it after a change).
"""

from __future__ import annotations

import argparse
import math
import pickle
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from dataclasses import fields
from pathlib import Path

import numpy as np
from scipy.optimize import minimize, nnls

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.uncertainty import ErrorModelGains
from vehicle_plant.maneuvers import MANEUVERS, maneuver
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.calibration import FLAGS
from vehicle_rigs.evaluation_sets import SET_NAMES, evaluation_set
from vehicle_rigs.worlds import draw_world

WHEELS = ("fl", "fr", "rl", "rr")
SKIP_S = 0.5  # the first samples start from the estimator's initial state
# estimator output → the plant's truth (library run names)
TRUTH = {"vx": "vx", "vy": "vy", "roll": "roll", "pitch": "pitch", "mass": "mass", "road_bank": "road_bank",
         "road_grade": "road_grade", "road_friction": "peak_friction",
         **{f"{q}_{w}": f"{q}_{w}" for q in ("fx", "fy", "fz") for w in WHEELS},
         "cornering_stiffness_front": "cornering_stiffness_front",
         "cornering_stiffness_rear": "cornering_stiffness_rear"}
# the terms' keys (uncertainty.OutputUncertainty.terms) → output names
TERM_KEYS = {**{k: k for k in ("vx", "vy", "roll", "pitch", "mass", "road_bank", "road_grade", "road_friction",
                                "cornering_stiffness_front", "cornering_stiffness_rear")},
             **{f"{q}_{i}": f"{q}_{w}" for q in ("fx", "fy", "fz") for i, w in enumerate(WHEELS)}}


def one_run(job: tuple[str, int, int]) -> dict:
    """Errors, σ and terms of every output on one world (every ``every``-th sample)."""
    rig, seed, every = job
    world = draw_world(maneuver(rig), seed)
    run = run_maneuver(world.maneuver)
    estimator = IntegratedEstimator(world.estimator)
    estimator.uncertainty.record_terms = True
    columns = [run[f"meas_{n}"] for n in INPUT_NAMES]
    rows: dict[str, list] = defaultdict(list)
    flags: dict[str, list[tuple[bool, bool]]] = defaultdict(list)  # flag → (valid, beyond its bound) per sample
    bounds = world.estimator.validity
    for k in range(len(run["time"])):
        out = estimator.step(SensorSample.from_list([float(c[k]) for c in columns]), 0.005)
        values = out.values()
        for flag, (names, field, relative) in FLAGS.items():
            bound = getattr(bounds, field)
            beyond = False
            for name in names:
                estimate = values[name]
                limit = bound * abs(estimate) if relative else bound
                beyond = beyond or abs(estimate - float(run[TRUTH[name]][k])) > limit
            flags[flag].append((bool(getattr(out, flag)), beyond))
        if run["time"][k] < SKIP_S or k % every:
            continue
        for key, terms in estimator.uncertainty.terms.items():
            if terms is None:
                continue
            name = TERM_KEYS[key]
            error = values[name] - float(run[TRUTH[name]][k])
            rows[name].append((error, values[f"{name}_std"], terms))
        for name in ("cornering_stiffness_front", "cornering_stiffness_rear", "mass", "road_friction"):
            if name not in estimator.uncertainty.terms or estimator.uncertainty.terms[name] is None:
                rows[name].append((values[name] - float(run[TRUTH[name]][k]), values[f"{name}_std"], None))
    return {"run": f"{rig}_w{seed}", "rows": dict(rows), "flags": _flags(flags)}


def _flags(samples: dict[str, list[tuple[bool, bool]]]) -> dict[str, tuple[int, int, int]]:
    """flag → (samples, valid samples, valid samples beyond the bound)."""
    return {flag: (len(v), sum(a for a, _ in v), sum(a and b for a, b in v)) for flag, v in samples.items()}


def print_flags(runs: list[dict]) -> None:
    print(f"{'flag':28s} {'valid share':>11s} {'beyond, all':>11s} {'runs > 1 %':>10s}  worst run")
    for flag in FLAGS:
        stats = [(r["flags"][flag], r["run"]) for r in runs]
        n, valid, beyond = (sum(s[i] for s, _ in stats) for i in range(3))
        share = [(s[2] / s[1] if s[1] else 0.0, run) for s, run in stats]
        worst = max(share)
        print(f"{flag:28s} {valid / n:11.3f} {beyond / valid if valid else 0.0:11.4f} "
              f"{sum(x > 0.01 for x, _ in share):10d}  {worst[1]} ({worst[0]:.3f})")


def fit(runs: list[dict]) -> dict[str, float]:
    """Each ErrorModelGains coefficient by maximum likelihood over every output that uses it: the
    errors as zero-mean Gaussians of variance fixed + Σ c_i² f_i², the c_i² ≥ 0 minimising
    Σ w (log σ² + e² / σ²), every run's samples of an output weighing 1 together (started from the
    least-squares fit of e² − fixed on the f_i²)."""
    systems: dict[tuple[str, ...], list] = defaultdict(list)
    for run in runs:
        for rows in run["rows"].values():
            used = [terms for _, _, terms in rows if terms is not None]
            for error, _, terms in rows:
                if terms is None:
                    continue
                fixed, features, names = terms
                # every run weighs the same (a 180 s drive would otherwise outweigh twelve 15 s rigs)
                systems[names].append((error * error, fixed, [f * f for f in features], 1.0 / len(used)))
    fitted: dict[str, float] = {}
    for names, rows in systems.items():
        e2 = np.array([r[0] for r in rows])
        fixed = np.array([r[1] for r in rows])
        a = np.array([r[2] for r in rows])
        weight = np.array([r[3] for r in rows])
        weight /= weight.sum()
        scale = np.maximum(np.sqrt(np.mean(a * a, axis=0)), 1e-30)  # conditioning
        a = a / scale
        start, _ = nnls(a, e2 - fixed)
        tiny = 1e-12 * max(float(np.mean(e2)), 1e-30)

        def nll(log_c2: np.ndarray, fixed=fixed, a=a, e2=e2, tiny=tiny, weight=weight) -> float:
            var = fixed + a @ np.exp(log_c2) + tiny
            return float(np.sum(weight * (np.log(var) + e2 / var)))

        x0 = np.log(np.maximum(start, 1e-6 * max(float(np.mean(e2)), 1e-30)))
        best = minimize(nll, x0, method="Nelder-Mead" if len(x0) > 1 else "Powell",
                        options={"maxiter": 4000, "xatol": 1e-4, "fatol": 1e-9})
        for name, value in zip(names, np.exp(best.x) / scale):
            fitted[name] = math.sqrt(max(float(value), 0.0))
    return fitted


def calibration(runs: list[dict], gains: dict[str, float] | None) -> None:
    """Coverage and sharpness per output, σ from ``gains`` (None: as the estimator reported)."""
    per_output: dict[str, list[tuple[float, float]]] = defaultdict(list)  # (coverage, sharpness) per run
    pooled: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for run in runs:
        for name, rows in run["rows"].items():
            errors, sigmas = [], []
            for error, sigma, terms in rows:
                if gains is not None and terms is not None:
                    fixed, features, names = terms
                    sigma = math.sqrt(fixed + sum((gains[n] * f) ** 2 for n, f in zip(names, features)))
                errors.append(error)
                sigmas.append(sigma)
            e, s = np.abs(np.array(errors)), np.array(sigmas)
            if len(e) == 0:
                continue
            rms = float(np.sqrt(np.mean(e * e)))
            per_output[name].append((float(np.mean(e <= 2.0 * s)), float(np.median(s)) / rms if rms > 0 else math.inf))
            pooled[name].extend(zip(e, s))
    print(f"{'output':28s} {'pooled cov':>10s} {'median run':>10s} {'p5 run':>7s} {'sharpness':>9s}")
    for name in TRUTH:
        if name not in per_output:
            continue
        cov = np.array([c for c, _ in per_output[name]])
        sharp = np.array([h for _, h in per_output[name]])
        e, s = np.array(pooled[name]).T
        print(f"{name:28s} {np.mean(e <= 2 * s):10.3f} {np.median(cov):10.3f} {np.percentile(cov, 5):7.3f} "
              f"{np.median(sharp):9.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--set", choices=SET_NAMES, default="tuning")
    parser.add_argument("--worlds", type=int, default=2, help="world draws per rig")
    parser.add_argument("--rigs", nargs="+", default=list(MANEUVERS))
    parser.add_argument("--every", type=int, default=5, help="use every n-th sample")
    parser.add_argument("--check", action="store_true", help="no fit: the calibration of the defaults")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cache", type=Path, help="keep the runs in this pickle and reuse them (same code only)")
    args = parser.parse_args()
    seeds = evaluation_set(args.set).world_seeds
    jobs = [(rig, seeds[(i * args.worlds + j) % len(seeds)], args.every)
            for i, rig in enumerate(args.rigs) for j in range(args.worlds)]
    if args.cache is not None and args.cache.is_file():
        runs = pickle.loads(args.cache.read_bytes())
    else:
        with ProcessPoolExecutor(args.workers) as pool:
            runs = list(pool.map(one_run, jobs))
        if args.cache is not None:
            args.cache.write_bytes(pickle.dumps(runs))
    print(f"{len(runs)} runs on the {args.set} set ({', '.join(r['run'] for r in runs)})")
    print("\nthe defaults' calibration:")
    calibration(runs, None)
    print("\nthe defaults' validity flags (valid samples whose error exceeds the flag's bound):")
    print_flags(runs)
    if args.check:
        return
    fitted = fit(runs)
    defaults = ErrorModelGains()
    gains = {f.name: fitted.get(f.name, getattr(defaults, f.name)) for f in fields(defaults)}
    print("\nfitted ErrorModelGains:")
    for f in fields(defaults):
        mark = "" if f.name in fitted else "   (not fitted: no truth)"
        print(f"    {f.name} = {gains[f.name]:.4g}{mark}")
    print("\nwith the fitted coefficients:")
    calibration(runs, gains)


if __name__ == "__main__":
    main()
