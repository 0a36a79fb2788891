"""Count the (output, rig) pairs of a campaign summary whose median-run sharpness (median σ / RMS
error) lies within a band, and the pooled coverage per output, from a summary file written by
``benchmarks/tune_on_worlds.py --summary`` or a campaign's ``summary.txt``.

    python benchmarks/calibration_pairs.py SUMMARY [--band 0.7 2.0] [--outputs vx fx_fl fz_fl]
"""

from __future__ import annotations

import argparse
import re
from collections import defaultdict
from pathlib import Path

ROW = re.compile(r"^\s{2}(\w+)\s+(M\d+)\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+|inf)\s*$")


def pairs(text: str) -> dict[tuple[str, str], tuple[float, float, float]]:
    """(output, rig) → (median-run coverage, 5th-percentile coverage, median sharpness)."""
    out = {}
    for line in text.splitlines():
        m = ROW.match(line)
        if m:
            out[(m.group(1), m.group(2))] = (float(m.group(4)), float(m.group(5)), float(m.group(6)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("summary", type=Path)
    parser.add_argument("--band", nargs=2, type=float, default=(0.7, 2.0))
    parser.add_argument("--outputs", nargs="*", help="only these outputs (default: all)")
    args = parser.parse_args()
    table = pairs(args.summary.read_text())
    if args.outputs:
        table = {k: v for k, v in table.items() if k[0] in args.outputs}
    low, high = args.band
    within = [k for k, v in table.items() if low <= v[2] <= high]
    print(f"{len(within)} of {len(table)} (output, rig) pairs have a median sharpness within {low}-{high} "
          f"({100 * len(within) / max(len(table), 1):.0f} %)")
    by_output: dict[str, list[float]] = defaultdict(list)
    for (output, _), (_, _, sharp) in table.items():
        by_output[output].append(sharp)
    for output, values in by_output.items():
        print(f"  {output:<28} sharpness per rig {min(values):6.2f}–{max(values):6.2f}, "
              f"within: {sum(low <= v <= high for v in values)}/{len(values)}")


if __name__ == "__main__":
    main()
