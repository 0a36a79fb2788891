"""Command line: ``python -m vehicle_rigs <command>`` (or the ``vehicle-rigs`` console script).

Commands:
    build [--out DIR]                 build the plant and driver FMUs
    list                              list the maneuver catalogue
    envelope [IDS...] [--fmu-dir D]   run maneuvers through fmpy and print their envelopes
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from vehicle_plant.maneuvers import MANEUVERS, maneuver

from .envelope import envelope, format_table
from .fmu_runner import DEFAULT_FMU_DIR, run_plant_rig

ROOT = Path(__file__).resolve().parents[2]


def _build(out: Path) -> None:
    sys.path.insert(0, str(ROOT))
    import build_fmu

    for path in build_fmu.build(out):
        print(f"built {path}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="vehicle_rigs", description="Vehicle plant rigs and tooling")
    sub = parser.add_subparsers(dest="command", required=True)
    p_build = sub.add_parser("build", help="build the FMUs")
    p_build.add_argument("--out", type=Path, default=DEFAULT_FMU_DIR)
    sub.add_parser("list", help="list the maneuvers")
    p_env = sub.add_parser("envelope", help="run maneuvers through fmpy and print their envelopes")
    p_env.add_argument("ids", nargs="*", help="maneuver ids (default: all)")
    p_env.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    p_env.add_argument("--build", action="store_true", help="build the FMUs first")
    args = parser.parse_args(argv)

    if args.command == "build":
        _build(args.out)
    elif args.command == "list":
        for m in MANEUVERS.values():
            print(f"{m.id:<4} {m.duration_s:5.1f} s  {m.title}  [{m.vehicle}, {m.payload}, mu {m.road_mu}]")
    elif args.command == "envelope":
        if args.build:
            _build(args.fmu_dir)
        ids = args.ids or list(MANEUVERS)
        rows = []
        for k, mid in enumerate(ids, 1):
            m = maneuver(mid)
            start = time.perf_counter()
            result = run_plant_rig(m, args.fmu_dir)
            elapsed = time.perf_counter() - start
            print(f"[{k}/{len(ids)}] {m.id}: {m.duration_s:.0f} s simulated in {elapsed:.1f} s "
                  f"({m.duration_s / elapsed:.1f}x real time)", file=sys.stderr)
            rows.append(envelope(m, result))
        print(format_table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
