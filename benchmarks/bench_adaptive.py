"""The adaptive blocks (road friction, cornering stiffness, v_y) on an evaluation set (library runs; not a test).

- Cornering stiffness (truth: each axle's tires' K_y at the static load, as the plant reports it):
  for M2, M11, M3, M4, M5 and M10 on the set's noise seeds and first worlds, per run the error of
  both axles at the end, the share of the samples ``cornering_stiffness_valid`` is true from 5 s
  after cornering starts (true |a_y| > 1 m/s²), and the share of the valid samples with an axle
  more than 15 % off; per rig how many runs end within 15 % on both axles.
- Rear-axle v_y path (``vy_axle_path``): v_y RMS per rig with the path off and on, median and worst
  over the runs, and the count of runs above the protocol's 0.10 m/s.
- Road friction (truth: the plant's peak μ): per run the share of time ``road_friction_valid`` is
  true, the share of its valid samples beyond the flag's 0.15, and the error 3 s after the true
  utilisation of some tire (|F| / (F_z μ_peak)) first exceeds 50 % and 70 % (target ±0.1; "-" if
  it never does), and, where the friction from the tires' curvature was the estimate, its share
  of the time, its median |error| and σ then; the RMS error over the run; the runs with more than
  1 % of their valid samples beyond 0.15, and the median of the runs' RMS errors.

    python benchmarks/bench_adaptive.py --set tuning|validation [--worlds 4] [--per-run]
        [--only stiffness|vy|friction] [--param NAME=VALUE ...]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.parameter_names import flat_parameters, parameters_from_flat
from vehicle_plant.maneuvers import Maneuver, maneuver
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.evaluation_sets import evaluation_set
from vehicle_rigs.worlds import draw_world

sys.path.insert(0, str(Path(__file__).resolve().parent))
from library_runs import apply_overrides  # noqa: E402  (the tuning aids' shared helpers)

STIFFNESS_RIGS = ("M2", "M11", "M3", "M4", "M5", "M10")
VY_RIGS = ("M2", "M3", "M5", "M6", "M7", "M8", "M10", "M11")
FRICTION_RIGS = ("M1", "M2", "M3", "M4", "M5", "M6", "M7", "M10")
WHEELS = ("fl", "fr", "rl", "rr")
UTILISATION_LEVELS = (0.5, 0.7)
SETTLE_SAMPLES = 600  # 3 s at 5 ms
FRICTION_BOUND = 0.15  # road_friction_valid's bound (ValidityBounds.road_friction_error)
STIFFNESS_BOUND = 0.15
CORNERING_AY_M_S2 = 1.0


OVERRIDES: dict[str, str] = {}  # ``--param``: flat estimator parameters for every run


def run_setup(rig: str, kind: str, value: int) -> tuple[Maneuver, EstimatorParameters]:
    """The maneuver and estimator parameters of ``rig`` with sensor seed ``value`` (``kind``
    "seed": the catalogue car and its data sheet) or on drawn world ``value`` ("world"), with
    ``OVERRIDES``."""
    if kind == "seed":
        base = maneuver(rig)
        m, params = replace(base, sensors=replace(base.sensors, seed=value)), EstimatorParameters()
    else:
        world = draw_world(maneuver(rig), value)
        m, params = world.maneuver, world.estimator
    if OVERRIDES:
        flat = flat_parameters(params)
        apply_overrides(flat, OVERRIDES)
        params = parameters_from_flat(flat)
    return m, params


def _runs(rig: str, seeds, worlds):
    """(label, recorded plant run, sensor samples, estimator parameters) per seed and world."""
    for label, kind, value in [(f"s{s}", "seed", s) for s in seeds] + [(f"w{w}", "world", w) for w in worlds]:
        m, params = run_setup(rig, kind, value)
        r = run_maneuver(m)
        samples = [SensorSample.from_mapping({n: float(r[f"meas_{n}"][k]) for n in INPUT_NAMES})
                   for k in range(len(r["time"]))]
        yield label, r, samples, params


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="validation", choices=("tuning", "validation", "report"))
    parser.add_argument("--worlds", type=int, default=4)
    parser.add_argument("--per-run", action="store_true", help="one line per run")
    parser.add_argument("--only", choices=("stiffness", "vy", "friction"))
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                        help="an estimator parameter (flat name) for every run")
    args = parser.parse_args()
    OVERRIDES.update(dict(p.split("=", 1) for p in args.param))
    chosen = evaluation_set(args.set)
    seeds, worlds = chosen.sensor_seeds, chosen.world_seeds[:args.worlds]
    print(f"{args.set} set: noise seeds {list(seeds)}, worlds {list(worlds)}")
    if args.only in (None, "stiffness"):
        _stiffness(seeds, worlds, args.per_run)
    if args.only in (None, "vy"):
        _lateral_velocity(seeds, worlds, args.per_run)
    if args.only in (None, "friction"):
        _friction(seeds, worlds, args.per_run)
    return 0


def _utilisation_crossing(r, truth: np.ndarray, level: float) -> int | None:
    """The first sample at which some tire's true utilisation |F| / (F_z μ_peak) exceeds ``level``."""
    use = np.max([np.hypot(r[f"fx_{w}"], r[f"fy_{w}"]) / np.maximum(r[f"fz_{w}"], 1.0) for w in WHEELS],
                 axis=0) / truth
    above = np.flatnonzero(use > level)
    return int(above[0]) if above.size else None


