"""Rewrite ``benchmarks/ci_thresholds.json``: the regression guard's thresholds.

Runs the guarded rigs (M5, M9 — short, and between them braking, slalom and a grade) through the
SSP master on their own seed, and writes each achieved figure times ``FACTOR`` plus a small
absolute margin, so that a figure near zero is not guarded at noise level (the mass error, for
one, is mostly a torque-sensor gain error of ±3 % averaged over four wheels: 0.1 % on one seed is
luck). Signals whose truth is about zero on a rig (M9's lateral velocity and lateral forces) are
left out: their NRMS divides by almost nothing. Run it, with a reason in the commit, when an accuracy improvement lands:

    python -m vehicle_rigs build && python benchmarks/write_ci_thresholds.py
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

from vehicle_rigs.cli import run_one

FACTOR = 1.25
MARGIN = {"nrms_percent": 0.1, "mass_error_percent": 0.5, "grade_steady_error_deg": 0.05}
RIGS = {"M5": (), "M9": ("vy", "fy_")}  # rig → signal prefixes not guarded there
OUT = Path(__file__).resolve().parent / "ci_thresholds.json"


def thresholds_for(rig: str, excluded: tuple[str, ...], out: Path) -> dict[str, float]:
    score = run_one(rig, out)
    found: dict[str, float] = {}
    for s in score.signals:
        if s.signal.startswith(excluded) or not math.isfinite(s.nrms_percent):
            continue
        found[f"{s.signal}.nrms_percent"] = s.nrms_percent
    found["mass_error_percent"] = score.mass_error_percent
    if rig == "M9" and score.grade_steady_error_deg is not None:
        found["grade_steady_error_deg"] = score.grade_steady_error_deg
    return {name: round(value * FACTOR + MARGIN[name.split(".")[-1]], 2) for name, value in found.items()}


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        table = {rig: thresholds_for(rig, excluded, Path(tmp)) for rig, excluded in RIGS.items()}
    OUT.write_text(json.dumps(table, indent=2) + "\n")
    print(f"wrote {OUT}")
    for rig, values in table.items():
        print(rig, ", ".join(f"{k} {v}" for k, v in values.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
