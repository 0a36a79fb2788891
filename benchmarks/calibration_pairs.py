"""Count the (output, rig) pairs of a campaign summary whose median-run sharpness (median σ / RMS
error) lies within a band, and those whose median-run RMS ratio (RMS σ / RMS error) does, from a
summary file written by ``benchmarks/tune_on_worlds.py --summary`` or a campaign's ``summary.txt``.

The two differ where the σ varies: an honest σ that widens in transients has an RMS ratio of 1
(E[e²] = E[σ²]) and a median σ below the RMS error, as its error's tail lies where its σ is wide.

    python benchmarks/calibration_pairs.py SUMMARY [--band 0.7 2.0] [--outputs vx fx_fl fz_fl]
"""

from __future__ import annotations

import argparse
import math
import re
from collections import defaultdict
from pathlib import Path

ROW = re.compile(r"^\s{2}(\w+)\s+(M\d+)\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+|inf|-)(?:\s+([\d.]+|inf|-))?\s*$")


def _number(text: str | None) -> float:
    return math.nan if text in (None, "-") else float(text)


def pairs(text: str) -> dict[tuple[str, str], tuple[float, float, float, float]]:
    """(output, rig) → (median-run coverage, 5th-percentile coverage, median sharpness, median RMS
    ratio; NaN where the summary has none)."""
    out = {}
    for line in text.splitlines():
        m = ROW.match(line)
        if m:
            out[(m.group(1), m.group(2))] = (float(m.group(4)), float(m.group(5)), _number(m.group(6)),
                                             _number(m.group(7)))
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
    for column, label in ((2, "median sharpness (median σ / RMS error)"), (3, "RMS ratio (RMS σ / RMS error)")):
        values = [v[column] for v in table.values() if math.isfinite(v[column])]
        if not values:
            continue
        within = sum(low <= v <= high for v in values)
        print(f"{within} of {len(values)} (output, rig) pairs have a {label} within {low}-{high} "
              f"({100 * within / len(values):.0f} %)")
        by_output: dict[str, list[float]] = defaultdict(list)
        for (output, _), row in table.items():
            if math.isfinite(row[column]):
                by_output[output].append(row[column])
        for output, per_rig in by_output.items():
            print(f"  {output:<28} per rig {min(per_rig):6.2f}–{max(per_rig):6.2f}, "
                  f"within: {sum(low <= v <= high for v in per_rig)}/{len(per_rig)}")


if __name__ == "__main__":
    main()
