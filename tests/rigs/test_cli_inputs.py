"""The command line as a hostile user calls it: each bad input is refused before anything is
simulated, with one line naming the file, key or value and what is allowed, and exit status 2; a
gate that would check nothing is bad input, not a pass. Every case runs the real command in a
subprocess on real files."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from vehicle_rigs.campaign import SHIPPED_CAMPAIGNS
from vehicle_rigs.campaign_runs import FMU_FILES
from vehicle_rigs.ssp_master import pack_rig
from vehicle_rigs.ssp_sources import RIG_SOURCES

ROOT = Path(__file__).resolve().parents[2]


def cli(*args: str, cwd: Path | None = None, timeout: float = 120.0) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.run([sys.executable, "-m", "vehicle_rigs", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd or ROOT, env=env)


def refused(done: subprocess.CompletedProcess, *needles: str) -> str:
    """Exit status 2, one line on stderr starting ``error:``, holding each of ``needles``; no traceback."""
    assert done.returncode == 2, (done.returncode, done.stdout[-2000:], done.stderr[-2000:])
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    assert "Traceback" not in done.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def rigs(fmu_dir, tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("cli_rigs")
    return {rig: pack_rig(RIG_SOURCES / rig, fmu_dir, out / f"{rig}.ssp") for rig in ("M1", "M2", "M9")}


def _thresholds(tmp_path: Path, content) -> Path:
    path = tmp_path / "thresholds.json"
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


# -- regress -----------------------------------------------------------------------------------

@pytest.mark.parametrize("content, needles", [
    ({"m9": {"vx.nrms_percent": 0.01}}, ("unknown rig 'm9'", "did you mean M9")),
    ({}, ("names no rig", "checks nothing")),
    ({"M9": {}}, ("M9", "non-empty")),
    ({"M9": {"vx.nrms_percent": "0.01"}}, ("M9 vx.nrms_percent", "'0.01' is not a finite number")),
    ({"M9": {"vx.nrms_percent": True}}, ("is not a finite number",)),
    ({"M9": {"vx.nrms": 1.0}}, ("unknown metric 'vx.nrms'", "vx.nrms_percent")),
    ([1, 2], ("expected an object",)),
    ("{not json", ("is not valid JSON", "line 1")),
])
def test_a_thresholds_file_that_cannot_gate_is_refused_before_any_rig_runs(tmp_path, content, needles):
    start = time.perf_counter()
    refused(cli("regress", str(_thresholds(tmp_path, content)), "--out", str(tmp_path / "out")), *needles)
    assert not (tmp_path / "out" / "M9").exists()  # nothing ran
    assert time.perf_counter() - start < 60.0


def test_a_missing_thresholds_file_is_named(tmp_path):
    refused(cli("regress", str(tmp_path / "nowhere.json")), "thresholds file", "nowhere.json", "not found")


def test_a_rig_selection_the_thresholds_do_not_cover_is_refused(tmp_path, rigs):
    path = _thresholds(tmp_path, {"M9": {"vx.nrms_percent": 50.0}})
    refused(cli("regress", str(path), str(rigs["M2"]), "--out", str(tmp_path / "out")),
            "rig 'M2' has no thresholds", "it has: M9")


def test_regress_passes_only_what_it_checked(tmp_path, rigs):
    """A real gate: a met and a missed threshold on M9 (a short rig), selected by path."""
    path = _thresholds(tmp_path, {"M9": {"vx.nrms_percent": 50.0, "mass_error_percent": 1e-9}})
    done = cli("regress", str(path), str(rigs["M9"]), "--out", str(tmp_path / "out"), timeout=600)
    assert done.returncode == 1, done.stderr[-2000:]
    assert "1 passed, 1 failed" in done.stdout and "REGRESSION: M9 mass_error_percent" in done.stdout


# -- rigs and their parameter sets ---------------------------------------------------------------

def _broken_rig(tmp_path: Path, fmu_dir: Path, old: str, new: str) -> Path:
    folder = shutil.copytree(RIG_SOURCES / "M1", tmp_path / "M1")
    for name in FMU_FILES:
        shutil.copy(fmu_dir / name, folder / "resources" / name)
    ssv = folder / "resources" / "estimator.ssv"
    text = ssv.read_text()
    assert old in text
    ssv.write_text(text.replace(old, new))
    return folder


@pytest.mark.parametrize("value, needles", [
    ("NaN", ("mass_kg", "nan is not a finite number")),
    ("-1900", ("mass_kg = -1900 is outside its allowed range [100, 20000]",)),
    ("heavy", ("'heavy' is not a valid value",)),  # the SSV schema's check
])
def test_a_parameter_set_value_outside_the_fmus_range_is_one_line(tmp_path, fmu_dir, value, needles):
    folder = _broken_rig(tmp_path, fmu_dir, 'name="mass_kg"><ssv:Real value="1900.0"/>',
                         f'name="mass_kg"><ssv:Real value="{value}"/>')
    line = refused(cli("run", str(folder), "--out", str(tmp_path / "out")), *needles)
    assert "estimator.ssv" in line
    assert not (tmp_path / "out" / "M1").exists()


def test_a_truncated_fmu_in_a_rig_is_named(tmp_path, fmu_dir):
    folder = _broken_rig(tmp_path, fmu_dir, "", "")
    fmu = folder / "resources" / "VehiclePlant.fmu"
    fmu.write_bytes(fmu.read_bytes()[:50_000])
    refused(cli("run", str(folder), "--out", str(tmp_path / "out")), "VehiclePlant.fmu", "not a readable zip")


def test_a_folder_that_is_not_a_rig_does_not_shadow_the_rig_of_that_id(tmp_path):
    """``cd results && run M3``: results/M3 (a results folder) is not taken for the rig."""
    from vehicle_rigs.cli import resolve_rig

    (tmp_path / "M3").mkdir()
    (tmp_path / "M3" / "M3.csv").write_text("time\n")
    here = Path.cwd()
    try:
        os.chdir(tmp_path)
        with pytest.raises(ValueError, match="is not built"):  # no ./ssp/packed/M3.ssp here
            resolve_rig("M3")
        with pytest.raises(ValueError, match="neither a rig folder"):
            resolve_rig(str(tmp_path / "M3" / ".."))
        (tmp_path / "ssp" / "packed").mkdir(parents=True)
        (tmp_path / "ssp" / "packed" / "M3.ssp").write_bytes(b"")
        assert resolve_rig("M3") == Path("ssp") / "packed" / "M3.ssp"  # the working folder's packed rig
    finally:
        os.chdir(here)


@pytest.mark.parametrize("rig, needles", [("M99", ("unknown rig 'M99'",)), ("nowhere.ssp", ("unknown rig",))])
def test_an_unknown_rig_is_one_line(tmp_path, rig, needles):
    refused(cli("run", rig, "--out", str(tmp_path / "out")), *needles)


def test_envelope_of_an_unknown_maneuver_is_one_line():
    refused(cli("envelope", "M99"), "unknown rig 'M99'", "M1, M2")


# -- output folders --------------------------------------------------------------------------------

@pytest.mark.parametrize("where", ["under_a_file", "proc"])
def test_an_output_folder_that_cannot_be_written_is_refused_before_the_run(tmp_path, rigs, where):
    """Root ignores permission bits, so the unwritable folders are a path under a file and /proc."""
    if where == "under_a_file":
        (tmp_path / "a_file").write_text("x")
        out = tmp_path / "a_file" / "results"
    else:
        out = Path("/proc/vehicle_rigs_results")
    start = time.perf_counter()
    refused(cli("run", str(rigs["M9"]), "--out", str(out)), "output folder", str(out))
    assert time.perf_counter() - start < 60.0


# -- score -----------------------------------------------------------------------------------------

def test_score_on_a_truncated_or_foreign_csv_is_one_line(tmp_path):
    header = "time,plant.true_vx,estimator.vx"
    truncated = tmp_path / "M1.csv"
    truncated.write_text(header + "\n0,1,1\n0.005,1,1\n0.01,1")
    refused(cli("score", str(truncated)), "M1.csv", "line 4", "truncated")
    foreign = tmp_path / "foreign.csv"
    foreign.write_text(header + "\n0,1,1\n0.005,1,1\n")
    refused(cli("score", str(foreign)), "not a rig result", "no column")
    refused(cli("score", str(tmp_path / "missing.csv")), "result file not found")


# -- FMU folders -------------------------------------------------------------------------------------

def test_cross_check_on_a_missing_fmu_folder_is_one_line(tmp_path):
    refused(cli("cross-check", "M3", "--fmu-dir", str(tmp_path / "nowhere"), "--out", str(tmp_path / "out")),
            "FMU folder", "does not exist")


def test_a_campaign_with_a_truncated_fmu_refuses_to_start(tmp_path, fmu_dir):
    folder = tmp_path / "fmus"
    shutil.copytree(fmu_dir, folder)
    (folder / "IntegratedEstimatorFmu.fmu").write_bytes((fmu_dir / "IntegratedEstimatorFmu.fmu").read_bytes()[:9999])
    campaign = tmp_path / "c.toml"
    campaign.write_text('[campaign]\nname = "c"\n[grid]\nrigs = ["M9"]\nworlds = 1\n')
    refused(cli("campaign", str(campaign), "--fmu-dir", str(folder), "--out", str(tmp_path / "out")),
            "IntegratedEstimatorFmu.fmu", "not a readable zip")
    assert not (tmp_path / "out").exists()


# -- campaign files ----------------------------------------------------------------------------------

@pytest.mark.parametrize("body, needles", [
    ('[grid]\nrigs = ["M9"]\nworlds = 1\nrigs_typo = 3\n', ("[grid]", "unknown key 'rigs_typo'", "allowed: rigs")),
    ('[grid]\nrigs = ["M9"]\nworlds = 1\nvehicle = ["light_van"]\n', ("unknown key 'vehicle'", "vehicles")),
    ('[grid]\nrigs = ["M9"]\nworlds = 1\nvehicles = ["lightvan"]\n', ("unknown vehicle 'lightvan'", "light_van")),
    ('[grid]\nrigs = ["M9"]\nworlds = 1\ntire_families = ["slick"]\n', ("unknown tire family 'slick'", "summer")),
    ('[grid]\nrigs = ["M99"]\nworlds = 1\n', ("unknown rig 'M99'",)),
    # rigs without accuracy targets and no fault: "0 of 0 targets met" would pass whatever happened
    ('[grid]\nrigs = ["M10", "M11"]\nworlds = 1\n', ("checks nothing", "(M10, M11)", "[faults] table")),
    ('[grid]\nrigs = ["M9"]\nworlds = "two"\n', ("worlds", "not an integer")),
    ('[grid]\nrigs = ["M9"]\nworlds = 1\nestimator = { mass_kgs = 1900.0 }\n',
     ("unknown estimator parameter 'mass_kgs'", "mass_kg")),
    ('[grid]\nrigs = ["M9"]\nworlds = 1\nestimator = { mass_kg = "heavy" }\n', ("mass_kg", "expected a float")),
    ('[grid]\nrigs = ["M9"]\nworlds = 1\nestimator = { mass_kg = -5.0 }\n',
     ("estimator mass_kg = -5 is outside its allowed range",)),
    ('[faults]\nrigs = ["M1"]\nkinds = ["melted"]\n', ("[faults] kinds", "unknown fault kind 'melted'")),
    ('[faults]\nrigs = ["M1"]\nchannels = ["yaw"]\n', ("unknown estimator input 'yaw'", "yaw_rate")),
    ('[faults]\nrigs = ["M1"]\ndouble = [["ax"]]\n', ("double", "pair")),
    ('[campaign]\nset = "holdout"\n[grid]\nrigs = ["M9"]\n', ("unknown evaluation set 'holdout'",)),
    ('[grid]\nrigs = ["M9"]\nworlds = 0\n', ("the campaign has no runs",)),
    ('[grid\nrigs = ["M9"]\n', ("c.toml",)),
    ('[gird]\nrigs = ["M9"]\n', ("unknown key 'gird'", "grid")),
])
def test_a_campaign_file_is_checked_against_its_schema(tmp_path, fmu_dir, body, needles):
    campaign = tmp_path / "c.toml"
    campaign.write_text(body)
    refused(cli("campaign", str(campaign), "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "out")), *needles)
    assert not (tmp_path / "out").exists()


def test_a_campaign_is_a_file_or_a_shipped_name(tmp_path):
    from vehicle_rigs.campaign import resolve_campaign

    assert resolve_campaign("standard") == SHIPPED_CAMPAIGNS / "standard.toml"
    assert resolve_campaign("faults") == SHIPPED_CAMPAIGNS / "faults.toml"
    own = tmp_path / "standard.toml"
    own.write_text("")
    assert resolve_campaign(own) == own  # a path is a path, even with a shipped campaign's name
    refused(cli("campaign", "standrd", "--out", str(tmp_path / "out")), "campaign 'standrd'",
            "not a shipped campaign", "standard, thesis_sensitivity")
    refused(cli("campaign", str(tmp_path / "gone.toml"), "--out", str(tmp_path / "out")), "no such file")


def test_the_shipped_campaign_files_pass_their_schema():
    from vehicle_rigs.campaign import load_campaign

    for path in sorted(SHIPPED_CAMPAIGNS.glob("*.toml")):
        assert load_campaign(path).runs, path


# -- exit codes from structured results -----------------------------------------------------------------

def test_the_campaign_outcome_comes_from_runs_and_targets_not_from_text():
    from vehicle_rigs.campaign_runs import Campaign, RunSpec
    from vehicle_rigs.campaign_summary import campaign_outcome

    spec = RunSpec("M9", noise_seed=2)
    sensitivity = Campaign("sens", "validation", (spec,), sensitivity=("a table",))
    ok = {"run": "M9_s2", "rig": "M9", "error": None, "signals": [], "mass_error_percent": 50.0}
    assert campaign_outcome([ok], sensitivity).passed  # no targets: its runs decide
    failed = {**ok, "error": "TimeoutError"}
    assert not campaign_outcome([failed], sensitivity).passed
    assert not campaign_outcome([], sensitivity).passed  # a run whose result never came counts as failed
    plain = Campaign("plain", "validation", (RunSpec("M12", noise_seed=2),))
    m12 = {**ok, "run": "M12_s2", "rig": "M12", "mass_error_percent": 5.0}
    outcome = campaign_outcome([m12], plain)
    assert not outcome.passed and [t.metric for t in outcome.missed] == ["mass_error_percent"]
    assert campaign_outcome([{**m12, "mass_error_percent": 1.0}], plain).passed


def test_a_rig_packed_where_older_builds_put_it_runs_with_a_warning(tmp_path, capsys):
    """Builds before 0.3 packed rigs into ./ssp/<ID>.ssp: such a rig still resolves, and says where
    rigs are packed now; an explicit --rig-dir is never second-guessed."""
    from vehicle_rigs.cli import resolve_rig

    here = Path.cwd()
    try:
        os.chdir(tmp_path)
        (tmp_path / "ssp").mkdir()
        (tmp_path / "ssp" / "M3.ssp").write_bytes(b"")
        assert resolve_rig("M3") == Path("ssp") / "M3.ssp"
        warning = capsys.readouterr().err
        assert "warning" in warning and "ssp/packed" in warning and "older build" in warning
        with pytest.raises(ValueError, match="is not built"):
            resolve_rig("M3", tmp_path / "elsewhere")
        (tmp_path / "ssp" / "packed").mkdir()
        (tmp_path / "ssp" / "packed" / "M3.ssp").write_bytes(b"")
        assert resolve_rig("M3") == Path("ssp") / "packed" / "M3.ssp"  # the new place wins
        assert capsys.readouterr().err == ""
    finally:
        os.chdir(here)
