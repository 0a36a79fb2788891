"""Run a maneuver on the plant library directly (no FMI): driver → vehicle → sensors.

The stepping order is the one the FMU rigs use: in each communication step the driver acts on the
truth of the previous step, the plant integrates with the driver's command held, and the sensors
sample the new state. Used by tests and for tuning the catalogue; the FMU rigs must reproduce it.
"""

from __future__ import annotations

import numpy as np

from vehicle_common.units import SAMPLE_TIME_S

from .driver import ManeuverDriver
from .gnss import GNSS_OUTPUTS, GnssReceiver
from .interface import TRUTH
from .maneuvers import Maneuver
from .parameters import payload_case
from .sensors import SensorModel
from .vehicle import VehicleInputs, VehicleModel

__all__ = ["build_plant", "run_maneuver"]


def build_plant(m: Maneuver, max_substep_s: float = 2.5e-3) -> VehicleModel:
    return VehicleModel(
        m.vehicle_parameters(), m.road(), payload_case(m.payload),
        max_substep_s=max_substep_s, initial_speed_m_s=m.initial_speed_m_s, load_change=m.load_change(),
    )


def run_maneuver(m: Maneuver, dt: float = SAMPLE_TIME_S, max_substep_s: float = 2.5e-3) -> dict[str, np.ndarray]:
    """Simulate ``m`` and return time series of truth and measurements (name → array): the
    interface's truth outputs without their ``true_`` prefix, ``meas_<name>`` (the GNSS receiver's
    ``meas_gnss_*`` among them, all 0 for a maneuver without one) and ``time``."""
    truth_fields = [(c.name.removeprefix("true_"), c.source, c.index) for c in TRUTH]
    plant = build_plant(m, max_substep_s)
    driver = ManeuverDriver(m.driver)
    sensors = SensorModel(m.sensors)
    sensors.reset(plant.truth)
    receiver = GnssReceiver(m.gnss)
    n = int(round(m.duration_s / dt))
    rows: dict[str, list[float]] = {}

    def record(t: float, truth, meas) -> None:
        rows.setdefault("time", []).append(t)
        for key, attribute, index in truth_fields:
            value = getattr(truth, attribute)
            rows.setdefault(key, []).append(float(value if index is None else value[index]))
        for key, value in meas.items():
            rows.setdefault(f"meas_{key}", []).append(value)
        gnss = receiver.step(t, truth.vx, truth.vy, truth.yaw_rate, truth.heading, truth.road_grade,
                                    truth.angular_rate[0], truth.angular_rate[1])
        for key in GNSS_OUTPUTS:
            rows.setdefault(f"meas_{key}", []).append(gnss[key])

    truth = plant.truth
    record(0.0, truth, sensors.measurement)
    for k in range(n):
        t = k * dt
        cmd = driver.step(t, dt, truth.vx, truth.heading, truth.position_y, truth.omega)
        truth = plant.step(VehicleInputs(cmd.steering_wheel_angle, cmd.drive_torque, cmd.brake_torque), dt)
        meas = sensors.sample(truth, dt, cmd.steering_wheel_angle)
        record(t + dt, truth, meas)
    return {key: np.asarray(values, dtype=float) for key, values in rows.items()}
