"""Run the driver and plant FMUs together through fmpy, as a user's master would.

Stepping order (Gauss-Seidel, fixed step): in each communication step the driver FMU steps first
on the plant's outputs at t and its command is fed to the plant, which then steps over [t, t+dt].
This is the order ``vehicle_plant.simulation.run_maneuver`` uses, so both give identical results.
"""

from __future__ import annotations

import ctypes
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)
from fmpy.logging import addLoggerProxy

from vehicle_plant.maneuvers import Maneuver
from vehicle_plant.parameters import WHEELS

__all__ = ["FmuInstance", "run_plant_rig", "DEFAULT_FMU_DIR"]

DEFAULT_FMU_DIR = Path(__file__).resolve().parents[2] / "plant_fmus"

DRIVER_TO_PLANT = ["steering_wheel_angle"] + [f"{k}_torque_{w}" for k in ("drive", "brake") for w in WHEELS]
PLANT_TO_DRIVER = {"vx": "true_vx", "yaw_angle": "true_heading", "lateral_position": "true_position_y"}


@dataclass
class FmuInstance:
    """An extracted, instantiated FMU with name-based access to its variables."""

    path: Path
    name: str
    echo_log: bool = False  # also print the FMU's log messages

    def __post_init__(self) -> None:
        if not Path(self.path).is_file():
            raise FileNotFoundError(f"FMU not found: {self.path} (run `python build_fmu.py`)")
        self.description = read_model_description(str(self.path))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.unzipdir = extract(str(self.path))
        self.slave = FMU2Slave(
            guid=self.description.guid, unzipDirectory=self.unzipdir,
            modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=self.name,
        )
        self.messages: list[tuple[int, str]] = []  # (FMI status, message) from the FMU's logger
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self._callbacks))
        self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)

    def _log(self, component, instance_name, status, category, message) -> None:
        text = message.decode("utf-8", "replace")
        self.messages.append((int(status), text))
        if self.echo_log:
            print(f"[{self.name}] {text}")

    def errors(self) -> str:
        """Every error message the FMU logged, one per line."""
        return "\n".join(text for status, text in self.messages if status >= 3)

    def vr(self, names: list[str]) -> list[int]:
        try:
            return [self.variables[n].valueReference for n in names]
        except KeyError as error:
            raise KeyError(f"{self.path.name} has no variable {error.args[0]!r}") from None

    def set(self, values: dict) -> None:
        """Set variables by name, each with the FMI type its declaration has."""
        for name, value in values.items():
            var = self.variables.get(name)
            if var is None:
                raise KeyError(f"{self.path.name} has no variable {name!r}")
            if var.type == "Real":
                self.slave.setReal([var.valueReference], [float(value)])
            elif var.type == "Integer":
                self.slave.setInteger([var.valueReference], [int(value)])
            elif var.type == "Boolean":
                self.slave.setBoolean([var.valueReference], [bool(value)])
            else:
                self.slave.setString([var.valueReference], [str(value)])

    def initialize(self, parameters: dict, start_time: float = 0.0) -> None:
        self.slave.setupExperiment(startTime=start_time)
        self.slave.enterInitializationMode()
        self.set(parameters)
        self.slave.exitInitializationMode()
        if self.errors():  # our slaves report invalid parameters by logging (see fmu_support)
            raise ValueError(f"{self.path.name} ({self.name}) failed to initialise: {self.errors()}")

    def close(self) -> None:
        try:
            self.slave.terminate()
        finally:
            # Free the instance but keep the shared library loaded: unloading a pythonfmu binary
            # (fmpy's freeInstance does dlclose) corrupts the heap of the hosting interpreter and
            # aborts it at exit ("corrupted double-linked list", measured with pythonfmu 0.7.0).
            self.slave.fmi2FreeInstance(self.slave.component)
            shutil.rmtree(self.unzipdir, ignore_errors=True)


def run_plant_rig(
    m: Maneuver, fmu_dir: Path = DEFAULT_FMU_DIR, dt: float = 0.005, record: list[str] | None = None
) -> dict[str, np.ndarray]:
    """Simulate maneuver ``m`` with the driver and plant FMUs; return recorded plant outputs."""
    fmu_dir = Path(fmu_dir)
    driver = FmuInstance(fmu_dir / "ManeuverDriverFmu.fmu", f"driver_{m.id}")
    plant = FmuInstance(fmu_dir / "VehiclePlant.fmu", f"plant_{m.id}")
    try:
        driver.initialize(m.driver_parameters())
        plant.initialize(m.plant_parameters())
        outputs = record or [v.name for v in plant.description.modelVariables
                             if v.causality == "output" and v.type == "Real"]
        out_vr = plant.vr(outputs)
        cmd_vr_driver = driver.vr(DRIVER_TO_PLANT)
        cmd_vr_plant = plant.vr(DRIVER_TO_PLANT)
        fb_vr_plant = plant.vr(list(PLANT_TO_DRIVER.values()))
        fb_vr_driver = driver.vr(list(PLANT_TO_DRIVER))
        n = int(round(m.duration_s / dt))
        data = np.empty((n + 1, len(outputs)))
        data[0] = plant.slave.getReal(out_vr)
        t = 0.0
        for k in range(n):
            driver.slave.setReal(fb_vr_driver, plant.slave.getReal(fb_vr_plant))
            driver.slave.doStep(t, dt)
            plant.slave.setReal(cmd_vr_plant, driver.slave.getReal(cmd_vr_driver))
            plant.slave.doStep(t, dt)
            data[k + 1] = plant.slave.getReal(out_vr)
            t = (k + 1) * dt
        result = {name: data[:, j] for j, name in enumerate(outputs)}
        result["time"] = np.arange(n + 1) * dt
        return result
    finally:
        driver.close()
        plant.close()
