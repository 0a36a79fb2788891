"""PNG plots of each estimate against the truth, in the spirit of thesis Figures 5.10–5.43."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["plot_rig"]

WHEELS = ("fl", "fr", "rl", "rr")


def plot_rig(rig: str, result: dict[str, np.ndarray], out_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    t = result["time"]
    deg = math.degrees(1.0)
    paths = []
    panels = [
        ("states", [("vx", "true_vx", 1.0, "m/s"), ("vy", "true_vy", 1.0, "m/s"), ("roll", "true_roll", deg, "deg"),
                    ("pitch", "true_pitch", deg, "deg"), ("mass", "true_mass", 1.0, "kg"),
                    ("road_bank", "true_road_bank", deg, "deg"), ("road_grade", "true_road_grade", deg, "deg")]),
    ] + [(f"{q}_forces", [(f"{q}_{w}", f"true_{q}_{w}", 1.0, "N") for w in WHEELS]) for q in ("fx", "fy", "fz")]
    for name, rows in panels:
        fig, axes = plt.subplots(len(rows), 1, figsize=(9, 1.9 * len(rows)), sharex=True)
        for ax, (est, truth, scale, unit) in zip(np.atleast_1d(axes), rows):
            ax.plot(t, result[f"plant.{truth}"] * scale, "k-", lw=1.2, label="truth (plant)")
            ax.plot(t, result[f"estimator.{est}"] * scale, "r--", lw=1.0, label="estimate")
            ax.set_ylabel(f"{est} [{unit}]")
            ax.grid(True, alpha=0.3)
        np.atleast_1d(axes)[0].legend(loc="upper right", fontsize=8)
        np.atleast_1d(axes)[-1].set_xlabel("time [s]")
        fig.suptitle(f"{rig}: {name.replace('_', ' ')}")
        fig.tight_layout()
        path = out_dir / f"{rig}_{name}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)
    return paths
