"""The GNSS campaign's figures, with and without a receiver on the same worlds (not a test):
``vehicle_rigs.gnss_summary``'s tables, per receiver rate, without the receiver, with it and (where
the campaign ran it) with it as a dual antenna.

    python benchmarks/gnss_targets.py gnss [--set validation] [--fmu-dir plant_fmus]
    python benchmarks/gnss_targets.py gnss_faults    # a fault campaign: its summary per receiver

Only the campaign's runs with the FMUs of ``--fmu-dir`` are read; one missing or failed is an
error naming it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from vehicle_rigs.gnss_summary import RECEIVER_TITLES, gnss_fault_summaries, gnss_tables


def rows_of(name: str, set_name: str | None, fmu_dir: Path) -> tuple[Path, list[dict]]:
    from vehicle_rigs.campaign import load_campaign, resolve_campaign
    from vehicle_rigs.results_page import campaign_rows

    campaign = load_campaign(resolve_campaign(name), set_name)
    folder = Path("results") / "campaigns" / (name if set_name in (None, "validation") else f"{name}-{set_name}")
    return folder, campaign_rows(campaign, folder, fmu_dir)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("campaign", nargs="?", default="gnss")
    parser.add_argument("--set", default=None, help="the evaluation set the campaign was run on (default: its own)")
    parser.add_argument("--fmu-dir", type=Path, default=Path("plant_fmus"))
    args = parser.parse_args()
    folder, rows = rows_of(args.campaign, args.set, args.fmu_dir)
    print(f"{folder}: {len(rows)} runs")
    if any(r.get("faults") for r in rows):  # a fault campaign: its summary per receiver
        for title, text in gnss_fault_summaries(rows):
            print(f"\n=== {title}: {sum(1 for r in rows if RECEIVER_TITLES.get(r.get('gnss')) == title)} runs")
            print(text)
        return 0
    print()
    print("\n".join(gnss_tables(rows)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
