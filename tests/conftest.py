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


_EXIT_STATUS: list[int] = []


@pytest.hookimpl(trylast=True)
def pytest_sessionfinish(session, exitstatus) -> None:
    _EXIT_STATUS.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config) -> None:
    """After the last report: leave without the interpreter's teardown, where the FMUs' pythonfmu
    binaries loaded by the tests occasionally corrupt the heap (SIGABRT after a passing run; see
    ``vehicle_rigs.cli.exit_without_teardown``, issue 14 owns the fix). Only for a whole test run
    in its own process (not when pytest runs inside another program)."""
    if _EXIT_STATUS and config.pluginmanager.has_plugin("terminalreporter") and not hasattr(sys, "ps1"):
        from vehicle_rigs.cli import exit_without_teardown

        exit_without_teardown(_EXIT_STATUS[-1])
