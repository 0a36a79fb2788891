"""Wall time of ``vehicle-rigs replay`` on the shipped 60 s RAV4 log (not a test).

Runs the command as a user does (a fresh process: reading the log, resampling, stepping the
estimator FMU through fmpy, writing the estimates and the scores), ``--rounds`` times, and prints
each wall time and the median, with the machine's core count beside it (the target: a 60 s log
within 10 s on 2 cores).

    python benchmarks/bench_replay.py [--rounds 3] [--fmu-dir plant_fmus]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "comma2k19-rav4"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--fmu-dir", type=Path, default=Path("plant_fmus"))
    args = parser.parse_args()
    times = []
    for _ in range(args.rounds):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "vehicle_rigs", "replay", str(EXAMPLE / "log.csv"),
                                   "--channels", str(EXAMPLE / "channels.toml"), "--vehicle",
                                   str(EXAMPLE / "vehicle.toml"), "--fmu-dir", str(args.fmu_dir), "--out", out],
                                  capture_output=True, text=True)
            elapsed = time.perf_counter() - start
        if done.returncode not in (0, 1):
            print(done.stderr, file=sys.stderr)
            return done.returncode
        times.append(elapsed)
        print(f"  replay of the 60 s RAV4 log: {elapsed:.2f} s")
    print(f"median of {len(times)}: {statistics.median(times):.2f} s on {os.cpu_count()} cores (target: <= 10 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
