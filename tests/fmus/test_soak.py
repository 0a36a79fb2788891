"""1000 consecutive host processes per FMU and host kind (load, run 1 s, exit), none may crash:
pythonfmu's binary aborted about one Python-host process in 70 at exit (its Py_Finalize during
the interpreter's own teardown), and the plant in a C host every time (numpy after Py_Finalize).

Marked ``soak`` (and ``slow``): about 20 minutes per test on 2 cores, so CI's slow run leaves them
out; run them with ``python -m pytest -m soak``.
"""

from __future__ import annotations

import collections
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor

import pytest
from test_c_host import extract

PROCESSES = 1000

PYTHON_HOST = textwrap.dedent("""
    import sys
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    path, folder = sys.argv[1], sys.argv[2]
    md = read_model_description(path)
    s = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="soak")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    for k in range(200):
        s.doStep(k * 0.005, 0.005)
        s.getReal(outputs)
    s.terminate()
    s.freeInstance()
    """)


def _soak(run_one) -> collections.Counter:
    with ThreadPoolExecutor(2) as pool:
        return collections.Counter(pool.map(lambda _: run_one(), range(PROCESSES)))


@pytest.mark.slow
@pytest.mark.soak
@pytest.mark.parametrize("model", ["IntegratedEstimatorFmu", "VehiclePlant"])
def test_python_host_processes_exit_cleanly(fmu_dir, tmp_path, model):
    fmu = extract(fmu_dir, model, tmp_path)
    command = [sys.executable, "-c", PYTHON_HOST, str(fmu_dir / f"{model}.fmu"), str(fmu.folder)]
    codes = _soak(lambda: subprocess.run(command, capture_output=True, timeout=120).returncode)
    assert codes == {0: PROCESSES}, codes


@pytest.mark.slow
@pytest.mark.soak
@pytest.mark.parametrize("model", ["IntegratedEstimatorFmu", "VehiclePlant"])
def test_c_host_processes_exit_cleanly(fmu_dir, c_host, tmp_path, model):  # noqa: F811
    fmu = extract(fmu_dir, model, tmp_path)
    script = "instantiate soak\nsetup 0\nenter\nexit\n" + "".join(
        f"dostep {k * 0.005!r} 0.005\n" for k in range(200)) + "terminate\nfree\n"

    def one() -> int:
        done = fmu.run(c_host, script)
        return done.returncode if "terminate 0" in done.stdout else -1000

    codes = _soak(one)
    assert codes == {0: PROCESSES}, codes
