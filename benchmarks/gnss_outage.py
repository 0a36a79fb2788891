"""A 5 s GNSS outage at 25 m/s: does any estimate leave its no-GNSS accuracy, and does σ grow during
the outage rather than after it? (library runs; not a test)

The rig is the ordinary-driving catalogue run (M11) with its highway stretch at 25 m/s instead of
22 m/s, on the set's worlds that drew a receiver; each world's receiver keeps everything it drew
but its outages, replaced by one of ``--outage-s`` from ``--at-s``. Three runs per world: no
receiver, the receiver without an outage and with it. Printed per world and estimate (v_x, v_y,
grade): the RMS error over the outage and the second after it in each run, the fused σ's 2σ
coverage there (without a receiver and with the outage), and the GNSS block's own σ (its
corrections' before the estimator's σ bounds them) at
the outage's start, just before the first solution after it and the most within the second after
that solution (within 1 %: σ grows during the outage, not after), and its ratio to the σ without
the outage just before that solution.

    python benchmarks/gnss_outage.py --set validation [--worlds 12] [--at-s 100] [--outage-s 5]
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from vehicle_estimator.integrated import IntegratedEstimator
from vehicle_estimator.interface import GNSS_INPUT_NAMES, INPUT_NAMES
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.evaluation_sets import evaluation_set
from vehicle_rigs.worlds import draw_world, with_gnss

DT = 0.005
HIGHWAY_M_S = 25.0
ESTIMATES = ("vx", "vy", "road_grade")


def _rig():
    """M11 with its highway stretch (70–150 s) at 25 m/s."""
    m = MANEUVERS["M11"]
    profile = m.driver.speed_profile.replace("70:22, 150:22", f"70:{HIGHWAY_M_S:g}, 150:{HIGHWAY_M_S:g}")
    if profile == m.driver.speed_profile:
        raise SystemExit("M11's speed profile changed: update this benchmark")
    return replace(m, driver=replace(m.driver, speed_profile=profile))


def _outputs(run: dict, params, with_receiver: bool) -> dict[str, np.ndarray]:
    names = INPUT_NAMES + (GNSS_INPUT_NAMES if with_receiver else ())
    columns = [run[f"meas_{n}"] for n in names]
    estimator = IntegratedEstimator(params)
    n = len(run["time"])
    out = {k: np.zeros(n) for k in ESTIMATES + tuple(f"{e}_std" for e in ESTIMATES) + tuple(
        f"{e}_block_std" for e in ESTIMATES)}
    for k in range(n):
        o = estimator.step_values([float(c[k]) for c in columns], DT)
        for e in ESTIMATES:
            out[e][k], out[f"{e}_std"][k] = getattr(o, e), getattr(o, f"{e}_std")
        g = estimator.gnss
        out["vx_block_std"][k] = g.vx_std(o.vx, math.inf)
        out["vy_block_std"][k] = g.vy_std(math.inf)
        out["road_grade_block_std"][k] = g.grade_std(math.inf)
    return out


def one_world(args: tuple[int, float, float]) -> dict | None:
    seed, at_s, outage_s = args
    world = draw_world(_rig(), seed)
    maneuver, params, _ = with_gnss(world.maneuver, world.estimator, seed, "drawn")
    if not maneuver.gnss.enabled:
        return None
    runs = {}
    for label, outages in (("without", ()), ("outage", ((at_s, outage_s),))):
        m = replace(maneuver, gnss=replace(maneuver.gnss, outages=outages))
        recording = run_maneuver(m)
        runs[label] = (recording, _outputs(recording, params, True))
    recording = runs["without"][0]
    runs["none"] = (recording, _outputs(recording, params, False))
    t = recording["time"]
    window = (t >= at_s) & (t <= at_s + outage_s + 1.0)
    i_start, i_end = (int(np.searchsorted(t, x)) for x in (at_s, at_s + outage_s))
    count = runs["outage"][0]["meas_gnss_solution_count"]
    i_first = i_end + int(np.argmax(count[i_end:] != count[i_end]))  # the first solution after the outage
    row: dict = {"seed": seed, "rate_hz": maneuver.gnss.rate_hz, "speed": float(np.mean(recording["vx"][window]))}
    for e in ESTIMATES:
        for label, (rec, out) in runs.items():
            err = out[e][window] - rec[e][window]
            row[f"{e}_rms_{label}"] = float(np.sqrt(np.mean(err ** 2)))
            row[f"{e}_coverage_{label}"] = float(np.mean(np.abs(err) <= 2.0 * out[f"{e}_std"][window]))
        # the block's σ in the outage run: at the outage's start, just before the first solution
        # after it arrives, and the most within the second after that (σ that grows after the
        # outage would show there); and how much more than without the outage before that solution
        block, without = runs["outage"][1][f"{e}_block_std"], runs["without"][1][f"{e}_block_std"]
        row[f"{e}_block_std"] = (float(block[i_start]), float(block[i_first - 1]),
                                 float(np.max(block[i_first:i_first + int(round(1.0 / DT)) + 1])))
        row[f"{e}_block_ratio"] = float(block[i_first - 1] / max(without[i_first - 1], 1e-12))
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="validation", choices=("tuning", "validation", "report"))
    parser.add_argument("--worlds", type=int, default=12)
    parser.add_argument("--at-s", type=float, default=100.0)
    parser.add_argument("--outage-s", type=float, default=5.0)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    seeds = evaluation_set(args.set).world_seeds[:args.worlds]
    print(f"{args.set} set, worlds {list(seeds)}: M11 with its highway at {HIGHWAY_M_S:g} m/s, a {args.outage_s:g} s "
          f"outage from {args.at_s:g} s; RMS over the outage and the second after it")
    with ProcessPoolExecutor(args.workers) as pool:
        rows = [r for r in pool.map(one_world, [(s, args.at_s, args.outage_s) for s in seeds]) if r]
    units = {"vx": ("m/s", 1.0), "vy": ("m/s", 1.0), "road_grade": ("deg", math.degrees(1.0))}
    print(f"{len(rows)} worlds with a receiver")
    header = "  ".join(f"{e + ' none/with/outage':>28} {'cov none/outage':>15}" for e in ESTIMATES)
    print(f"{'world':>10} {'Hz':>4} {'v m/s':>6}  {header}")
    for r in rows:
        cells = []
        for e in ESTIMATES:
            unit, scale = units[e]
            cells.append(f"{r[f'{e}_rms_none'] * scale:8.3f}/{r[f'{e}_rms_without'] * scale:.3f}/"
                         f"{r[f'{e}_rms_outage'] * scale:.3f} {unit:>3} "
                         f"{r[f'{e}_coverage_none']:9.2f}/{r[f'{e}_coverage_outage']:.2f}")
        print(f"{r['seed']:>10} {r['rate_hz']:4g} {r['speed']:6.1f}  " + "  ".join(cells))
    print("the GNSS block's own σ at the outage's start / before the first solution after it / the most in the "
          "second after that, and its ratio to the σ without the outage before that solution:")
    for r in rows:
        cells = []
        for e in ESTIMATES:
            unit, scale = units[e]
            a, b, c = (x * scale for x in r[f"{e}_block_std"])
            cells.append(f"{e} {a:.3f}/{b:.3f}/{c:.3f} {unit} ×{r[f'{e}_block_ratio']:.2f}")
        print(f"{r['seed']:>10}  " + "  ".join(cells))
    print("summary:")
    for e in ESTIMATES:
        worse = sum(r[f"{e}_rms_outage"] > r[f"{e}_rms_none"] for r in rows)
        grew = sum(r[f"{e}_block_ratio"] > 1.0 for r in rows)
        no_jump = sum(r[f"{e}_block_std"][2] <= r[f"{e}_block_std"][1] * 1.01 for r in rows)
        coverage = [np.median([r[f"{e}_coverage_{k}"] for r in rows]) for k in ("none", "outage")]
        print(f"  {e}: outage RMS worse than without a receiver in {worse} of {len(rows)} worlds; σ grew through "
              f"the outage in {grew}, grew no further after it in {no_jump}; median 2σ coverage without a "
              f"receiver {coverage[0]:.2f}, with the outage {coverage[1]:.2f}")


if __name__ == "__main__":
    main()
