"""The filters' Monte-Carlo consistency (``vehicle_rigs.consistency``): the NEES and NIS averaged
across world draws at each time step, and the share of the steps within their 95 % χ² interval
(blocks: the velocity and lateral-force filters on their covariances, the body-angle observers
and the mass identification on their output σ).

    python benchmarks/filter_consistency.py --set tuning --runs 50 [--rigs M1 M3] [--blocks velocity]
        [--param NAME=VALUE]

``--param`` sets an estimator parameter (flat name) in every run, to try a model-error term on the
tuning set before it is accepted on the validation set.
"""

from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor

from vehicle_plant.maneuvers import MANEUVERS
from vehicle_rigs import consistency


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="tuning", choices=tuple(consistency.MONTE_CARLO_BASE))
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--rigs", nargs="+", default=[r for r in MANEUVERS if r != "M11"])
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--blocks", nargs="+", default=list(consistency.BLOCKS), choices=tuple(consistency.BLOCKS))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    if args.param:  # read by consistency.record_run in every worker
        os.environ[consistency.OVERRIDES_ENV] = ";".join(args.param)
    seeds = consistency.monte_carlo_seeds(args.set, args.runs)
    print(f"{args.set} set, {args.runs} world draws per rig (seeds {seeds[0]}–{seeds[-1]}), 95 % χ² interval")
    with ProcessPoolExecutor(args.workers) as pool:
        for block in args.blocks:
            for rig in args.rigs:
                for statistic in consistency.filter_statistics(block, rig, seeds, pool.map):
                    if len(statistic.average):  # the observers without innovations have no NIS
                        print(statistic.line(), flush=True)


if __name__ == "__main__":
    main()
