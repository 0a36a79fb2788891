"""Shared FMU-slave support: units in the modelDescription and a declarative variable table.

pythonfmu 0.7's ``Real`` takes no unit and writes no ``<UnitDefinitions>``; ``UnitReal`` adds the
``unit`` attribute and ``DescribedSlave.to_xml`` inserts the unit definitions (with SI base-unit
exponents) where FMI 2.0 wants them, right after ``<CoSimulation>``. Outputs are declared
``initial="exact"`` because pythonfmu writes no ``<InitialUnknowns>``.

This file is packed into each FMU's own library package (``build_fmu.py``), so every FMU imports
its own copy under a distinct module name; the unit table it uses is the library's ``units``
module (``vehicle_estimator/units.py``, packed into the plant's package too).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status, Fmi2Variability

from .units import UNITS, unit_from_name

__all__ = ["UnitReal", "DescribedSlave", "unit_from_name", "UNITS"]

class UnitReal(Real):
    """A pythonfmu ``Real`` that writes its ``unit`` attribute."""

    def __init__(self, name: str, unit: str, **kwargs: Any) -> None:
        if unit not in UNITS:
            raise ValueError(f"unit {unit!r} of {name} has no definition")
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self) -> Element:
        element = super().to_xml()
        element.find("Real").set("unit", self.unit)
        return element


class DescribedSlave(Fmi2Slave):
    """A slave whose variables live in ``self.values`` and are declared with units."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.values: dict[str, Any] = {}
        self._names_by_kind: dict[type, dict[int, str]] = {}
        self._getters: dict[tuple[type, tuple[int, ...]], Callable[[dict], tuple]] = {}
        self._setters: dict[tuple[int, ...], tuple[str, ...]] = {}

    # -- declarations -------------------------------------------------------------------------
    def _accessors(self, name: str, cast: Callable[[Any], Any]):
        values = self.values

        def getter() -> Any:
            return values[name]

        def setter(value: Any) -> None:
            values[name] = cast(value)

        return getter, setter

    def real(self, name: str, start: float, unit: str, description: str, causality: str) -> None:
        self.values[name] = float(start)
        getter, setter = self._accessors(name, float)
        kwargs: dict[str, Any] = dict(getter=getter, description=description)
        if causality == "input":
            kwargs.update(causality=Fmi2Causality.input, variability=Fmi2Variability.continuous, setter=setter)
        elif causality == "output":
            kwargs.update(causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                          initial=Fmi2Initial.exact)
        else:
            kwargs.update(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed, setter=setter)
        self.register_variable(UnitReal(name, unit, **kwargs))

    def other(self, kind: type, name: str, start: Any, description: str, causality: str) -> None:
        cast = {Integer: int, Boolean: bool, String: str}[kind]
        self.values[name] = cast(start)
        getter, setter = self._accessors(name, cast)
        kwargs: dict[str, Any] = dict(getter=getter, description=description)
        if causality == "output":
            kwargs.update(causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                          initial=Fmi2Initial.exact)
        elif causality == "input":
            kwargs.update(causality=Fmi2Causality.input, variability=Fmi2Variability.discrete, setter=setter)
        else:
            kwargs.update(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed, setter=setter)
        self.register_variable(kind(name, **kwargs))

    # -- fast value access ----------------------------------------------------------------------
    # pythonfmu's get_*/set_* check each variable's class with isinstance and call its accessor on
    # every call; at 200 Hz with ~100 signals that is a sizeable share of a rig's time. Every
    # variable here lives in ``self.values``, and a master asks for the same value references every
    # step: each list of them is checked once and then read with one C-level itemgetter.
    def _names_of(self, kind: type) -> dict[int, str]:
        names = self._names_by_kind.get(kind)
        if names is None:
            names = {vr: v.name for vr, v in self.vars.items() if isinstance(v, kind)}
            self._names_by_kind[kind] = names
        return names

    def _fast_get(self, kind: type, vrs, fallback):
        key = (kind, tuple(vrs))
        getter = self._getters.get(key)
        if getter is None:
            names = self._names_of(kind)
            if not all(vr in names for vr in key[1]):
                return fallback(vrs)  # pythonfmu's path names the variable at fault
            selected = [names[vr] for vr in key[1]]
            if len(selected) == 1:
                getter = lambda values, name=selected[0]: (values[name],)  # noqa: E731 - one key: no tuple
            else:
                getter = operator.itemgetter(*selected)
            self._getters[key] = getter
        return getter(self.values)

    def get_real(self, vrs):
        return list(self._fast_get(UnitReal, vrs, super().get_real))

    def get_integer(self, vrs):
        return [int(v) for v in self._fast_get(Integer, vrs, super().get_integer)]

    def get_boolean(self, vrs):
        return [bool(v) for v in self._fast_get(Boolean, vrs, super().get_boolean)]

    def set_real(self, vrs, values):
        key = tuple(vrs)
        names = self._setters.get(key)
        if names is None:
            real = self._names_of(UnitReal)
            if not all(vr in real for vr in key):
                return super().set_real(vrs, values)
            names = self._setters[key] = tuple(real[vr] for vr in key)
        store = self.values
        for name, value in zip(names, values):
            store[name] = float(value)

    # -- checks -------------------------------------------------------------------------------
    # pythonfmu 0.7 turns any Python exception into fmi2Fatal, after which fmi2FreeInstance
    # crashes the host process (segmentation fault). So a slave never raises: it logs the error
    # with status fmi2Error, remembers it, and fails every later doStep by returning False
    # (fmi2DoStep then returns fmi2Discard); the master sees the message and the failed step.
    error: str | None = None

    def fail(self, message: str) -> bool:
        """Log ``message`` as an FMI error, latch it, and return False (for ``do_step``)."""
        if self.error is None:
            self.error = message
        self.log(message, Fmi2Status.error)
        return False

    def nonfinite_input(self, names: list[str]) -> str | None:
        """The first input in ``names`` whose value is NaN or infinite, if any."""
        for name in names:
            if not math.isfinite(self.values[name]):
                return name
        return None

    # -- modelDescription ---------------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] = dict()) -> Element:  # noqa: B006 (pythonfmu's signature)
        root = super().to_xml(model_options)
        used = sorted({v.unit for v in self.vars.values() if isinstance(v, UnitReal)})
        definitions = Element("UnitDefinitions")
        for unit in used:
            node = SubElement(definitions, "Unit", attrib={"name": unit})
            exponents = UNITS[unit]
            if exponents:
                SubElement(node, "BaseUnit", attrib={k: str(v) for k, v in exponents.items()})
        position = list(root).index(root.find("CoSimulation")) + 1
        root.insert(position, definitions)
        return root
