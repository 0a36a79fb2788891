"""Maneuver-driver FMU (FMI 2.0 co-simulation): a thin wrapper of ``vehicle_plant.driver``.

It reads the plant's true speed, heading and lateral position and commands the steering-wheel
angle and per-wheel drive and brake torques. The maneuver is entirely in its parameters (steering
profile, speed profile, brake events, launch torque), so a rig is data. A malformed parameter
makes ``fmi2ExitInitializationMode`` return fmi2Error naming it; a non-finite input refuses the
step (fmi2Discard). Its library is packed as ``maneuver_driver_fmu_lib``, a name no other FMU uses.
"""

from __future__ import annotations

from dataclasses import fields

from maneuver_driver_fmu_lib.driver import DriverParameters, ManeuverDriver
from maneuver_driver_fmu_lib.fmu_support import AUTO, Slave, String, unit_from_name
from maneuver_driver_fmu_lib.interface import DRIVER_COMMANDS, DRIVER_DESCRIPTIONS, DRIVER_FEEDBACK


class ManeuverDriverFmu(Slave):
    description = "Robot driver: steering profiles, PI speed tracking, brake events and launch"

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        defaults = DriverParameters()
        for f in fields(DriverParameters):
            value = getattr(defaults, f.name)
            if isinstance(value, str):
                self.other(String, f.name, value, DRIVER_DESCRIPTIONS[f.name], "parameter")
            else:
                self.real(f.name, value, unit_from_name(f.name), DRIVER_DESCRIPTIONS[f.name], "parameter")
        # Inputs and outputs: the interface tables (vehicle_plant.interface).
        self._inputs = [c.name for c, _ in DRIVER_FEEDBACK]
        for c, _ in DRIVER_FEEDBACK:
            self.real(c.name, 0.0, c.unit, c.description, "input", display_unit=_display(c.name))
        for c in DRIVER_COMMANDS:
            self.real(c.name, 0.0, c.unit, c.description, "output")
        self.driver: ManeuverDriver | None = None

    def initialize(self) -> None:
        self.driver = ManeuverDriver(DriverParameters(**{f.name: self.values[f.name]
                                                         for f in fields(DriverParameters)}))

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.refuse_nonfinite_inputs(current_time, self._inputs):
            return False
        v = self.values
        # The command is for the step that starts now; it is published at the step's end, where
        # a Gauss-Seidel master reads it before stepping the plant over the same interval.
        x = [v[name] for name in self._inputs]  # DRIVER_FEEDBACK's order: vx, yaw, y, four wheel speeds
        cmd = self.driver.step(current_time, step_size, x[0], x[1], x[2], tuple(x[3:7]))
        for c in DRIVER_COMMANDS:
            value = getattr(cmd, c.source)
            v[c.name] = value if c.index is None else value[c.index]
        return True


def _display(name: str) -> str | None:
    """Wheel spin speeds are shown in rad/s; other rates in deg/s, speeds in km/h."""
    return None if "omega" in name else AUTO
