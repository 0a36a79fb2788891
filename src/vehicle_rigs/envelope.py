"""Achieved envelope of each maneuver next to the thesis's description.

For a run of the driver and plant FMUs: speed range, longitudinal acceleration range (kinematic),
lateral acceleration range as an accelerometer reads it (specific force, like the thesis's
a_y,m), largest wheel slip, and how long each wheel spun (κ > 0.2) or was locked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vehicle_plant.maneuvers import Maneuver
from vehicle_plant.parameters import WHEELS

__all__ = ["Envelope", "envelope", "format_table"]

SPIN_SLIP = 0.2


@dataclass(frozen=True)
class Envelope:
    id: str
    title: str
    vx: tuple[float, float]
    ax: tuple[float, float]
    ay: tuple[float, float]
    max_abs_slip: float
    spin_s: tuple[float, ...]  # per wheel, seconds with κ > 0.2
    locked_s: tuple[float, ...]  # per wheel, seconds with ω = 0 while the car moves
    spin_window: tuple[float, float] | None  # first and last instant with every wheel spinning
    thesis: str


def envelope(m: Maneuver, result: dict[str, np.ndarray]) -> Envelope:
    t = result["time"]
    dt = float(t[1] - t[0])
    moving = np.abs(result["true_vx"]) > 0.5
    slips = np.array([result[f"true_long_slip_{w}"] for w in WHEELS])
    omegas = np.array([result[f"true_omega_{w}"] for w in WHEELS])
    spinning = slips > SPIN_SLIP
    all_spin = np.all(spinning, axis=0)
    window = (float(t[all_spin][0]), float(t[all_spin][-1])) if all_spin.any() else None
    return Envelope(
        id=m.id, title=m.title,
        vx=(float(result["true_vx"].min()), float(result["true_vx"].max())),
        ax=(float(result["true_ax"].min()), float(result["true_ax"].max())),
        ay=(float(result["true_specific_force_y"].min()), float(result["true_specific_force_y"].max())),
        max_abs_slip=float(np.abs(slips[:, moving]).max()) if moving.any() else 0.0,
        spin_s=tuple(float(s.sum() * dt) for s in spinning),
        locked_s=tuple(float(((o == 0.0) & moving).sum() * dt) for o in omegas),
        spin_window=window, thesis=m.thesis,
    )


def format_table(rows: list[Envelope]) -> str:
    header = (f"{'rig':<4} {'vx [m/s]':>13} {'ax [m/s2]':>14} {'ay [m/s2]':>14} {'|slip|':>6} "
              f"{'spin s fl/fr/rl/rr':>20} {'lock s fl/fr/rl/rr':>20}  thesis")
    lines = [header, "-" * len(header)]
    for e in rows:
        spin = "/".join(f"{s:.1f}" for s in e.spin_s)
        lock = "/".join(f"{s:.1f}" for s in e.locked_s)
        lines.append(
            f"{e.id:<4} {e.vx[0]:6.2f}..{e.vx[1]:5.2f} {e.ax[0]:6.2f}..{e.ax[1]:6.2f} {e.ay[0]:6.2f}..{e.ay[1]:6.2f}"
            f" {e.max_abs_slip:6.2f} {spin:>20} {lock:>20}  {e.thesis}"
        )
        if e.spin_window:
            lines.append(f"{'':<4} all four wheels spin {e.spin_window[0]:.2f}..{e.spin_window[1]:.2f} s")
    return "\n".join(lines)
