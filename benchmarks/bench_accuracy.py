"""Accuracy benchmark (issue 5): every rig, M3 with each payload case and with the compact car,
on three noise seeds, against the targets (half the thesis's errors) and the thesis's figures.

Runs the product path: for each variant and seed the rig sources are written to a temporary folder,
packed with the built FMUs into an .ssp, run by the SSP master and scored (SPEC 8). Prints one
table — rig, metric, mean and worst over the seeds, thesis figure, target, pass/fail (the worst
seed must meet the target; a control case, whose truth is the estimator's nominal value, is shown
but not counted) — writes it as JSON, and ends with ``N passed, M failed``; exits 1 if anything
failed. The sensor-noise seeds are an evaluation set's (SPEC 11, ``vehicle_rigs.evaluation_sets``):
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
from dataclasses import dataclass, replace
from pathlib import Path
from statistics import fmean

from vehicle_estimator.integrated import EstimatorParameters, flat_parameters
from vehicle_estimator.parameters import (
    COMPACT_NOMINAL,
    WHEELS,  # noqa: E402
)
from vehicle_plant.maneuvers import MANEUVERS, variant
from vehicle_rigs.evaluation_sets import REPORT_SEED, SET_NAMES, evaluation_set
from vehicle_rigs.fmu_runner import DEFAULT_FMU_DIR
from vehicle_rigs.scoring import RigScore, score
from vehicle_rigs.ssp_master import load_rig, pack_rig, run_rig
from vehicle_rigs.ssp_sources import rig_files

PAYLOADS = ("empty", "case1_driver", "case2_driver_1", "case3_driver_2", "case4_driver_3", "case5_driver_3_bags")


@dataclass(frozen=True)
class Target:
    rigs: tuple[str, ...]
    metric: str  # RigScore.metric name
    limit: float
    thesis: str


def targets() -> list[Target]:
    out = []
    force = {"fx": ("4.4-7.1 %", 3.5), "fz": ("1.8-7.0 %", 3.5), "fy": ("5.5-18.3 %", 9.0)}
    for q, (thesis, limit) in force.items():
        for w in WHEELS:
            out.append(Target(("M2", "M3", "M4"), f"{q}_{w}.nrms_percent", limit, thesis))
    out += [
        Target(("M5",), "vx.nrms_percent", 0.5, "0.74 %"),
        Target(("M6",), "vx.nrms_percent", 3.5, "7.43 %"),
        Target(("M7",), "vx.nrms_percent", 1.0, "1.95 %"),
        Target(("M5",), "vy.nrms_percent", 4.0, "6.29 %"),
        Target(("M6",), "vy.nrms_percent", 4.0, "8.34 %"),
        Target(("M7",), "vy.max_abs", 0.05, "< 0.05 m/s"),
        Target(("M2",), "roll.nrms_percent", 4.0, "7.88 %"),
        Target(("M1", "M2"), "pitch.nrms_percent", 4.5, "6.28 / 9.63 %"),
        Target(("M9",), "grade_steady_error_deg", 0.3, "identified"),
        # Thesis 5.4.4.2: "the constant road grade is identified in 1.2 s" - from the moment the
        # grade is constant (the ramp's end), which is where scoring measures the settle time from.
        Target(("M9",), "grade_settle_s", 1.2, "1.2 s once constant"),
        Target(("M8",), "bank_steady_error_deg", 0.5, "tracked"),
    ]
    mass_rigs = ("M2", "M3", "M4") + tuple(f"M3_{p}" for p in PAYLOADS) + ("M3_compact",)
    # mass_convergence_s is scored on the error target's band (MASS_BAND), not SPEC 8's 3 %.
    out += [Target(mass_rigs, "mass_error_percent", 1.5, "0.68-2.91 %"),
            Target(mass_rigs, "mass_convergence_s", 5.0, "< 5 s (1.5 % band)")]
    return out


MASS_BAND = 0.015  # the mass error target: convergence is timed into this band
# Variants whose truth equals the estimator's nominal data for a metric: reported as controls, not
# counted (M3_empty carries exactly the nominal mass, so its mass targets are met at t = 0).
CONTROLS = {("M3_empty", "mass_error_percent"), ("M3_empty", "mass_convergence_s")}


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
    for rel, text in rig_files(seeded, flat_parameters(params)).items():
        path = folder / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    archive = pack_rig(folder, fmu_dir, work / f"{folder.name}.ssp")
    return score(m.id, run_rig(load_rig(archive)), mass_band=MASS_BAND)


def _fmt(value: float | None) -> str:
    return "never" if value is None else f"{value:9.3f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=SET_NAMES, default="validation", help="evaluation set (SPEC 11)")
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
