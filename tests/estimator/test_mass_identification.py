"""The mass identification (``mass_identification``, thesis 4.2.2): the mass and the a_x offset from F = m a."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_estimator.mass_identification import MassIdentification
from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

VEHICLE = VehicleModelParameters()


DT = 0.005


def test_mass_rls_recovers_known_mass_and_accelerometer_bias_and_converges():
    """Drive pulses (4 kN ± 2.5 kN) between coasting phases, accelerometer with a 0.1 m/s² bias:
    the coasting samples pin the intercept (the bias), the pulses the mass."""
    true_mass, bias = 2260.0, 0.1
    mass_id = MassIdentification(VEHICLE)
    rng = np.random.default_rng(2)
    v = VEHICLE
    vx = 5.0
    for k in range(int(12.0 / DT)):
        t = k * DT
        driving = (t % 3.0) < 2.0
        total = 4000.0 + 2500.0 * math.sin(2 * math.pi * 0.4 * t) if driving else 0.0
        fx = [0.3 * total, 0.3 * total, 0.2 * total, 0.2 * total]
        drag = 0.5 * v.air_density_kg_m3 * v.drag_area_m2 * vx * vx
        f_x = (total - drag) / true_mass + bias + rng.normal(0, 0.05)
        mass_id.step((f_x, 0.0), 0.0, 0.0, vx, fx, DT)
        vx += DT * (total - drag) / true_mass
    assert mass_id.mass == pytest.approx(true_mass, rel=0.01)
    assert mass_id.accel_bias == pytest.approx(bias, abs=0.02)
    assert mass_id.converged


def test_mass_rls_skips_force_transients():
    """A throttle release: the accelerometer drops at once, the force estimate (which
    differentiates the wheel speed through a filter) follows over 50 ms. Those samples say
    "a big force and no acceleration" and must not be learnt."""
    mass_id = MassIdentification(VEHICLE)
    for k in range(600):  # 6 ± 1 kN at 2000 kg
        force = 6000.0 + 1000.0 * math.sin(2 * math.pi * 0.5 * k * DT)
        mass_id.step((force / 2000.0, 0.0), 0.0, 0.0, 10.0, [force / 2, force / 2, 0.0, 0.0], DT)
    settled = mass_id.mass
    force = 6000.0 + 1000.0 * math.sin(2 * math.pi * 0.5 * 600 * DT)
    for k in range(10):
        lagging = force * (1.0 - k / 10.0)
        mass_id.step((0.0, 0.0), 0.0, 0.0, 10.0, [lagging / 2, lagging / 2, 0.0, 0.0], DT)
    assert mass_id.mass == pytest.approx(settled, rel=2e-3)
