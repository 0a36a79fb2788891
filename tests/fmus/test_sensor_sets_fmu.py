"""A car's own sensor set through the estimator FMU, as a user declares it (``<input>_available``):
the inputs it lacks carry garbage and must be ignored, never flagged, never make an output
non-finite, and the estimates that need them say so in their σ."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator.interface import INPUT_NAMES, WHEELS
from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.fmu_runner import FmuInstance
from vehicle_rigs.sensor_sets import SENSOR_SETS

FMU = "IntegratedEstimatorFmu.fmu"
REALS = ("vx", "vy", "roll", "pitch", "mass", "mass_std", "road_grade", "road_grade_std",
         *(f"fx_{w}" for w in WHEELS), *(f"fx_{w}_std" for w in WHEELS))
FLAGS = ("mass_converged", "estimate_degraded")
DT = 0.005


@pytest.fixture(scope="module")
def recorded():
    """10 s of M5: the slalom, then braking on the front wheels only (the layout does not say so)."""
    m5 = MANEUVERS["M5"]
    return run_maneuver(replace(m5, duration_s=10.0, driver=replace(m5.driver, brake_events="7:10:1500:0")), dt=DT)


def run(fmu_dir, record: dict, sensor_set: str, garbage: float = math.nan) -> dict[str, np.ndarray]:
    lacking = {name.removesuffix("_available") for name in SENSOR_SETS[sensor_set]}
    fmu = FmuInstance(fmu_dir / FMU, f"sensor_set_{sensor_set}")
    try:
        fmu.initialize(dict(SENSOR_SETS[sensor_set]))
        in_vr, real_vr, flag_vr = fmu.vr(list(INPUT_NAMES)), fmu.vr(list(REALS)), fmu.vr(list(FLAGS))
        fault_vr = fmu.vr(["input_fault", "input_implausible"])
        rows: dict[str, list] = {name: [] for name in (*REALS, *FLAGS, "input_fault", "input_implausible", "all")}
        all_vr = fmu.vr([v.name for v in fmu.description.modelVariables if v.causality == "output"
                         and v.type == "Real"])
        for k in range(len(record["time"]) - 1):
            values = [garbage if name in lacking else float(record[f"meas_{name}"][k]) for name in INPUT_NAMES]
            fmu.slave.setReal(in_vr, values)
            fmu.slave.doStep(k * DT, DT)
            for name, value in zip(REALS, fmu.slave.getReal(real_vr)):
                rows[name].append(value)
            for name, value in zip(FLAGS, fmu.slave.getBoolean(flag_vr)):
                rows[name].append(value)
            fault, implausible = fmu.slave.getInteger(fault_vr)
            rows["input_fault"].append(fault)
            rows["input_implausible"].append(implausible)
            rows["all"].append(all(math.isfinite(v) for v in fmu.slave.getReal(all_vr)))
        return {name: np.asarray(values) for name, values in rows.items()}
    finally:
        fmu.close()


def check_ignored_and_finite(out: dict[str, np.ndarray]) -> None:
    for name in REALS:
        assert np.all(np.isfinite(out[name])), name
    assert np.all(out["input_fault"] == 0)
    assert np.all(out["input_implausible"] == 0)
    assert not np.any(out["estimate_degraded"])
    assert np.all(out["all"])


def total_fx_nrms(out, record) -> float:
    truth = sum(record[f"fx_{w}"][1:] for w in WHEELS)
    estimate = sum(out[f"fx_{w}"] for w in WHEELS)
    return float(np.sqrt(np.mean((estimate - truth) ** 2)) / np.max(np.abs(truth)))


def test_no_wheel_torques(fmu_dir, recorded):
    out = run(fmu_dir, recorded, "no_torque")
    check_ignored_and_finite(out)
    sheet = VehicleModelParameters()
    # the mass stays the data sheet's, with its σ, and never converges
    assert np.all(out["mass"] == sheet.mass_kg)
    assert np.allclose(out["mass_std"], 0.10 * sheet.mass_kg)
    assert not np.any(out["mass_converged"])
    # the total F_x from the measured acceleration; each wheel's σ covers its split
    assert total_fx_nrms(out, recorded) <= 0.10
    skip = int(1.0 / DT)
    covered = [np.abs(out[f"fx_{w}"][skip:] - recorded[f"fx_{w}"][1 + skip:]) <= 2.0 * out[f"fx_{w}_std"][skip:]
               for w in WHEELS]
    assert np.mean(covered) >= 0.85
    # braking on the front wheels only: their slip, not the brake balance, splits the force
    braking = (recorded["time"][1:] > 8.0) & (recorded["time"][1:] < 9.5)
    front = np.mean(out["fx_fl"][braking] + out["fx_fr"][braking])
    total = np.mean(sum(out[f"fx_{w}"][braking] for w in WHEELS))
    assert front / total > 0.8


def test_can_only(fmu_dir, recorded):
    """Wheel speeds, steering, yaw rate and a_y: no a_x, a_z, roll or pitch rate, no torques."""
    out = run(fmu_dir, recorded, "can_only", garbage=1e9)
    check_ignored_and_finite(out)
    assert np.sqrt(np.mean((out["vy"] - recorded["vy"][1:]) ** 2)) <= 0.10
    assert np.sqrt(np.mean((out["vx"] - recorded["vx"][1:]) ** 2)) <= 0.3
    # the grade cannot be seen without a_x: its σ is the road's own spread
    assert np.all(out["road_grade_std"] >= 0.04)


def test_no_roll_or_pitch_rate(fmu_dir, recorded):
    out = run(fmu_dir, recorded, "no_body_rates")
    check_ignored_and_finite(out)
    skip = int(1.0 / DT)
    for angle in ("roll", "pitch"):
        assert np.sqrt(np.mean((out[angle][skip:] - recorded[angle][1 + skip:]) ** 2)) <= 0.01, angle
    assert np.sqrt(np.mean((out["vy"] - recorded["vy"][1:]) ** 2)) <= 0.10
