"""Two finished runs of one campaign side by side (not a test): per rig and signal the median RMS
error over the runs both have, their ratio (new over old), and the pooled 2σ coverage of every σ,
listing what got worse by more than ``--tolerance``. Runs are paired by their label (rig, world or
noise seed, vehicle, tire family), so a changed FMU digest still pairs them.

    python benchmarks/compare_campaigns.py OLD_FOLDER NEW_FOLDER [--tolerance 0.05]
        [--campaign standard --set validation --fmu-dir plant_fmus --old-fmu-dir OTHER/plant_fmus]

With ``--campaign`` only the new folder's runs of that campaign with the FMUs in ``--fmu-dir`` are
read (a folder keeps the results of earlier FMUs too); given one folder twice, the old runs are
the others in it (the release before's, when only it ran there since).
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np


def rows_by_label(folder: Path, wanted: set[str] | None = None) -> dict[str, dict]:
    rows = [json.loads(p.read_text()) for p in sorted((folder / "runs").glob("*.json"))
            if wanted is None or p.stem in wanted]
    return by_label(rows)


def by_label(rows: list[dict]) -> dict[str, dict]:
    return {r["run"]: r for r in rows if not r.get("error")}


def campaign_runs(name: str, set_name: str | None, folder: Path, fmu_dir: Path) -> list[dict]:
    """Every run of campaign ``name`` in ``folder`` with the FMUs of ``fmu_dir`` (an error names
    one missing)."""
    from vehicle_rigs.campaign import load_campaign, resolve_campaign
    from vehicle_rigs.results_page import campaign_rows

    return campaign_rows(load_campaign(resolve_campaign(name), set_name), folder, fmu_dir)


def errors(row: dict) -> dict[str, float]:
    out = {s["signal"]: s["rms"] for s in row["signals"]}
    out.update(road_bank_deg=row["bank_rms_deg"], road_grade_deg=row["grade_rms_deg"],
               mass_error_percent=abs(row["mass_error_percent"]))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--tolerance", type=float, default=0.05, help="a ratio above 1 + this is reported worse")
    parser.add_argument("--campaign", help="read only this campaign's runs with the FMUs of --fmu-dir in NEW")
    parser.add_argument("--set", default=None)
    parser.add_argument("--fmu-dir", type=Path, default=Path("plant_fmus"))
    parser.add_argument("--old-fmu-dir", type=Path, help="with --campaign: read OLD's runs of these FMUs only")
    args = parser.parse_args()
    if not args.campaign:
        old, new = rows_by_label(args.old), rows_by_label(args.new)
    else:
        new_rows = campaign_runs(args.campaign, args.set, args.new, args.fmu_dir)
        new = by_label(new_rows)
        if args.old_fmu_dir:
            old = by_label(campaign_runs(args.campaign, args.set, args.old, args.old_fmu_dir))
        elif args.old.resolve() == args.new.resolve():  # one folder holding both: the old are the other FMUs'
            old = rows_by_label(args.old, {p.stem for p in (args.old / "runs").glob("*.json")}
                                - {r["digest"] for r in new_rows})
        else:
            old = rows_by_label(args.old)
    common = sorted(set(old) & set(new))
    print(f"{len(common)} runs in both ({len(old)} old, {len(new)} new)")
    medians: dict[tuple[str, str], tuple[list, list]] = defaultdict(lambda: ([], []))
    coverage: dict[str, tuple[list, list]] = defaultdict(lambda: ([], []))
    for label in common:
        a, b = old[label], new[label]
        ea, eb = errors(a), errors(b)
        for name in ea:
            if name in eb:
                medians[(a["rig"], name)][0].append(ea[name])
                medians[(a["rig"], name)][1].append(eb[name])
        for name, c in a.get("calibration", {}).items():
            if name in b.get("calibration", {}):
                coverage[name][0].append(c["coverage"])
                coverage[name][1].append(b["calibration"][name]["coverage"])
    worse = []
    for (rig, name), (a, b) in sorted(medians.items()):
        ma, mb = float(np.median(a)), float(np.median(b))
        ratio = mb / ma if ma > 0 else (1.0 if mb == 0 else float("inf"))
        if ratio > 1.0 + args.tolerance and mb - ma > 1e-9:
            worse.append(f"  {rig:<4} {name:<20} median {ma:10.4f} -> {mb:10.4f} ({ratio:.3f}x)")
    print(f"median RMS errors worse by more than {args.tolerance:.1%} (rig, signal): {len(worse)} of {len(medians)}")
    print("\n".join(worse) if worse else "  none")
    print("pooled 2σ coverage, old -> new")
    for name, (a, b) in sorted(coverage.items()):
        print(f"  {name:<28} {np.mean(a):.3f} -> {np.mean(b):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
