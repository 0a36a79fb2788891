"""The library tuning aid (`benchmarks/tune_on_library.py`) runs a candidate against the defaults."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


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
