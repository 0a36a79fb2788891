"""FMU state (canGetAndSetFMUstate, canSerializeFMUstate) through fmpy, as a user's master uses it
for rollback and for checkpoints: save at 10 s, run to 20 s, restore, re-run — bit-identical; a
serialised state restored into a fresh instance continues bit-identically."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator.interface import INPUT_NAMES
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver
from vehicle_rigs.fmu_runner import ESTIMATOR_OUTPUTS, FmuInstance

DT = 0.005


@pytest.fixture(scope="module")
def m3_20s():
    r = run_maneuver(replace(MANEUVERS["M3"], duration_s=20.0), dt=DT)
    return np.column_stack([r[f"meas_{n}"] for n in INPUT_NAMES]), r


def _run(fmu: FmuInstance, rows: np.ndarray, first_step: int) -> np.ndarray:
    in_vr, out_vr = fmu.vr(list(INPUT_NAMES)), fmu.vr(ESTIMATOR_OUTPUTS)
    out = []
    for k, row in enumerate(rows, start=first_step):
        fmu.slave.setReal(in_vr, [float(x) for x in row])
        fmu.slave.doStep(k * DT, DT)
        out.append(fmu.slave.getReal(out_vr))
    return np.array(out)


def test_estimator_state_restores_bit_for_bit(fmu_dir, m3_20s):
    rows, truth = m3_20s
    half = 2000  # 10 s
    fmu = FmuInstance(fmu_dir / "IntegratedEstimatorFmu.fmu", "state_a")
    fresh = FmuInstance(fmu_dir / "IntegratedEstimatorFmu.fmu", "state_b")
    try:
        fmu.initialize({})
        _run(fmu, rows[:half], 0)
        vx_at_10 = fmu.slave.getReal(fmu.vr(["vx"]))[0]
        assert vx_at_10 == pytest.approx(truth["vx"][half], abs=0.3)  # a state worth restoring
        saved = fmu.slave.getFMUstate()
        first = _run(fmu, rows[half:], half)
        fmu.slave.setFMUstate(saved)
        assert fmu.slave.getReal(fmu.vr(["vx"]))[0] == vx_at_10  # the probe: read 0.017 before
        again = _run(fmu, rows[half:], half)
        assert np.array_equal(first, again)

        data = fmu.slave.serializeFMUstate(saved)
        assert isinstance(data, bytes) and len(data) > 1000
        fresh.initialize({})
        state = fresh.slave.deSerializeFMUstate(data)
        fresh.slave.setFMUstate(state)
        elsewhere = _run(fresh, rows[half:], half)
        assert np.array_equal(first, elsewhere)
        fresh.slave.freeFMUstate(state)
        fmu.slave.freeFMUstate(saved)
    finally:
        fmu.close()
        fresh.close()


def test_state_from_before_initialisation_restores_that_mode(fmu_dir):
    """A state saved in initialization mode brings the instance back to it (parameters settable)."""
    fmu = FmuInstance(fmu_dir / "IntegratedEstimatorFmu.fmu", "state_init")
    try:
        fmu.slave.setupExperiment(startTime=0.0)
        fmu.slave.enterInitializationMode()
        saved = fmu.slave.getFMUstate()
        fmu.slave.exitInitializationMode()
        fmu.slave.doStep(0.0, DT)
        fmu.slave.setFMUstate(saved)
        fmu.set({"mass_kg": 2100.0})  # allowed again: initialization mode
        fmu.slave.exitInitializationMode()
        assert fmu.slave.getReal(fmu.vr(["mass"]))[0] == 2100.0
        fmu.initialized = True
    finally:
        fmu.close()


def test_plant_state_restores_bit_for_bit(fmu_dir):
    plant = FmuInstance(fmu_dir / "VehiclePlant.fmu", "plant_state")
    fresh = FmuInstance(fmu_dir / "VehiclePlant.fmu", "plant_state_fresh")
    try:
        params = MANEUVERS["M3"].plant_parameters()
        plant.initialize(params)
        inputs = plant.vr(["steering_wheel_angle", "drive_torque_fl", "drive_torque_fr", "drive_torque_rl",
                           "drive_torque_rr"])
        outputs = plant.vr([v.name for v in plant.description.modelVariables
                            if v.causality == "output" and v.type == "Real"])

        def run(instance, start, steps):
            out = []
            for k in range(start, start + steps):
                instance.slave.setReal(inputs, [0.6 * np.sin(0.002 * k), 200.0, 200.0, 200.0, 200.0])
                instance.slave.doStep(k * DT, DT)
                out.append(instance.slave.getReal(outputs))
            return np.array(out)

        run(plant, 0, 1000)
        saved = plant.slave.getFMUstate()
        first = run(plant, 1000, 600)
        plant.slave.setFMUstate(saved)
        assert np.array_equal(first, run(plant, 1000, 600))  # sensor noise generator included
        fresh.initialize(params)
        fresh.slave.setFMUstate(fresh.slave.deSerializeFMUstate(plant.slave.serializeFMUstate(saved)))
        assert np.array_equal(first, run(fresh, 1000, 600))
    finally:
        plant.close()
        fresh.close()
