"""The library tuning aids (`benchmarks/tune_on_library.py`, `benchmarks/tune_on_worlds.py` and their
shared loop `benchmarks/library_runs.py`) run a candidate against the defaults."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.interface import INPUT_NAMES, OUTPUTS
from vehicle_rigs.fault_injection import Fault

ROOT = Path(__file__).resolve().parents[2]


def test_tuning_aid_scores_a_candidate_against_the_defaults(tmp_path):
    cmd = [sys.executable, str(ROOT / "benchmarks" / "tune_on_library.py"), "--seeds", "1", "--rigs", "M9",
           "--workers", "1", "--cache", str(tmp_path), "--set", "mass_id_bias_tolerance_m_s2=0.01"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=True).stdout
    assert out.startswith("defaults: 2 passed, 0 failed")  # M9's grade targets
    # A tolerance the RLS never reaches on M9: the bias is not used, the grade error is back.
    assert "mass_id_bias_tolerance_m_s2=0.01: 0 passed, 2 failed" in out
    assert "grade_steady_error_deg" in out
    assert list(tmp_path.glob("M9_seed1.pkl"))  # the plant run is cached for the next candidate


def test_tuning_aid_names_an_unknown_parameter(tmp_path):
    cmd = [sys.executable, str(ROOT / "benchmarks" / "tune_on_library.py"), "--seeds", "1", "--rigs", "M9",
           "--workers", "1", "--cache", str(tmp_path), "--set", "no_such_gain=1"]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert result.returncode != 0 and "no_such_gain" in result.stderr + result.stdout


def _standing_recording(seconds: float) -> dict:
    """A car parked on a level road, as the plant library records it: gravity on the z axis."""
    n = int(round(seconds / 0.005))
    run = {"time": np.arange(1, n + 1) * 0.005}
    for name in INPUT_NAMES:
        run[f"meas_{name}"] = np.full(n, 9.81 if name == "az" else 0.0)
    return run


def test_the_shared_loop_runs_the_estimator_on_a_recording_through_its_faults():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from library_runs import estimator_outputs

    run = _standing_recording(2.0)
    clean = estimator_outputs(run, EstimatorParameters())
    assert set(clean) == {s.name for s in OUTPUTS} and all(len(v) == 400 for v in clean.values())
    assert np.all(clean["input_fault"] == 0) and np.max(np.abs(clean["vx"])) < 1e-6
    faulted = estimator_outputs(run, EstimatorParameters(), (Fault("ax", "nan", 1.0, 0.5),), seed=3)
    bit = 1 << INPUT_NAMES.index("ax")
    flagged = (faulted["input_fault"].astype(int) & bit) != 0
    assert not flagged[:195].any() and flagged[205:295].all()  # the NaN from 1.0 s to 1.5 s


def test_overrides_take_their_parameters_type_and_an_unknown_name_stops():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from library_runs import apply_overrides

    flat = {"gain": 1.0, "steps": 3, "enabled": True}
    apply_overrides(flat, {"gain": "0.5", "steps": "4", "enabled": "0"})
    assert flat == {"gain": 0.5, "steps": 4, "enabled": False}
    with pytest.raises(SystemExit, match="no_such_gain"):
        apply_overrides(flat, {"no_such_gain": "1"})
