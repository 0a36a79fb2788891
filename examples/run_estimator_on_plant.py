"""Example: drive a maneuver on the plant library and run the estimator library on its sensors.

No FMI involved: this is the two libraries side by side, as a user would prototype. Prints, per
estimate, the NRMS error (thesis Eq. 4-22) against the plant's truth where the truth is excited
and its RMS error in the signal's unit where it is not (v_y on a straight line: a near-zero
denominator makes NRMS meaningless); the final mass against the plant's mass at the end (after a
load change, the new one); and the step time.

    python examples/run_estimator_on_plant.py M3 M12
"""

from __future__ import annotations

import sys
import time

import numpy as np

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.vehicle_data_sheet import WHEELS
from vehicle_plant.maneuvers import MANEUVERS, maneuver
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.scoring import excitation_floor


def error_text(name: str, truth: np.ndarray, estimate: np.ndarray, unit: str = "", scale: float = 1.0) -> str:
    """NRMS [%] (Eq. 4-22) where the truth's peak reaches the signal's excitation floor, else the
    RMS error in the reported unit."""
    peak = float(np.max(np.abs(truth))) * scale
    rms = float(np.sqrt(np.mean((truth - estimate) ** 2))) * scale
    if peak >= excitation_floor(name) and peak > 0.0:
        return f"{100.0 * rms / peak:.1f}%"
    return f"rms {rms:.3g} {unit}".rstrip() + " (not excited)"


def main(ids: list[str]) -> int:
    unknown = [i for i in ids if i not in MANEUVERS]
    if unknown:
        print(f"error: unknown maneuver {unknown[0]!r}; known: {', '.join(MANEUVERS)}", file=sys.stderr)
        return 2
    for mid in ids or list(MANEUVERS):
        m = maneuver(mid)
        r = run_maneuver(m)
        est = IntegratedEstimator()
        rows = []
        start = time.perf_counter()
        for k in range(len(r["time"])):
            sample = SensorSample.from_mapping({n: float(r[f"meas_{n}"][k]) for n in INPUT_NAMES})
            rows.append(est.step(sample, 0.005).values())
        elapsed = time.perf_counter() - start
        out = {key: np.array([row[key] for row in rows], dtype=float) for key in rows[0]}
        parts = [f"{m.id}: {elapsed / len(rows) * 1e6:.0f} us/step"]
        parts.append(f"vx {error_text('vx', r['vx'], out['vx'], 'm/s')}")
        parts.append(f"vy {error_text('vy', r['vy'], out['vy'], 'm/s')}")
        for key in ("roll", "pitch"):
            parts.append(f"{key} {error_text(key, r[key], out[key], 'deg', float(np.degrees(1.0)))}")
        for q in ("fx", "fy", "fz"):
            parts.append(q + " " + " / ".join(error_text(f"{q}_{w}", r[f"{q}_{w}"], out[f"{q}_{w}"], "N")
                                              for w in WHEELS))
        true_mass = float(r["mass"][-1])  # the plant's mass at the end: after a load change, the new one
        parts.append(f"mass {out['mass'][-1]:.0f} kg (true at the end {true_mass:.0f} kg)")
        parts.append(f"bank |err| max {np.degrees(np.abs(out['road_bank'] - r['road_bank']).max()):.2f} deg")
        parts.append(f"grade |err| max {np.degrees(np.abs(out['road_grade'] - r['road_grade']).max()):.2f} deg")
        print(" | ".join(parts))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
