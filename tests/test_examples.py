"""The examples run as a user runs them and print what they claim."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from vehicle_plant import payload_case
from vehicle_plant.maneuvers import maneuver

ROOT = Path(__file__).resolve().parents[1]


def test_the_plant_and_estimator_example_compares_with_the_mass_after_the_load_change():
    """M12 changes the load at a stop: the truth printed is the plant's mass after it, and the
    barely excited signals of a straight drive are reported by their RMS error, not a huge NRMS."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "run_estimator_on_plant.py"), "M12"],
                          capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr
    m = maneuver("M12")
    after = m.vehicle_parameters().with_payload(payload_case(m.payload_after)).mass_kg
    printed = float(re.search(r"true at the end (\d+) kg", done.stdout).group(1))
    assert printed == round(after) and after != m.vehicle_parameters().with_payload(payload_case(m.payload)).mass_kg
    assert re.search(r"vy rms [0-9.e-]+ m/s \(not excited\)", done.stdout)
    assert not re.search(r"\b\d{3,}\.\d%", done.stdout)  # no NRMS of hundreds of percent


def test_the_example_refuses_an_unknown_maneuver_in_one_line():
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "run_estimator_on_plant.py"), "M99"],
                          capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 2 and done.stderr.startswith("error: unknown maneuver 'M99'")


def test_the_fmpy_example_runs_the_estimator_fmu_as_the_readme_shows(fmu_dir):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "estimator_fmu_in_fmpy.py"),
                           str(fmu_dir / "IntegratedEstimatorFmu.fmu")], capture_output=True, text=True, timeout=600,
                          env=env)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stdout.splitlines() if line.startswith("t =")]
    assert len(lines) == 17  # M3: 17 s, one line a second
    vx = [float(re.search(r"vx +([-0-9.]+) ±", line).group(1)) for line in lines]
    assert max(vx) > 14.0 and vx[-1] < 0.5  # the slalom at 55 km/h, then the stop
    assert "(converged)" in done.stdout
