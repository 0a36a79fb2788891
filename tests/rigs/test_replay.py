"""``vehicle-rigs replay``: a recorded drive through the estimator FMU, as a user runs it.

The real log is the RAV4 example (``examples/comma2k19-rav4``); the bad logs are made from it. Each
bad input is tried through the command line and must end with one line naming the file, column or
key, exit status 2 and nothing written."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vehicle_estimator.interface import INPUT_NAMES
from vehicle_rigs.channel_map import axes_matrix, convert, load_channel_map
from vehicle_rigs.input_checks import InputError
from vehicle_rigs.log_channels import Channel, read_channels
from vehicle_rigs.replay import ESTIMATOR_FMU, load_vehicle, replay_inputs, resample_held, run_estimator

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "comma2k19-rav4"
LOG, MAP, VEHICLE, REFERENCE = (EXAMPLE / "log.csv", EXAMPLE / "channels.toml", EXAMPLE / "vehicle.toml",
                                EXAMPLE / "reference.csv")


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "vehicle_rigs", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def replay_args(fmu_dir: Path, out: Path, log: Path = LOG, channels: Path = MAP, vehicle: Path = VEHICLE,
                *extra: str) -> list[str]:
    return ["replay", str(log), "--channels", str(channels), "--vehicle", str(vehicle), "--fmu-dir", str(fmu_dir),
            "--out", str(out), *extra]


# -- causal resampling, units, axes ------------------------------------------------------------------

def test_a_sample_is_used_from_its_timestamp_on_and_never_across_a_gap():
    channel = Channel("x", np.array([0.0, 0.01, 0.02, 0.30]), np.array([1.0, 2.0, 3.0, 4.0]))
    grid = np.array([-0.005, 0.0, 0.009, 0.01, 0.05, 0.08, 0.29, 0.30, 0.31])
    held = resample_held(channel, 0.0, 0.05, grid)
    assert np.isnan(held[0])  # before the first sample
    assert list(held[1:5]) == [1.0, 1.0, 2.0, 3.0]  # the latest sample at or before each time
    assert np.isnan(held[5]) and np.isnan(held[6])  # 0.06 s and 0.27 s old: beyond the 0.05 s gap
    assert list(held[7:]) == [4.0, 4.0]
    shifted = resample_held(channel, 0.005, 0.05, np.array([0.009, 0.0149, 0.015]))
    assert list(shifted) == [1.0, 1.0, 2.0]  # a source's clock offset moves its samples


@pytest.mark.parametrize("unit, quantity, value, si", [
    ("km/h", "speed", 36.0, 10.0), ("mph", "speed", 1.0, 0.44704), ("deg/s", "angular rate", 180.0, math.pi),
    ("rpm", "angular rate", 60.0, 2.0 * math.pi), ("g", "acceleration", 1.0, 9.80665),
    ("deg", "angle", 90.0, math.pi / 2), ("N·m", "torque", 5.0, 5.0)])
def test_units_convert_to_si(unit, quantity, value, si):
    found, factor = convert(unit, (quantity,), "map")
    assert found == quantity and value * factor == pytest.approx(si)


def test_a_unit_of_another_quantity_or_none_known_is_refused():
    with pytest.raises(InputError, match="unit 'deg' is an angle; this input takes angular rate"):
        convert("deg", ("angular rate",), "map [inputs.yaw_rate]")
    with pytest.raises(InputError, match="unknown unit 'furlong/s'"):
        convert("furlong/s", ("speed",), "map")


def test_forward_right_down_axes_become_iso_8855():
    rotation = np.array(axes_matrix("forward-right-down", "map"))
    parked = rotation @ np.array([0.0, 0.0, -9.81])  # a level device reads its down axis −g
    assert list(parked) == [0.0, 0.0, 9.81]
    turning_left = rotation @ np.array([0.0, 0.0, -0.2])  # yaw left is negative about 'down'
    assert turning_left[2] == pytest.approx(0.2)
    assert list(rotation @ np.array([1.0, 2.0, 3.0])) == [1.0, -2.0, -3.0]
    assert np.array(axes_matrix("left-backward-up", "map")) @ np.array([1.0, 0.0, 0.0]) == pytest.approx([0, 1, 0])


@pytest.mark.parametrize("axes, message", [("forward-left-down", "left-handed"),
                                           ("forward-forward-up", "one direction twice"),
                                           ("north-east-down", "must be three of")])
def test_impossible_axes_are_refused(axes, message):
    with pytest.raises(InputError, match=message):
        axes_matrix(axes, "map [imu]")


def test_the_example_map_reads_its_log_with_every_input_in_si():
    cmap = load_channel_map(MAP)
    inputs = replay_inputs(LOG, cmap)
    assert len(inputs.time_s) > 11000 and np.allclose(np.diff(inputs.time_s), 0.005)
    column = {name: inputs.values[:, i] for i, name in enumerate(INPUT_NAMES)}
    assert np.nanmedian(column["az"]) == pytest.approx(9.8, abs=0.4)  # the device's down axis turned up
    speed = np.nanmedian(column["omega_rl"]) * 0.36
    assert 8.0 < speed < 22.0  # the car's speed from the CAN wheel speeds and their radius
    assert np.nanmax(np.abs(column["steering_wheel_angle"])) < math.radians(10.0)  # degrees became radians
    assert inputs.absent == ("torque_fl", "torque_fr", "torque_rl", "torque_rr")
    assert all((column[f"torque_{w}"] == 0.0).all() for w in ("fl", "fr", "rl", "rr"))


# -- the example, end to end ---------------------------------------------------------------------------

def test_the_example_replays_and_scores_against_its_reference(fmu_dir, tmp_path):
    out = tmp_path / "rav4"
    done = cli(*replay_args(fmu_dir, out, LOG, MAP, VEHICLE, "--reference", str(REFERENCE), "--plots"))
    assert done.returncode == 0, done.stderr[-2000:]
    assert ("inputs the car does not have, declared unavailable: torque_fl, torque_fr, torque_rl, torque_rr"
            in done.stdout)
    assert "estimates against the reference" in done.stdout and "road_grade" in done.stdout
    import pyarrow.parquet as pq

    table = pq.read_table(out / "estimates.parquet")
    for name in ("time_s", "vx", "vx_std", "road_grade", "road_grade_std", "input_fault", "mass_converged",
                 "gnss_speed"):
        assert name in table.column_names, name
    assert table.num_rows > 11000
    vx = table.column("vx").to_numpy()
    assert np.isfinite(vx).all() and 18.0 < vx.max() < 22.0  # the reference peaks at 20.0 m/s
    assert (out / "vx.png").is_file() and (out / "road_grade.png").is_file() and (out / "scores.json").is_file()
    # no torques: the mass stays the vehicle file's; the grade's σ owns the phone's unknown mounting
    assert (table.column("mass").to_numpy() == 1660.0).all() and not table.column("mass_converged").to_numpy().any()
    # the log has a GNSS: replayed without and with it, both tables printed, the reference's note beside
    assert "without GNSS" in done.stdout and "with GNSS" in done.stdout and "not independent" in done.stdout
    assert "altitude differentiated" in done.stdout
    assert (out / "estimates_without_gnss.parquet").is_file()
    scores = json.loads((out / "scores.json").read_text())
    for run in ("without_gnss", "with_gnss"):
        coverage = {c["channel"]: c["coverage_2sigma"] for c in scores[run]}
        assert coverage["road_grade"] >= 0.9 and coverage["vx"] >= 0.9, (run, coverage)
    rms = {run: {c["channel"]: c["rms"] for c in scores[run]} for run in scores}
    # the receiver's speed over ground gives the rolling radius: v_x's bias goes
    assert rms["with_gnss"]["vx"] < 0.5 * rms["without_gnss"]["vx"]
    assert rms["with_gnss"]["road_grade"] < rms["without_gnss"]["road_grade"]
    assert table.column("gnss_in_use").to_numpy().mean() > 0.9


def test_a_log_s_gnss_columns_become_the_receiver_s_inputs(tmp_path):
    """Each new speed sample is a solution (counted; the counter stops in a gap), every value held
    between, the course in degrees wrapped to [0, 2π), the altitude differentiated over a second."""
    from vehicle_estimator.interface import GNSS_INPUT_NAMES
    from vehicle_rigs.replay import ALTITUDE_WINDOW_S, gnss_inputs

    fix = np.concatenate([np.arange(0.0, 5.0, 0.1), np.arange(8.0, 10.0, 0.1)])  # a 3 s outage
    channels = {"v": Channel("v", fix, 20.0 + 0.0 * fix), "c": Channel("c", fix, np.full(len(fix), 361.0)),
                "h": Channel("h", fix, 100.0 + 0.5 * fix)}  # climbing at 0.5 m/s
    path = tmp_path / "map.toml"
    path.write_text('absent = ["ax", "ay", "az", "roll_rate", "pitch_rate", "yaw_rate", "omega_fl", "omega_fr", '
                    '"omega_rl", "omega_rr", "torque_fl", "torque_fr", "torque_rl", "torque_rr", '
                    '"steering_wheel_angle"]\n[gnss]\nspeed = { column = "v", unit = "m/s" }\n'
                    'course = { column = "c", unit = "deg" }\naltitude = { column = "h", unit = "m" }\n')
    cmap = load_channel_map(path)
    grid = np.arange(-0.1, 10.0, 0.005)
    values, notes = gnss_inputs(channels, cmap, grid)
    column = {name: values[:, i] for i, name in enumerate(GNSS_INPUT_NAMES)}
    count = column["gnss_solution_count"]
    assert count[0] == 0 and count[-1] == len(fix)
    outage = (grid > 5.0) & (grid < 8.0)
    assert np.all(count[outage] == 50) and np.all(column["gnss_speed"][outage] == 20.0)  # held, not NaN
    assert np.allclose(column["gnss_course"][count > 0], math.radians(1.0))
    late = (grid > 2.0) & (grid < 4.9)
    assert np.allclose(column["gnss_vertical_velocity"][late], 0.5)
    assert any("differentiated" in n and f"{ALTITUDE_WINDOW_S:g} s" in n for n in notes)
    assert np.all(column["gnss_speed_accuracy"] == 0.0) and np.all(column["gnss_heading_accuracy"] == 0.0)


def test_a_gnss_channel_the_map_does_not_know_is_refused(tmp_path):
    path = tmp_path / "map.toml"
    path.write_text('absent = ["ax", "ay", "az", "roll_rate", "pitch_rate", "yaw_rate", "omega_fl", "omega_fr", '
                    '"omega_rl", "omega_rr", "torque_fl", "torque_fr", "torque_rl", "torque_rr", '
                    '"steering_wheel_angle"]\n[gnss]\nlatitude = { column = "lat", unit = "deg" }\n')
    with pytest.raises(InputError, match="latitude"):
        load_channel_map(path)


def test_a_vehicle_file_claiming_an_input_the_log_lacks_is_refused(fmu_dir, tmp_path):
    vehicle = tmp_path / "vehicle.toml"
    vehicle.write_text(VEHICLE.read_text() + "torque_fl_available = true\n")
    done = cli(*replay_args(fmu_dir, tmp_path / "out", LOG, MAP, vehicle))
    assert done.returncode == 2 and "torque_fl_available = true" in done.stdout + done.stderr


def test_a_reference_limit_missed_is_exit_1(fmu_dir, tmp_path):
    strict = tmp_path / "channels.toml"
    strict.write_text(MAP.read_text().replace('vx = { column = "ref_horizontal_speed_m_s", unit = "m/s" }',
                                              'vx = { column = "ref_horizontal_speed_m_s", unit = "m/s", '
                                              'limit_rms = 0.01 }'))
    done = cli(*replay_args(fmu_dir, tmp_path / "out", LOG, strict, VEHICLE, "--reference", str(REFERENCE)))
    assert done.returncode == 1, done.stderr[-2000:]
    assert "FAIL" in done.stdout


def test_an_mdf4_log_replays_to_the_csv_logs_outputs(fmu_dir, tmp_path):
    """The same log written to ASAM MDF 4 (one channel group per column, each with its own
    timestamps, as loggers write them) gives the estimator exactly the inputs, and so outputs."""
    from asammdf import MDF, Signal

    from vehicle_rigs.fmu_runner import FmuInstance

    cmap = load_channel_map(MAP)
    channels = read_channels(LOG, cmap.log_columns(), "time_s")
    mdf = MDF(version="4.10")
    for name, channel in channels.items():
        mdf.append([Signal(samples=channel.values, timestamps=channel.time_s, name=name)])
    mf4 = tmp_path / "log.mf4"
    mdf.save(str(mf4), overwrite=True)
    from_csv, from_mdf = replay_inputs(LOG, cmap, end=20.0), replay_inputs(mf4, cmap, end=20.0)
    assert np.array_equal(from_csv.time_s, from_mdf.time_s)
    assert np.array_equal(from_csv.values, from_mdf.values, equal_nan=True)
    outputs = []
    for inputs in (from_csv, from_mdf):
        fmu = FmuInstance(fmu_dir / ESTIMATOR_FMU, "mdf")
        try:
            outputs.append(run_estimator(fmu, load_vehicle(VEHICLE, fmu), inputs, progress=False))
        finally:
            fmu.close()
    assert all(np.array_equal(outputs[0][k], outputs[1][k], equal_nan=True) for k in outputs[0])


def test_replay_adds_no_arithmetic_of_its_own_to_the_inputs(fmu_dir, tmp_path):
    """The FMU fed directly (fmpy, by hand) with the resampled inputs gives replay's outputs."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from vehicle_rigs.fmu_runner import FmuInstance

    cmap = load_channel_map(MAP)
    inputs = replay_inputs(LOG, cmap, end=10.0)
    fmu = FmuInstance(fmu_dir / ESTIMATOR_FMU, "replayed")
    try:
        parameters = load_vehicle(VEHICLE, fmu)
        replayed = run_estimator(fmu, parameters, inputs, progress=False)
    finally:
        fmu.close()
    path = str(fmu_dir / ESTIMATOR_FMU)
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="direct")
    slave.instantiate()
    slave.setupExperiment(startTime=float(inputs.time_s[0]))
    slave.enterInitializationMode()
    for name, value in parameters.items():
        slave.setReal([vr[name]], [float(value)])
    slave.exitInitializationMode()
    direct = []
    from vehicle_estimator.interface import GNSS_INPUTS

    gnss = inputs.gnss_values  # the log's receiver, as replay resampled it
    assert gnss is not None
    for k, row in enumerate(inputs.values):
        slave.setReal([vr[n] for n in INPUT_NAMES], [float(v) for v in row])
        for j, s in enumerate(GNSS_INPUTS):
            if s.type == "Integer":
                slave.setInteger([vr[s.name]], [int(gnss[k, j])])
            else:
                slave.setReal([vr[s.name]], [float(gnss[k, j])])
        slave.doStep(float(inputs.time_s[k]), 0.005)
        direct.append(slave.getReal([vr["vx"], vr["vy"], vr["road_grade"], vr["fz_fl_std"]]))
    slave.terminate()
    slave.freeInstance()
    direct = np.array(direct)
    for j, name in enumerate(("vx", "vy", "road_grade", "fz_fl_std")):
        assert np.array_equal(direct[:, j], replayed[name]), name


