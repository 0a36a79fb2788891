"""The protocol's sets are disjoint, reproducible, and what the accuracy benchmark runs."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from vehicle_rigs.evaluation_sets import REPORT_SEED, TUNING, VALIDATION, evaluation_set, report_set

ROOT = Path(__file__).resolve().parents[2]


def test_sets_are_disjoint_and_the_report_set_is_reproducible():
    report = report_set()
    assert report == report_set(REPORT_SEED) == evaluation_set("report")
    for a, b in ((TUNING, VALIDATION), (TUNING, report), (VALIDATION, report)):
        assert not set(a.sensor_seeds) & set(b.sensor_seeds), (a.name, b.name)
        assert not set(a.world_seeds) & set(b.world_seeds), (a.name, b.name)
    assert not set(report.sensor_seeds) & set(report.world_seeds)
    assert report_set(REPORT_SEED + 1).sensor_seeds != report.sensor_seeds  # a new draw is new
    assert TUNING.sensor_seeds == (1,) and VALIDATION.sensor_seeds == (2, 3, 4)  # the history
    with pytest.raises(ValueError, match="unknown evaluation set 'training'"):
        evaluation_set("training")


def test_accuracy_benchmark_runs_the_named_set(monkeypatch, tmp_path, capsys):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import bench_accuracy

    ran = []

    def fake_run(m, params, seed, fmu_dir, work):
        ran.append((m.id, seed))
        raise SystemExit(0)  # stop after the first run: only the seeds are under test

    monkeypatch.setattr(bench_accuracy, "run_variant", fake_run)
    for name, seed in (("validation", 2), ("tuning", 1), ("report", report_set().sensor_seeds[0])):
        monkeypatch.setattr(sys, "argv", ["bench_accuracy", "--set", name, "--json", str(tmp_path / "a.json")])
        with pytest.raises(SystemExit):
            bench_accuracy.main()
        assert ran[-1][1] == seed
        assert f"evaluation set: {name} set" in capsys.readouterr().out
