"""Shared fixtures: the FMUs are built once per test session into a temporary folder."""

from __future__ import annotations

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
