"""Accuracy benchmark: every rig, M3 with each payload case and with the compact car,
on three noise seeds, against the targets (half the thesis's errors) and the thesis's figures.

Runs the product path: for each variant and seed the rig sources are written to a temporary folder,
packed with the built FMUs into an .ssp, run by the SSP master and scored. Prints one
table — rig, metric, mean and worst over the seeds, thesis figure, target, pass/fail (the worst
seed must meet the target; a control case, whose truth is the estimator's nominal value, is shown
but not counted) — writes it as JSON, and ends with ``N passed, M failed``; exits 1 if anything
failed. The sensor-noise seeds are an evaluation set's (``vehicle_rigs.evaluation_sets``):
``--set validation`` (the default: seeds 2, 3, 4, which accepted the design changes so far),
``--set tuning`` (seed 1, the defaults were chosen on it) or ``--set report`` (drawn from the report
seed; for the report only). ``--seeds`` runs ad-hoc seeds, reported as belonging to no set.

    python -m vehicle_rigs build && python benchmarks/bench_accuracy.py [--set validation] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from statistics import fmean

from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.parameter_names import flat_parameters
from vehicle_estimator.vehicle_data_sheet import (
    COMPACT_NOMINAL,  # noqa: E402
)
from vehicle_plant.maneuvers import MANEUVERS, variant
from vehicle_rigs.evaluation_sets import REPORT_SEED, SET_NAMES, evaluation_set
from vehicle_rigs.fmu_runner import DEFAULT_FMU_DIR
from vehicle_rigs.scoring import RigScore, score
from vehicle_rigs.ssp_master import load_rig, pack_rig, run_rig
from vehicle_rigs.ssp_sources import write_rig
from vehicle_rigs.targets import CONTROLS, MASS_BAND, PAYLOADS, Target, targets  # noqa: F401 (the tuning aid's)


def variants() -> list[tuple[str, object, EstimatorParameters]]:
    base = EstimatorParameters()
    out = [(m.id, m, base) for m in MANEUVERS.values()]
    m3 = MANEUVERS["M3"]
    out += [(f"M3_{p}", variant(m3, p, payload=p), base) for p in PAYLOADS]
    compact = replace(variant(m3, "compact", vehicle="compact_corsa"),
                      driver=replace(m3.driver, vehicle_mass_kg=1250.0, wheel_radius_m=0.300, steering_ratio=15.0))
    out.append(("M3_compact", compact, replace(base, vehicle=COMPACT_NOMINAL)))
    return out


def run_variant(m, params: EstimatorParameters, seed: int, fmu_dir: Path, work: Path) -> RigScore:
    seeded = replace(m, sensors=replace(m.sensors, seed=seed))
    folder = work / f"{m.id}_seed{seed}"
    write_rig(seeded, folder, flat_parameters(params))
    archive = pack_rig(folder, fmu_dir, work / f"{folder.name}.ssp")
    return score(m.id, run_rig(load_rig(archive)), mass_band=MASS_BAND)


def _fmt(value: float | None) -> str:
    return "never" if value is None else f"{value:9.3f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=SET_NAMES, default="validation", help="evaluation set")
    parser.add_argument("--report-seed", type=int, default=REPORT_SEED, help="the report set's draw")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="ad-hoc seeds instead of a set")
    parser.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    parser.add_argument("--json", type=Path, default=Path("results/accuracy.json"))
    args = parser.parse_args()
    if args.seeds is None:
        chosen = evaluation_set(args.set, args.report_seed)
        seeds, set_name = list(chosen.sensor_seeds), chosen.name
        print(f"evaluation set: {chosen.describe()}")
    else:
        seeds, set_name = args.seeds, "ad hoc (no evaluation set)"
        print(f"seeds {seeds}: {set_name}")
    scores: dict[str, list[RigScore]] = {}
    with tempfile.TemporaryDirectory(prefix="accuracy_") as tmp:
        for name, m, params in variants():
            for seed in seeds:
                sys.stderr.write(f"\r{name:<24} seed {seed}   ")
                sys.stderr.flush()
                scores.setdefault(name, []).append(run_variant(m, params, seed, args.fmu_dir, Path(tmp)))
    sys.stderr.write("\n")
    rows, passed, failed = [], 0, 0
    header = f"{'rig':<24} {'metric':<28} {'mean':>9} {'worst':>9} {'thesis':>18} {'target':>8}  result"
    print(header)
    print("-" * len(header))
    for t in targets():
        for rig in t.rigs:
            values = [s.metric(t.metric) for s in scores[rig]]
            missing = any(v is None for v in values)
            worst = None if missing else max(values)
            mean = None if missing else fmean(values)
            ok = worst is not None and worst <= t.limit
            control = (rig, t.metric) in CONTROLS
            if not control:
                passed, failed = passed + ok, failed + (not ok)
            verdict = "control" if control else ("pass" if ok else "FAIL")
            rows.append({"rig": rig, "metric": t.metric, "mean": mean, "worst": worst, "values": values,
                         "thesis": t.thesis, "target": t.limit, "pass": ok, "control": control})
            print(f"{rig:<24} {t.metric:<28} {_fmt(mean):>9} {_fmt(worst):>9} {t.thesis:>18} {t.limit:>8.2f}  "
                  f"{verdict}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"set": set_name, "seeds": seeds, "rows": rows}, indent=2))
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
