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


def _forged(guid: str, payload: bytes, version: int = 2) -> bytes:
    """A state file as a forger writes it: the right magic, format, GUID and SHA-256 of its payload
    (all public knowledge), any payload."""
    import hashlib
    import struct

    header = b"VEFMU-STATE" + struct.pack("=H", version) + guid.encode("ascii").ljust(64, b" ")
    return header + hashlib.sha256(payload).digest() + payload


class _Touch:
    """Unpickling this runs ``Path(marker).touch()``: what a forger would put in a pickle."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        import pathlib

        return (pathlib.Path.touch, (pathlib.Path(self.marker),))


def _with_attribute(tree: dict, name: str) -> bytes:
    """The state ``tree`` with an attribute ``name`` added to its first object."""
    import copy
    import json

    forged = copy.deepcopy(tree)
    slave = dict(forged["v"])["slave"]
    node = next(node for _, node in slave["v"] if isinstance(node, dict) and node.get("$") == "object")
    node["v"].insert(0, [name, 1])
    return json.dumps(forged).encode()


def test_a_forged_state_with_a_valid_header_and_hash_is_refused_and_runs_nothing(fmu_dir, tmp_path):
    import json
    import pickle

    from fmpy.fmi1 import FMICallException

    marker = tmp_path / "code_ran"
    fmu = FmuInstance(fmu_dir / "IntegratedEstimatorFmu.fmu", "forged")
    try:
        fmu.initialize({})
        guid = fmu.description.guid
        genuine = fmu.slave.serializeFMUstate(fmu.slave.getFMUstate())
        tree = json.loads(genuine[11 + 2 + 64 + 32:])
        package = next(c for _, v in tree["v"] if isinstance(v, dict) and v.get("$") == "dict"
                       for _, node in v["v"] if isinstance(node, dict) and node.get("$") == "object"
                       for c in [node["class"].split(".")[0]])

        def with_class(name: str) -> bytes:
            text = json.dumps(tree)
            first = next(node["class"] for _, v in tree["v"] if isinstance(v, dict) and v.get("$") == "dict"
                         for _, node in v["v"] if isinstance(node, dict) and node.get("$") == "object")
            return text.replace(json.dumps(first), json.dumps(name), 1).encode()

        pickled = {name: _Touch(str(marker)) for name in ("guid", "slave", "mode", "time", "start_time",
                                                          "last_successful_time", "parameters_set")}
        forgeries = {
            "a pickle in the current format": _forged(guid, pickle.dumps(pickled)),
            "a pickle in the old pickle format": _forged(guid, pickle.dumps(pickled), version=1),
            "a standard-library function as a class": _forged(guid, with_class("posix:system")),
            "a builtin as a class": _forged(guid, with_class("builtins:eval")),
            "this FMU's own function as a class": _forged(guid, with_class(f"{package}.flat_parameters:"
                                                                               "flat_parameters")),
            "a module never imported": _forged(guid, with_class(f"{package}_evil.module:Class")),
            "a dunder attribute": _forged(guid, _with_attribute(tree, "__class__")),
        }
        accepted = []
        for what, data in forgeries.items():
            try:
                fmu.slave.deSerializeFMUstate(data)
                accepted.append(what)
            except FMICallException:
                pass
            assert not marker.exists(), what
            assert any("refused" in text or "format" in text for _, text in fmu.messages[-2:]), what
        assert not accepted
        # The genuine state still restores the instance after every refusal.
        state = fmu.slave.deSerializeFMUstate(genuine)
        fmu.slave.setFMUstate(state)
        fmu.slave.freeFMUstate(state)
        fmu.slave.doStep(0.0, DT)
    finally:
        fmu.close()
    assert not marker.exists()
    assert json.loads(genuine[11 + 2 + 64 + 32:])  # the payload is plain JSON: numbers and names