def _friction(seeds, worlds, per_run: bool) -> None:
    print("road friction: valid [% of time], share of the valid samples beyond 0.15, RMS error over the run, |error| "
          "3 s after the true utilisation first exceeds 50 % and 70 % ('-': never, or too late in the run)")
    counts = {level: [0, 0, []] for level in UTILISATION_LEVELS}  # met, counted, errors
    beyond_runs, runs, worst_all, rms_all = 0, 0, 0.0, []
    for rig in FRICTION_RIGS:
        cells = []
        for label, r, samples, params in _runs(rig, seeds, worlds):
            est = IntegratedEstimator(params)
            out, from_curvature = [], []
            for s in samples:
                out.append(est.step(s, 0.005))
                from_curvature.append(getattr(est.road_friction, "from_curvature", False))  # (older estimators: none)
            curvature = np.array(from_curvature)
            mu = np.array([o.road_friction for o in out])
            valid = np.array([o.road_friction_valid for o in out])
            truth = r["peak_friction"]
            error = np.abs(mu - truth)
            beyond = float(np.mean(error[valid] > FRICTION_BOUND)) if valid.any() else 0.0
            rms = float(np.sqrt(np.mean(error ** 2)))
            rms_all.append(rms)
            runs += 1
            beyond_runs += beyond > 0.01
            if valid.any():
                worst_all = max(worst_all, float(error[valid].max()))
            cell = f"{label}: {100 * valid.mean():3.0f}% {100 * beyond:3.0f}% rms {rms:.2f}"
            if curvature.any():  # the tires' curvature as the estimate: its share of time, |error| and σ
                sigma = np.array([o.road_friction_std for o in out])
                cell += (f" [curvature {100 * curvature.mean():.0f}% |e| {np.median(error[curvature]):.2f}"
                         f" σ {np.median(sigma[curvature]):.2f}]")
            for level in UTILISATION_LEVELS:
                k = _utilisation_crossing(r, truth, level)
                if k is not None and k + SETTLE_SAMPLES < len(mu):
                    e3 = float(error[k + SETTLE_SAMPLES])
                    met, counted, errors = counts[level]
                    counts[level] = [met + (e3 <= 0.1), counted + 1, errors + [e3]]
                    cell += f" {e3:.2f}"
                else:
                    cell += " -"
            cells.append(cell)
        print(f"  {rig:<4} " + ("\n       " if per_run else "  ").join(cells))
    for level in UTILISATION_LEVELS:
        met, counted, errors = counts[level]
        print(f"  all: within 0.1 three seconds after utilisation > {100 * level:.0f} %: {met} of {counted} runs "
              f"(of {runs}; median error {np.median(errors) if errors else float('nan'):.2f})")
    print(f"  all: runs with more than 1 % of their valid samples beyond {FRICTION_BOUND}: {beyond_runs} of {runs}; "
          f"worst error while valid {worst_all:.2f}; median RMS error over the runs {np.median(rms_all):.3f}")