# -- bad input: one line, exit 2, nothing written -------------------------------------------------------

def refused(done: subprocess.CompletedProcess, out: Path, *needles: str) -> None:
    assert done.returncode == 2, (done.returncode, done.stdout[-1000:], done.stderr[-1500:])
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert not out.exists()


def _log_lines() -> list[str]:
    return LOG.read_text().splitlines()


@pytest.mark.parametrize("case", ["backwards", "missing_column", "unknown_unit", "degrees_as_radians", "empty",
                                  "header_only", "truncated_row", "bad_vehicle_name", "bad_parquet", "bad_mf4",
                                  "truncated_parquet", "truncated_mf4"])
def test_a_bad_log_map_or_vehicle_is_one_line_and_exit_2(fmu_dir, tmp_path, case):
    log, channels, vehicle, needles = tmp_path / "log.csv", MAP, VEHICLE, ()
    lines = _log_lines()
    if case == "backwards":
        rows = lines[1:]
        cells = rows[1001].split(",")
        cells[0] = "0.0001"  # an earlier time than the row before it
        rows[1001] = ",".join(cells)
        log.write_text("\n".join([lines[0], *rows]) + "\n")
        needles = (str(log), "time goes backwards")
    elif case == "missing_column":
        header = lines[0].replace("steering_wheel_angle_deg", "steer_deg")
        log.write_text("\n".join([header, *lines[1:]]) + "\n")
        needles = (str(log), "no column 'steering_wheel_angle_deg'")
    elif case == "unknown_unit":
        shutil.copy(LOG, log)
        channels = tmp_path / "channels.toml"
        channels.write_text(MAP.read_text().replace('unit = "deg"            # positive left, as the estimator\'s',
                                                    'unit = "degree"'))
        needles = (str(channels), "unknown unit 'degree'")
    elif case == "degrees_as_radians":
        shutil.copy(LOG, log)
        channels = tmp_path / "channels.toml"
        channels.write_text(MAP.read_text().replace('unit = "deg"            # positive left, as the estimator\'s',
                                                    'unit = "rad"'))
        # the log's steering stays within ±5°: scaled to a parking-lot 300°, declared as radians
        scaled = [lines[0]]
        index = lines[0].split(",").index("steering_wheel_angle_deg")
        for row in lines[1:]:
            cells = row.split(",")
            if cells[index]:
                cells[index] = repr(float(cells[index]) * 60.0)
            scaled.append(",".join(cells))
        log.write_text("\n".join(scaled) + "\n")
        needles = ("steering_wheel_angle", "column 'steering_wheel_angle_deg' in 'rad'", "is the unit right?")
    elif case == "empty":
        log.write_text("")
        needles = (str(log), "the file is empty")
    elif case == "header_only":
        log.write_text(lines[0] + "\n")
        needles = (str(log), "no rows")
    elif case == "truncated_row":
        text = LOG.read_text()
        log.write_text(text[:len(text) // 2].rsplit(",", 3)[0])  # cut inside a row
        needles = (str(log), "not a readable CSV file")
    elif case == "bad_vehicle_name":
        shutil.copy(LOG, log)
        vehicle = tmp_path / "vehicle.toml"
        vehicle.write_text(VEHICLE.read_text() + "cog_heigth_m = 0.7\n")
        needles = (str(vehicle), "unknown estimator parameter 'cog_heigth_m'", "cog_height_m")
    elif case == "bad_parquet":
        log = tmp_path / "log.parquet"
        log.write_bytes(b"PAR1" + b"\0" * 100)
        needles = (str(log), "not a readable Parquet file")
    elif case == "bad_mf4":
        log = tmp_path / "log.mf4"
        log.write_bytes(b"MDF     4.10    " + b"\0" * 200)
        needles = (str(log), "not a readable ASAM MDF 4 file")
    elif case in ("truncated_parquet", "truncated_mf4"):
        log = tmp_path / ("log.parquet" if case == "truncated_parquet" else "log.mf4")
        _write_log(log, load_channel_map(MAP))
        data = log.read_bytes()
        log.write_bytes(data[:len(data) // 2])  # a copy that stopped half way
        needles = (str(log), "Parquet" if case == "truncated_parquet" else "MDF")
    out = tmp_path / "out"
    refused(cli(*replay_args(fmu_dir, out, log, channels, vehicle)), out, *needles)


def _write_log(path: Path, cmap) -> None:
    """The example log as Parquet (its table) or MDF 4 (a channel group per column)."""
    if path.suffix == ".parquet":
        import pyarrow.csv as pa_csv
        import pyarrow.parquet as pq

        pq.write_table(pa_csv.read_csv(LOG), path)
        return
    from asammdf import MDF, Signal

    mdf = MDF(version="4.10")
    for name, channel in read_channels(LOG, cmap.log_columns(), "time_s").items():
        mdf.append([Signal(samples=channel.values, timestamps=channel.time_s, name=name)])
    mdf.save(str(path), overwrite=True)


def test_a_parquet_log_replays_as_its_csv(tmp_path):
    cmap = load_channel_map(MAP)
    parquet = tmp_path / "log.parquet"
    _write_log(parquet, cmap)
    a, b = replay_inputs(LOG, cmap, end=15.0), replay_inputs(parquet, cmap, end=15.0)
    assert np.array_equal(a.values, b.values, equal_nan=True) and np.array_equal(a.time_s, b.time_s)


def test_check_validates_the_map_against_the_log_and_writes_nothing(fmu_dir, tmp_path):
    out = tmp_path / "out"
    done = cli(*replay_args(fmu_dir, out, LOG, MAP, VEHICLE, "--check"))
    assert done.returncode == 0, done.stderr
    assert "the map fits the log (nothing written)" in done.stdout
    assert not out.exists()


def test_the_sideslip_is_scored_on_the_velocity_estimates_with_its_propagated_sigma():
    from vehicle_rigs.replay import scored_estimate

    estimates = {"vx": np.array([20.0, 10.0]), "vy": np.array([0.0, 10.0]), "vx_std": np.array([0.1, 0.2]),
                 "vy_std": np.array([0.2, 0.2]), "roll": np.array([0.01, 0.02]), "roll_std": np.array([0.001, 0.002])}
    beta, sigma = scored_estimate(estimates, "sideslip")
    assert beta == pytest.approx([0.0, math.pi / 4])
    assert sigma[0] == pytest.approx(0.2 / 20.0)  # σ_vy / v_x going straight
    assert sigma[1] == pytest.approx(math.hypot(10.0 * 0.2, 10.0 * 0.2) / 200.0)
    value, std = scored_estimate(estimates, "roll")
    assert value is estimates["roll"] and std is estimates["roll_std"]
