"""What an FMU slave of this project declares and implements; no FMI call reaches it directly.

A slave (``Slave`` subclass, one per FMU, in ``vehicle_fmus/sources/*_fmu.py``) declares its variables in
``__init__`` with ``real`` and ``other`` — name, start, unit, description, causality, and for
parameters the range that ``initialize`` checks — keeps every value in ``self.values``, and
implements two methods:

- ``initialize()``: build the model from the parameter values; raise ``ValueError`` naming the
  parameter and its range when one is invalid (``fmi2ExitInitializationMode`` then returns
  ``fmi2Error`` with that message);
- ``do_step(t, h) -> bool``: advance by ``h`` seconds; ``False`` refuses the step (the slave has
  logged why and kept its state), which ``fmi2DoStep`` answers with ``fmi2Discard``.

``fmi2_instance`` (the runtime the FMU's C binary calls) owns everything else: the FMI 2.0 call
sequence, value-reference and type checks, sub-stepping at ``sample_time_parameter``, and the FMU
state, which is the slave's whole ``__dict__`` (so every block's internal state is in it by
construction). ``model_description`` (build time) writes the modelDescription from the declarations.

This file is packed into each FMU's own library package (``vehicle_fmus.build``), so every FMU imports
its own copy under a distinct module name; its unit tables are ``vehicle_common.units``, packed
into each FMU likewise. Standard library only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

from vehicle_common.units import DISPLAY_UNITS, UNITS, unit_from_name

__all__ = ["Slave", "Variable", "Status", "Real", "Integer", "Boolean", "String", "CASTS", "DISPLAY_UNITS", "AUTO",
           "LOG_CATEGORIES", "log_category", "unit_from_name", "UNITS"]

Real, Integer, Boolean, String = "Real", "Integer", "Boolean", "String"
AUTO = "auto"  # a Real's display unit follows from its unit (DISPLAY_UNITS)
CASTS = {Real: float, Integer: int, Boolean: bool, String: str}  # the Python type of each FMI type


class Status(IntEnum):
    """fmi2Status (the runtime never returns fmi2Fatal)."""

    OK = 0
    WARNING = 1
    DISCARD = 2
    ERROR = 3


# The FMUs' log categories (modelDescription <LogCategories>) and what each carries.
LOG_CATEGORIES: dict[str, str] = {
    "logStatusWarning": "warnings (ignored log categories, outputs kept at start values)",
    "logStatusDiscard": "refused steps (step size not a multiple of the sample time, non-finite commands)",
    "logStatusError": "errors (invalid parameters, calls in the wrong state, wrong types, unknown references)",
    "logAll": "everything, including informational messages",
}
_STATUS_CATEGORY = {Status.WARNING: "logStatusWarning", Status.DISCARD: "logStatusDiscard",
                    Status.ERROR: "logStatusError"}


def log_category(status: int) -> str:
    """The log category of a message with ``status``."""
    return _STATUS_CATEGORY.get(status, "logAll")


@dataclass(frozen=True)
class Variable:
    """One FMI scalar variable as the modelDescription declares it."""

    name: str
    type: str  # Real, Integer, Boolean or String
    causality: str  # parameter, input or output
    variability: str  # fixed (parameters), continuous (Real inputs and outputs) or discrete
    start: Any
    description: str
    value_reference: int
    unit: str | None = None
    display_unit: str | None = None
    min: float | None = None
    max: float | None = None

    @property
    def initial(self) -> str | None:
        """``exact`` for parameters; ``calculated`` for outputs (set when initialisation ends);
        inputs carry no ``initial`` in FMI 2.0."""
        return {"parameter": "exact", "output": "calculated"}.get(self.causality)


class Slave:
    """Base of every FMU slave: variable declarations, ``self.values``, and the log queue."""

    author = "vehicle-estimator project"
    description = ""
    # Name of the Real parameter giving the slave's own sample time [s]; ``None``: any step size.
    sample_time_parameter: str | None = None

    def __init__(self, instance_name: str = "", **_: Any) -> None:
        self.instance_name = instance_name
        self.values: dict[str, Any] = {}
        self.variables: list[Variable] = []
        self.messages: list[tuple[int, str, str]] = []  # (status, category, text) for the host's logger

    # -- declarations -------------------------------------------------------------------------
    def real(self, name: str, start: float, unit: str, description: str, causality: str,
             minimum: float | None = None, maximum: float | None = None, display_unit: str | None = AUTO) -> None:
        """Declare a Real; its display unit follows from ``unit`` (``DISPLAY_UNITS``) unless given
        (``None``: shown in its unit, e.g. a wheel's spin speed in rad/s)."""
        if unit not in UNITS:
            raise ValueError(f"unit {unit!r} of {name} has no definition")
        variability = "fixed" if causality == "parameter" else "continuous"
        display = DISPLAY_UNITS.get(unit, (None, 1.0))[0] if display_unit == AUTO else display_unit
        if display is not None and DISPLAY_UNITS.get(unit, (None,))[0] != display:
            raise ValueError(f"display unit {display!r} of {name} is not defined for {unit!r}")
        self._declare(Variable(name, Real, causality, variability, float(start), description,
                               len(self.variables), unit, display, minimum, maximum))

    def other(self, kind: str, name: str, start: Any, description: str, causality: str) -> None:
        """Declare an Integer, Boolean or String."""
        variability = "fixed" if causality == "parameter" else "discrete"
        self._declare(Variable(name, kind, causality, variability, CASTS[kind](start), description,
                               len(self.variables)))

    def _declare(self, variable: Variable) -> None:
        if variable.name in self.values:
            raise ValueError(f"variable {variable.name} declared twice")
        self.variables.append(variable)
        self.values[variable.name] = variable.start

    # -- what a subclass implements -----------------------------------------------------------
    def initialize(self) -> None:
        """Build the model from the parameter values (raise ``ValueError`` naming a bad one)."""

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Advance by ``step_size``; ``False`` refuses the step (after logging why)."""
        raise NotImplementedError

    # -- helpers ------------------------------------------------------------------------------
    def log(self, message: str, status: int = Status.OK, category: str | None = None) -> None:
        """Queue ``message`` for the host's logger."""
        if category is None:
            category = log_category(status)
        self.messages.append((int(status), category, f"{self.instance_name}: {message}"))

    def nonfinite_input(self, names: list[str]) -> str | None:
        """The first input in ``names`` whose value is NaN or infinite, if any."""
        for name in names:
            if not math.isfinite(self.values[name]):
                return name
        return None

    def refuse_nonfinite_inputs(self, current_time: float, names: list[str]) -> bool:
        """Whether the step must be refused because an input in ``names`` is NaN or infinite: a
        non-finite command is the master's error. Logs the input at fault (fmi2Discard's message)."""
        bad = self.nonfinite_input(names)
        if bad is None:
            return False
        self.log(f"t={current_time:.4f} s: input {bad} is {self.values[bad]!r}; a finite value is required "
                 "(step refused, state kept)", Status.DISCARD)
        return True
