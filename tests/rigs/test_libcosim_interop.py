"""The same .ssp rigs under Open Simulation Platform's libcosim agree with our fmpy master."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_rigs.libcosim_runner import available, run_with_libcosim
from vehicle_rigs.ssp_master import load_rig, pack_rig, run_rig
from vehicle_rigs.ssp_sources import RIG_SOURCES

pytestmark = pytest.mark.skipif(not available(), reason="libcosimpy not installed")

PAIRS = {"vx": "true_vx", "vy": "true_vy", "roll": "true_roll", "pitch": "true_pitch", "fx_rl": "true_fx_rl",
         "fy_fl": "true_fy_fl", "fz_fl": "true_fz_fl", "road_grade": "true_road_grade"}
SIGNALS = {"plant": sorted(set(PAIRS.values()) | {"true_mass"}), "estimator": sorted(PAIRS) + ["mass"]}


def rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


@pytest.mark.parametrize("rig", ["M3", "M9"])
def test_libcosim_runs_the_same_rig_and_agrees(rig, fmu_dir, tmp_path):
    """The .ssp runs unchanged under libcosim; its truth follows ours and its estimates are as
    accurate as ours.

    libcosim steps the components in parallel (Jacobi), ours one after another (Gauss-Seidel):
    under libcosim the driver's command reaches the plant, and the plant's sensors the estimator,
    one 5 ms step later. The maneuver itself therefore differs slightly (the truth is compared
    with tolerances), and each engine's estimates are scored against its own truth."""
    ssp = pack_rig(RIG_SOURCES / rig, fmu_dir, tmp_path / f"{rig}.ssp")
    ours = run_rig(load_rig(ssp))
    spec = load_rig(ssp)
    theirs = run_with_libcosim(ssp, spec.stop_time, spec.step_size, SIGNALS)
    # libcosim applied the parameter bindings (payload and road of the rig's .ssv files).
    assert theirs["plant.true_mass"][-1] == pytest.approx(ours["plant.true_mass"][-1])
    n = len(theirs["time"])
    ours = {k: v[1:n + 1] for k, v in ours.items()}
    assert np.sqrt(np.mean((ours["plant.true_vx"] - theirs["plant.true_vx"]) ** 2)) < 0.05
    assert np.sqrt(np.mean((ours["plant.true_fz_fl"] - theirs["plant.true_fz_fl"]) ** 2)) < 100.0
    for est, truth in PAIRS.items():
        mine = rms(ours[f"plant.{truth}"], ours[f"estimator.{est}"])
        other = rms(theirs[f"plant.{truth}"], theirs[f"estimator.{est}"])
        scale = float(np.abs(ours[f"plant.{truth}"]).max())
        assert np.all(np.isfinite(theirs[f"estimator.{est}"])), est
        # Road angles on a level road (scale 0): their error is mostly the accelerometer bias
        # (0.1 m/s² = 0.6°), removed once the mass RLS has identified it — and when that happens
        # depends on which samples pass its gates, which a 5 ms delay per connection shifts.
        floor = 0.005 if est.startswith("road_") else 0.0  # rad
        assert other < 1.25 * mine + 0.01 * scale + floor + 1e-3, (est, mine, other)  # RMS error, signal units
    assert abs(theirs["estimator.mass"][-1] - ours["estimator.mass"][-1]) < 0.02 * ours["plant.true_mass"][-1]
