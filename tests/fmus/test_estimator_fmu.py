"""The estimator FMU as a user drives it through fmpy."""

from __future__ import annotations

import math
import os
from dataclasses import replace

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.fmu_runner import ESTIMATOR_OUTPUTS, FmuInstance, run_estimator_rig

FMU = "IntegratedEstimatorFmu.fmu"
INTERFACE_OUTPUTS = set(ESTIMATOR_OUTPUTS) | {"mass_converged", "input_fault", "cornering_stiffness_valid",
                                          "road_friction_valid", "input_implausible", "estimate_degraded",
                                          "rolling_radius_valid", "heading_offset_valid", "ax_total_offset_valid",
                                          "gnss_in_use"} | {
    f"wheel_valid_{w}" for w in ("fl", "fr", "rl", "rr")}


@pytest.fixture(scope="module")
def recorded():
    """Sensor signals of 6 s of M3 (acceleration into the slalom) as an fmpy input array."""
    dt = 0.005
    r = run_maneuver(replace(MANEUVERS["M3"], duration_s=6.0), dt=dt)
    dtype = [("time", np.float64)] + [(n, np.float64) for n in INPUT_NAMES]
    signals = np.zeros(len(r["time"]), dtype=dtype)
    signals["time"] = r["time"]
    for n in INPUT_NAMES:
        signals[n] = r[f"meas_{n}"]
    return signals, r


def test_estimator_fmu_validates_with_the_spec_interface(fmu_dir):
    path = str(fmu_dir / FMU)
    assert validate_fmu(path) == []
    md = read_model_description(path)
    variables = {v.name: v for v in md.modelVariables}
    # the sensors' inputs and the optional GNSS receiver's, by the names other tools are fed by
    gnss = {"gnss_speed", "gnss_course", "gnss_vertical_velocity", "gnss_speed_accuracy", "gnss_solution_count",
            "gnss_heading", "gnss_heading_accuracy"}
    assert {n for n, v in variables.items() if v.causality == "input"} == set(INPUT_NAMES) | gnss
    assert variables["gnss_solution_count"].type == "Integer"
    assert variables["gnss_course"].unit == "rad" and variables["gnss_speed"].unit == "m/s"
    assert {n for n, v in variables.items() if v.causality == "output"} == INTERFACE_OUTPUTS
    assert variables["mass_converged"].type == "Boolean" and variables["input_fault"].type == "Integer"
    units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        if v.type == "Real":
            assert v.unit in units and v.description, v.name
    for name in ("mass_kg", "cog_to_front_axle_m", "roll_stiffness_n_m_per_rad", "fx_kp_n_m_s_per_rad", "fy_alpha",
                 "vx_alpha1_rad_s", "lugre_sigma0_per_m", "bank_kp_per_s", "mass_id_tolerance"):
        assert variables[name].causality == "parameter", name


def library_outputs(signals) -> dict[str, np.ndarray]:
    est = IntegratedEstimator()
    rows = [est.step(SensorSample.from_mapping({n: float(s[n]) for n in INPUT_NAMES}), 0.005).values()
            for s in signals[:-1]]
    return {name: np.array([row[name] for row in rows], dtype=float) for name in ESTIMATOR_OUTPUTS}


def test_simulate_fmu_from_another_directory(fmu_dir, recorded, tmp_path):
    """fmpy.simulate_fmu on recorded inputs, run from another working directory.

    fmpy interpolates the inputs at its own communication times, which differ from the recorded
    ones by rounding; the slip rules' thresholds turn such 1e-16 differences into different
    decisions after a while, so this run is compared with the library within tolerances (the
    exact comparison is ``test_fmu_equals_library_bit_for_bit``)."""
    signals, r = recorded
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        result = simulate_fmu(str(fmu_dir / FMU), stop_time=float(signals["time"][-1]), output_interval=0.005,
                              input=signals, output=ESTIMATOR_OUTPUTS + ["input_fault"])
    finally:
        os.chdir(cwd)
    library = library_outputs(signals)
    assert np.all(result["input_fault"] == 0)
    for name, tol in (("vx", 0.2), ("roll", 2e-3), ("fz_fl", 80.0), ("fy_rr", 150.0), ("mass", 30.0)):
        assert np.all(np.isfinite(result[name]))
        assert np.sqrt(np.mean((result[name][1:] - library[name]) ** 2)) < tol, name


