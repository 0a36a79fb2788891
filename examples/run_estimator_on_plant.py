"""Example: drive a maneuver on the plant library and run the estimator library on its sensors.

No FMI involved: this is the two libraries side by side, as a user would prototype. Prints the
NRMS error (thesis Eq. 4-22) of each estimate against the plant's truth, and the step time.

    python examples/run_estimator_on_plant.py M3 M5
"""

from __future__ import annotations

import sys
import time

import numpy as np

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.parameters import WHEELS  # noqa: E402
from vehicle_plant.maneuvers import MANEUVERS, maneuver
from vehicle_plant.simulation import run_maneuver


def nrms(truth: np.ndarray, estimate: np.ndarray) -> float:
    """Eq. 4-22: RMS error over the maximum absolute truth, in percent."""
    return 100.0 * float(np.sqrt(np.mean((truth - estimate) ** 2)) / max(np.max(np.abs(truth)), 1e-12))


def main(ids: list[str]) -> None:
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
        for key in ("vx", "vy", "roll", "pitch"):
            parts.append(f"{key} {nrms(r[key], out[key]):.1f}%")
        for q in ("fx", "fy", "fz"):
            parts.append(q + " " + "/".join(f"{nrms(r[f'{q}_{w}'], out[f'{q}_{w}']):.1f}" for w in WHEELS) + "%")
        true_mass = m.vehicle_parameters().with_payload(__import__("vehicle_plant").payload_case(m.payload)).mass_kg
        parts.append(f"mass {out['mass'][-1]:.0f} kg (true {true_mass:.0f})")
        parts.append(f"bank |err| max {np.degrees(np.abs(out['road_bank'] - r['road_bank']).max()):.2f} deg")
        parts.append(f"grade |err| max {np.degrees(np.abs(out['road_grade'] - r['road_grade']).max()):.2f} deg")
        print(" | ".join(parts))


if __name__ == "__main__":
    main(sys.argv[1:])
