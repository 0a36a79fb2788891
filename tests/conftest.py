"""Shared fixtures: the FMUs are built once per test session into a temporary folder."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # for build_fmu


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    import build_fmu

    out = tmp_path_factory.mktemp("fmus")
    build_fmu.build(out)
    return out


@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    """``tests/c_host/fmi2_host.c`` compiled: a plain C FMI host with no Python in it."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    assert compiler, "the system C compiler is needed to build the FMUs and this host"
    target = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    source = Path(__file__).parent / "c_host" / "fmi2_host.c"
    subprocess.run([compiler, "-O1", "-Wall", "-Werror", "-o", str(target), str(source), "-ldl"], check=True)
    return target