def test_fmu_equals_library_bit_for_bit(fmu_dir, recorded):
    signals, _ = recorded
    rows, _ = run_instance(fmu_dir, "estimator_exact", signals)
    library = library_outputs(signals)
    for j, name in enumerate(ESTIMATOR_OUTPUTS):
        assert np.array_equal(rows[:, j], library[name]), name


def run_instance(fmu_dir, name, signals, parameters=None, dt=0.005, instance=None):
    fmu = instance or FmuInstance(fmu_dir / FMU, name)
    try:
        if instance is None:
            fmu.initialize(parameters or {})
        in_vr, out_vr = fmu.vr(list(INPUT_NAMES)), fmu.vr(ESTIMATOR_OUTPUTS)
        fault_vr = fmu.vr(["input_fault"])
        rows, faults = [], []
        stride = max(1, int(round(dt / 0.005)))
        for k in range(0, len(signals) - 1, stride):
            fmu.slave.setReal(in_vr, [float(signals[n][k]) for n in INPUT_NAMES])
            fmu.slave.doStep(k * 0.005, dt)
            rows.append(fmu.slave.getReal(out_vr))
            faults.append(fmu.slave.getInteger(fault_vr)[0])
        return np.array(rows), np.array(faults)
    finally:
        if instance is None:
            fmu.close()


def test_two_instances_are_independent(fmu_dir, recorded):
    signals, _ = recorded
    a = FmuInstance(fmu_dir / FMU, "estimator_a")
    b = FmuInstance(fmu_dir / FMU, "estimator_b")
    try:
        a.initialize({})
        b.initialize({"mass_kg": 2300.0})
        # Interleaved stepping in one process: each instance keeps its own state.
        in_vr, out_vr = a.vr(list(INPUT_NAMES)), a.vr(ESTIMATOR_OUTPUTS)
        rows_a, rows_b = [], []
        for k in range(len(signals) - 1):
            values = [float(signals[n][k]) for n in INPUT_NAMES]
            for fmu, rows in ((a, rows_a), (b, rows_b)):
                fmu.slave.setReal(in_vr, values)
                fmu.slave.doStep(k * 0.005, 0.005)
                rows.append(fmu.slave.getReal(out_vr))
    finally:
        a.close()
        b.close()
    alone_a, _ = run_instance(fmu_dir, "estimator_alone", signals)
    assert np.array_equal(np.array(rows_a), alone_a)
    assert not np.allclose(np.array(rows_b)[:, ESTIMATOR_OUTPUTS.index("fz_fl")], alone_a[:, 8])


def test_reset_and_rerun_is_identical(fmu_dir, recorded):
    signals, _ = recorded
    fmu = FmuInstance(fmu_dir / FMU, "estimator_reset")
    try:
        fmu.initialize({})
        first, _ = run_instance(fmu_dir, "", signals, instance=fmu)
        fmu.slave.reset()
        fmu.initialize({})
        second, _ = run_instance(fmu_dir, "", signals, instance=fmu)
    finally:
        fmu.close()
    assert np.array_equal(first, second)


@pytest.mark.parametrize("dt, sample_time", [(0.001, 0.001), (0.005, None), (0.01, None), (0.01, 0.01)])
def test_step_sizes(fmu_dir, dt, sample_time):
    """Sample times other than 5 ms, and 10 ms communication steps sub-stepped at 5 ms."""
    m = replace(MANEUVERS["M3"], duration_s=6.0)
    r = run_maneuver(m, dt=dt)
    fmu = FmuInstance(fmu_dir / FMU, f"estimator_dt_{dt}")
    try:
        fmu.initialize({} if sample_time is None else {"sample_time_s": sample_time})
        in_vr, out_vr = fmu.vr(list(INPUT_NAMES)), fmu.vr(["vx", "fz_fl"])
        out = []
        for k in range(len(r["time"]) - 1):
            fmu.slave.setReal(in_vr, [float(r[f"meas_{n}"][k]) for n in INPUT_NAMES])
            fmu.slave.doStep(k * dt, dt)
            out.append(fmu.slave.getReal(out_vr))
    finally:
        fmu.close()
    out = np.array(out)
    late = r["time"][:-1] > 3.0
    assert np.all(np.isfinite(out))
    assert np.sqrt(np.mean((out[late, 0] - r["vx"][:-1][late]) ** 2)) < 0.3


