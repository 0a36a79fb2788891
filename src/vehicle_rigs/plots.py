"""PNG plots of each estimate against the truth, in the spirit of thesis Figures 5.10–5.43, with
the estimate's ±2σ band (its ``_std`` output)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from vehicle_estimator.interface import OUTPUTS, STD_OUTPUTS

__all__ = ["plot_rig", "PANELS"]


def _panels() -> dict[str, list[tuple[str, str, float, str]]]:
    """Figure → rows (estimate, truth, scale to the plotted unit, unit): the interface's ``plot``."""
    panels: dict[str, list[tuple[str, str, float, str]]] = {}
    for s in OUTPUTS:
        if s.plot is not None:
            angle = s.unit == "rad"
            panels.setdefault(s.plot, []).append(
                (s.name, s.truth, math.degrees(1.0) if angle else 1.0, "deg" if angle else s.unit))
    return panels


PANELS = _panels()


def plot_rig(rig: str, result: dict[str, np.ndarray], out_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    t = result["time"]
    paths = []
    for name, rows in PANELS.items():
        fig, axes = plt.subplots(len(rows), 1, figsize=(9, 1.9 * len(rows)), sharex=True)
        for ax, (est, truth, scale, unit) in zip(np.atleast_1d(axes), rows):
            ax.plot(t, result[f"plant.{truth}"] * scale, "k-", lw=1.2, label="truth (plant)")
            estimate = result[f"estimator.{est}"] * scale
            ax.plot(t, estimate, "r--", lw=1.0, label="estimate")
            std = result.get(f"estimator.{STD_OUTPUTS.get(est, '')}")
            if std is not None:  # the estimate's ±2σ: where the truth should lie 95 % of the time
                ax.fill_between(t, estimate - 2.0 * std * scale, estimate + 2.0 * std * scale, color="r", alpha=0.18,
                                lw=0, label="estimate ± 2σ")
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
