"""Units as FMI writes them, and the unit a parameter's name declares by its suffix.

Library field names carry their SI unit (``cog_height_m``, ``roll_stiffness_n_m_per_rad``,
``process_noise_velocity_m2_s2``); ``unit_from_name`` reads it back, so no parameter needs a unit
typed out anywhere else. ``UNITS`` gives each unit's SI base-unit exponents for FMI's
``<UnitDefinitions>``, ``DISPLAY_UNITS`` the unit each SI unit is shown in (FMI 2.0
``DisplayUnit``: display value = factor × value). Standard library only.
"""

from __future__ import annotations

import math

__all__ = ["UNITS", "DISPLAY_UNITS", "SAMPLE_TIME_S", "unit_from_name", "to_display"]

# The default sample time of the estimator, the plant's communication step, the rigs and every tool
# (the thesis's 200 Hz), and the sample the estimator's per-sample gains are given at: at another
# step ΔT a least-squares block forgets λ^(ΔT / this) per sample (its memory ΔT / (1 − λ) stays the
# same in seconds) and a CUSUM adds ΔT / this of a sample's deviation (it alarms after the same
# time). The estimator FMU's ``sample_time_s`` parameter defaults to it.
SAMPLE_TIME_S = 0.005

# SI unit → (display unit, factor): an angle in degrees, a rate in degrees per second, a speed in
# km/h; display value = factor × value.
DISPLAY_UNITS: dict[str, tuple[str, float]] = {
    "rad": ("deg", math.degrees(1.0)),
    "rad/s": ("deg/s", math.degrees(1.0)),
    "m/s": ("km/h", 3.6),
}

# unit → SI base-unit exponents (kg, m, s, rad); units with non-integer exponents have none.
UNITS: dict[str, dict[str, int] | None] = {
    "1": {},
    "m": {"m": 1},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "rad": {"rad": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg/m3": {"kg": 1, "m": -3},
    "m2": {"m": 2},
    "Hz": {"s": -1},
    "N.m/(m/s)": {"kg": 1, "m": 1, "s": -1},
    "N.m/m": {"kg": 1, "m": 1, "s": -2},
    "m/s2/s0.5": None,
    "rad/s/s0.5": None,
    "m/s2/Hz0.5": None,
    "rad/s/Hz0.5": None,
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "m/s3": {"m": 1, "s": -3},
    "rad/s2": {"rad": 1, "s": -2},
    "N/rad": {"kg": 1, "m": 1, "s": -2, "rad": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m.s/rad2": {"kg": 1, "m": 2, "s": -1, "rad": -2},
    "N.m.s2/rad": {"kg": 1, "m": 2, "rad": -1},
    "N.m/rad.s": {"kg": 1, "m": 2, "s": -3, "rad": -1},
    "N2": {"kg": 2, "m": 2, "s": -4},
    "m2/s2": {"m": 2, "s": -2},
    "m2/s4": {"m": 2, "s": -4},
    "s/m": {"s": 1, "m": -1},
    "1/kg2": {"kg": -2},
    "s2/m2": {"s": 2, "m": -2},
    "s3/m": {"s": 3, "m": -1},
    "rad.s2/m": {"rad": 1, "s": 2, "m": -1},
}

# Field-name suffix → unit, longest first (the library's names carry their units).
_SUFFIX_UNITS = (
    ("_n_m_s2_per_rad", "N.m.s2/rad"), ("_rad_s2_per_m", "rad.s2/m"), ("_s3_per_m", "s3/m"), ("_m2_s2", "m2/s2"),
    ("_m2_s4", "m2/s4"), ("_per_kg2", "1/kg2"),
    ("_n_m_s_per_rad", "N.m.s/rad"), ("_s2_per_m2", "s2/m2"), ("_n_m_per_rad", "N.m/rad"), ("_rad_s2", "rad/s2"),
    ("_m_s3", "m/s3"),
    ("_per_s2", "1/s2"), ("_per_s", "1/s"), ("_s_per_m", "s/m"), ("_per_m", "1/m"), ("_n2", "N2"),
    ("_n_m_per_m_s", "N.m/(m/s)"), ("_n_m_per_m", "N.m/m"), ("_m_s2_per_sqrt_s", "m/s2/s0.5"),
    ("_m_s2_per_sqrt_hz", "m/s2/Hz0.5"), ("_rad_s_per_sqrt_hz", "rad/s/Hz0.5"),
    ("_rad_s_per_sqrt_s", "rad/s/s0.5"), ("_n_s_per_m", "N.s/m"), ("_n_per_m", "N/m"), ("_kg_m2", "kg.m2"),
    ("_kg_m3", "kg/m3"), ("_rad_per_m", "1/m"), ("_m_s2", "m/s2"), ("_rad_s", "rad/s"), ("_m_s", "m/s"),
    ("_n_m", "N.m"), ("_kg", "kg"), ("_m2", "m2"), ("_rad", "rad"), ("_hz", "Hz"), ("_s", "s"), ("_m", "m"),
    ("_n", "N"),
)
UNITS["1/m"] = {"m": -1}


def unit_from_name(name: str) -> str:
    """The unit a library field name declares by its suffix (``"1"`` when dimensionless)."""
    for suffix, unit in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    return "1"


def to_display(value: float, unit: str, display_unit: str | None) -> float:
    """``value`` [``unit``] in ``display_unit`` (``None``: the value itself); a ValueError when
    ``DISPLAY_UNITS`` does not show ``unit`` in ``display_unit``."""
    if display_unit is None:
        return value
    shown, factor = DISPLAY_UNITS.get(unit, (None, 1.0))
    if shown != display_unit:
        raise ValueError(f"unit {unit!r} is not shown in {display_unit!r}")
    return factor * value
