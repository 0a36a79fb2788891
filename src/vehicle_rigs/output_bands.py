"""Every output against its target band over a window of a run (a mid-drive start —
"every output within its target band 10 s after the start").

The bands: the mid-drive start's own where it names the output (v_y RMS ≤ 0.10 m/s on every run; bank and
grade RMS ≤ 0.3° on flat roads, 0.5° on graded or banked ones; the mass within 2 %), the catalogue's
targets (``targets.targets()``) for the rest: v_x at its loosest catalogue target (NRMS 3.5 %), roll
4 % and pitch 4.5 % NRMS, the tire forces F_x 3.5 %, F_y 9 %, F_z 3.5 % NRMS per wheel. A signal
whose truth stays below the protocol's excitation threshold over the window (roll 1°, pitch 0.5°, a
force 1 kN) has no meaningful NRMS and is not judged (reported as not excited). Scored over
t ≥ ``from_s`` only: what the start itself costs is the window's complement.

    from vehicle_rigs.output_bands import check_bands
    rows = check_bands(result, from_s=10.0)      # result: a rig run (plant.true_*, estimator.*)
    all(r.ok for r in rows if r.ok is not None)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehicle_estimator.vehicle_data_sheet import WHEELS

from .targets import LOAD_CHANGE_MASS_LIMIT_PERCENT, VY_RMS_BOUND_M_S

__all__ = ["OutputBand", "BandResult", "output_bands", "check_bands"]


@dataclass(frozen=True)
class OutputBand:
    output: str  # estimator output (and plant truth ``true_<output>``)
    measure: str  # "nrms_percent", "rms" (in the output's unit; angles in degrees) or "final_percent"
    limit: float
    source: str
    excitation: float = 0.0  # judged only where max |truth| over the window reaches this


@dataclass(frozen=True)
class BandResult:
    band: OutputBand
    value: float
    ok: bool | None  # None: not excited enough to be judged


def output_bands(flat_road: bool) -> list[OutputBand]:
    """The bands of every output (the module docstring); bank and grade by the road."""
    angle = 0.3 if flat_road else 0.5
    road = "flat 0.3°, graded or banked 0.5°"
    bands = [OutputBand("vx", "nrms_percent", 3.5, "catalogue M6, the loosest v_x target"),
             OutputBand("vy", "rms", VY_RMS_BOUND_M_S, "every run"),
             OutputBand("roll", "nrms_percent", 4.0, "catalogue M2", excitation=math.radians(1.0)),
             OutputBand("pitch", "nrms_percent", 4.5, "catalogue M1/M2", excitation=math.radians(0.5)),
             OutputBand("mass", "final_percent", LOAD_CHANGE_MASS_LIMIT_PERCENT, "the mass re-identified"),
             OutputBand("road_bank", "rms", angle, road),
             OutputBand("road_grade", "rms", angle, road)]
    for quantity, limit in (("fx", 3.5), ("fy", 9.0), ("fz", 3.5)):
        bands += [OutputBand(f"{quantity}_{w}", "nrms_percent", limit, "catalogue M2-M4", excitation=1000.0)
                  for w in WHEELS]
    return bands


def _is_angle(name: str) -> bool:
    return name in ("roll", "pitch", "road_bank", "road_grade")


def check_bands(result: dict[str, np.ndarray], from_s: float = 10.0) -> list[BandResult]:
    """Each output of a rig run (``plant.true_<name>``, ``estimator.<name>``, ``time``) over
    t ≥ ``from_s`` against its band; the road is flat when its true bank and grade are 0 there."""
    window = result["time"] >= from_s
    if not window.any():
        raise ValueError(f"the run ends before t = {from_s} s")
    flat = all(float(np.max(np.abs(result[f"plant.true_{q}"][window]))) < 1e-6 for q in ("road_bank", "road_grade"))
    out = []
    for band in output_bands(flat):
        truth = result[f"plant.true_{band.output}"][window]
        estimate = result[f"estimator.{band.output}"][window]
        if band.measure == "final_percent":
            value = 100.0 * abs(float(estimate[-1]) - float(truth[-1])) / abs(float(truth[-1]))
        else:
            rms = float(np.sqrt(np.mean((estimate - truth) ** 2)))
            peak = float(np.max(np.abs(truth)))
            if band.excitation > 0.0 and peak < band.excitation:  # its RMS, not judged
                out.append(BandResult(band, math.degrees(rms) if _is_angle(band.output) else rms, None))
                continue
            value = 100.0 * rms / peak if band.measure == "nrms_percent" else (
                math.degrees(rms) if _is_angle(band.output) else rms)
        out.append(BandResult(band, value, bool(value <= band.limit)))
    return out
