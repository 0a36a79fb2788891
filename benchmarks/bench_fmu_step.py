"""The estimator FMU's cost per communication step through fmpy, this tree against another commit.

One step is what a co-simulation master does every 5 ms: ``fmi2SetReal`` of the 15 sensor inputs,
``fmi2DoStep``, ``fmi2GetReal`` of every Real output. The inputs are the plant's sensor signals
of rig M3 (slalom with acceleration and braking). Each tree's ``IntegratedEstimatorFmu`` is built
from that tree's sources (the other commit checked out with ``git worktree``), and the two FMUs are
timed alternately, each in a fresh process (``--rounds`` each), so that both see the same machine
state; the ratio of the medians is what to compare (absolute figures differ by 2× between
machines, the ratio of interleaved runs does not).

    python benchmarks/bench_fmu_step.py --against 5bf3e23 [--seconds 30] [--rounds 5] [--gnss]

``--gnss``: the rig with a 10 Hz GNSS receiver, its seven inputs set too (``fmi2SetInteger`` for the
solution counter) in an FMU that has them; one without them gets the 15 sensor inputs only.

Not a test: prints the median and p99 per round, the median of the rounds' medians per tree, and
their ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
STEP_S = 0.005  # the rigs' communication step: one estimator sample per doStep


def _samples(seconds: float, gnss: bool = False) -> list[list[float]]:
    """``seconds`` of rig M3's sensor signals (repeated), the estimator's inputs in interface order,
    and with ``gnss`` a 10 Hz receiver's seven after them (its counter going on across repeats)."""
    from dataclasses import replace

    from vehicle_estimator.interface import GNSS_INPUT_NAMES, INPUT_NAMES
    from vehicle_plant.gnss import GnssParameters
    from vehicle_plant.maneuvers import MANEUVERS
    from vehicle_plant.simulation import run_maneuver

    m = MANEUVERS["M3"]
    if gnss:
        m = replace(m, gnss=GnssParameters(enabled=True, rate_hz=10.0, latency_s=0.1))
    names = INPUT_NAMES + (GNSS_INPUT_NAMES if gnss else ())
    r = run_maneuver(m, STEP_S)
    base = [[float(r[f"meas_{n}"][k]) for n in names] for k in range(len(r["time"]))]
    count = names.index("gnss_solution_count") if gnss else None
    last = base[-1][count] if count is not None else 0.0
    rows = []
    for k in range(int(round(seconds / STEP_S))):
        row = list(base[k % len(base)])
        if count is not None:
            row[count] += (k // len(base)) * last
        rows.append(row)
    return rows


def time_fmu(fmu: str, samples: list[list[float]]) -> list[float]:
    """Per-step wall time [µs] of set inputs + doStep + get outputs of the estimator FMU ``fmu``."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(fmu)
    variables = {v.name: v for v in md.modelVariables}
    sensor_names = ("ax", "ay", "az", "roll_rate", "pitch_rate", "yaw_rate", "omega_fl", "omega_fr", "omega_rl",
                    "omega_rr", "torque_fl", "torque_fr", "torque_rl", "torque_rr", "steering_wheel_angle")
    gnss_names = ("gnss_speed", "gnss_course", "gnss_vertical_velocity", "gnss_speed_accuracy",
                  "gnss_solution_count", "gnss_heading", "gnss_heading_accuracy")
    with_gnss = len(samples[0]) > len(sensor_names) and "gnss_speed" in variables
    reals = [i for i, n in enumerate(sensor_names + gnss_names) if n != "gnss_solution_count"
             and (i < len(sensor_names) or with_gnss)]
    inputs = [variables[(sensor_names + gnss_names)[i]].valueReference for i in reals]
    count = len(sensor_names) + gnss_names.index("gnss_solution_count")
    count_vr = [variables["gnss_solution_count"].valueReference] if with_gnss else None
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    assert "vx" in variables
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="bench")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    clock, times = time.perf_counter_ns, []
    set_real, set_integer, do_step, get_real = slave.setReal, slave.setInteger, slave.doStep, slave.getReal
    for k, sample in enumerate(samples):
        row = [sample[i] for i in reals]
        t0 = clock()
        set_real(inputs, row)
        if count_vr is not None:
            set_integer(count_vr, [int(sample[count])])
        do_step(k * STEP_S, STEP_S)
        get_real(outputs)
        times.append((clock() - t0) / 1000.0)
    slave.terminate()
    slave.freeInstance()
    return times


def _child(fmu: str, samples_file: str, out_file: str) -> None:
    Path(out_file).write_text(json.dumps(time_fmu(fmu, json.loads(Path(samples_file).read_text()))))


def build_estimator_fmu(src: Path, out: Path) -> Path:
    """The estimator FMU of the tree whose ``src`` folder is given, built by that tree's build."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = str(src)
    code = ("from pathlib import Path; from vehicle_fmus.build import build; "
            f"build(Path({str(out)!r}), ['IntegratedEstimatorFmu'])")
    subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=out.parent, capture_output=True)
    return out / "IntegratedEstimatorFmu.fmu"


def _timed(fmu: Path, samples_file: Path, work: Path) -> list[float]:
    out = work / "times.json"
    code = (f"import sys; sys.path.insert(0, {str(REPO / 'benchmarks')!r}); import bench_fmu_step as b; "
            f"b._child({str(fmu)!r}, {str(samples_file)!r}, {str(out)!r})")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=work)
    return json.loads(out.read_text())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", required=True, metavar="REF", help="the commit to compare with")
    parser.add_argument("--seconds", type=float, default=30.0, help="sensor data per round [s]")
    parser.add_argument("--rounds", type=int, default=5, help="alternating timed runs of each FMU")
    parser.add_argument("--gnss", action="store_true", help="with a 10 Hz GNSS receiver's inputs")
    args = parser.parse_args()
    samples = _samples(args.seconds, args.gnss)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        samples_file = work / "samples.json"
        samples_file.write_text(json.dumps(samples))
        worktree = work / "ref"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(worktree), args.against],
                       check=True, capture_output=True)
        try:
            fmus = {"this tree": build_estimator_fmu(REPO / "src", work / "ours"),
                    args.against: build_estimator_fmu(worktree / "src", work / "theirs")}
            what = "15 inputs (and the GNSS's 7 where the FMU has them)" if args.gnss else "15 inputs"
            print(f"estimator FMU, set {what} + doStep + get every Real output, {len(samples)} steps of "
                  f"{STEP_S * 1e3:g} ms of rig M3 per round, through fmpy")
            medians: dict[str, list[float]] = {label: [] for label in fmus}
            for _ in range(args.rounds):
                for label, fmu in fmus.items():
                    times = sorted(_timed(fmu, samples_file, work))
                    medians[label].append(statistics.median(times))
                    print(f"  {label:>10}: median {statistics.median(times):6.1f} us  "
                          f"p99 {times[int(0.99 * len(times))]:6.1f} us")
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(worktree)],
                           check=False, capture_output=True)
    ours, theirs = statistics.median(medians["this tree"]), statistics.median(medians[args.against])
    print(f"median of {args.rounds} rounds: this tree {ours:.1f} us, {args.against} {theirs:.1f} us, "
          f"ratio {ours / theirs:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
