"""The results page is generated from a campaign's recorded runs with the current FMUs, refuses a
campaign with a missing or failed run, and rewrites only the README's results block."""

from __future__ import annotations

import json

import pytest

from vehicle_rigs.campaign import load_campaign
from vehicle_rigs.campaign_runs import fmu_digest, row_head
from vehicle_rigs.fault_injection import DEVIATION_LIMITS
from vehicle_rigs.input_checks import InputError
from vehicle_rigs.results_page import README_BEGIN, README_END, mass_within, write_results_page
from vehicle_rigs.scoring import PAIRS

STANDARD = '[campaign]\nname = "std"\nset = "validation"\n[grid]\nrigs = ["M9", "M2"]\ncatalogue = true\n'
FAULTS = ('[campaign]\nname = "flt"\nset = "validation"\n[faults]\nrigs = ["M1"]\nchannels = ["ax"]\n'
          'kinds = ["nan"]\n')


def _row(spec, digest: str, vx_rms: float) -> dict:
    signals = [{"signal": name, "nrms_percent": 2.0, "rms": vx_rms if name in ("vx", "vy") else 0.1, "max_abs": 1.0,
                "unit": unit, "truth_peak": 5000.0 if name[:3] in ("fx_", "fy_", "fz_") else 10.0, "excited": True}
               for name, (_, unit, _) in PAIRS.items()]
    row = {**row_head(spec, digest), "error": None, "signals": signals, "mass_error_percent": 1.0,
           "bank_rms_deg": 0.5, "grade_rms_deg": 0.3, "flagged_samples": 0, "calibration": {}, "flags": {},
           "mass_convergence_s": 2.0, "grade_steady_error_deg": 0.1, "grade_settle_s": 1.0,
           "bank_steady_error_deg": 0.2}
    if spec.faults:
        row["fault"] = {"latency_s": {f"ax:nan@{f[2]:g}+{f[3]:g}": 0.0 for f in spec.faults},
                        "deviation": dict.fromkeys(DEVIATION_LIMITS, 0.0),
                        "recovery_s": dict.fromkeys(DEVIATION_LIMITS, 0.0),
                        "flags_before_fault": False, "min_speed_m_s": {}}
    return row


@pytest.fixture()
def recorded(tmp_path, fmu_dir):
    digest = fmu_digest(fmu_dir)
    files = {}
    for name, text, folder in (("std", STANDARD, "std"), ("flt", FAULTS, "flt")):
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        files[name] = path
        runs = tmp_path / "results" / "campaigns" / folder / "runs"
        runs.mkdir(parents=True)
        for k, spec in enumerate(load_campaign(path).runs):
            row = _row(spec, digest, vx_rms=0.1 * (k + 1))
            (runs / f"{row['digest']}.json").write_text(json.dumps(row))
    readme = tmp_path / "README.md"
    readme.write_text(f"# Title\n\nbefore\n\n{README_BEGIN}\nold figures\n{README_END}\n\nafter\n")
    return files, readme


def test_the_page_and_the_readme_block_come_from_the_recorded_runs(tmp_path, fmu_dir, recorded):
    files, readme = recorded
    page = write_results_page(files["std"], files["flt"], "validation", tmp_path / "results", fmu_dir,
                              tmp_path / "docs" / "results.md", readme, tmp_path)
    text = page.read_text()
    assert "**validation set**" in text and "6 runs" in text  # 2 rigs x 3 noise seeds
    # v_x RMS over the six runs 0.1 ... 0.6 m/s: median 0.35, worst 0.60
    row = next(line for line in text.splitlines() if line.startswith("| v_x RMS"))
    assert "| 0.35 |" in row and "| 0.60 |" in row
    assert "v_y within 0.10 m/s RMS in 1 of 6 runs." in text  # v_y as v_x: only the first run's 0.1
    assert "| M9 | 3 |" in text and "| M2 | 3 |" in text
    assert "Sensor faults" in text and "per fault kind:" in text
    new = readme.read_text()
    assert new.startswith("# Title\n\nbefore\n\n") and new.endswith("\n\nafter\n") and "old figures" not in new
    assert "1 of 1 faulted runs within every deviation limit" in new


