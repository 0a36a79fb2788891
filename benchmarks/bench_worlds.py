"""The estimator on drawn worlds through the FMUs and the SSP master (not a test).

Each world of an evaluation set (``--set``, default validation) is drawn on each named
maneuver (``vehicle_rigs.worlds.draw_world``: vehicle, tire family, the plant's own rolling radius
and resistance, sensor imperfections, data-sheet errors), written as a rig, packed with the built
FMUs, run and scored. Prints one row per run: the world, then v_x and v_y RMS [m/s], roll and
pitch RMS [deg] (absolute errors where a signal is barely excited), the mean NRMS of the
F_x, F_y, F_z of the four wheels [%], the final mass error [%] and the bank and grade RMS [deg].
Every run is also scored from t = 10 s on against each output's band (``vehicle_rigs.output_bands``):
for a run that starts mid-drive (M9, M10) that is the "every output within its target band
10 s after the start" (its misses are listed); the standstill starts of the same worlds are the
control (per output: how many runs meet the band in each group). JSON in
``results/worlds.json``.

    python -m vehicle_rigs build && python benchmarks/bench_worlds.py [--set validation] [--worlds 4]
        [--rigs M3 M5 M10 M11]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from vehicle_estimator.vehicle_data_sheet import WHEELS
from vehicle_rigs.campaign import RunSpec, simulate
from vehicle_rigs.evaluation_sets import REPORT_SEED, SET_NAMES, evaluation_set
from vehicle_rigs.fmu_runner import DEFAULT_FMU_DIR
from vehicle_rigs.output_bands import check_bands
from vehicle_rigs.scoring import score

MID_DRIVE_WINDOW_S = 10.0  # within the bands 10 s after a mid-drive start


def run_world(rig: str, seed: int, fmu_dir: Path) -> dict:
    """World ``seed`` drawn on ``rig``, run through the FMUs (``campaign_runs.simulate``) and scored."""
    maneuver, drawn, result = simulate(RunSpec(rig, world_seed=seed), fmu_dir)
    s = score(maneuver.id, result)

    def rms(name: str, scale: float = 1.0) -> float:
        err = result[f"estimator.{name}"] - result[f"plant.true_{name}"]
        return scale * float(np.sqrt(np.mean(err**2)))

    deg = math.degrees(1.0)
    row = {"world": maneuver.id, "seed": seed, **drawn,
           "vx_rms_m_s": rms("vx"), "vy_rms_m_s": rms("vy"), "vy_nrms_percent": s.metric("vy.nrms_percent"),
           "vy_peak_m_s": float(np.max(np.abs(result["plant.true_vy"]))), "roll_rms_deg": rms("roll", deg),
           "pitch_rms_deg": rms("pitch", deg), "mass_error_percent": s.mass_error_percent,
           "bank_rms_deg": rms("road_bank", deg), "grade_rms_deg": rms("road_grade", deg)}
    for q in ("fx", "fy", "fz"):
        row[f"{q}_nrms_percent"] = float(np.mean([s.metric(f"{q}_{w}.nrms_percent") for w in WHEELS]))
    # Every run is checked against the output bands from 10 s on; a mid-drive start's check is
    # The target; a standstill start's the control: what the world costs without the start.
    row["mid_drive_start"] = maneuver.initial_speed_m_s > 0.0
    row["bands_from_s"] = MID_DRIVE_WINDOW_S
    row["bands"] = [{"output": b.band.output, "measure": b.band.measure, "value": b.value,
                     "limit": b.band.limit, "ok": b.ok} for b in check_bands(result, MID_DRIVE_WINDOW_S)
                    ] if result["time"][-1] > MID_DRIVE_WINDOW_S else []  # a run shorter than the window: none
    return row


def print_bands(rows: list[dict]) -> None:
    """The band check from 10 s on: each mid-drive start's misses, then per output how many judged
    runs met the band — mid-drive starts against the standstill starts of the same worlds."""
    started = [r for r in rows if r["mid_drive_start"] and r["bands"]]
    if not started:
        return
    met = 0
    print(f"\nmid-drive starts, every output from t = {MID_DRIVE_WINDOW_S:g} s against its band "
          "(vehicle_rigs.output_bands; value / band, NRMS % or RMS m/s, deg):")
    for r in started:
        judged = [b for b in r["bands"] if b["ok"] is not None]
        missed = [b for b in judged if not b["ok"]]
        met += not missed
        text = ", ".join(f"{b['output']} {b['value']:.3g}/{b['limit']:g}" for b in missed) or "every band met"
        print(f"  {r['world']:<38} {len(judged) - len(missed):2d} of {len(judged):2d} judged bands met: {text}")
    print(f"  {met} of {len(started)} mid-drive starts with every judged output within its band")
    groups = {"mid-drive starts": started,
              "standstill starts": [r for r in rows if not r["mid_drive_start"] and r["bands"]]}
    outputs = [b["output"] for b in started[0]["bands"]]
    print("  per output, runs within the band of those judged (from 10 s on):")
    print(f"    {'output':<11}" + "".join(f" {name:>18}" for name in groups))
    for name in outputs:
        cells = []
        for group in groups.values():
            judged = [b for r in group for b in r["bands"] if b["output"] == name and b["ok"] is not None]
            cells.append(f"{sum(b['ok'] for b in judged)} of {len(judged)}" if judged else "-")
        print(f"    {name:<11}" + "".join(f" {c:>18}" for c in cells))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=SET_NAMES, default="validation")
    parser.add_argument("--report-seed", type=int, default=REPORT_SEED)
    parser.add_argument("--worlds", type=int, default=4, help="how many of the set's world draws")
    parser.add_argument("--rigs", nargs="+", default=["M3", "M5", "M10", "M11"])
    parser.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    parser.add_argument("--json", type=Path, default=Path("results/worlds.json"))
    args = parser.parse_args()
    chosen = evaluation_set(args.set, args.report_seed)
    print(f"evaluation set: {chosen.describe()}; first {args.worlds} world draws on {', '.join(args.rigs)}")
    rows = []
    for seed in chosen.world_seeds[:args.worlds]:
        for rig in args.rigs:
            sys.stderr.write(f"\r{rig} world {seed:<30}")
            sys.stderr.flush()
            rows.append(run_world(rig, seed, args.fmu_dir))
    sys.stderr.write("\n")
    header = (f"{'world':<38} {'vx':>6} {'vy':>6} {'roll':>6} {'pitch':>6} {'Fx%':>6} {'Fy%':>6} {'Fz%':>6} "
              f"{'mass%':>6} {'bank':>6} {'grade':>6}")
    print(header)
    print(f"{'':<38} {'m/s':>6} {'m/s':>6} {'deg':>6} {'deg':>6} {'NRMS':>6} {'NRMS':>6} {'NRMS':>6} "
          f"{'err':>6} {'deg':>6} {'deg':>6}   (RMS unless noted)")
    for r in rows:
        print(f"{r['world']:<38} {r['vx_rms_m_s']:6.3f} {r['vy_rms_m_s']:6.3f} {r['roll_rms_deg']:6.2f} "
              f"{r['pitch_rms_deg']:6.2f} {r['fx_nrms_percent']:6.1f} {r['fy_nrms_percent']:6.1f} "
              f"{r['fz_nrms_percent']:6.1f} {r['mass_error_percent']:6.2f} {r['bank_rms_deg']:6.2f} "
              f"{r['grade_rms_deg']:6.2f}")
    print_bands(rows)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"set": chosen.name, "rows": rows}, indent=2, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
