"""Shared fixtures: the FMUs are built once per test session into a temporary folder."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    from vehicle_fmus.build import build

    out = tmp_path_factory.mktemp("fmus")
    build(out)
    return out


@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    """``tests/c_host/fmi2_host.c`` compiled against the FMI 2.0.1 standard's headers (the copies
    the FMU binary is built with): a plain C FMI host with no Python in it."""
    from vehicle_fmus.build import SOURCES

    compiler = shutil.which("cc") or shutil.which("gcc")
    assert compiler, "the system C compiler is needed to build the FMUs and this host"
    target = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    source = Path(__file__).parent / "c_host" / "fmi2_host.c"
    subprocess.run([compiler, "-O1", "-Wall", "-Wextra", "-Werror", "-Wno-unused-parameter", f"-I{SOURCES}", "-o",
                    str(target), str(source), "-ldl"], check=True)
    return target