def test_a_campaign_with_a_missing_or_failed_run_is_refused(tmp_path, fmu_dir, recorded):
    files, readme = recorded
    runs = sorted((tmp_path / "results" / "campaigns" / "std" / "runs").glob("*.json"))
    failed = json.loads(runs[0].read_text())
    runs[0].write_text(json.dumps({**failed, "error": "TimeoutError: run exceeded 900 s"}))
    with pytest.raises(InputError, match="failed"):
        write_results_page(files["std"], files["flt"], "validation", tmp_path / "results", fmu_dir,
                           tmp_path / "results.md", readme, tmp_path)
    runs[0].unlink()
    with pytest.raises(InputError, match="has no result with these FMUs"):
        write_results_page(files["std"], files["flt"], "validation", tmp_path / "results", fmu_dir,
                           tmp_path / "results.md", readme, tmp_path)
    assert not (tmp_path / "results.md").exists()


def test_the_load_change_rigs_mass_is_counted_on_its_clean_runs_only():
    rows = [{"rig": "M12", "faults": [], "mass_error_percent": 1.9},
            {"rig": "M12", "faults": [], "mass_error_percent": 2.1},
            {"rig": "M12", "faults": [["ax", "nan", 5.0, 0.5]], "mass_error_percent": 0.1},
            {"rig": "M3", "faults": [], "mass_error_percent": 0.1}]
    assert mass_within(rows) == (1, 2)
    assert mass_within(rows, limit=2.5) == (2, 2)
    assert mass_within(rows, rig="M9") == (0, 0)


GNSS = '[campaign]\nname = "gn"\nset = "validation"\n[grid]\nrigs = ["M9"]\ngnss = ["none", "drawn"]\nworlds = 2\n'
GNSS_FAULTS = ('[campaign]\nname = "gnf"\nset = "validation"\n[faults]\nrigs = ["M3"]\nchannels = ["ax"]\n'
               'kinds = ["nan"]\ncatalogue = false\nworlds = 1\ngnss = ["none", "drawn"]\n')


def test_the_gnss_section_sets_each_world_without_and_with_its_receiver_side_by_side(tmp_path, fmu_dir, recorded):
    files, readme = recorded
    digest = fmu_digest(fmu_dir)
    for name, text in (("gn", GNSS), ("gnf", GNSS_FAULTS)):
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        files[name] = path
        runs = tmp_path / "results" / "campaigns" / name / "runs"
        runs.mkdir(parents=True)
        for spec in load_campaign(path).runs:
            with_receiver = spec.gnss == "drawn"
            # the receiver halves v_y's error: 0.08 m/s without, 0.04 with
            row = _row(spec, digest, vx_rms=0.04 if with_receiver else 0.08)
            row.update({"world_gnss": spec.gnss, "world_gnss_rate_hz": 10.0 if spec.world_seed % 2 else 1.0,
                        "calibration": {n: {"coverage": 0.95} for n in ("vx", "vy", "road_grade")}})
            (runs / f"{row['digest']}.json").write_text(json.dumps(row))
    page = write_results_page(files["std"], files["flt"], "validation", tmp_path / "results", fmu_dir,
                              tmp_path / "docs" / "results.md", readme, tmp_path,
                              gnss=(files["gn"], files["gnf"])).read_text()
    section = page.split("## With a GNSS receiver", 1)[1]
    assert "| | without GNSS | with GNSS |" in section
    row = next(line for line in section.splitlines() if line.startswith("| v_y RMS <= 0.05 m/s"))
    assert row == "| v_y RMS <= 0.05 m/s | 0 of 1 (0 %) | 1 of 1 (100 %) |"
    assert "Worlds with a receiver at 5 Hz or more (1 world, 1 run each)" in section
    assert "Worlds with a receiver at 1–2 Hz (1 world," in section
    assert "without GNSS:" in section and "with GNSS:" in section and "per fault kind:" in section
