"""Integrated-estimator FMU (FMI 2.0 co-simulation): a thin wrapper of ``vehicle_estimator``.

Interface (SPEC 5): the inputs and outputs of ``vehicle_estimator.interface`` (one table, with
units and descriptions). Parameters: the vehicle (``<field>``) and every gain of every block
(``<block>_<field>``), with the library's defaults, the unit their name's suffix declares, and the
library's range checks at initialisation.

Errors: pythonfmu turns a Python exception into fmi2Fatal and the host then crashes in
fmi2FreeInstance, so this slave never raises. An invalid parameter is logged as fmi2Error naming it
and its range when initialisation ends, and every doStep then returns fmi2Discard; bad input values
are the estimator's business (SPEC 9: flagged in ``input_fault``, outputs stay finite). The library
is packed as ``vehicle_estimator_fmu_lib``, a name no other FMU uses.
"""

from __future__ import annotations

from pythonfmu import Boolean, Integer, String
from pythonfmu.enums import Fmi2Status
from vehicle_estimator_fmu_lib.fmu_support import DescribedSlave, unit_from_name
from vehicle_estimator_fmu_lib.integrated import (
    EstimatorParameters,
    IntegratedEstimator,
    SensorSample,
    flat_parameter_groups,
    flat_parameters,
    parameters_from_flat,
)
from vehicle_estimator_fmu_lib.interface import INPUT_NAMES, INPUTS, OUTPUTS, parameter_description

_KINDS = {bool: Boolean, int: Integer, str: String}
_TYPES = {"Boolean": Boolean, "Integer": Integer}


class IntegratedEstimatorFmu(DescribedSlave):
    author = "vehicle-estimator project"
    description = ("Integrated vehicle-state, tire-force and parameter estimator (Rezaeian 2015): "
                   "vx, vy, roll, pitch, Fx/Fy/Fz per wheel, mass, road bank and grade")

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        defaults = EstimatorParameters()
        # Parameters: every field of EstimatorParameters, flattened; the unit is the name's suffix.
        for (name, value), (group, field_name) in zip(flat_parameters(defaults).items(),
                                                      flat_parameter_groups().values()):
            text = parameter_description(group, field_name)
            kind = _KINDS.get(type(value))
            if kind is None:
                self.real(name, value, unit_from_name(field_name), text, "parameter")
            else:
                self.other(kind, name, value, text, "parameter")
        # Inputs and outputs: the interface table.
        for s in INPUTS + OUTPUTS:
            if s.type == "Real":
                start = defaults.vehicle.mass_kg if s.name == "mass" else s.start
                self.real(s.name, start, s.unit, s.description, s.causality)
            else:
                self.other(_TYPES[s.type], s.name, s.start, s.description, s.causality)
        self.estimator: IntegratedEstimator | None = None

    def parameters(self) -> EstimatorParameters:
        """The EstimatorParameters the current parameter values describe (raises ValueError)."""
        return parameters_from_flat(self.values)

    def exit_initialization_mode(self) -> None:
        try:
            self.estimator = IntegratedEstimator(self.parameters())
        except (ValueError, TypeError) as error:
            self.fail(f"{self.instance_name}: invalid parameter: {error}")
            return
        self._publish()

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.error is not None or self.estimator is None:
            return self.fail(self.error or f"{self.instance_name}: doStep before initialisation")
        v = self.values
        sample = SensorSample.from_list([v[name] for name in INPUT_NAMES])
        try:
            self.estimator.step(sample, step_size)
        except Exception as error:  # a defect, never the user's input: report it, keep the last outputs
            self.log(f"{self.instance_name}: t={current_time:.4f} s: estimator error {error!r}", Fmi2Status.error)
            return False
        self._publish()
        return True

    def _publish(self) -> None:
        self.values.update(self.estimator.output.values())
