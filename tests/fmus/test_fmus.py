"""The plant and driver FMUs as a user loads them: fmpy, validation, units, errors, all maneuvers."""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.parameters import VEHICLES
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.envelope import envelope, format_table
from vehicle_rigs.fmu_runner import FmuInstance, run_plant_rig

FMUS = ("VehiclePlant.fmu", "ManeuverDriverFmu.fmu", "IntegratedEstimatorFmu.fmu")


@pytest.mark.parametrize("name", FMUS)
def test_fmu_validates_and_declares_units(fmu_dir, name):
    path = fmu_dir / name
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        if v.type == "Real":
            assert v.unit in units, v.name
            assert v.description, v.name
    assert md.coSimulation.modelIdentifier == name.removesuffix(".fmu")


@pytest.mark.parametrize("name", FMUS)
def test_model_description_is_complete(fmu_dir, name):
    """DefaultExperiment, version, copyright, license, display units, min/max on
    parameters, output dependencies, the capabilities the runtime honours, documentation."""
    import tomllib
    import zipfile

    md = read_model_description(str(fmu_dir / name))
    version = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())["project"]["version"]
    assert md.version == version and md.license == "MIT" and "Copyright" in md.copyright
    experiment = md.defaultExperiment
    assert (experiment.startTime, experiment.stopTime, experiment.stepSize) == ("0.0", "30.0", "0.005")
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and not cs.canBeInstantiatedOnlyOncePerProcess
    displays = {u.name: {d.name: d.factor for d in u.displayUnits} for u in md.unitDefinitions}
    assert displays["rad"]["deg"] == pytest.approx(57.29577951308232)
    if "m/s" in displays:
        assert displays["m/s"]["km/h"] == 3.6
    by_name = {v.name: v for v in md.modelVariables}
    from vehicle_estimator.interface import signal

    for v in md.modelVariables:
        if v.type != "Real" or v.unit not in ("rad", "m/s", "rad/s"):
            continue
        if name == "IntegratedEstimatorFmu.fmu" and v.causality != "parameter":
            assert v.displayUnit == signal(v.name).display_unit, v.name  # the interface table's choice
        elif "omega" not in v.name:
            assert v.displayUnit == {"rad": "deg", "m/s": "km/h", "rad/s": "deg/s"}[v.unit], v.name
    outputs = [u for u in md.outputs]
    assert outputs and all(u.dependencies == [] for u in outputs)  # no direct feedthrough
    assert {u.variable.name for u in md.initialUnknowns} == {u.variable.name for u in outputs}
    with zipfile.ZipFile(fmu_dir / name) as archive:
        page = archive.read("documentation/index.html").decode()
        needs = archive.read("documentation/externalDependencies.txt").decode()
    assert all(v.name in page for v in md.modelVariables)
    assert "libpython" in needs and "CPython 3.10 or newer" in needs and "VEHICLE_FMU_PYTHON" in needs
    if name == "IntegratedEstimatorFmu.fmu":
        assert (by_name["mass_kg"].min, by_name["mass_kg"].max) == ("100.0", "20000.0")
        assert by_name["roll"].displayUnit == "deg" and by_name["omega_fl"].displayUnit is None
        assert "nothing beyond the standard library" in needs
        assert "Fault bits" in page and "OMEGA_RL" in page and "ISO 8855" in page
        assert "What the estimator needs at start-up" in page and "A standstill" in page
        assert "Expected accuracy" in page and "<td>v_x RMS [m/s]</td>" in page and "report set" in page
        parameters = [v for v in md.modelVariables if v.causality == "parameter"]
        assert all(v.description and " block: " not in v.description for v in parameters)
        assert len({v.description for v in parameters}) > 0.8 * len(parameters)  # each its own text
        assert "Uncertainty and validity" in page and "spec_accel_offset_std_m_s2" in page
        assert by_name["road_bank_std"].unit == "rad" and by_name["road_bank_std"].displayUnit == "deg"
        assert by_name["spec_accel_offset_std_m_s2"].causality == "parameter"
    else:
        assert "numpy" in needs


def test_fmus_pack_their_library_under_distinct_names(fmu_dir):
    import zipfile

    packages = []
    for name in FMUS:
        names = zipfile.ZipFile(fmu_dir / name).namelist()
        libs = {n.split("/")[1] for n in names if n.startswith("resources/") and n.count("/") >= 2}
        packages.append(libs)
    assert packages[0].isdisjoint(packages[1])


