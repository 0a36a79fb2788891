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

__all__ = ["GROUP_PREFIXES", "LEGACY_PREFIXES", "RETIRED_NAMES", "canonical_parameter_name",
           "flat_parameters", "parameters_from_flat", "flat_parameter_groups",
           "flat_parameter_ranges"]


# Flat parameter names (the FMU's and the rigs' .ssv): vehicle fields as they are, each block's
# gains as "<prefix>_<field>".
GROUP_PREFIXES = {
    "sensors": "", "roll": "roll", "pitch": "pitch", "longitudinal_force": "fx", "lateral_force": "fy",
    "longitudinal_velocity": "vx", "lugre": "lugre", "lateral_velocity": "vy", "bank": "bank", "grade": "grade",
    "road": "road", "mass": "mass_id", "guard": "guard",
    "gyro_calibration": "gyro_cal", "cornering": "cornering", "friction": "friction", "health": "health",
    "single_track": "single_track", "sensor_spec": "spec", "datasheet_spread": "sheet", "validity": "valid",
    "error_model": "error_model", "gnss": "gnss",
}
# Names of the previous release, still accepted (``canonical_parameter_name``): the error models'
# coefficients were "std_*", which read as a σ, and the single-track reference's "st_*"
LEGACY_PREFIXES = {"std_": "error_model_", "st_": "single_track_"}
# the velocity and lateral-force filters' tuned Q and R, now computed from the sensors' data
# sheets, and the factors that scaled their covariances into a σ (no new name)
RETIRED_NAMES = ("vx_process_noise_velocity_m2_s2", "vx_process_noise_bias_m2_s4", "vx_measurement_noise_m2_s2",
                 "vx_initial_covariance_bias_m2_s4", "std_vx_floor_m_s", "std_vx_covariance_scale",
                 "std_vx_per_accel_s", "std_vx_per_variance_s_per_m", "fy_process_noise_n2",
                 "fy_measurement_noise_n2", "std_fy_covariance_scale")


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


def canonical_parameter_name(name: str) -> str:
    """This release's flat name of ``name`` (a previous release's ``std_*`` / ``st_*`` name is
    mapped; any other name is returned as it is). A retired name raises with the reason."""
    if name in RETIRED_NAMES:
        raise ValueError(f"estimator parameter {name!r} is retired: the filters' noise comes from the sensors' "
                         "data sheets (spec_* and sheet_* parameters)")
    if name in _FLAT_NAMES:
        return name
    for old, new in LEGACY_PREFIXES.items():
        if name.startswith(old) and new + name[len(old):] in _FLAT_NAMES:
            return new + name[len(old):]
    return name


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
    """The inverse of ``flat_parameters`` (a previous release's names accepted); a ValueError names
    the flat parameter at fault."""
    values = {canonical_parameter_name(k): v for k, v in values.items()}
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
