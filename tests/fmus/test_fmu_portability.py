"""The FMUs on a machine without the Python they were built with.

Each test hides the building interpreter (its home and the package folders recorded in the FMU)
from one child process with a private mount namespace (``unshare --mount`` and an empty tmpfs over
each folder) and runs the FMUs on another CPython installed elsewhere: Debian's ``python3`` with
``libpython3.11`` here, or the one named by ``VEHICLE_TEST_OTHER_PYTHON``. The FMU must find that
Python (on PATH, or through ``VEHICLE_FMU_PYTHON``), say which it embedded, compute what it computes
on the building Python, and refuse a Python without the packages it imports with a message.

A machine without a second CPython (or without the means to hide the first) fails these tests:
they never pass without having run. ``VEHICLE_TEST_OTHER_PYTHON=none`` says there is none on
purpose; the tests are then reported as skipped, with that reason.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_c_host import CLEAN_ENV, extract, outputs_of, python_host_run, recorded_commands, run_script

from vehicle_estimator.interface import INPUT_NAMES
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver

ROOT = Path(__file__).resolve().parents[2]
QUERY = ("import json, os, sys, sysconfig; d = sysconfig.get_config_var('LIBDIR') or ''; "
         "n = sysconfig.get_config_var('INSTSONAME') or ''; "
         "print(json.dumps({'prefix': sys.base_prefix, 'version': list(sys.version_info[:2]), "
         "'shared': bool(sysconfig.get_config_var('Py_ENABLE_SHARED')) and os.path.isfile(os.path.join(d, n))}))")


OPT_OUT = "none"  # VEHICLE_TEST_OTHER_PYTHON=none: no second CPython here, on purpose


def not_run(reason: str):
    """These tests cannot run here: a failure, unless the user said there is no second Python."""
    if os.environ.get("VEHICLE_TEST_OTHER_PYTHON", "").lower() == OPT_OUT:
        pytest.skip(f"not run (VEHICLE_TEST_OTHER_PYTHON=none): {reason}")
    pytest.fail(f"portability not tested: {reason}; install a second CPython with a shared libpython "
                "(Debian: apt-get install python3 libpython3-dev), point VEHICLE_TEST_OTHER_PYTHON at one, "
                "or set it to 'none' to report these tests as not run", pytrace=False)


@pytest.fixture(scope="session")
def other_python() -> Path:
    """A second CPython (≥ 3.10, shared libpython) whose installation is not the building one's."""
    named = os.environ.get("VEHICLE_TEST_OTHER_PYTHON", "")
    if named.lower() == OPT_OUT:
        not_run("the user declared that there is no second CPython")
    candidate = Path(named or "/usr/bin/python3")
    if not candidate.is_file():
        not_run(f"no second CPython at {candidate}")
    facts = json.loads(subprocess.run([str(candidate), "-I", "-c", QUERY], capture_output=True, text=True,
                                      check=True).stdout)
    if Path(facts["prefix"]).resolve() == Path(sys.base_prefix).resolve():
        not_run(f"{candidate} is the building Python's installation, not a second one")
    if not facts["shared"] or tuple(facts["version"]) < (3, 10):
        not_run(f"{candidate} is not a CPython >= 3.10 with a shared libpython")
    return candidate


def hidden_folders(fmu_folder: Path) -> list[str]:
    """The building Python's home and the package folders an extracted FMU recorded."""
    folders = [sys.base_prefix]
    for line in (fmu_folder / "resources" / "fmu_entry.txt").read_text().splitlines():
        key, _, value = line.partition("=")
        if key == "python_path" and value not in folders:
            folders.append(value)
    return folders


