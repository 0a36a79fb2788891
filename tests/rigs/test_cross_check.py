"""The estimator's FMI cross-check files: valid by fmpy's vendor-repository rules, and an import
that reads ``_in.csv`` reproduces ``_ref.csv``."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.cross_check import validate_result
from fmpy.cross_check.validate_vendor_repo import read_csv, validate_test_fmu
from fmpy.util import read_ref_opt_file

from vehicle_rigs.cli import resolve_rig
from vehicle_rigs.cross_check import MODEL, REFERENCE_OUTPUTS, write_cross_check
from vehicle_rigs.ssp_master import pack_rig
from vehicle_rigs.ssp_sources import RIG_SOURCES


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # fmpy.cross_check's own scipy imports
def test_cross_check_files_are_valid_and_reproducible(fmu_dir, tmp_path):
    rig = pack_rig(RIG_SOURCES / "M3", fmu_dir, tmp_path / "M3.ssp")
    folder = write_cross_check(resolve_rig(str(rig)), fmu_dir, tmp_path / "cross", duration_s=4.0)
    assert folder.parts[-6:] == ("2.0", "cs", "linux64", "vehicle-estimator", folder.parts[-2], MODEL)
    assert validate_test_fmu(str(folder)) == []
    options = read_ref_opt_file(str(folder / f"{MODEL}_ref.opt"))
    assert options["StepSize"] == 0.005 and options["StopTime"] == 4.0
    inputs = read_csv(str(folder / f"{MODEL}_in.csv"))
    reference = read_csv(str(folder / f"{MODEL}_ref.csv"))
    assert list(reference.dtype.names[1:]) == REFERENCE_OUTPUTS and len(reference) == 801
    result = simulate_fmu(str(folder / f"{MODEL}.fmu"), stop_time=options["StopTime"], step_size=options["StepSize"],
                          output_interval=options["StepSize"], input=inputs, output=REFERENCE_OUTPUTS)
    assert validate_result(result, reference, 0.0, options["StopTime"]) is None
    assert np.allclose(result["vx"], reference["vx"], rtol=1e-9, atol=1e-9)  # %.10g in the files
