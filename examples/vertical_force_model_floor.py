"""Example: how well can the thesis's vertical-force model do on this plant, given perfect inputs?

Feeds `VerticalForceEstimator` (thesis Eqs. 3-21…3-27 with its documented deviation) with the
plant's own specific force, body roll and pitch, the true (loaded) mass and the loaded COG, and
prints each wheel's NRMS (Eq. 4-22) against the plant's F_z. What remains is the quasi-static
model itself against the 14-DOF body (suspension dynamics, dampers, unsprung masses): the floor
under any estimator built on these equations. The target for F_z is 3.5 %.

    python examples/vertical_force_model_floor.py M2 M3 M4
"""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np

from vehicle_estimator.vehicle_data_sheet import (
    SUV_NOMINAL,
    WHEELS,  # noqa: E402
)
from vehicle_estimator.vertical_force import VerticalForceEstimator
from vehicle_plant import payload_case
from vehicle_plant.maneuvers import MANEUVERS, maneuver
from vehicle_plant.simulation import run_maneuver


def nrms(truth: np.ndarray, estimate: np.ndarray) -> float:
    """Eq. 4-22: RMS error over the maximum absolute truth, in percent."""
    return 100.0 * float(np.sqrt(np.mean((truth - estimate) ** 2)) / np.max(np.abs(truth)))


def main(ids: list[str]) -> None:
    for mid in ids or ["M2", "M3", "M4"]:
        m = maneuver(mid)
        loaded = m.vehicle_parameters().with_payload(payload_case(m.payload))
        vehicle = replace(SUV_NOMINAL, mass_kg=loaded.mass_kg, cog_to_front_axle_m=loaded.cog_to_front_axle_m,
                          cog_to_rear_axle_m=loaded.cog_to_rear_axle_m, cog_height_m=loaded.cog_height_m)
        r = run_maneuver(replace(m, sensors=replace(m.sensors, enabled=False)))
        model = VerticalForceEstimator(vehicle)
        fz = np.array([model.step(float(ax), float(ay), float(az), float(roll), float(pitch), loaded.mass_kg)
                       for ax, ay, az, roll, pitch in zip(r["specific_force_x"], r["specific_force_y"],
                                                          r["specific_force_z"], r["roll"], r["pitch"])])
        figures = " / ".join(f"{w} {nrms(r[f'fz_{w}'], fz[:, i]):.2f}" for i, w in enumerate(WHEELS))
        print(f"{mid} ({m.payload or 'empty'}): F_z NRMS with perfect inputs {figures} %")


if __name__ == "__main__":
    unknown = [a for a in sys.argv[1:] if a not in MANEUVERS]
    if unknown:
        sys.exit(f"unknown maneuver(s) {unknown}; choose from {sorted(MANEUVERS)}")
    main(sys.argv[1:])
