"""Machine instructions per ``IntegratedEstimator.step`` under valgrind's callgrind (not a test).

Wall-clock timings on a shared machine move by 10 % from one run to the next; the instruction
count of the same interpreter on the same inputs does not, so it is the figure to compare two
versions of the estimator by. The M3 sensor recording is made once with this tree's plant; then,
for each ``--src`` folder (a ``src/`` holding ``vehicle_estimator``, e.g. of a ``git worktree`` of
another commit), the estimator is run under callgrind for 0 and for ``--steps`` steps, and the
difference divided by the steps is printed. Needs valgrind (Debian package ``valgrind``).

    python benchmarks/count_estimator_instructions.py [--steps 2000] [--src src /tmp/base/src]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import json, sys
from vehicle_estimator import EstimatorParameters, IntegratedEstimator, SensorSample
rows = json.load(open(sys.argv[1]))
samples = [SensorSample(*x[:6], tuple(x[6:10]), tuple(x[10:14]), x[14]) for x in rows]
estimator = IntegratedEstimator(EstimatorParameters())
for s in samples[:int(sys.argv[2])]:
    estimator.step(s, 0.005)
"""


def _recording(path: Path) -> int:
    from vehicle_estimator.interface import INPUT_NAMES
    from vehicle_plant.maneuvers import MANEUVERS
    from vehicle_plant.simulation import run_maneuver

    r = run_maneuver(MANEUVERS["M3"], 0.005)
    rows = [[float(r[f"meas_{n}"][k]) for n in INPUT_NAMES] for k in range(len(r["time"]))]
    path.write_text(json.dumps(rows))
    return len(rows)


def _instructions(src: Path, recording: Path, steps: int, out: Path) -> int:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = str(src)
    env["PYTHONHASHSEED"] = "0"  # the same dict and set layouts in every run
    # Once outside valgrind first, so that both counted runs find the bytecode caches written
    # (a first run compiles every module, which the run without steps would be charged for).
    subprocess.run([sys.executable, "-c", CHILD, str(recording), "0"], env=env, capture_output=True, check=True)
    command = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, "-c", CHILD,
               str(recording), str(steps)]
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    match = re.search(r"Collected\s*:\s*([0-9]+)", done.stderr) or re.search(r"refs:\s*([0-9,]+)", done.stderr)
    if match is None:
        raise RuntimeError(f"no instruction count in valgrind's output:\n{done.stderr[-2000:]}")
    return int(match.group(1).replace(",", ""))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--src", type=Path, nargs="+", default=[ROOT / "src"])
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        print("valgrind is not installed (apt-get install valgrind)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="instructions_") as tmp:
        recording = Path(tmp) / "m3.json"
        available = _recording(recording)
        steps = min(args.steps, available)
        print(f"IntegratedEstimator.step on M3 sensor data, {steps} steps of 5 ms, callgrind")
        for src in args.src:
            base = _instructions(src, recording, 0, Path(tmp) / "cg0.out")
            total = _instructions(src, recording, steps, Path(tmp) / "cg1.out")
            print(f"{src}: {(total - base) / steps:,.0f} instructions/step")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