def _cornering_start(r) -> int | None:
    """The first sample of cornering: the true |a_y| beyond ``CORNERING_AY_M_S2``."""
    above = np.flatnonzero(np.abs(r["ay"]) > CORNERING_AY_M_S2)
    return int(above[0]) if above.size else None


def _stiffness(seeds, worlds, per_run: bool) -> None:
    print("cornering stiffness: final error front/rear [%]; valid share of the samples from 5 s after cornering "
          f"starts (|a_y| > {CORNERING_AY_M_S2} m/s²) [%]; share of the valid samples more than 15 % off [%]")
    total_valid, total_beyond, runs_beyond, runs = 0, 0, 0, 0
    for rig in STIFFNESS_RIGS:
        cells, finals, shares = [], [], []
        for label, r, samples, params in _runs(rig, seeds, worlds):
            truth = np.array([r["cornering_stiffness_front"][0], r["cornering_stiffness_rear"][0]])
            est = IntegratedEstimator(params)
            out = [est.step(s, 0.005) for s in samples]
            stiffness = np.array([o.cornering_stiffness for o in out])
            valid = np.array([o.cornering_stiffness_valid for o in out])
            off = np.max(np.abs(stiffness / truth - 1.0), axis=1) > STIFFNESS_BOUND
            start = _cornering_start(r)
            late = valid[start + 1000:] if start is not None and start + 1000 < len(valid) else valid[:0]
            share = float(late.mean()) if late.size else float("nan")
            beyond = int(np.count_nonzero(off & valid))
            total_valid, total_beyond, runs = total_valid + int(valid.sum()), total_beyond + beyond, runs + 1
            runs_beyond += valid.any() and beyond > 0.01 * valid.sum()
            final = 100.0 * (stiffness[-1] / truth - 1.0)
            finals.append(np.abs(final))
            shares.append(share)
            cells.append(f"{label}:{final[0]:+.0f}/{final[1]:+.0f} V{100 * share:.0f}"
                         + (f" off{100 * beyond / valid.sum():.0f}" if valid.any() else ""))
        finals = np.array(finals)
        within = int(np.count_nonzero(np.all(finals <= 100 * STIFFNESS_BOUND, axis=1)))
        least = 100 * np.nanmin(shares) if not np.all(np.isnan(shares)) else float("nan")
        print(f"  {rig:<4} final within 15 % both axles: {within} of {len(finals)}; valid share median "
              f"{100 * np.nanmedian(shares):.0f} %, least {least:.0f} %")
        print("       " + ("\n       " if per_run else "  ").join(cells))
    print(f"  all: {total_beyond} of {total_valid} valid samples more than 15 % off "
          f"({100 * total_beyond / max(total_valid, 1):.2f} %); runs with more than 1 %: {runs_beyond} of {runs}")


def _lateral_velocity(seeds, worlds, per_run: bool) -> None:
    print("v_y RMS [m/s] with the rear-axle path off | on: median / worst over the runs")
    all_runs = {False: [], True: []}
    for rig in VY_RIGS:
        per = {False: [], True: []}
        labels = []
        for label, r, samples, params in _runs(rig, seeds, worlds):
            labels.append(label)
            for on in (False, True):
                flat = flat_parameters(params)
                flat["vy_axle_path"] = on
                est = IntegratedEstimator(parameters_from_flat(flat))
                vy = np.array([est.step(s, 0.005).vy for s in samples])
                per[on].append(float(np.sqrt(np.mean((vy - r["vy"]) ** 2))))
        for on in (False, True):
            all_runs[on] += per[on]
        print(f"  {rig:<4} off {np.median(per[False]):.3f} / {max(per[False]):.3f}   "
              f"on {np.median(per[True]):.3f} / {max(per[True]):.3f}")
        if per_run:
            cells = (f"{label}: {a:.3f}|{b:.3f}" for label, a, b in zip(labels, per[False], per[True]))
            print("       " + "  ".join(cells))
    for on in (False, True):
        v = all_runs[on]
        print(f"  all  {'on ' if on else 'off'}: median {np.median(v):.3f}, worst {max(v):.3f}, "
              f"{sum(x > 0.10 for x in v)} of {len(v)} runs above 0.10 m/s")


if __name__ == "__main__":
    raise SystemExit(main())
