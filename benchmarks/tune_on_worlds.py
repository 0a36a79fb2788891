"""Tuning aid: a shipped campaign's runs on the libraries (no FMI), scored as the campaign scores them.

Each run of the campaign on the chosen set (``--set``, default tuning) is set up as the campaign sets
it up (``campaign_runs.run_setup``: the drawn world's vehicle, tires, sensors and data sheet), the
plant library simulates it once (cached under ``--cache``), the estimator library runs on its recorded
sensors (through the run's fault injector, if it has faults) with the defaults and any ``--param``
overrides, and the row is scored by the campaign's own code (``campaign_runs.score_into``). Prints
the campaign summary's target lines and the run counts the method's targets are stated in; with
``--summary FILE`` the whole summary.

    python benchmarks/tune_on_worlds.py standard --set tuning [--rigs M5 M6] [--param vy_axle_path=0]
    python benchmarks/tune_on_worlds.py faults --set tuning --rigs M3
    python benchmarks/tune_on_worlds.py standard --set validation --known-imu-position
    python benchmarks/tune_on_worlds.py standard --set validation --exact-datasheet --known-imu-position

The last two are diagnoses, not settings: with the world's true IMU mounting, and with its car's data
sheet without the drawn errors, what is left is the method's (and the sensors' noise and offsets).

The libraries are not bit-identical to the FMU rigs (the master's step order and the FMUs' input
handling differ by a step): the campaign through the FMUs has the final word.
"""

from __future__ import annotations

import argparse
import hashlib
import pickle
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

from vehicle_estimator.parameter_names import parameters_from_flat
from vehicle_plant.parameters import VEHICLES
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.campaign import load_campaign, resolve_campaign
from vehicle_rigs.campaign_runs import RunSpec, row_head, run_setup, score_into
from vehicle_rigs.campaign_summary import summarize, target_results
from vehicle_rigs.results_page import vy_within
from vehicle_rigs.worlds import datasheet

sys.path.insert(0, str(Path(__file__).resolve().parent))
from library_runs import apply_overrides, estimator_outputs  # noqa: E402  (the tuning aids' shared loop)


def plant_run(spec: RunSpec, cache: Path) -> tuple:
    """(maneuver, flat estimator parameters, drawn values, the plant library's run) of ``spec``."""
    maneuver, flat, drawn = run_setup(spec)
    key = hashlib.sha256(repr(replace(spec, estimator_overrides=(), faults=None,
                                      score_window_s=None)).encode()).hexdigest()[:20]
    path = cache / f"{spec.rig}_{key}.pkl"
    if path.exists():
        run = pickle.loads(path.read_bytes())
    else:
        run = run_maneuver(maneuver)
        cache.mkdir(parents=True, exist_ok=True)
        path.write_bytes(pickle.dumps(run))
    return maneuver, flat, drawn, run


def estimator_result(run: dict, flat: dict, faults: tuple | None, seed: int) -> dict[str, np.ndarray]:
    """The estimator library on the recorded (and, with ``faults``, faulted) sensors, named as the
    SSP master names a rig's recorded signals."""
    outputs = estimator_outputs(run, parameters_from_flat(flat), faults, seed)
    result: dict[str, np.ndarray] = {"time": run["time"]}
    for key, series in run.items():
        if not key.startswith("meas_") and key != "time":
            result[f"plant.true_{key}"] = series
    result.update({f"estimator.{name}": series for name, series in outputs.items()})
    return result


def job(args: tuple[RunSpec, dict, Path, bool, bool]) -> dict:
    spec, overrides, cache, known_imu_position, exact_datasheet = args
    row = row_head(spec, "library")
    maneuver, flat, drawn, run = plant_run(spec, cache)
    apply_overrides(flat, overrides)
    # Diagnoses, not settings: the campaigns keep the mounting unknown and the data sheet drawn.
    if known_imu_position:
        for axis in "xyz":
            flat[f"imu_position_{axis}_m"] = getattr(maneuver.sensors, f"imu_position_{axis}_m")
    if exact_datasheet and "vehicle" in drawn:
        exact = datasheet(VEHICLES[str(drawn["vehicle"])])  # the nominal car's: its payload stays unknown
        flat.update({k: v for k, v in exact.scalar_parameters().items() if not k.startswith("imu_position")})
    seed = maneuver.sensors.seed
    result = estimator_result(run, flat, spec.fault_list() if spec.faults else None, seed)
    clean = None
    if spec.faults:
        key = (repr(replace(spec, faults=None)), repr(sorted(overrides.items())))
        if key not in _CLEAN:
            _CLEAN.clear()  # one world at a time: the campaign lists a world's fault runs together
            _CLEAN[key] = estimator_result(run, flat, None, seed)
        clean = _CLEAN[key]
    return score_into(row, spec, maneuver, drawn, result, clean)


_CLEAN: dict[tuple, dict] = {}  # per worker process: the clean run the fault runs compare with


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("campaign", help="a shipped campaign's name or a campaign file")
    parser.add_argument("--set", default="tuning", choices=("tuning", "validation", "report"))
    parser.add_argument("--rigs", nargs="*", help="only these rigs")
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                        help="an estimator parameter (flat name) for every run")
    parser.add_argument("--known-imu-position", action="store_true",
                        help="diagnosis: each world's true IMU mounting position on the estimator's data sheet")
    parser.add_argument("--exact-datasheet", action="store_true",
                        help="diagnosis: each world's car's data sheet without the drawn errors (payload unknown)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cache", type=Path, default=Path("results/library_cache"))
    parser.add_argument("--summary", type=Path, help="write the campaign summary here")
    parser.add_argument("--rows", type=Path, help="write the scored rows here (pickle)")
    args = parser.parse_args()
    campaign = load_campaign(resolve_campaign(args.campaign), args.set)
    specs = [s for s in campaign.runs if not args.rigs or s.rig in args.rigs]
    overrides = dict(p.split("=", 1) for p in args.param)
    with ProcessPoolExecutor(args.workers) as pool:
        jobs = [(s, overrides, args.cache, args.known_imu_position, args.exact_datasheet) for s in specs]
        rows = list(pool.map(job, jobs, chunksize=8))
    campaign = replace(campaign, runs=tuple(specs))
    text = summarize(rows, campaign)
    if args.summary:
        args.summary.write_text(text)
    if args.rows:
        args.rows.write_bytes(pickle.dumps(rows))
    results = target_results(rows)
    for t in results:
        print(f"  {t.rig:<5} {t.metric:<30} {t.value if t.value is not None else float('nan'):9.3f} "
              f"{t.limit:8.2f}  {'pass' if t.passed else 'FAIL'}")
    met, total = vy_within(rows)
    print(f"{sum(t.passed for t in results)} passed, {sum(not t.passed for t in results)} failed; "
          f"v_y RMS <= 0.10 m/s in {met} of {total} clean runs ({campaign.set_name} set, library)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