def test_a_long_communication_step_is_sub_stepped_on_held_inputs(fmu_dir, recorded):
    """h = 1 s is 200 estimator samples on the held inputs: the same outputs, bit for bit, as 200
    steps of 5 ms with the inputs unchanged (it pinned the outputs at their clamps before)."""
    signals, _ = recorded
    row = [float(signals[n][600]) for n in INPUT_NAMES]
    results = []
    for steps, h in ((1, 1.0), (200, 0.005)):
        fmu = FmuInstance(fmu_dir / FMU, f"estimator_h_{h}")
        try:
            fmu.initialize({})
            in_vr, out_vr = fmu.vr(list(INPUT_NAMES)), fmu.vr(ESTIMATOR_OUTPUTS)
            fmu.slave.setReal(in_vr, row)
            for k in range(steps):
                fmu.slave.doStep(k * h, h)
            results.append(fmu.slave.getReal(out_vr))
        finally:
            fmu.close()
    assert results[0] == results[1]


@pytest.mark.parametrize("name, value, pattern", [
    ("mass_kg", -1.0, r"mass_kg=-1.0 outside allowed range \[100.0, 20000.0\]"),
    ("fx_kp_ratio", 1.5, "fx_kp_ratio"),
    ("fy_alpha", 2.0, r"fy_alpha=2.0 outside allowed range \[0.0001, 1.0\]"),
    ("imu_position_x_m", 4.0, r"imu_position_x_m=4.0 outside allowed range \[-3.0, 3.0\]"),
    ("imu_mounting_yaw_rad", 4.0, r"imu_mounting_yaw_rad=4.0 outside allowed range \[-3.14159"),
    ("imu_mounting_pitch_rad", -2.0, r"imu_mounting_pitch_rad=-2.0 outside allowed range \[-1.5707"),
    ("pitch_trim_max_rad", 0.6, r"trim_max_rad=0.6 outside allowed range \[0.0, 0.5\]"),
    ("gyro_cal_reject_rad_s", -0.01, r"reject_rad_s=-0.01 outside allowed range \[0.0, 1.0\]"),
])
def test_invalid_parameter_fails_initialisation_with_its_name(fmu_dir, name, value, pattern):
    fmu = FmuInstance(fmu_dir / FMU, "estimator_bad")
    try:
        with pytest.raises(ValueError, match=pattern):
            fmu.initialize({name: value})
        with pytest.raises(Exception, match="fmi2DoStep"):
            fmu.slave.doStep(0.0, 0.005)
    finally:
        fmu.close()


def test_nan_input_gives_finite_outputs_and_a_fault_bit(fmu_dir, recorded):
    signals, _ = recorded
    bad = signals.copy()
    bad["yaw_rate"][400:500] = math.nan
    bad["omega_rl"][600:650] = math.inf
    rows, faults = run_instance(fmu_dir, "estimator_nan", bad)
    assert np.all(np.isfinite(rows))
    yaw_bit, omega_bit = 1 << INPUT_NAMES.index("yaw_rate"), 1 << INPUT_NAMES.index("omega_rl")
    assert np.all(faults[400:500] & yaw_bit) and not np.any(faults[:400] & yaw_bit)
    assert np.all(faults[600:650] & omega_bit) and not np.any(faults[650:] & omega_bit)


def test_driver_plant_and_estimator_fmus_side_by_side(fmu_dir):
    r = run_estimator_rig(replace(MANEUVERS["M3"], duration_s=8.0), fmu_dir)
    assert all(np.all(np.isfinite(v)) for v in r.values())
    late = r["time"] > 3.0
    assert np.sqrt(np.mean((r["est_vx"] - r["true_vx"])[late] ** 2)) < 0.3
    assert abs(r["est_fz_fl"][late] - r["true_fz_fl"][late]).mean() < 0.05 * r["true_fz_fl"].max()
