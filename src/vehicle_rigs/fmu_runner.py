"""Run the driver and plant FMUs together through fmpy, as a user's master would.

Stepping order (Gauss-Seidel, fixed step): in each communication step the driver FMU steps first
on the plant's outputs at t and its command is fed to the plant, which then steps over [t, t+dt].
This is the order ``vehicle_plant.simulation.run_maneuver`` uses, so both give identical results.
"""

from __future__ import annotations

import ctypes
import hashlib
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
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

from vehicle_common.units import SAMPLE_TIME_S
from vehicle_estimator.interface import GNSS_INPUTS, INPUT_NAMES, REAL_OUTPUT_NAMES
from vehicle_plant.interface import DRIVER_COMMANDS, DRIVER_FEEDBACK
from vehicle_plant.maneuvers import Maneuver

__all__ = ["FmuInstance", "run_plant_rig", "run_estimator_rig", "DEFAULT_FMU_DIR", "ESTIMATOR_INPUTS",
           "ESTIMATOR_OUTPUTS"]

DEFAULT_FMU_DIR = Path("plant_fmus")  # where `vehicle-rigs build` puts the FMUs: relative to the working folder

# Connections, from the interface tables of vehicle_plant.interface and vehicle_estimator.interface.
DRIVER_TO_PLANT = [c.name for c in DRIVER_COMMANDS]
PLANT_TO_DRIVER = {c.name: truth for c, truth in DRIVER_FEEDBACK}
ESTIMATOR_INPUTS = list(INPUT_NAMES)  # fed from the plant's meas_<name>
# the GNSS receiver's, Real and Integer (a plant without one publishes a solution count of 0)
GNSS_REAL_INPUTS = [s.name for s in GNSS_INPUTS if s.type == "Real"]
GNSS_INTEGER_INPUTS = [s.name for s in GNSS_INPUTS if s.type == "Integer"]
ESTIMATOR_OUTPUTS = list(REAL_OUTPUT_NAMES)


_EXTRACTED: dict[str, tempfile.TemporaryDirectory] = {}


def _extracted(path: Path) -> str:
    """One extraction per distinct FMU (by content) for the whole process.

    The binaries stay loaded after their instances are freed (see ``close``), so every extraction
    of the same FMU to a new folder would load another copy of its shared library; reusing one
    folder per FMU content makes every later load the same, already loaded library.
    """
    digest = hashlib.sha1(path.read_bytes()).hexdigest()
    if digest not in _EXTRACTED:
        folder = tempfile.TemporaryDirectory(prefix=f"fmu_{path.stem}_")
        extract(str(path), folder.name)
        _EXTRACTED[digest] = folder
    return _EXTRACTED[digest].name


@dataclass
class FmuInstance:
    """An extracted, instantiated FMU with name-based access to its variables."""

    path: Path
    name: str
    echo_log: bool = False  # also print the FMU's log messages

    def __post_init__(self) -> None:
        if not Path(self.path).is_file():
            raise FileNotFoundError(f"FMU not found: {self.path} (run `vehicle-rigs build`)")
        self.description = read_model_description(str(self.path))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.unzipdir = _extracted(Path(self.path))
        self.slave = FMU2Slave(
            guid=self.description.guid, unzipDirectory=self.unzipdir,
            modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=self.name,
        )
        self.initialized = False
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
        """Set up, set ``parameters`` and initialise (an instance run before is reset first)."""
        if self.initialized:
            self.slave.reset()
            self.initialized = False
        self.slave.setupExperiment(startTime=start_time)
        self.slave.enterInitializationMode()
        self.set(parameters)
        try:
            self.slave.exitInitializationMode()
        except FMICallException:  # fmi2Error: the FMU logged which parameter is invalid
            raise ValueError(f"{self.path.name} ({self.name}) failed to initialise: {self.errors()}") from None
        self.initialized = True

    def close(self) -> None:
        try:
            if self.initialized:  # fmi2Terminate is only allowed once initialisation has ended
                self.slave.terminate()
        except FMICallException:
            pass  # an instance in FMI's error mode cannot terminate; freeing it is what is left
        finally:
            # Free the instance, keep the shared library loaded (one load per FMU and process).
            self.slave.fmi2FreeInstance(self.slave.component)


