"""``pip install .`` (not editable) into a fresh virtual environment, then the ``vehicle-rigs``
command from a folder that is not the checkout: build, run, campaign. The installed package must
carry everything those commands read (FMU sources, rig sources, campaign files) and build the same
FMUs as the checkout."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

ROOT = Path(__file__).resolve().parents[2]
# installs every dependency into a new environment (minutes): once, on one worker
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("package_install")]


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The ``bin`` folder of a fresh environment with the package installed from a copy of the sources."""
    venv = tmp_path_factory.mktemp("installed") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    done = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", str(ROOT), "-c",
                           str(ROOT / "constraints.txt")], capture_output=True, text=True, timeout=1800,
                          cwd=tmp_path_factory.mktemp("elsewhere"))
    assert done.returncode == 0, done.stderr[-3000:]
    return venv / "bin"


def run(bin_dir: Path, cwd: Path, *args: str, timeout: float = 1200) -> subprocess.CompletedProcess:
    env = {key: value for key, value in os.environ.items()
           if key not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    return subprocess.run([str(bin_dir / args[0]), *args[1:]], capture_output=True, text=True, timeout=timeout,
                          cwd=cwd, env=env)


def test_the_installed_package_imports_from_its_environment_not_the_checkout(installed, tmp_path):
    done = run(installed, tmp_path, "python", "-c",
               "import vehicle_rigs, vehicle_fmus.build as b; print(vehicle_rigs.__file__); print(b.SOURCES)")
    assert done.returncode == 0, done.stderr
    for line in done.stdout.splitlines():
        assert str(ROOT) not in line and str(installed.parent) in line, line


def test_build_run_and_campaign_from_any_folder(installed, tmp_path, fmu_dir):
    work = tmp_path / "work"
    work.mkdir()
    built = run(installed, work, "vehicle-rigs", "build")
    assert built.returncode == 0, built.stderr[-3000:]
    fmus = sorted(p.name for p in (work / "plant_fmus").glob("*.fmu"))
    assert fmus == ["IntegratedEstimatorFmu.fmu", "ManeuverDriverFmu.fmu", "VehiclePlant.fmu"]
    assert sorted(p.stem for p in (work / "ssp" / "packed").glob("*.ssp")) == sorted(
        p.parent.name for p in (ROOT / "ssp").glob("*/SystemStructure.ssd"))
    for name in fmus:  # the same sources, so the same FMU (its GUID is a digest of them)
        assert read_model_description(str(work / "plant_fmus" / name)).guid == \
            read_model_description(str(fmu_dir / name)).guid, name
    with zipfile.ZipFile(work / "plant_fmus" / "IntegratedEstimatorFmu.fmu") as archive:
        assert "Expected accuracy" in archive.read("documentation/index.html").decode()

    ran = run(installed, work, "vehicle-rigs", "run", "M9")
    assert ran.returncode == 0, ran.stderr[-3000:]
    assert (work / "results" / "M9" / "M9_score.json").is_file() and "M9" in ran.stdout

    campaign = work / "one.toml"
    campaign.write_text('[campaign]\nname = "one"\n[grid]\nrigs = ["M9"]\nworlds = 1\n')
    done = run(installed, work, "vehicle-rigs", "campaign", str(campaign), "--workers", "1")
    assert done.returncode in (0, 1), done.stderr[-3000:]  # 1: a target missed, never bad input
    summary = (work / "results" / "campaigns" / "one" / "summary.txt").read_text()
    assert "outcome:" in done.stdout and "0 failed" in summary
    refused = run(installed, work, "vehicle-rigs", "campaign", "standrd")
    assert refused.returncode == 2 and "standard" in refused.stderr  # the shipped campaigns by name
