"""The figures of real cars' sensor sets and IMU mountings, read from finished campaigns
(``real_cars``, ``loggers``; not a test): per rig and sensor set the v_y RMS error, the total F_x
NRMS, the per-wheel F_x and the mass 2σ coverage and the samples flagged; per mounting the body
and road angles' pooled 2σ coverage, the accuracy against the aligned IMU's on the same seeds, and
the mounting learnt by the end of each run.

    python benchmarks/real_car_targets.py real_cars loggers [--set validation] [--fmu-dir plant_fmus]

Only the campaign's runs with the FMUs of ``--fmu-dir`` are read (a folder keeps the results of
earlier FMUs too); one missing or failed is an error naming it.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

WHEELS = ("fl", "fr", "rl", "rr")
ANGLES = ("roll", "pitch", "road_bank", "road_grade")
ACCURACY = ("vx", "vy", "roll", "pitch", "road_bank", "road_grade")


def rows_of(name: str, set_name: str | None, fmu_dir: Path) -> tuple[Path, list[dict]]:
    """The results folder of campaign ``name`` on ``set_name`` and its runs for the current FMUs."""
    from vehicle_rigs.campaign import load_campaign, resolve_campaign
    from vehicle_rigs.results_page import campaign_rows

    campaign = load_campaign(resolve_campaign(name), set_name)
    folder = Path("results") / "campaigns" / (name if set_name in (None, "validation") else f"{name}-{set_name}")
    return folder, campaign_rows(campaign, folder, fmu_dir)  # every run, none failed, or it says which


def rms(row: dict, name: str) -> float:
    """The RMS error of ``name`` (the road angles' in degrees, as the scoring keeps them)."""
    if name in ("road_bank", "road_grade"):
        return row["bank_rms_deg" if name == "road_bank" else "grade_rms_deg"]
    return next(s["rms"] for s in row["signals"] if s["signal"] == name)


def kind(row: dict) -> str:
    return "catalogue" if row.get("world_seed") is None else "worlds"


def sensor_sets(rows: list[dict]) -> None:
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r.get("sensor_set") or "full", r["rig"], kind(r))].append(r)
    print(f"{'sensor set':<10} {'rig':<4} {'runs':<10} {'vy RMS max':>10} {'vy RMS mean':>11} "
          f"{'Fx total NRMS max':>17} "
          f"{'Fx 2σ cov':>9} {'mass 2σ cov':>11} {'flagged':>7}")
    for (name, rig, where), group in sorted(groups.items()):
        vy = [rms(r, "vy") for r in group]
        fx_cov = np.mean([r["calibration"][f"fx_{w}"]["coverage"] for r in group for w in WHEELS])
        mass_cov = np.mean([r["calibration"]["mass"]["coverage"] for r in group])
        flagged = sum(r["flagged_samples"] for r in group)
        print(f"{name:<10} {rig:<4} {where:<10} {max(vy):10.3f} {np.mean(vy):11.3f} "
              f"{max(r['fx_total_nrms'] for r in group):17.3f} {fx_cov:9.3f} {mass_cov:11.3f} {flagged:7d}")


def mountings(rows: list[dict]) -> None:
    by_mounting: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by_mounting[r.get("mounting") or "cluster"].append(r)
    print("pooled 2σ coverage of the body and road angles (mean over runs)")
    for name, group in sorted(by_mounting.items()):
        coverage = {a: np.mean([r["calibration"][a]["coverage"] for r in group]) for a in ANGLES}
        pooled = np.mean(list(coverage.values()))
        print(f"  {name:<14} {len(group):3d} runs  " + "  ".join(f"{a} {c:.3f}" for a, c in coverage.items())
              + f"  pooled {pooled:.3f}")
    aligned = {(r["rig"], r.get("world_seed"), r.get("noise_seed")): r for r in by_mounting.get("aligned", [])}
    print("RMS error against the aligned IMU on the same seeds (median ratio over runs)")
    for name, group in sorted(by_mounting.items()):
        pairs = [(r, aligned[(r["rig"], r.get("world_seed"), r.get("noise_seed"))]) for r in group
                 if (r["rig"], r.get("world_seed"), r.get("noise_seed")) in aligned]
        if not pairs or name == "aligned":
            continue
        ratios = {s: np.median([rms(r, s) / max(rms(a, s), 1e-12) for r, a in pairs]) for s in ACCURACY}
        print(f"  {name:<14} " + "  ".join(f"{s} {v:.3f}" for s, v in ratios.items()))
    print("mounting learnt by the end of the run, |error| [deg] (max over runs) and its σ (median)")
    for name, group in sorted(by_mounting.items()):
        for rig in sorted({r["rig"] for r in group}):
            runs = [r for r in group if r["rig"] == rig and "mounting_yaw_error_deg" in r]
            if not runs:
                continue
            text = "  ".join(f"{axis} {max(abs(r[f'mounting_{axis}_error_deg']) for r in runs):.2f} "
                             f"(σ {np.median([r[f'mounting_{axis}_std_deg'] for r in runs]):.2f})"
                             for axis in ("roll", "pitch", "yaw"))
            print(f"  {name:<14} {rig:<4} {len(runs):2d} runs  {text}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("campaigns", nargs="+", help="shipped campaign names (real_cars, loggers)")
    parser.add_argument("--set", default=None, help="the evaluation set the campaign was run on (default: its own)")
    parser.add_argument("--fmu-dir", type=Path, default=Path("plant_fmus"))
    args = parser.parse_args()
    for name in args.campaigns:
        folder, rows = rows_of(name, args.set, args.fmu_dir)
        print(f"{folder}: {len(rows)} runs")
        if any(r.get("sensor_set") for r in rows):
            sensor_sets(rows)
        if any(r.get("mounting") for r in rows):
            mountings(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