def hiding(folders: list[str]) -> tuple[str, ...]:
    """A command prefix that runs its command with ``folders`` replaced by empty ones."""
    unshare, shell, mount = shutil.which("unshare"), shutil.which("sh"), shutil.which("mount")
    if unshare is None or shell is None or mount is None:
        not_run("unshare and mount (util-linux) are needed to hide the building Python")
    mounts = "; ".join(f"{mount} -t tmpfs tmpfs {shlex.quote(f)}" for f in folders)
    empty = f'test -z "$(ls -A {shlex.quote(folders[0])})"'
    probe = subprocess.run([unshare, "--mount", shell, "-c", f"set -e; {mounts}; {empty}"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        not_run(f"cannot hide folders in a mount namespace here: {probe.stderr.strip()}")
    return (unshare, "--mount", shell, "-c", f"set -e; {mounts}; exec \"$@\"", "sh")


def path_with(tmp_path: Path, python: Path, name: str = "python3") -> dict[str, str]:
    """CLEAN_ENV whose PATH holds only ``python`` as ``name`` (nothing else to find)."""
    folder = tmp_path / f"path_{name}"
    folder.mkdir(exist_ok=True)
    link = folder / name
    if not link.exists():
        link.symlink_to(python)
    return {**CLEAN_ENV, "PATH": str(folder)}


def bare_environment(python: Path, folder: Path) -> Path:
    """A virtual environment of ``python`` without any package (no pip, no numpy)."""
    if not (folder / "bin" / "python").exists():
        subprocess.run([str(python), "-m", "venv", "--without-pip", str(folder)], check=True, capture_output=True)
    return folder / "bin" / "python"


def test_the_estimator_runs_on_the_python_found_on_path(fmu_dir, c_host, tmp_path, other_python):
    """The recorded interpreter hidden, ``python3`` on PATH another CPython: the C host's estimator
    runs on it and computes what it computes on the building Python (the estimator is pure Python
    and the standard library's float arithmetic is the same)."""
    fmu = extract(fmu_dir, "IntegratedEstimatorFmu", tmp_path)
    rows = np.column_stack([run_maneuver(replace(MANEUVERS["M3"], duration_s=4.0))[f"meas_{n}"]
                            for n in INPUT_NAMES])
    outputs = ["vx", "vy", "roll", "fy_fl", "fz_rr", "mass"]
    done = fmu.run(c_host, run_script(fmu, {}, list(INPUT_NAMES), outputs, rows, 0.005),
                   env=path_with(tmp_path, other_python), prefix=hiding(hidden_folders(fmu.folder)))
    assert done.returncode == 0, done.stderr[-3000:]
    assert "instantiate ok" in done.stdout, done.stderr[-3000:]
    assert "from python3 on PATH" in done.stderr and sys.base_prefix not in done.stderr.split("embedded")[1]
    in_c = outputs_of(done.stdout)
    in_python = python_host_run(fmu_dir, fmu.model, {}, list(INPUT_NAMES), outputs, rows, 0.005)
    np.testing.assert_allclose(in_c, in_python, rtol=1e-12, atol=1e-12)
    assert in_c[-1, 0] > 10.0


def test_a_plant_on_a_python_without_numpy_is_refused_with_the_reason(fmu_dir, c_host, tmp_path, other_python):
    """The plant imports numpy: a Python on PATH without it is not a candidate, and with
    nothing else found fmi2Instantiate answers NULL naming each candidate and what it lacks."""
    fmu = extract(fmu_dir, "VehiclePlant", tmp_path)
    bare = bare_environment(other_python, tmp_path / "bare_venv")
    done = fmu.run(c_host, "instantiate x\nfree\n", env=path_with(tmp_path, bare),
                   prefix=hiding(hidden_folders(fmu.folder)))
    assert done.returncode == 0, done.stderr[-3000:]
    assert "instantiate null" in done.stdout
    assert "recorded Python:" in done.stderr and "is not there" in done.stderr
    assert "python3 is Python 3." in done.stderr and "without numpy" in done.stderr


@pytest.fixture(scope="session")
def other_environment(other_python, tmp_path_factory) -> Path:
    """A virtual environment of the other Python with the plant's packages and fmpy, installed
    with the project's constraints (what a user of the FMUs sets up on their machine)."""
    folder = tmp_path_factory.mktemp("other_venv")
    subprocess.run([str(other_python), "-m", "venv", str(folder)], check=True, capture_output=True)
    python = folder / "bin" / "python"
    done = subprocess.run([str(python), "-m", "pip", "install", "--quiet", "-c", str(ROOT / "constraints.txt"),
                           "numpy", "numba", "fmpy"], capture_output=True, text=True)
    if done.returncode != 0:
        not_run(f"cannot install numpy, numba and fmpy for {other_python}: {done.stderr[-500:]}")
    return python


@pytest.mark.slow
def test_the_plant_runs_in_a_c_host_on_the_python_named_by_the_environment(fmu_dir, c_host, tmp_path,
                                                                          other_environment):
    """VEHICLE_FMU_PYTHON names the other Python's virtual environment: the plant finds numpy and
    numba there (the recorded folders hidden) and computes what the library computes."""
    from vehicle_plant.interface import DRIVER_COMMANDS

    m = replace(MANEUVERS["M3"], duration_s=4.0)
    rows, library = recorded_commands(m)
    fmu = extract(fmu_dir, "VehiclePlant", tmp_path)
    parameters = m.plant_parameters()
    inputs = [c.name for c in DRIVER_COMMANDS]
    outputs = ["true_vx", "true_vy", "true_roll", "true_fz_fl"]
    env = {**CLEAN_ENV, "VEHICLE_FMU_PYTHON": str(other_environment)}
    done = fmu.run(c_host, run_script(fmu, parameters, inputs, outputs, rows, 0.005), env=env,
                   prefix=hiding(hidden_folders(fmu.folder)), timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert f"from VEHICLE_FMU_PYTHON={other_environment}" in done.stderr
    in_c = outputs_of(done.stdout)
    assert in_c.shape == (len(rows), len(outputs))
    for j, name in enumerate(outputs):
        np.testing.assert_allclose(in_c[:, j], library[name.removeprefix("true_")][1:], rtol=1e-9, atol=1e-9)


FMPY_SCRIPT = """
import json, sys
import numpy as np
from fmpy import simulate_fmu
result = {}
for path in sys.argv[1:]:
    r = simulate_fmu(path, stop_time=1.0, step_size=0.005, output_interval=0.005)
    result[path] = {name: r[name].tolist() for name in r.dtype.names}
print(json.dumps(result))
"""


@pytest.mark.slow
def test_fmpy_on_another_python_runs_the_fmus(fmu_dir, tmp_path, other_environment):
    """fmpy installed in the other Python's environment, the building Python hidden: both FMUs run
    on the host's interpreter and give what they give in this process's fmpy."""
    from fmpy import simulate_fmu

    paths = [str(fmu_dir / "VehiclePlant.fmu"), str(fmu_dir / "IntegratedEstimatorFmu.fmu")]
    folders = [sys.base_prefix, str(Path(np.__file__).resolve().parents[1])]
    done = subprocess.run([*hiding(folders), str(other_environment), "-I", "-c", FMPY_SCRIPT, *paths],
                          capture_output=True, text=True, timeout=600, env=CLEAN_ENV, cwd="/")
    assert done.returncode == 0, done.stderr[-3000:]
    there = json.loads(done.stdout)
    for path in paths:
        here = simulate_fmu(path, stop_time=1.0, step_size=0.005, output_interval=0.005)
        for name in here.dtype.names:
            np.testing.assert_allclose(there[path][name], here[name], rtol=1e-9, atol=1e-9, err_msg=name)
