"""The FMUs in a plain C host (no Python in the program, no Python environment variables), as
FMI Library-based tools, Simulink or Dymola load them: dlopen(RTLD_NOW | RTLD_LOCAL).

``tests/c_host/fmi2_host.c`` is compiled with the system compiler and driven by a script of FMI
calls; value references come from the modelDescription. Every run must exit 0 — a crash of the
host (SIGSEGV, SIGABRT at exit) fails the test whatever the statuses were.
"""

from __future__ import annotations

import platform
import subprocess
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from vehicle_estimator.interface import INPUT_NAMES
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.fmu_runner import FmuInstance

CLEAN_ENV = {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"}  # no PYTHONPATH, PYTHONHOME, VIRTUAL_ENV, ...


@dataclass
class CFmu:
    """An FMU extracted for the C host, with its variables by name."""

    folder: Path
    model: str
    guid: str
    variables: dict

    def vr(self, name: str) -> int:
        return self.variables[name].valueReference

    def arguments(self) -> list[str]:
        return [str(self.folder / "binaries" / "linux64" / f"{self.model}.so"), (self.folder / "resources").as_uri(),
                self.guid]

    def run(self, host: Path, script: str, timeout: float = 120.0, second: CFmu | None = None,
            env: dict[str, str] | None = None, prefix: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
        extra = second.arguments() if second is not None else []
        return subprocess.run([*prefix, str(host), *self.arguments(), *extra], input=script, capture_output=True,
                              text=True, timeout=timeout, env=CLEAN_ENV if env is None else env, cwd="/")


def extract(fmu_dir: Path, model: str, into: Path) -> CFmu:
    path = fmu_dir / f"{model}.fmu"
    folder = into / model
    if not folder.exists():
        with zipfile.ZipFile(path) as archive:
            archive.extractall(folder)
    md = read_model_description(str(path))
    return CFmu(folder, model, md.guid, {v.name: v for v in md.modelVariables})


def outputs_of(stdout: str) -> np.ndarray:
    return np.array([[float(x) for x in line.split()[1:]] for line in stdout.splitlines() if line.startswith("y ")])


def statuses(stdout: str) -> dict[str, list[int]]:
    """command → the statuses it returned, in order."""
    found: dict[str, list[int]] = {}
    for line in stdout.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[1].lstrip("-").isdigit():
            found.setdefault(parts[0], []).append(int(parts[1]))
        elif "| status" in line:
            found.setdefault(parts[0], []).append(int(line.rsplit(" ", 1)[1]))
    return found


@pytest.fixture(scope="module")
def m3_inputs():
    """10 s of rig M3's sensor signals (the estimator's inputs), interface order."""
    r = run_maneuver(replace(MANEUVERS["M3"], duration_s=10.0))
    return np.column_stack([r[f"meas_{n}"] for n in INPUT_NAMES])


def python_host_run(fmu_dir: Path, model: str, parameters: dict, inputs: list[str], outputs: list[str],
                    rows: np.ndarray, dt: float) -> np.ndarray:
    fmu = FmuInstance(fmu_dir / f"{model}.fmu", f"python_{model}")
    try:
        fmu.initialize(parameters)
        in_vr, out_vr = fmu.vr(inputs), fmu.vr(outputs)
        result = []
        for k, row in enumerate(rows):
            fmu.slave.setReal(in_vr, [float(x) for x in row])
            fmu.slave.doStep(k * dt, dt)
            result.append(fmu.slave.getReal(out_vr))
        return np.array(result)
    finally:
        fmu.close()


def run_script(fmu: CFmu, parameters: dict, inputs: list[str], outputs: list[str], rows: np.ndarray,
               dt: float) -> str:
    lines = ["instantiate c_host", "setup 0"]
    for name, value in parameters.items():
        kind = fmu.variables[name].type
        if kind == "Real":
            lines.append(f"setr {fmu.vr(name)} {float(value)!r}")
        elif kind == "Boolean":
            lines.append(f"setb {fmu.vr(name)} {int(bool(value))}")
        elif kind == "Integer":
            lines.append(f"seti {fmu.vr(name)} {int(value)}")
        else:
            lines.append(f"sets {fmu.vr(name)} {value}")
    lines = lines[:2] + ["enter"] + lines[2:] + ["exit"]
    lines.append(f"run {len(rows)} {dt!r} {len(inputs)} {' '.join(str(fmu.vr(n)) for n in inputs)} "
                 f"{len(outputs)} {' '.join(str(fmu.vr(n)) for n in outputs)}")
    lines += [" ".join(repr(float(x)) for x in row) for row in rows]
    lines += ["terminate", "free"]
    return "\n".join(lines) + "\n"


def test_estimator_runs_in_a_c_host_as_in_fmpy(fmu_dir, c_host, tmp_path, m3_inputs):
    fmu = extract(fmu_dir, "IntegratedEstimatorFmu", tmp_path)
    outputs = [n for n, v in fmu.variables.items() if v.causality == "output" and v.type == "Real"]
    done = fmu.run(c_host, run_script(fmu, {}, list(INPUT_NAMES), outputs, m3_inputs, 0.005))
    assert done.returncode == 0, done.stderr[-3000:]
    status = statuses(done.stdout)
    assert "instantiate ok" in done.stdout
    assert status["exit"] == [0] and status["terminate"] == [0] and done.stdout.rstrip().endswith("done")
    in_c = outputs_of(done.stdout)
    in_python = python_host_run(fmu_dir, fmu.model, {}, list(INPUT_NAMES), outputs, m3_inputs, 0.005)
    assert in_c.shape == in_python.shape == (len(m3_inputs), len(outputs))
    assert np.array_equal(in_c, in_python)  # the same code on the same interpreter: bit for bit
    assert in_c[-1, outputs.index("vx")] > 10.0  # and it estimated something: M3 runs at ~15 m/s


def test_the_estimator_takes_a_gnss_receiver_in_a_c_host_as_in_fmpy(fmu_dir, c_host, tmp_path):
    """The receiver's inputs, the solution counter an Integer, through the C host: the same outputs
    as fmpy's, and the receiver in use (the rolling radius learnt from the speed over ground)."""
    from vehicle_estimator.interface import GNSS_INPUTS
    from vehicle_plant.gnss import GnssParameters

    m = replace(MANEUVERS["M1"], duration_s=8.0, gnss=GnssParameters(enabled=True, rate_hz=10.0, latency_s=0.1))
    r = run_maneuver(m)
    reals = list(INPUT_NAMES) + [s.name for s in GNSS_INPUTS if s.type == "Real"]
    count = next(s.name for s in GNSS_INPUTS if s.type == "Integer")
    rows = np.column_stack([r[f"meas_{n}"] for n in reals] + [r[f"meas_{count}"]])
    fmu = extract(fmu_dir, "IntegratedEstimatorFmu", tmp_path)
    outputs = ["vx", "vx_std", "rolling_radius", "rolling_radius_std", "road_grade"]
    script = run_script(fmu, {"gnss_latency_s": 0.1}, reals, outputs, rows[:, :-1], 0.005)
    lines = script.splitlines()
    run = next(i for i, line in enumerate(lines) if line.startswith("run "))
    head = lines[run].split()
    nin = int(head[3])
    lines[run] = " ".join(["runi", *head[1:4 + nin], "1", str(fmu.vr(count)), *head[4 + nin:]])
    for k in range(len(rows)):
        lines[run + 1 + k] += f" {int(rows[k, -1])}"
    done = fmu.run(c_host, "\n".join(lines) + "\n")
    assert done.returncode == 0, done.stderr[-3000:]
    in_c = outputs_of(done.stdout)
    python = FmuInstance(fmu_dir / "IntegratedEstimatorFmu.fmu", "python_gnss")
    try:
        python.initialize({"gnss_latency_s": 0.1})
        real_vr, count_vr, out_vr = python.vr(reals), python.vr([count]), python.vr(outputs)
        in_python = []
        for k, row in enumerate(rows):
            python.slave.setReal(real_vr, [float(x) for x in row[:-1]])
            python.slave.setInteger(count_vr, [int(row[-1])])
            python.slave.doStep(k * 0.005, 0.005)
            in_python.append(python.slave.getReal(out_vr))
    finally:
        python.close()
    assert np.array_equal(in_c, np.array(in_python))
    assert in_c[-1, outputs.index("rolling_radius_std")] < in_c[0, outputs.index("rolling_radius_std")]


def recorded_commands(m, dt: float = 0.005) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The driver's commands of maneuver ``m`` (DRIVER_COMMANDS order) and the library's run."""
    from vehicle_plant.driver import ManeuverDriver
    from vehicle_plant.simulation import build_plant
    from vehicle_plant.vehicle import VehicleInputs

    plant, driver = build_plant(m), ManeuverDriver(m.driver)
    truth, rows = plant.truth, []
    for k in range(int(round(m.duration_s / dt))):
        cmd = driver.step(k * dt, dt, truth.vx, truth.heading, truth.position_y, truth.omega)
        rows.append([cmd.steering_wheel_angle, *cmd.drive_torque, *cmd.brake_torque])
        truth = plant.step(VehicleInputs(cmd.steering_wheel_angle, cmd.drive_torque, cmd.brake_torque), dt)
    return np.array(rows), run_maneuver(m, dt)


def test_plant_runs_in_a_c_host_as_in_fmpy(fmu_dir, c_host, tmp_path):
    """10 s of rig M3's driver commands into the plant: the C host's outputs equal fmpy's and the
    library's, bit for bit. The plant imports numpy and numba (from the site-packages recorded at
    build time) in the interpreter the FMU starts, and must leave the C host without an abort."""
    from vehicle_plant.interface import DRIVER_COMMANDS

    m = replace(MANEUVERS["M3"], duration_s=10.0)
    rows, library = recorded_commands(m)
    fmu = extract(fmu_dir, "VehiclePlant", tmp_path)
    parameters = m.plant_parameters()
    inputs = [c.name for c in DRIVER_COMMANDS]
    outputs = ["true_vx", "true_vy", "true_roll", "meas_ay", "meas_omega_rl", "true_fz_fl"]
    done = fmu.run(c_host, run_script(fmu, parameters, inputs, outputs, rows, 0.005))
    assert done.returncode == 0, done.stderr[-3000:]
    in_c = outputs_of(done.stdout)
    in_python = python_host_run(fmu_dir, fmu.model, parameters, inputs, outputs, rows, 0.005)
    assert np.array_equal(in_c, in_python)
    for j, name in enumerate(outputs):
        assert np.array_equal(in_c[:, j], library[name.removeprefix("true_")][1:]), name
    assert in_c[-1, 0] > 10.0 and np.abs(in_c[:, 3]).max() > 5.0  # the slalom


def no_python_env(tmp_path: Path) -> dict[str, str]:
    """CLEAN_ENV with a PATH on which no Python can be found (the last candidates the FMU tries)."""
    empty = tmp_path / "no_python_on_path"
    empty.mkdir(exist_ok=True)
    return {**CLEAN_ENV, "PATH": str(empty)}


def test_missing_libpython_is_an_error_not_a_crash(fmu_dir, c_host, tmp_path):
    """The recorded Python gone and none on PATH: fmi2Instantiate returns NULL and names every
    candidate it tried."""
    fmu = extract(fmu_dir, "IntegratedEstimatorFmu", tmp_path / "moved")
    entry = fmu.folder / "resources" / "fmu_entry.txt"
    text = entry.read_text()
    entry.write_text("\n".join("libpython=/nonexistent/libpython3.11.so.1.0" if line.startswith("libpython=")
                               else line for line in text.splitlines()) + "\n")
    done = fmu.run(c_host, "instantiate x\nfree\n", env=no_python_env(tmp_path))
    assert done.returncode == 0, done.stderr
    assert "instantiate null" in done.stdout
    assert "no usable Python found" in done.stderr and "/nonexistent/libpython3.11.so.1.0 is not there" in done.stderr
    assert "python3 cannot be run" in done.stderr and "VEHICLE_FMU_PYTHON" in done.stderr


@pytest.mark.parametrize("home", ["empty", "not_python", "env_not_python"])
def test_a_python_home_that_is_not_a_python_is_an_error_not_a_crash(fmu_dir, c_host, tmp_path, home):
    """Python ends the process when its home holds no standard library; the FMU checks the home
    (recorded, or the host's PYTHONHOME) first: a recorded Python whose home is broken is not a
    candidate, and PYTHONHOME pointing at a broken home makes fmi2Instantiate answer NULL."""
    fmu = extract(fmu_dir, "IntegratedEstimatorFmu", tmp_path / "moved")
    entry = fmu.folder / "resources" / "fmu_entry.txt"
    original = entry.read_text()
    fake = tmp_path / "fake_home"
    (fake / "lib" / "python3.11").mkdir(parents=True)
    if home != "empty":  # a folder that looks like a Python at a glance: the version folder, no stdlib
        (fake / "lib" / "python3.11" / "os.py").write_text("raise SystemExit('not a Python')\n")
    env = no_python_env(tmp_path)
    if home == "env_not_python":
        env["PYTHONHOME"] = str(fake)
    else:
        entry.write_text("\n".join(f"python_home={fake}" if line.startswith("python_home=") else line
                                   for line in original.splitlines()) + "\n")
    done = subprocess.run([str(c_host), *fmu.arguments()], input="instantiate x\nfree\n", capture_output=True,
                          text=True, timeout=60, env=env, cwd="/")
    assert done.returncode == 0, done.stderr  # the host lives on
    assert "instantiate null" in done.stdout
    if home == "env_not_python":
        assert f"the Python home {fake}" in done.stderr and "holds no standard library" in done.stderr
        assert "PYTHONHOME" in done.stderr
    else:
        assert f"recorded Python: {fake} has no standard library" in done.stderr


@pytest.mark.parametrize("named", ["/bin/true", "/nonexistent/python3", "no-such-python-on-path"])
def test_a_named_python_that_is_not_usable_is_an_error_not_a_fallback(fmu_dir, c_host, tmp_path, named):
    """VEHICLE_FMU_PYTHON is the user's explicit choice: when it is not a usable Python the FMU says
    so instead of quietly embedding another one (the recorded Python is still installed here)."""
    fmu = extract(fmu_dir, "IntegratedEstimatorFmu", tmp_path)
    done = fmu.run(c_host, "instantiate x\nfree\n", env={**CLEAN_ENV, "VEHICLE_FMU_PYTHON": named})
    assert done.returncode == 0, done.stderr
    assert "instantiate null" in done.stdout
    assert f"VEHICLE_FMU_PYTHON={named} " in done.stderr
    assert ("is not a working Python" if named == "/bin/true" else "cannot be run") in done.stderr


def test_the_log_names_the_python_the_fmu_embedded(fmu_dir, c_host, tmp_path):
    fmu = extract(fmu_dir, "IntegratedEstimatorFmu", tmp_path)
    done = fmu.run(c_host, "instantiate x\nfree\n")
    assert "instantiate ok" in done.stdout, done.stderr
    assert f"embedded Python {platform.python_version()}" in done.stderr
    assert "from the Python recorded when the FMU was built" in done.stderr


def test_estimator_and_plant_in_one_c_host_process(fmu_dir, c_host, tmp_path):
    """Two of the FMUs' libraries in one C host (as an SSP importer loads a rig): the first starts
    the interpreter, the second uses it and still finds numpy and numba (the plant's needs)."""
    estimator = extract(fmu_dir, "IntegratedEstimatorFmu", tmp_path)
    plant = extract(fmu_dir, "VehiclePlant", tmp_path)
    script = "instantiate est\nsetup 0\nenter\nexit\ndostep 0 0.005\nsecond\ndostep 0.005 0.005\nterminate\nfree\n"
    done = estimator.run(c_host, script, second=plant)
    assert done.returncode == 0, done.stderr[-3000:]
    assert statuses(done.stdout)["second"] == [0], done.stderr[-3000:]
    assert statuses(done.stdout)["dostep"] == [0, 0]
