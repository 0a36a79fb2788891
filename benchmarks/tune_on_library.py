"""Tuning aid: score candidate estimator settings on the libraries (no FMI), seed by seed.

How the defaults were tuned (README, "The estimator"): every variant of `bench_accuracy.py` is
simulated on the plant library once per seed (cached under ``--cache``), the estimator library is
run on the recorded sensors with the defaults and with each candidate setting, and both are scored
against `bench_accuracy.py`'s targets. Candidates are flat parameter names as in the estimator FMU
and the rigs' ``estimator.ssv`` (``vehicle_rigs``' ``flat_parameters``). Tune on seed 1; confirm on
2–4 (what `bench_accuracy.py` reports, through the FMUs).

    python benchmarks/tune_on_library.py --seeds 1 --set vy_straight_hold_s=0.3 --set vy_straight_hold_s=0.6
    python benchmarks/tune_on_library.py --seeds 2 3 4 --rigs M5 M6 M7 --set road_quiet_hold_s=1.0

Prints, per candidate, every target whose figures differ from the defaults', and the pass counts.
The libraries are not bit-identical to the FMU rigs (the master's step order and the FMUs' input
handling differ by a step), so the final word is `bench_accuracy.py`'s.
"""

from __future__ import annotations

import argparse
import pickle
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_accuracy  # noqa: E402  (the variants and targets of the benchmark itself)
from library_runs import apply_overrides, estimator_outputs  # noqa: E402

from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.interface import OUTPUTS  # noqa: E402
from vehicle_estimator.parameter_names import flat_parameters, parameters_from_flat  # noqa: E402
from vehicle_plant import payload_case  # noqa: E402
from vehicle_plant.simulation import run_maneuver  # noqa: E402
from vehicle_rigs.scoring import score  # noqa: E402

VARIANTS = {name: (m, params) for name, m, params in bench_accuracy.variants()}


def plant_run(name: str, seed: int, cache: Path) -> dict:
    """The plant library's run of a variant on a seed (truth and measurements), cached."""
    path = cache / f"{name}_seed{seed}.pkl"
    if path.exists():
        return pickle.loads(path.read_bytes())
    m, _ = VARIANTS[name]
    m = replace(m, sensors=replace(m.sensors, seed=seed))
    run = run_maneuver(m)
    run["true_mass"] = m.vehicle_parameters().with_payload(payload_case(m.payload)).mass_kg
    cache.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps(run))
    return run


def estimator_result(run: dict, params: EstimatorParameters) -> dict[str, np.ndarray]:
    """The estimator library on the recorded sensors, as the connector names `score` expects."""
    outputs = estimator_outputs(run, params)
    result = {"time": run["time"]}
    for s in OUTPUTS:  # every scored output with its truth, as the interface table pairs them
        if s.scored_as is not None:
            result[f"plant.{s.truth}"] = run[s.truth.removeprefix("true_")]
            result[f"estimator.{s.name}"] = outputs[s.name]
    result["plant.true_mass"] = np.full(len(run["time"]), run["true_mass"])
    return result


def job(args: tuple[str, int, dict, Path]):
    name, seed, overrides, cache = args
    m, defaults = VARIANTS[name]
    flat = flat_parameters(defaults)
    apply_overrides(flat, overrides)
    params = parameters_from_flat(flat)
    return name, seed, score(m.id, estimator_result(plant_run(name, seed, cache), params),
                             mass_band=bench_accuracy.MASS_BAND)


def evaluate(overrides: dict, names: list[str], seeds: list[int], cache: Path, workers: int) -> list[str]:
    with ProcessPoolExecutor(workers) as pool:
        results = list(pool.map(job, [(n, s, overrides, cache) for n in names for s in seeds]))
    scores: dict[str, list] = {}
    for name, _, s in results:
        scores.setdefault(name, []).append(s)
    lines = []
    for target in bench_accuracy.targets():
        for rig in target.rigs:
            if rig not in scores or (rig, target.metric) in bench_accuracy.CONTROLS:
                continue  # a control case says nothing about a candidate (bench_accuracy.CONTROLS)
            values = [s.metric(target.metric) for s in scores[rig]]
            ok = all(v is not None and v <= target.limit for v in values)
            shown = " ".join("None" if v is None else f"{v:.3f}" for v in values)
            lines.append(f"{rig:<24}{target.metric:<28}{shown:<28}/ {target.limit:<6} {'pass' if ok else 'FAIL'}")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1])
    parser.add_argument("--rigs", nargs="+", default=list(VARIANTS), help="variant names (default: all)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a candidate (one per --set; each is scored on its own against the defaults)")
    parser.add_argument("--cache", type=Path, default=Path("results") / "tuning_cache")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    unknown = [r for r in args.rigs if r not in VARIANTS]
    if unknown:
        parser.error(f"unknown rigs {unknown}; choose from {sorted(VARIANTS)}")
    base = evaluate({}, args.rigs, args.seeds, args.cache, args.workers)
    print(f"defaults: {sum(line.endswith('pass') for line in base)} passed, "
          f"{sum(line.endswith('FAIL') for line in base)} failed")
    for candidate in args.set:
        key, _, value = candidate.partition("=")
        lines = evaluate({key: value}, args.rigs, args.seeds, args.cache, args.workers)
        print(f"\n{key}={value}: {sum(line.endswith('pass') for line in lines)} passed, "
              f"{sum(line.endswith('FAIL') for line in lines)} failed")
        for was, now in zip(base, lines):
            if was != now:
                print(f"  was {was}\n  now {now}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
