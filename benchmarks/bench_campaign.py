"""Campaign throughput on a local Dask cluster: 1 worker against N (not a test).

Runs the same small campaign (``--runs`` world draws of M3 cut to ``--seconds``, through the FMUs)
on a ``LocalCluster`` of 1 worker and of ``--workers`` workers, each into a fresh results folder,
and prints the wall time, the steady-state runs per second and their ratio (target on 2 cores:
≥ 1.7×). Steady state: the rate between the first finished run and the last, so the cluster's
start-up and each worker's warm-up (loading the FMUs and the plant's compiled code) are timed
separately, as "first result after".

    python -m vehicle_rigs build && python benchmarks/bench_campaign.py [--runs 24] [--workers 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from vehicle_rigs.campaign import Campaign, RunSpec, run_campaign
from vehicle_rigs.evaluation_sets import VALIDATION
from vehicle_rigs.fmu_runner import DEFAULT_FMU_DIR


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=24)
    parser.add_argument("--seconds", type=float, default=15.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    args = parser.parse_args()
    seeds = (VALIDATION.world_seeds * (args.runs // len(VALIDATION.world_seeds) + 1))[:args.runs]
    specs = tuple(RunSpec("M3", world_seed=s, duration_s=args.seconds + 0.001 * k) for k, s in enumerate(seeds))
    campaign = Campaign("throughput", VALIDATION.name, specs)
    rates, totals = {}, {}
    for workers in (1, args.workers):
        with tempfile.TemporaryDirectory(prefix="bench_campaign_") as tmp:
            start = time.perf_counter()
            finished: list[float] = []
            run_campaign(campaign, Path(tmp), fmu_dir=args.fmu_dir, workers=workers, progress=False,
                         on_row=lambda row, finished=finished: finished.append(time.perf_counter()), report=False)
            total = time.perf_counter() - start
            # After the first result, the other workers' first runs are already under way: count the
            # runs finished after it less one per further worker (a conservative steady-state rate).
            rates[workers] = (len(finished) - workers) / (finished[-1] - finished[0])
            totals[workers] = total
            print(f"{workers} worker(s): {args.runs} runs of M3 ({args.seconds:g} s) in {total:.1f} s; "
                  f"steady state {rates[workers]:.2f} runs/s; first result after {finished[0] - start:.1f} s "
                  "(cluster start-up and worker warm-up)")
    ratio = rates[args.workers] / rates[1]
    print(f"throughput ratio {args.workers} / 1 workers: {ratio:.2f} steady state (target >= 1.7 on 2 cores), "
          f"{totals[1] / totals[args.workers]:.2f} in total wall time")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
