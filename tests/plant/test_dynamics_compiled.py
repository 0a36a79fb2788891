"""The plant's compiled kernels (vehicle_plant.dynamics) against the same code interpreted.

The interpreted run (NUMBA_DISABLE_JIT=1, in a subprocess) is the reference: numba must not change
a single number of the truth — on a banked, graded μ-split road, through steering, wheel spin,
brake lock and release.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from vehicle_plant import dynamics

SCENARIO = r"""
import json, math
from vehicle_plant.parameters import SUV_EQUINOX
from vehicle_plant.road import Road
from vehicle_plant.vehicle import VehicleInputs, VehicleModel

road = Road.from_text(bank="0:0, 5:0.05, 15:-0.03", grade="0:0.02, 10:-0.04", mu="0.9",
                      mu_right="0:0.25, 12:0.6")
model = VehicleModel(SUV_EQUINOX, road, initial_speed_m_s=8.0)
rows = []
for k in range(260):
    t = k * 0.005
    if t < 0.4:    # steer into a curve and drive hard: the right wheels spin on the low-mu patch
        inputs = VehicleInputs(1.2 * math.sin(6.0 * t), (1500.0, 1500.0, 0.0, 0.0), (0.0,) * 4)
    elif t < 1.0:  # brake hard: the wheels lock on the slippery side
        inputs = VehicleInputs(0.3, (0.0,) * 4, (2500.0, 2500.0, 1500.0, 1500.0))
    else:          # release and drive off again: the locks break free
        inputs = VehicleInputs(-0.4, (400.0,) * 4, (0.0,) * 4)
    truth = model.step(inputs, 0.005)
    rows.append([truth.vx, truth.vy, truth.yaw_rate, truth.roll, truth.pitch, *truth.fx, *truth.fy, *truth.fz,
                 *truth.omega, *truth.specific_force, *truth.angular_rate, *truth.long_slip, *truth.slip_angle,
                 *truth.rolling_radius, *truth.wheel_torque, *map(float, truth.wheel_locked), *truth.mu,
                 truth.road_bank, truth.road_grade, truth.distance])
print(json.dumps([model.state.tolist(), rows]))
"""


def _run(disable_jit: bool) -> tuple[list[float], list[list[float]]]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    if disable_jit:
        env["NUMBA_DISABLE_JIT"] = "1"
    out = subprocess.run([sys.executable, "-c", SCENARIO], env=env, check=True, capture_output=True, text=True)
    return tuple(json.loads(out.stdout))


@pytest.mark.skipif(not dynamics.JIT, reason="numba not installed or disabled: nothing compiled to compare")
def test_compiled_plant_reproduces_the_interpreted_kernels_bit_for_bit():
    compiled_state, compiled = _run(disable_jit=False)
    reference_state, reference = _run(disable_jit=True)
    assert len(compiled) == len(reference) == 260
    locked = [row[-11:-7] for row in reference]
    assert any(any(r) for r in locked) and not any(locked[-1]), "the scenario must lock and release a wheel"
    assert max(abs(kappa) for row in reference[:80] for kappa in row[27:31]) > 0.3, "the scenario must spin a wheel"
    assert compiled_state == reference_state
    for k, (a, b) in enumerate(zip(compiled, reference)):
        assert a == b, f"step {k}: compiled truth differs from the interpreted kernels"


def test_the_kernels_are_compiled_when_numba_is_installed():
    pytest.importorskip("numba")
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        pytest.skip("NUMBA_DISABLE_JIT set")
    assert dynamics.JIT and type(dynamics.step).__name__ == "CPUDispatcher"