def test_plant_fmu_standalone_with_simulate_fmu_from_another_directory(fmu_dir, tmp_path):
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        result = simulate_fmu(
            str(fmu_dir / "VehiclePlant.fmu"), stop_time=2.0, output_interval=0.005,
            start_values={"sensor_enabled": False, "brake_torque_fl": 2000.0, "brake_torque_fr": 2000.0,
                          "brake_torque_rl": 2000.0, "brake_torque_rr": 2000.0},
            output=["meas_az", "true_fz_fl", "true_fz_fr", "true_fz_rl", "true_fz_rr", "true_mass"],
        )
    finally:
        os.chdir(cwd)
    total = sum(result[f"true_fz_{w}"][-1] for w in ("fl", "fr", "rl", "rr"))
    assert total == pytest.approx(result["true_mass"][-1] * 9.80665, rel=1e-3)
    assert result["meas_az"][-1] == pytest.approx(9.81, abs=0.01)


@pytest.mark.parametrize("vehicle", ["suv_equinox", "compact_corsa"])
def test_fmu_rig_reproduces_library_simulation_exactly(fmu_dir, vehicle):
    # The compact car's plant carries its own tire (fz_nominal 3200 N): only scalar fields reached
    # the FMU before, which then built the SUV's tire for every vehicle.
    m = replace(MANEUVERS["M3"], vehicle=vehicle, duration_s=6.0 if vehicle != "suv_equinox" else 20.0)
    assert m.plant_parameters()["tire_fz_nominal_n"] == VEHICLES[vehicle].tire.fz_nominal_n
    fmu = run_plant_rig(m, fmu_dir)
    lib = run_maneuver(m)
    for key in ("vx", "vy", "roll", "pitch", "fz_fl", "fy_rr", "meas_ay", "meas_omega_rl"):
        fmu_key = key if key.startswith("meas_") else f"true_{key}"
        assert np.array_equal(fmu[fmu_key], lib[key]), key


def test_invalid_parameter_gives_fmi_error_naming_it(fmu_dir):
    plant = FmuInstance(fmu_dir / "VehiclePlant.fmu", "bad_plant")
    try:
        params = MANEUVERS["M1"].plant_parameters()
        params["mass_kg"] = -5.0
        with pytest.raises(ValueError, match=r"mass_kg=-5.0 outside allowed range \[100.0, 20000.0\]"):
            plant.initialize(params)
        with pytest.raises(Exception, match="fmi2DoStep"):
            plant.slave.doStep(0.0, 0.005)  # the instance stays failed, and says why
        assert "mass_kg" in plant.errors()
    finally:
        plant.close()  # no crash on cleanup


def test_malformed_profile_is_named(fmu_dir):
    driver = FmuInstance(fmu_dir / "ManeuverDriverFmu.fmu", "bad_driver")
    try:
        params = MANEUVERS["M1"].driver_parameters()
        params["speed_profile"] = "0:0, 3:x"
        with pytest.raises(ValueError, match="speed_profile"):
            driver.initialize(params)
    finally:
        driver.close()


def test_nan_input_refuses_the_step_and_a_saved_state_recovers(fmu_dir):
    """A NaN command: fmi2Discard with a message, outputs stay finite; FMI 2.0 then allows no further
    step (stepFailed) until the master restores a saved FMU state and gives a finite input."""
    plant = FmuInstance(fmu_dir / "VehiclePlant.fmu", "nan_plant")
    try:
        plant.initialize(MANEUVERS["M1"].plant_parameters())
        outputs = [v.name for v in plant.description.modelVariables if v.causality == "output" and v.type == "Real"]
        vr = plant.vr(outputs)
        saved = plant.slave.getFMUstate()
        plant.set({"drive_torque_fl": math.nan})
        with pytest.raises(Exception, match="fmi2DoStep failed with status 2"):
            plant.slave.doStep(0.0, 0.005)
        assert any(status == 2 and "drive_torque_fl is nan" in text for status, text in plant.messages)
        assert all(math.isfinite(x) for x in plant.slave.getReal(vr))
        with pytest.raises(Exception, match="fmi2DoStep failed with status 3"):
            plant.slave.doStep(0.0, 0.005)  # stepFailed: no step before a restore
        assert "fmi2DoStep is not allowed in stepFailed" in plant.errors()
        plant.slave.setFMUstate(saved)
        plant.set({"drive_torque_fl": 100.0})  # the master recovers by giving a finite input
        plant.slave.doStep(0.0, 0.005)
        assert all(math.isfinite(x) for x in plant.slave.getReal(vr))
        plant.slave.freeFMUstate(saved)
    finally:
        plant.close()


