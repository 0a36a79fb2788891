"""A log's channel map: which column feeds which estimator input, in which unit, axes and sign.

A map is a TOML file (``docs/replay.md`` has the format and a worked example)::

    absent = ["torque_fl", "torque_fr", "torque_rl", "torque_rr"]   # inputs the car does not have
                                          # (a top-level key: before the first table)
    [log]
    time = "time_s"                       # the time column of a CSV or Parquet log [s]

    [sources.can]                         # a source: the inputs recorded by one device or bus
    time_offset_s = 0.0                   # added to its timestamps (its clock against the log's)
    gap_s = 0.1                           # a gap longer than this is never bridged: the input goes stale

    [inputs.omega_fl]                     # an estimator input (interface name)
    column = "wheel_speed_fl_m_s"
    unit = "m/s"                          # a speed: turned into rad/s by radius_m
    radius_m = 0.36
    source = "can"
    scale = 1.0                           # optional: multiplies the converted value (-1.0 flips it)

    [imu]                                 # the accelerometer and gyro, in the device's axes
    source = "phone"
    axes = "forward-right-down"           # the device's x, y, z as car directions
    accel = ["ax_col", "ay_col", "az_col"]
    accel_unit = "m/s2"
    gyro = ["p_col", "q_col", "r_col"]
    gyro_unit = "rad/s"

    [gnss]                                # the GNSS receiver's columns (optional): fed to the
    speed = { column = "gnss_speed_m_s", unit = "m/s", source = "gnss" }   # estimator's gnss_* inputs
    course = { column = "gnss_course_deg", unit = "deg", source = "gnss" }  # clockwise from north
    altitude = { column = "gnss_altitude_m", unit = "m", source = "gnss" }  # or vertical_velocity
    # speed_accuracy, heading, heading_accuracy likewise where the log has them

    [reference]                           # what to score against (a file of its own, or the log)
    time = "time_s"
    note = "..."                          # optional: printed beside the scores (where it comes from)
    vx = { column = "ref_horizontal_speed_m_s", unit = "m/s", limit_rms = 0.3 }

Every input is converted to the interface's SI unit and ISO 8855 axes here; ``replay`` adds no
arithmetic of its own beyond this map. A mistake is an ``InputError`` naming the file and key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vehicle_estimator.input_guard import InputGuardParameters
from vehicle_estimator.interface import INPUT_AX, INPUT_NAMES, INPUT_OMEGA, INPUT_YAW_RATE, INPUTS

from .input_checks import InputError, check_keys, known, read_toml

__all__ = ["UNITS", "REFERENCE_CHANNELS", "GNSS_CHANNELS", "ChannelMap", "InputChannel", "ReferenceChannel",
           "load_channel_map", "axes_matrix", "convert"]

# unit → (quantity, factor to SI). A wheel speed given as a speed is divided by its radius.
UNITS: dict[str, tuple[str, float]] = {
    "m/s": ("speed", 1.0), "km/h": ("speed", 1.0 / 3.6), "mph": ("speed", 0.44704),
    "rad/s": ("angular rate", 1.0), "deg/s": ("angular rate", math.pi / 180.0), "rpm": ("angular rate", math.pi / 30.0),
    "m/s2": ("acceleration", 1.0), "m/s²": ("acceleration", 1.0), "g": ("acceleration", 9.80665),
    "rad": ("angle", 1.0), "deg": ("angle", math.pi / 180.0),
    "N.m": ("torque", 1.0), "N·m": ("torque", 1.0), "Nm": ("torque", 1.0),
    "m": ("length", 1.0),
}
# what each input may be given in: the quantity of its interface unit; a wheel speed also as a speed
_WHEEL_SPEEDS = tuple(INPUT_NAMES[i] for i in INPUT_OMEGA)
_QUANTITIES = {s.name: (UNITS[s.unit][0], "speed") if s.name in _WHEEL_SPEEDS else (UNITS[s.unit][0],)
               for s in INPUTS}
_DIRECTIONS = {"forward": (1, 0, 0), "backward": (-1, 0, 0), "left": (0, 1, 0), "right": (0, -1, 0),
               "up": (0, 0, 1), "down": (0, 0, -1)}
_IMU_INPUTS = tuple(INPUT_NAMES[INPUT_AX:INPUT_YAW_RATE + 1])  # the IMU's six, in interface order
# reference channel → the estimator output it scores, and its quantity
# reference channel → (the estimator output it scores, its quantity); sideslip is atan2(v_y, v_x)
# of the estimates
# the GNSS columns a map may name → their quantity (speed and course are needed to feed the receiver's
# inputs; the vertical velocity may come as an altitude, which replay differentiates)
GNSS_CHANNELS: dict[str, str] = {
    "speed": "speed", "course": "angle", "vertical_velocity": "speed", "altitude": "length",
    "speed_accuracy": "speed", "heading": "angle", "heading_accuracy": "angle"}
REFERENCE_CHANNELS: dict[str, tuple[str | None, str]] = {
    "vx": ("vx", "speed"), "vy": ("vy", "speed"), "roll": ("roll", "angle"), "pitch": ("pitch", "angle"),
    "road_grade": ("road_grade", "angle"), "road_bank": ("road_bank", "angle"), "sideslip": (None, "angle")}


@dataclass(frozen=True)
class InputChannel:
    """Where one estimator input comes from and how it becomes SI."""

    name: str  # the interface's input name
    column: str
    source: str
    factor: float  # SI per log unit, times the scale (and over the radius for a speed)
    unit: str


@dataclass(frozen=True)
class ImuChannels:
    """The IMU's six columns and the rotation from the device's axes to ISO 8855."""

    source: str
    accel: tuple[str, str, str]
    gyro: tuple[str, str, str]
    accel_factor: float
    gyro_factor: float
    rotation: tuple[tuple[float, float, float], ...]  # ISO row i = Σ_j rotation[i][j] device_j
    axes: str


@dataclass(frozen=True)
class ReferenceChannel:
    """A reference column and the output it scores (an SI value after ``factor``)."""

    name: str  # vx, vy, roll, pitch, road_grade, road_bank, sideslip
    column: str
    factor: float
    limit_rms: float | None  # the score's bound in SI units (None: scored, not judged)


@dataclass(frozen=True)
class Source:
    name: str
    time_offset_s: float = 0.0
    gap_s: float = 0.2


@dataclass(frozen=True)
class ChannelMap:
    path: Path
    time_column: str | None
    sources: dict[str, Source]
    inputs: dict[str, InputChannel]  # every input but the IMU's and the absent ones
    imu: ImuChannels | None
    absent: tuple[str, ...]
    gnss: dict[str, InputChannel] = field(default_factory=dict)
    reference_time: str | None = None
    reference: dict[str, ReferenceChannel] = field(default_factory=dict)
    reference_file: Path | None = None  # the map's [reference] file, relative to the map
    reference_note: str | None = None  # the map's [reference] note: where the reference comes from

    @property
    def feeds_gnss(self) -> bool:
        """The map gives the receiver's speed and course (and so feeds the estimator's gnss_* inputs)."""
        return "speed" in self.gnss and "course" in self.gnss

    def log_columns(self) -> list[str]:
        """Every column the map reads from the log (inputs, IMU, GNSS)."""
        columns = [c.column for c in self.inputs.values()] + [c.column for c in self.gnss.values()]
        if self.imu is not None:
            columns += [*self.imu.accel, *self.imu.gyro]
        return list(dict.fromkeys(columns))


def convert(unit: str, quantities: tuple[str, ...], where: str) -> tuple[str, float]:
    """(quantity, factor to SI) of ``unit``; an InputError for an unknown unit or one of another
    quantity than ``quantities``."""
    known("unit", unit, UNITS, where)
    quantity, factor = UNITS[unit]
    if quantity not in quantities:
        allowed = [u for u, (q, _) in UNITS.items() if q in quantities]
        article = "an" if quantity[0] in "aeiou" else "a"
        raise InputError(f"{where}: unit {unit!r} is {article} {quantity}; this input takes {' or '.join(quantities)} "
                         f"({', '.join(allowed)})")
    return quantity, factor


def axes_matrix(axes: str, where: str) -> tuple[tuple[float, float, float], ...]:
    """The rotation from a device frame named ``x-y-z`` by car directions (``forward-right-down``)
    to ISO 8855 (x forward, y left, z up); a left-handed or degenerate frame is an error."""
    names = axes.split("-")
    if len(names) != 3 or not all(n in _DIRECTIONS for n in names):
        raise InputError(f"{where}: axes {axes!r} must be three of {', '.join(_DIRECTIONS)} joined by '-' "
                         "(the device's x, y and z as car directions, e.g. forward-right-down)")
    columns = np.array([_DIRECTIONS[n] for n in names], dtype=float).T  # device axis j → ISO vector
    det = float(np.linalg.det(columns))
    if abs(det) < 0.5:
        raise InputError(f"{where}: axes {axes!r} name one direction twice")
    if det < 0.0:
        raise InputError(f"{where}: axes {axes!r} form a left-handed frame; an IMU's axes are right-handed "
                         "(check the sign of one axis)")
    return tuple(tuple(float(v) for v in row) for row in columns)


def load_channel_map(path: Path) -> ChannelMap:
    """Read and check a channel map (module docstring)."""
    path = Path(path)
    data = read_toml(path, "channel map")
    check_keys(f"{path}", data, ("log", "sources", "inputs", "imu", "absent", "gnss", "reference"))
    log = data.get("log", {})
    check_keys(f"{path} [log]", log, ("time",))
    sources = _sources(path, data.get("sources", {}))
    absent = tuple(known("input", a, INPUT_NAMES, f"{path} absent") for a in data.get("absent", []))
    imu = _imu(path, data["imu"], sources) if "imu" in data else None
    inputs = _inputs(path, data.get("inputs", {}), sources, imu, absent)
    missing = [n for n in INPUT_NAMES if n not in inputs and n not in absent and (imu is None or n not in _IMU_INPUTS)]
    if missing:
        raise InputError(f"{path}: no channel for {', '.join(missing)}; map each to a column or list it in absent")
    gnss = {}
    for name, spec in data.get("gnss", {}).items():
        known("GNSS channel", name, GNSS_CHANNELS, f"{path} [gnss]")
        gnss[name] = _column(path, f"gnss.{name}", spec, sources, (GNSS_CHANNELS[name],))
    if "vertical_velocity" in gnss and "altitude" in gnss:
        raise InputError(f"{path} [gnss]: map vertical_velocity or altitude, not both")
    reference = data.get("reference", {})
    ref_time = reference.get("time") if isinstance(reference, dict) else None
    refs = {}
    for name, spec in (reference.items() if isinstance(reference, dict) else []):
        if name in ("time", "file", "note"):
            if not isinstance(spec, str):
                raise InputError(f"{path} [reference] {name}: text (a column or file name, or the note)")
            continue
        known("reference channel", name, REFERENCE_CHANNELS, f"{path} [reference]")
        where = f"{path} [reference] {name}"
        check_keys(where, spec, ("column", "unit", "scale", "limit_rms"))
        _, factor = convert(spec.get("unit", ""), (REFERENCE_CHANNELS[name][1],), where)
        limit = spec.get("limit_rms")
        refs[name] = ReferenceChannel(name, spec["column"], factor * float(spec.get("scale", 1.0)),
                                      None if limit is None else float(limit) * factor)
    ref_file = reference.get("file") if isinstance(reference, dict) else None
    note = reference.get("note") if isinstance(reference, dict) else None
    return ChannelMap(path, log.get("time"), sources, inputs, imu, absent, gnss, ref_time, refs,
                      None if ref_file is None else (path.parent / ref_file), note)


def _sources(path: Path, table: dict) -> dict[str, Source]:
    out = {"log": Source("log")}
    for name, spec in table.items():
        where = f"{path} [sources.{name}]"
        check_keys(where, spec, ("time_offset_s", "gap_s"))
        gap = float(spec.get("gap_s", 0.2))
        if not gap > 0.0:
            raise InputError(f"{where}: gap_s = {gap:g} must be positive")
        out[name] = Source(name, float(spec.get("time_offset_s", 0.0)), gap)
    return out


def _column(path: Path, name: str, spec: dict, sources: dict[str, Source], quantities: tuple[str, ...],
            radius: bool = False) -> InputChannel:
    where = f"{path} [{name}]"
    check_keys(where, spec, ("column", "unit", "scale", "radius_m", "source"))
    if "column" not in spec:
        raise InputError(f"{where}: no column")
    quantity, factor = convert(spec.get("unit", ""), quantities, where)
    if quantity == "speed" and radius:
        r = spec.get("radius_m")
        if not isinstance(r, (int, float)) or not r > 0.0:
            raise InputError(f"{where}: a wheel speed given as a speed needs radius_m, the tire's rolling radius [m]")
        factor /= float(r)
    source = known("source", spec.get("source", "log"), sources, where)
    return InputChannel(name.split(".")[-1], spec["column"], source, factor * float(spec.get("scale", 1.0)),
                        spec["unit"])


def _inputs(path: Path, table: dict, sources: dict[str, Source], imu: ImuChannels | None,
            absent: tuple[str, ...]) -> dict[str, InputChannel]:
    out = {}
    for name, spec in table.items():
        known("input", name, INPUT_NAMES, f"{path} [inputs]")
        if name in absent:
            raise InputError(f"{path} [inputs.{name}]: also listed in absent")
        if imu is not None and name in _IMU_INPUTS:
            raise InputError(f"{path} [inputs.{name}]: the [imu] table maps it already")
        out[name] = _column(path, f"inputs.{name}", spec, sources, _QUANTITIES[name], radius=name in _WHEEL_SPEEDS)
    return out


def _imu(path: Path, spec: dict, sources: dict[str, Source]) -> ImuChannels:
    where = f"{path} [imu]"
    check_keys(where, spec, ("source", "axes", "accel", "gyro", "accel_unit", "gyro_unit"))
    for key in ("accel", "gyro"):
        if not (isinstance(spec.get(key), list) and len(spec[key]) == 3 and all(isinstance(c, str) for c in spec[key])):
            raise InputError(f"{where}: {key} must list the three columns of the device's x, y and z axes")
    _, accel_factor = convert(spec.get("accel_unit", "m/s2"), ("acceleration",), where)
    _, gyro_factor = convert(spec.get("gyro_unit", "rad/s"), ("angular rate",), where)
    source = known("source", spec.get("source", "log"), sources, where)
    axes = spec.get("axes", "forward-left-up")
    return ImuChannels(source, tuple(spec["accel"]), tuple(spec["gyro"]), accel_factor, gyro_factor,
                       axes_matrix(axes, where), axes)


# |value| an input can reach in a real car: beyond, the declared unit cannot be right
_GUARD = InputGuardParameters()
PLAUSIBLE_LIMIT = {s.name: getattr(_GUARD, s.limit) for s in INPUTS}
