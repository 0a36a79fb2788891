"""Campaigns on a real Dask scheduler and worker, started as separate processes."""

from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from vehicle_estimator.interface import INPUT_NAMES
from vehicle_rigs.campaign import SHIPPED_CAMPAIGNS, RunSpec, load_campaign, run_campaign
from vehicle_rigs.evaluation_sets import VALIDATION

CAMPAIGN = """
[campaign]
name = "small"
set = "validation"

[grid]
rigs = ["M9"]
vehicles = ["sports_sedan"]
worlds = 1
catalogue = true
duration_s = 2.0
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def scheduler():
    """A Dask scheduler and one worker, as separate processes on 127.0.0.1 (stopped afterwards)."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    bindir = Path(sys.executable).parent
    dask = str(bindir / "dask") if (bindir / "dask").exists() else "dask"
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        from distributed import Client

        deadline = time.monotonic() + 60.0
        while True:
            try:
                Client(address, timeout=2).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        procs.append(subprocess.Popen([dask, "worker", address, "--nworkers", "1", "--nthreads", "1",
                                       "--no-dashboard", "--host", "127.0.0.1"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(address, timeout=10) as client:
            client.wait_for_workers(1, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_campaign_file_names_its_set_and_runs(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(CAMPAIGN)
    c = load_campaign(path)
    assert c.set_name == "validation"
    assert [r.noise_seed for r in c.runs if r.world_seed is None] == list(VALIDATION.sensor_seeds)
    assert [r.world_seed for r in c.runs if r.world_seed is not None] == [VALIDATION.world_seeds[0]]
    path.write_text(CAMPAIGN.replace('rigs = ["M9"]', 'rigs = ["M99"]'))
    with pytest.raises(ValueError, match=r"small.toml: \[grid\] rigs: unknown rig 'M99'"):
        load_campaign(path)


def test_campaign_on_a_scheduler_address_is_resumable_and_records_failures(scheduler, fmu_dir, tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(CAMPAIGN)
    campaign = load_campaign(path)
    # One run that must fail: an estimator parameter outside its range.
    bad = RunSpec("M9", noise_seed=2, duration_s=2.0, estimator_overrides=(("mass_kg", -5.0),))
    campaign = type(campaign)(campaign.name, campaign.set_name, campaign.runs + (bad,))
    out = tmp_path / "out"
    seen = []
    rows = run_campaign(campaign, out, scheduler=scheduler, fmu_dir=fmu_dir, progress=False, on_row=seen.append)
    assert len(rows) == len(seen) == 5
    failed = [r for r in rows if r["error"] is not None]
    assert len(failed) == 1 and "mass_kg = -5 is outside its allowed range" in failed[0]["error"]
    good = [r for r in rows if r["error"] is None]
    assert {r["world_vehicle"] for r in good} == {"suv_equinox", "sports_sedan"}
    table = pq.read_table(out / "runs.parquet").to_pydict()
    assert set(table["run"]) == {r["run"] for r in rows} and "nrms_percent" in table and "world_vehicle" in table
    summary = (out / "summary.txt").read_text()
    assert "FAILED M9_s2" in summary and "M9     grade_steady_error_deg" in summary
    assert summary.splitlines()[-1].endswith(" failed") and " passed, " in summary.splitlines()[-1]
    # Resumable: no finished run runs again, the results stay; the failed one is tried again.
    again = []
    rows2 = run_campaign(campaign, out, scheduler=scheduler, fmu_dir=fmu_dir, progress=False, on_row=again.append)
    assert [r["run"] for r in again] == [failed[0]["run"]] and len(rows2) == 5
    # A run's result is its digest's file: the same description on other FMUs would be another run.
    digest = json.loads(next((out / "runs").glob("*.json")).read_text())["digest"]
    assert (out / "runs" / f"{digest}.json").is_file()


def test_the_shipped_standard_campaign_covers_the_worlds():
    c = load_campaign(SHIPPED_CAMPAIGNS / "standard.toml")
    assert c.set_name == "validation"
    worlds = [r for r in c.runs if r.world_seed is not None]
    assert {r.rig for r in c.runs} == {f"M{i}" for i in range(1, 13)}
    assert {r.vehicle for r in worlds} == {"suv_equinox", "compact_corsa", "light_van", "sports_sedan"}
    assert {r.tire_family for r in worlds} == {"summer", "winter"}
    assert len({r.world_seed for r in worlds}) == 2 and len(c.runs) == 12 * 4 * 2 * 2 + 12 * 3
    assert len({r.digest("fmus") for r in c.runs}) == len(c.runs)  # every run its own result


def test_report_is_one_html_file_with_its_figures(tmp_path, fmu_dir):
    import re

    from vehicle_rigs.campaign import Campaign, execute_run, fmu_digest
    from vehicle_rigs.campaign_report import write_report

    digest = fmu_digest(fmu_dir)
    fmus = {n: (fmu_dir / n).read_bytes() for n in ("ManeuverDriverFmu.fmu", "VehiclePlant.fmu",
                                                   "IntegratedEstimatorFmu.fmu")}
    specs = (RunSpec("M9", noise_seed=2, duration_s=2.0), RunSpec("M1", world_seed=200, duration_s=2.0),
             RunSpec("M9", noise_seed=3, duration_s=2.0, estimator_overrides=(("mass_kg", -1.0),)))
    rows = [execute_run(s, fmus, digest) for s in specs]
    path = write_report(rows, Campaign("tiny", "validation", specs), tmp_path, fmu_dir)
    page = path.read_text()
    assert page.startswith("<!DOCTYPE html>") and "validation</b> set" in page
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(images) >= 5 and all(len(i) > 1000 for i in images)  # distributions + worst runs
    assert "Failed runs" in page and "mass_kg = -1 is outside its allowed range" in page
    assert "worst" in page and ("M1_w200" in page or "M9_s2" in page)


def test_the_real_car_campaigns_run_sensor_sets_and_mountings():
    cars = load_campaign(SHIPPED_CAMPAIGNS / "real_cars.toml")
    assert {r.sensor_set for r in cars.runs} == {"no_torque", "can_only", "can_quantised"}
    assert {r.rig for r in cars.runs} == {"M2", "M3", "M4", "M5", "M11"}
    loggers = load_campaign(SHIPPED_CAMPAIGNS / "loggers.toml")
    assert {r.mounting for r in loggers.runs} == {None, "aligned", "logger_told", "logger_untold"}
    for c in (cars, loggers):
        assert len({r.digest("fmus") for r in c.runs}) == len(c.runs)
        assert len({r.label() for r in c.runs}) == len(c.runs)


def test_a_grid_with_an_unknown_sensor_set_or_mounting_is_refused(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(CAMPAIGN.replace("[grid]", '[grid]\nsensor_sets = ["no_gyro"]'))
    with pytest.raises(ValueError, match=r"sensor_sets: unknown sensor set 'no_gyro'"):
        load_campaign(path)
    path.write_text(CAMPAIGN.replace("[grid]", '[grid]\nmountings = ["roof"]'))
    with pytest.raises(ValueError, match=r"mountings: unknown IMU mounting 'roof'"):
        load_campaign(path)


def test_a_run_s_sensor_set_and_mounting_reach_the_estimator_and_the_plant():
    from vehicle_rigs.campaign_runs import run_setup

    plain, flat, drawn = run_setup(RunSpec("M3", world_seed=205))
    assert all(flat[f"{name}_available"] for name in INPUT_NAMES)
    lacking, flat, _ = run_setup(RunSpec("M3", world_seed=205, sensor_set="can_only"))
    assert not flat["ax_available"] and not flat["torque_rr_available"] and flat["yaw_rate_available"]
    told, told_flat, told_drawn = run_setup(RunSpec("M3", world_seed=205, mounting="logger_told"))
    untold, untold_flat, _ = run_setup(RunSpec("M3", world_seed=205, mounting="logger_untold"))
    s = told.sensors
    angles = (s.imu_misalignment_x_rad, s.imu_misalignment_y_rad, s.imu_misalignment_z_rad)
    assert max(abs(a) for a in angles) > math.radians(0.5) and max(abs(a) for a in angles) <= math.radians(5.0)
    assert (told_flat["imu_mounting_roll_rad"], told_flat["imu_mounting_pitch_rad"],
            told_flat["imu_mounting_yaw_rad"]) == angles
    assert untold_flat["imu_mounting_pitch_rad"] == 0.0 and untold_flat["imu_mounting_angle_std_rad"] == 0.05
    assert untold.sensors == told.sensors
    # the logger's own stream: every other draw of the world is the cluster world's
    cluster = plain.sensors
    assert replace(told.sensors, imu_misalignment_x_rad=cluster.imu_misalignment_x_rad,
                   imu_misalignment_y_rad=cluster.imu_misalignment_y_rad,
                   imu_misalignment_z_rad=cluster.imu_misalignment_z_rad) == cluster
    assert told.vehicle_overrides == plain.vehicle_overrides and told_drawn["mounting"] == "logger_told"
