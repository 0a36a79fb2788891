"""The repository's top level as the product's design card names it, and the FMU binary's C built
on the FMI standard's own headers rather than on declarations of its own."""

from __future__ import annotations

import re
import subprocess
import tomllib
from pathlib import Path

import fmpy
import pytest

ROOT = Path(__file__).resolve().parents[1]
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


def test_the_design_cards_top_level_is_there():
    for name in ("pyproject.toml", "build_fmu.py"):
        assert (ROOT / name).is_file(), name
    for name in ("fmu_src", "plant_fmus", "tests", "ssp"):
        assert (ROOT / name).is_dir(), name
    assert (ROOT / "fmu_src" / "integrated_estimator_fmu.py").is_file()
    assert (ROOT / "ssp" / "campaigns" / "standard.toml").is_file()


def test_every_catalogue_rig_has_committed_sources_under_ssp():
    from vehicle_plant.maneuvers import MANEUVERS

    tracked = set(subprocess.run(["git", "ls-files", "ssp"], cwd=ROOT, capture_output=True, text=True,
                                 check=True).stdout.split())
    if not tracked:
        pytest.fail("not a git checkout: cannot tell committed sources from built ones", pytrace=False)
    for rig in MANEUVERS:
        for rel in ("SystemStructure.ssd", "resources/driver.ssv", "resources/plant.ssv", "resources/estimator.ssv"):
            assert f"ssp/{rig}/{rel}" in tracked, f"ssp/{rig}/{rel}"
    assert not any(path.endswith(".ssp") for path in tracked)  # archives are built, never committed


def test_the_wheel_maps_fmu_src_and_ssp_and_lists_every_rig_folder():
    """The packaging maps the top-level folders in place (no copies); every rig folder is a listed
    package, so that none is left out of a wheel when a rig is added to the catalogue."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert config["package-dir"] == {"": "src", "vehicle_fmus.fmu_src": "fmu_src", "vehicle_rigs.ssp": "ssp"}
    folders = {f"vehicle_rigs.ssp.{p.parent.name}" for p in (ROOT / "ssp").glob("*/SystemStructure.ssd")}
    folders |= {f"{name}.resources" for name in folders}
    assert folders <= set(config["packages"]), sorted(folders - set(config["packages"]))
    assert not (ROOT / "src" / "vehicle_fmus" / "sources").exists()
    assert not (ROOT / "src" / "vehicle_rigs" / "rigs").exists()


def test_the_build_and_the_tools_read_the_top_level_folders():
    from vehicle_fmus.build import C_SOURCES, SOURCES
    from vehicle_rigs.campaign import SHIPPED_CAMPAIGNS
    from vehicle_rigs.ssp_sources import RIG_SOURCES

    assert SOURCES == ROOT / "fmu_src" and RIG_SOURCES == ROOT / "ssp"
    assert SHIPPED_CAMPAIGNS == ROOT / "ssp" / "campaigns"
    assert [p.name for p in C_SOURCES] == ["fmi2_functions.c", "python_embedding.c"]


def test_the_vendored_fmi_headers_are_the_standards_unchanged():
    """Byte for byte the FMI 2.0.1 headers fmpy ships (fmpy/c-code), with their licence beside them."""
    shipped = Path(fmpy.__file__).parent / "c-code"
    for name in FMI_HEADERS:
        assert (ROOT / "fmu_src" / name).read_bytes() == (shipped / name).read_bytes(), name
    assert "2-Clause BSD License" in (ROOT / "fmu_src" / "LICENSE-fmi2-headers.txt").read_text()


@pytest.mark.parametrize("source", ["fmu_src/fmi2_functions.c", "fmu_src/python_embedding.c",
                                    "fmu_src/python_embedding.h", "tests/c_host/fmi2_host.c"])
def test_no_c_source_declares_fmi_types_of_its_own(source):
    text = (ROOT / source).read_text()
    own = re.findall(r"typedef[^;]*\bfmi2\w+\s*;|}\s*fmi2\w+\s*;", text)
    assert own == [], own


def test_the_fmi_functions_include_the_standards_header():
    text = (ROOT / "fmu_src" / "fmi2_functions.c").read_text()
    assert '#include "fmi2Functions.h"' in text
    assert '#include "fmi2FunctionTypes.h"' in (ROOT / "tests" / "c_host" / "fmi2_host.c").read_text()


def test_a_signature_that_drifts_from_the_standard_does_not_compile(tmp_path):
    """The check the headers buy: fmi2DoStep defined with a float step size is a compile error."""
    from vehicle_fmus.build import SOURCES, compile_binary

    drifted = tmp_path / "fmu_src"
    drifted.mkdir()
    for f in SOURCES.iterdir():
        if f.suffix in (".c", ".h"):
            (drifted / f.name).write_bytes(f.read_bytes())
    functions = drifted / "fmi2_functions.c"
    text = functions.read_text()
    changed = text.replace("fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, "
                           "fmi2Real communicationStepSize,",
                           "fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, "
                           "float communicationStepSize,")
    assert changed != text
    functions.write_text(changed)
    import vehicle_fmus.build as build

    original = (build.SOURCES, build.C_SOURCES)
    build.SOURCES, build.C_SOURCES = drifted, [drifted / p.name for p in original[1]]
    try:
        with pytest.raises(RuntimeError, match="conflicting types for .fmi2DoStep"):
            compile_binary(tmp_path)
    finally:
        build.SOURCES, build.C_SOURCES = original