def test_missing_fmu_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="ManeuverDriverFmu.fmu"):
        run_plant_rig(MANEUVERS["M1"], tmp_path)


def test_every_maneuver_runs_through_fmpy_and_reaches_its_envelope(fmu_dir, capsys):
    rows = {}
    for mid, m in MANEUVERS.items():
        result = run_plant_rig(m, fmu_dir)
        assert all(np.all(np.isfinite(v)) for v in result.values()), mid
        rows[mid] = envelope(m, result)
    table = format_table(list(rows.values()))
    with capsys.disabled():
        print("\n" + table)
    m3 = rows["M3"]
    assert -7.83 * 1.15 <= m3.ay[0] <= -7.83 * 0.85 and 8.94 * 0.85 <= m3.ay[1] <= 8.94 * 1.15
    assert rows["M7"].spin_window is not None and rows["M7"].spin_window[1] - rows["M7"].spin_window[0] > 3.0
    assert rows["M6"].locked_s[0] > 2.0 and rows["M6"].locked_s[1] > 2.0  # front wheels lock
    assert rows["M1"].ax[0] < -5.0 and rows["M1"].ax[1] > 4.5
    assert rows["M2"].ay[0] < -5.0 and rows["M2"].ay[1] > 5.6
    assert rows["M5"].ay[0] < -8.3 and rows["M5"].ay[1] > 8.3  # within 15 % of ±9.8
    assert rows["M8"].ay[1] > 2.4  # the 15° bank shows in the accelerometer (g sin 15° = 2.54)
    assert rows["M9"].vx[0] > 4.0 and rows["M9"].vx[1] == pytest.approx(5.5, abs=0.1)


def test_cli_envelope_exits_cleanly(fmu_dir):
    """Driver and plant FMUs side by side in one process, then the interpreter's own exit (the
    CLI no longer skips its teardown): no abort. pythonfmu's binaries aborted 3 of 4 such runs;
    run the CLI as a user does, three times."""
    import subprocess
    import sys

    for _ in range(3):
        done = subprocess.run([sys.executable, "-m", "vehicle_rigs", "envelope", "M9", "--fmu-dir", str(fmu_dir)],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr[-2000:]
        assert "M9" in done.stdout


def test_plant_fmu_ships_its_compiled_code(fmu_dir, tmp_path):
    """The plant FMU carries numba's cache of its kernels: a fresh process that unpacks it anywhere
    loads the machine code instead of compiling (on this machine's CPU type)."""
    import json
    import subprocess
    import sys
    import zipfile

    pytest.importorskip("numba")
    with zipfile.ZipFile(fmu_dir / "VehiclePlant.fmu") as archive:
        cached = [n for n in archive.namelist() if n.endswith((".nbi", ".nbc"))]
        archive.extractall(tmp_path)
    assert any("dynamics.step" in n for n in cached), cached
    resources = tmp_path / "resources"
    package = next(p.name for p in resources.iterdir() if p.name.startswith("vehicle_plant_fmu_lib"))
    code = (f"import sys, json; sys.path.insert(0, {str(resources)!r}); import importlib\n"
            f"lib = importlib.import_module({package!r}); dyn = importlib.import_module({package!r} + '.dynamics')\n"
            f"v = importlib.import_module({package!r} + '.vehicle')\n"
            "m = v.VehicleModel(lib.SUV_EQUINOX); m.step(v.VehicleInputs(), 0.005)\n"
            "s = dyn.step.stats\n"
            "print(json.dumps([dyn.JIT, sum(s.cache_hits.values()), sum(s.cache_misses.values())]))")
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True)
    jit, hits, misses = json.loads(out.stdout)
    assert jit and hits >= 1 and misses == 0, (hits, misses)
