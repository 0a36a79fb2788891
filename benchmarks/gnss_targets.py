"""The GNSS campaign's figures, with and without a receiver on the same worlds (not a test): for
the worlds whose receiver runs at 5 Hz or more, the grade RMS (median, worst), the share of runs
with v_y RMS within 0.05 m/s, the worst v_x NRMS, the a_x total offset's error after 120 s on the
mixed drive (M11), the bank RMS (which a single antenna cannot improve) and the 2σ coverage of
v_x, v_y and the grade; then the same per receiver rate (and, where the campaign ran it, the
same receiver with a dual-antenna heading).

    python benchmarks/gnss_targets.py gnss [--set validation] [--fmu-dir plant_fmus]
    python benchmarks/gnss_targets.py gnss_faults    # a fault campaign: its summary per receiver

Only the campaign's runs with the FMUs of ``--fmu-dir`` are read; one missing or failed is an
error naming it.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np


def rows_of(name: str, set_name: str | None, fmu_dir: Path) -> tuple[Path, list[dict]]:
    from vehicle_rigs.campaign import load_campaign, resolve_campaign
    from vehicle_rigs.results_page import campaign_rows

    campaign = load_campaign(resolve_campaign(name), set_name)
    folder = Path("results") / "campaigns" / (name if set_name in (None, "validation") else f"{name}-{set_name}")
    return folder, campaign_rows(campaign, folder, fmu_dir)


def signal(row: dict, name: str, field: str = "rms") -> float:
    return next(s[field] for s in row["signals"] if s["signal"] == name)


def figures(runs: list[dict]) -> dict[str, str]:
    grade = [r["grade_rms_deg"] for r in runs]
    vy = [signal(r, "vy") for r in runs]
    vx = [signal(r, "vx", "nrms_percent") for r in runs]
    bank = [r["bank_rms_deg"] for r in runs]
    cover = {n: np.mean([r["calibration"][n]["coverage"] for r in runs]) for n in ("vx", "vy", "road_grade")}
    offsets = [abs(r["ax_total_offset_error_120s"]) for r in runs if r["rig"] == "M11"
               and "ax_total_offset_error_120s" in r]
    return {
        "runs": f"{len(runs)}",
        "grade RMS [deg] median / worst": f"{np.median(grade):.3f} / {max(grade):.3f}",
        "v_y RMS <= 0.05 m/s": f"{sum(v <= 0.05 for v in vy)} of {len(vy)} "
                               f"({100 * np.mean(np.array(vy) <= 0.05):.0f} %)",
        "v_y RMS [m/s] median / worst": f"{np.median(vy):.3f} / {max(vy):.3f}",
        "v_x NRMS [%] median / worst": f"{np.median(vx):.2f} / {max(vx):.2f}",
        "|a_x total offset error| at 120 s, M11 [m/s2] median / worst":
            f"{np.median(offsets):.3f} / {max(offsets):.3f}" if offsets else "-",
        "bank RMS [deg] median / worst": f"{np.median(bank):.3f} / {max(bank):.3f}",
        "2σ coverage v_x / v_y / grade": " / ".join(f"{cover[n]:.2f}" for n in ("vx", "vy", "road_grade")),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("campaign", nargs="?", default="gnss")
    parser.add_argument("--set", default=None, help="the evaluation set the campaign was run on (default: its own)")
    parser.add_argument("--fmu-dir", type=Path, default=Path("plant_fmus"))
    args = parser.parse_args()
    folder, rows = rows_of(args.campaign, args.set, args.fmu_dir)
    print(f"{folder}: {len(rows)} runs")
    if any(r.get("faults") for r in rows):  # a fault campaign: its summary per receiver
        from vehicle_rigs.fault_injection import summarize_faults

        described = {"none": "worlds without one", "drawn": "worlds with their receiver",
                     "dual_antenna": "their receiver with a dual-antenna heading"}
        for receiver in [k for k in described if any(r.get("gnss") == k for r in rows)]:
            group = [r for r in rows if r.get("gnss") == receiver]
            print(f"\n=== {receiver} ({described[receiver]}): {len(group)} runs")
            print(summarize_faults(group))
        return 0
    pairs: dict[tuple, dict[str, dict]] = defaultdict(dict)
    for r in rows:
        pairs[(r["rig"], r["world_seed"])][r["gnss"]] = r
    with_receiver = [p for p in pairs.values() if p["drawn"].get("world_gnss") == "drawn"]
    fast = [p for p in with_receiver if p["drawn"]["world_gnss_rate_hz"] >= 5.0]
    groups = [("receiver at >= 5 Hz", fast),
              ("receiver at 1-2 Hz", [p for p in with_receiver if p["drawn"]["world_gnss_rate_hz"] < 5.0])]
    for title, group in groups:
        if not group:
            continue
        columns = [("without GNSS", "none"), ("with GNSS", "drawn")]
        if all("dual_antenna" in p for p in group):
            columns.append(("dual antenna", "dual_antenna"))
        tables = [figures([p[receiver] for p in group]) for _, receiver in columns]
        print(f"\nworlds with a {title}: the same worlds without and with it")
        width = max(len(k) for k in tables[0])
        print(f"  {'':<{width}}  " + "  ".join(f"{title:>22}" for title, _ in columns))
        for key in tables[0]:
            print(f"  {key:<{width}}  " + "  ".join(f"{table[key]:>22}" for table in tables))
    none = [p["none"] for p in pairs.values() if p["drawn"].get("world_gnss") != "drawn"]
    print(f"\n{len(none)} world(s) drew no receiver (their two runs are the same world without one)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