def run_plant_rig(
    m: Maneuver, fmu_dir: Path = DEFAULT_FMU_DIR, dt: float = SAMPLE_TIME_S, record: list[str] | None = None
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


def run_estimator_rig(
    m: Maneuver, fmu_dir: Path = DEFAULT_FMU_DIR, dt: float = SAMPLE_TIME_S, estimator_parameters: dict | None = None,
    timing: list[float] | None = None,
) -> dict[str, np.ndarray]:
    """Driver → plant → estimator FMUs for maneuver ``m`` (Gauss-Seidel, in that order).

    Returns the plant's outputs and the estimator's as ``est_<name>`` (Reals, plus
    ``est_input_fault``, ``est_mass_converged``). ``timing``, if given, receives the wall time of
    each estimator doStep [s]."""
    import time as _time

    fmu_dir = Path(fmu_dir)
    driver = FmuInstance(fmu_dir / "ManeuverDriverFmu.fmu", f"driver_{m.id}")
    plant = FmuInstance(fmu_dir / "VehiclePlant.fmu", f"plant_{m.id}")
    estimator = FmuInstance(fmu_dir / "IntegratedEstimatorFmu.fmu", f"estimator_{m.id}")
    try:
        driver.initialize(m.driver_parameters())
        plant.initialize(m.plant_parameters())
        estimator.initialize(estimator_parameters or {})
        plant_out = [v.name for v in plant.description.modelVariables if v.causality == "output" and v.type == "Real"]
        plant_vr = plant.vr(plant_out)
        meas_vr = plant.vr([f"meas_{n}" for n in ESTIMATOR_INPUTS + GNSS_REAL_INPUTS])
        est_in_vr = estimator.vr(ESTIMATOR_INPUTS + GNSS_REAL_INPUTS)
        count_vr_plant = plant.vr([f"meas_{n}" for n in GNSS_INTEGER_INPUTS])
        count_vr_estimator = estimator.vr(GNSS_INTEGER_INPUTS)
        est_out_vr = estimator.vr(ESTIMATOR_OUTPUTS)
        fault_vr = estimator.vr(["input_fault"])
        converged_vr = estimator.vr(["mass_converged"])
        cmd_vr_driver, cmd_vr_plant = driver.vr(DRIVER_TO_PLANT), plant.vr(DRIVER_TO_PLANT)
        fb_vr_plant, fb_vr_driver = plant.vr(list(PLANT_TO_DRIVER.values())), driver.vr(list(PLANT_TO_DRIVER))
        n = int(round(m.duration_s / dt))
        plant_data = np.empty((n + 1, len(plant_out)))
        est_data = np.empty((n + 1, len(ESTIMATOR_OUTPUTS)))
        faults = np.zeros(n + 1, dtype=np.int64)
        converged = np.zeros(n + 1, dtype=bool)
        plant_data[0] = plant.slave.getReal(plant_vr)
        est_data[0] = estimator.slave.getReal(est_out_vr)
        t = 0.0
        clock = _time.perf_counter
        for k in range(n):
            driver.slave.setReal(fb_vr_driver, plant.slave.getReal(fb_vr_plant))
            driver.slave.doStep(t, dt)
            plant.slave.setReal(cmd_vr_plant, driver.slave.getReal(cmd_vr_driver))
            plant.slave.doStep(t, dt)
            estimator.slave.setReal(est_in_vr, plant.slave.getReal(meas_vr))
            estimator.slave.setInteger(count_vr_estimator, plant.slave.getInteger(count_vr_plant))
            start = clock()
            estimator.slave.doStep(t, dt)
            if timing is not None:
                timing.append(clock() - start)
            plant_data[k + 1] = plant.slave.getReal(plant_vr)
            est_data[k + 1] = estimator.slave.getReal(est_out_vr)
            faults[k + 1] = estimator.slave.getInteger(fault_vr)[0]
            converged[k + 1] = estimator.slave.getBoolean(converged_vr)[0]
            t = (k + 1) * dt
        result = {name: plant_data[:, j] for j, name in enumerate(plant_out)}
        result.update({f"est_{name}": est_data[:, j] for j, name in enumerate(ESTIMATOR_OUTPUTS)})
        result["est_input_fault"] = faults
        result["est_mass_converged"] = converged
        result["time"] = np.arange(n + 1) * dt
        return result
    finally:
        for fmu in (driver, plant, estimator):
            fmu.close()
