"""Compare the library's recordings and estimates on the catalogue with another commit's (not a test).

For each tree (this one and ``--against REF``, checked out with ``git worktree``), a child process
with that tree's ``src/`` on ``sys.path`` records every maneuver of the catalogue with that tree's
plant (``vehicle_plant.simulation.run_maneuver``, truth and measurements) and runs that tree's
estimator on the measurements (``--dt`` step). The two trees' arrays are then compared name by
name: a refactoring must leave every one bit-identical, and any difference is printed with the
largest absolute deviation and the first sample it appears at.

    python benchmarks/compare_outputs.py --against 5ec9b5e [--maneuvers M1 M2] [--dt 0.005] [--faults]
        [--keep base.npz]

The FMUs' side: ``--rig-results A B`` compares two folders written by ``python -m vehicle_rigs
run-all --out A`` (each rig's ``<rig>/<rig>.mat``, every connector of every component, the
plant's and the estimator's through fmpy and the SSP master) instead.

Exit status 1 when any array differs (or a name is missing on one side).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

CHILD = """
import sys
import numpy as np
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver
from vehicle_estimator import EstimatorParameters, IntegratedEstimator, SensorSample
from vehicle_estimator.interface import INPUT_NAMES

out, dt, faults, names = sys.argv[1], float(sys.argv[2]), sys.argv[3] == "faults", sys.argv[4:]
arrays = {}


def estimate(label, r, injector=None):
    estimator = IntegratedEstimator(EstimatorParameters())
    rows = {}
    for k in range(len(r["time"])):
        values = [float(r[f"meas_{n}"][k]) for n in INPUT_NAMES]
        if injector is not None:
            values = injector.apply(float(r["time"][k]), values)
        for key, value in estimator.step(SensorSample.from_list(values), dt).values().items():
            rows.setdefault(key, []).append(float(value))
    for key, values in rows.items():
        arrays[f"{label}/estimate/{key}"] = np.asarray(values)


for name in names:
    r = run_maneuver(MANEUVERS[name], dt)
    for key, value in r.items():
        arrays[f"{name}/plant/{key}"] = value
    estimate(name, r)
    if faults:
        from vehicle_rigs.fault_injection import Fault, FaultInjector
        for channel in INPUT_NAMES:
            for kind in ("nan", "stuck", "zero", "bias", "noise", "intermittent"):
                fault = Fault(channel, kind, start_s=min(8.0, 0.5 * r["time"][-1]))
                estimate(f"{name}/{fault.label()}", r, FaultInjector([fault], dt=dt))
np.savez(out, **arrays)
"""


def record(src: Path, out: Path, dt: float, maneuvers: list[str], faults: bool = False) -> dict[str, np.ndarray]:
    """Every array of ``maneuvers`` as the tree whose ``src`` folder is given computes it."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = str(src)
    subprocess.run([sys.executable, "-c", CHILD, str(out), str(dt), "faults" if faults else "clean", *maneuvers],
                   env=env, check=True)
    with np.load(out) as data:
        return {key: data[key] for key in data.files}


def differences(ours: dict[str, np.ndarray], theirs: dict[str, np.ndarray]) -> list[str]:
    """One line per array that is not bit-identical between the two recordings."""
    lines = []
    for key in sorted(set(ours) | set(theirs)):
        if key not in ours or key not in theirs:
            lines.append(f"{key}: only in {'this tree' if key in ours else 'the other'}")
            continue
        a, b = ours[key], theirs[key]
        if a.shape != b.shape:
            lines.append(f"{key}: {a.shape[0]} samples against {b.shape[0]}")
            continue
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        if not same.all():
            first = int(np.argmin(same))
            deviation = float(np.nanmax(np.abs(a - b)))
            lines.append(f"{key}: differs from sample {first} on, largest |difference| {deviation:.3g}")
    return lines


def report(what: str, lines: list[str]) -> int:
    """Print how many of ``what`` differ and each difference; the exit status (1: any differs)."""
    print(f"{what}: {len(lines)} differ")
    for line in lines:
        print("  " + line)
    return 1 if lines else 0


def rig_results(folder: Path) -> dict[str, np.ndarray]:
    """Every recorded connector of every rig in a ``run-all`` results folder, ``rig/connector`` → array."""
    from scipy.io import loadmat

    arrays = {}
    for path in sorted(folder.glob("*/*.mat")):
        for name, value in loadmat(str(path)).items():
            if not name.startswith("__"):
                arrays[f"{path.stem}/{name}"] = np.asarray(value, dtype=float).ravel()
    if not arrays:
        raise SystemExit(f"{folder}: no <rig>/<rig>.mat results (run `python -m vehicle_rigs run-all --out {folder}`)")
    return arrays


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rig-results", nargs=2, type=Path, metavar=("OURS", "THEIRS"),
                        help="compare two run-all result folders instead of running the library")
    parser.add_argument("--against", help="commit to compare with")
    parser.add_argument("--maneuvers", nargs="+", default=[f"M{i}" for i in range(1, 13)])
    parser.add_argument("--dt", type=float, default=0.005)
    parser.add_argument("--faults", action="store_true",
                        help="also run the estimator with one fault at a time on each input (NaN, stuck, zero, "
                        "bias, noise, intermittent; fault_injection) and compare those runs too")
    parser.add_argument("--keep", type=Path, help="the other commit's recording: read it from this .npz if "
                        "it exists, else write it there (for repeated comparisons against one commit)")
    args = parser.parse_args(argv)
    if args.rig_results is not None:
        ours, theirs = (rig_results(folder) for folder in args.rig_results)
        return report(f"{len(ours)} recorded connectors of {args.rig_results[0]} against {args.rig_results[1]}",
                      differences(ours, theirs))
    if args.against is None:
        parser.error("--against COMMIT is required (or --rig-results OURS THEIRS)")
    with tempfile.TemporaryDirectory(prefix="compare_outputs_") as work:
        ours = record(REPO / "src", Path(work) / "ours.npz", args.dt, args.maneuvers, args.faults)
        if args.keep is not None and args.keep.is_file():
            with np.load(args.keep) as data:
                theirs = {key: data[key] for key in data.files}
        else:
            other = Path(work) / "tree"
            subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(other), args.against],
                           check=True, capture_output=True)
            try:
                theirs = record(other / "src", args.keep or Path(work) / "theirs.npz", args.dt, args.maneuvers,
                                args.faults)
            finally:
                subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(other)], check=False)
    return report(f"{len(ours)} arrays of {', '.join(args.maneuvers)} at dt = {args.dt} s against {args.against}",
                  differences(ours, theirs))


if __name__ == "__main__":
    raise SystemExit(main())
