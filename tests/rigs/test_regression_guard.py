"""Accuracy guard: short rigs against thresholds at the achieved figures plus a margin.

`benchmarks/ci_thresholds.json` holds, for M5 and M9 on the rigs' own seed, the NRMS of each
estimate, the mass error and the grade error achieved when it was written, times 1.25 plus a small
absolute margin. Any change that makes an estimate worse than that fails the test suite. Rewrite
the file (with a reason in the commit) when an improvement lands.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vehicle_rigs.cli import main as cli_main
from vehicle_rigs.ssp_master import pack_rig
from vehicle_rigs.ssp_sources import RIG_SOURCES

THRESHOLDS = Path(__file__).resolve().parents[2] / "benchmarks" / "ci_thresholds.json"


@pytest.fixture()
def packed_rigs(fmu_dir, tmp_path):
    for rig in json.loads(THRESHOLDS.read_text()):
        pack_rig(RIG_SOURCES / rig, fmu_dir, tmp_path / f"{rig}.ssp")
    return tmp_path


def test_short_rigs_meet_the_regression_thresholds(packed_rigs, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("vehicle_rigs.cli.RIG_DIR", packed_rigs)
    status = cli_main(["regress", str(THRESHOLDS), "--out", str(tmp_path / "results")])
    out = capsys.readouterr().out
    assert status == 0, "\n".join(line for line in out.splitlines() if line.startswith("REGRESSION"))
