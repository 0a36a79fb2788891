"""Flat parameter names: every field of ``EstimatorParameters`` as one name (the estimator FMU's
parameters and the rigs' .ssv files).

The vehicle's fields keep their names (``mass_kg``), as do the sensor set's (``torque_fl_available``:
its prefix is empty); each block's gains are ``<prefix>_<field>`` with the block's prefix from
``GROUP_PREFIXES`` (``vy_correction_per_s``). Units are the names'
suffixes (``units.unit_from_name``), ranges each dataclass's ``RANGES``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

from .estimator_parameters import EstimatorParameters

__all__ = ["GROUP_PREFIXES", "flat_parameters", "parameters_from_flat", "flat_parameter_groups",
           "flat_parameter_ranges"]


# Flat parameter names (the FMU's and the rigs' .ssv): vehicle fields as they are, each block's
# gains as "<prefix>_<field>".
GROUP_PREFIXES = {
    "sensors": "", "roll": "roll", "pitch": "pitch", "longitudinal_force": "fx", "lateral_force": "fy",
    "longitudinal_velocity": "vx", "lugre": "lugre", "lateral_velocity": "vy", "bank": "bank", "grade": "grade",
    "road": "road", "mass": "mass_id", "guard": "guard",
    "gyro_calibration": "gyro_cal", "cornering": "cornering", "friction": "friction", "health": "health",
    "single_track": "st", "sensor_spec": "spec", "datasheet_spread": "sheet", "validity": "valid",
    "error_model": "std",
}


def _flat(prefix: str, name: str) -> str:
    return f"{prefix}_{name}" if prefix else name


def flat_parameter_groups() -> dict[str, tuple[str, str]]:
    """Flat parameter name → (EstimatorParameters group, field); ``"vehicle"`` for the vehicle's
    fields. Raises if two fields flatten to one name (a vehicle field ``fx_...`` beside the force
    block's prefix, say), which would make one of them unreachable from the FMU."""
    defaults = EstimatorParameters()
    names: dict[str, tuple[str, str]] = {f.name: ("vehicle", f.name) for f in fields(defaults.vehicle)}
    for group, prefix in GROUP_PREFIXES.items():
        for f in fields(getattr(defaults, group)):
            flat = _flat(prefix, f.name)
            if flat in names:
                raise ValueError(f"flat parameter name {flat!r} of {group}.{f.name} collides with "
                                 f"{'.'.join(names[flat])}")
            names[flat] = (group, f.name)
    return names


_FLAT_NAMES = flat_parameter_groups()  # checked once, at import


def flat_parameters(params: EstimatorParameters) -> dict[str, float | int | bool | str]:
    """``params`` as flat name → value (the estimator FMU's parameter names)."""
    return {flat: getattr(getattr(params, group), name) for flat, (group, name) in _FLAT_NAMES.items()}


def flat_parameter_ranges() -> dict[str, tuple[float, float]]:
    """Flat parameter name → (low, high) of its dataclass's ``RANGES`` check (the FMU's min/max);
    parameters without a range check are absent."""
    defaults = EstimatorParameters()
    ranges = {name: (low, high) for name, low, high in getattr(defaults.vehicle, "RANGES", ())}
    for group, prefix in GROUP_PREFIXES.items():
        for name, low, high in getattr(getattr(defaults, group), "RANGES", ()):
            ranges[_flat(prefix, name)] = (low, high)
    return ranges


def parameters_from_flat(values: Mapping[str, float | int | bool | str]) -> EstimatorParameters:
    """The inverse of ``flat_parameters``; a ValueError names the flat parameter at fault."""
    defaults = EstimatorParameters()
    vehicle_fields: dict[str, Any] = {f.name: values[f.name] for f in fields(defaults.vehicle)}
    vehicle = type(defaults.vehicle)(**vehicle_fields)
    groups = {}
    for group, prefix in GROUP_PREFIXES.items():
        cls = type(getattr(defaults, group))
        try:
            groups[group] = cls(**{f.name: values[_flat(prefix, f.name)] for f in fields(cls)})
        except ValueError as error:  # name the flat parameter, not the library field
            message = str(error)
            for f in fields(cls) if prefix else ():
                message = message.replace(f" {f.name}=", f" {prefix}_{f.name}=").replace(
                    f" {f.name} ", f" {prefix}_{f.name} ")
            raise ValueError(message) from None
    return EstimatorParameters(vehicle=vehicle, **groups)
