"""What the estimator takes and gives each step: ``SensorSample`` (the interface's inputs) and
``EstimatorOutput`` (its outputs), both in the interface table's order and names
(``interface.INPUTS``, ``interface.OUTPUTS``), SI units, ISO 8855 axes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

from .interface import GNSS_INPUT_NAMES, INPUT_NAMES, OUTPUTS
from .vehicle_data_sheet import GRAVITY_M_S2

__all__ = ["SensorSample", "EstimatorOutput", "ImuSample", "imu_sample"]


class ImuSample(NamedTuple):
    """The six IMU channels as the blocks use them: specific force [m/s²] and body rates [rad/s],
    ISO 8855 axes (``imu_sample`` builds one without NamedTuple's keyword handling)."""

    ax: float = 0.0
    ay: float = 0.0
    az: float = GRAVITY_M_S2
    roll_rate: float = 0.0
    pitch_rate: float = 0.0
    yaw_rate: float = 0.0


def imu_sample(ax: float, ay: float, az: float, roll_rate: float, pitch_rate: float, yaw_rate: float) -> ImuSample:
    """``ImuSample(ax, …, yaw_rate)``, made as a plain tuple is (every step makes two)."""
    return tuple.__new__(ImuSample, (ax, ay, az, roll_rate, pitch_rate, yaw_rate))


@dataclass
class SensorSample:
    """One sample of the sensor set (the interface's inputs), SI units, ISO 8855 axes."""

    ax: float = 0.0
    ay: float = 0.0
    az: float = GRAVITY_M_S2
    roll_rate: float = 0.0
    pitch_rate: float = 0.0
    yaw_rate: float = 0.0
    omega: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    torque: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    steering_wheel_angle: float = 0.0
    # the GNSS receiver's values in ``interface.GNSS_INPUT_NAMES``' order; empty: no receiver
    gnss: tuple[float, ...] = ()

    @classmethod
    def from_mapping(cls, values: Mapping[str, float]) -> SensorSample:
        """From the interface's input names (``ax`` … ``omega_fl`` … ``steering_wheel_angle``, and
        the ``gnss_*`` ones where the mapping has them)."""
        names = INPUT_NAMES + GNSS_INPUT_NAMES if GNSS_INPUT_NAMES[0] in values else INPUT_NAMES
        return cls.from_list([values[name] for name in names])

    @classmethod
    def from_list(cls, x: Sequence[float]) -> SensorSample:
        """From the inputs in the interface's order (``as_list``'s inverse)."""
        return cls(x[0], x[1], x[2], x[3], x[4], x[5], (x[6], x[7], x[8], x[9]), (x[10], x[11], x[12], x[13]), x[14],
                   tuple(x[15:]))

    def as_list(self) -> list[float]:
        """The inputs in the interface's order (``interface.INPUT_NAMES``, then the GNSS ones if any)."""
        return [self.ax, self.ay, self.az, self.roll_rate, self.pitch_rate, self.yaw_rate, *self.omega,
                *self.torque, self.steering_wheel_angle, *self.gnss]


@dataclass
class EstimatorOutput:
    """The interface's outputs (wheel tuples in fl, fr, rl, rr order)."""

    vx: float = 0.0
    vy: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    fx: tuple[float, ...] = (0.0,) * 4
    fy: tuple[float, ...] = (0.0,) * 4
    fz: tuple[float, ...] = (0.0,) * 4
    mass: float = 0.0
    mass_converged: bool = False
    road_bank: float = 0.0
    road_grade: float = 0.0
    wheel_valid: tuple[bool, ...] = (True,) * 4
    input_fault: int = 0
    input_implausible: int = 0  # bit i: input i disagrees with the other sensors (sensor_health)
    estimate_degraded: bool = False  # some input is being substituted
    cornering_stiffness: tuple[float, float] = (0.0, 0.0)  # front, rear axle [N/rad]
    cornering_stiffness_valid: bool = False
    road_friction: float = 1.0
    road_friction_valid: bool = False
    # Identified sensor biases: a_x [m/s²], roll, pitch, yaw gyro [rad/s] (interface: accel_bias_x …).
    sensor_biases: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    # The IMU's mounting angles, roll, pitch, yaw [rad]: told plus learnt (interface: imu_mounting_roll …)
    imu_mounting: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # What a GNSS receiver lets the estimator learn (``gnss_reference``): the wheels' rolling radius
    # [m], the heading offset [rad], the a_x channel's total offset [m/s²], each with its flag
    rolling_radius: float = 0.0
    heading_offset: float = 0.0
    ax_total_offset: float = 0.0
    rolling_radius_valid: bool = False
    heading_offset_valid: bool = False
    ax_total_offset_valid: bool = False
    gnss_in_use: bool = False
    # 1σ of each estimate, in its unit (``uncertainty``; interface: <output>_std)
    vx_std: float = 0.0
    vy_std: float = 0.0
    roll_std: float = 0.0
    pitch_std: float = 0.0
    fx_std: tuple[float, ...] = (0.0,) * 4
    fy_std: tuple[float, ...] = (0.0,) * 4
    fz_std: tuple[float, ...] = (0.0,) * 4
    mass_std: float = 0.0
    road_bank_std: float = 0.0
    road_grade_std: float = 0.0
    road_friction_std: float = 0.0
    cornering_stiffness_std: tuple[float, float] = (0.0, 0.0)
    sensor_bias_std: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    imu_mounting_std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rolling_radius_std: float = 0.0
    heading_offset_std: float = 0.0
    ax_total_offset_std: float = 0.0

    def values(self) -> dict[str, float | int | bool]:
        """The interface's output names (``interface.OUTPUTS``) → values, in the table's order."""
        return _output_values(self)

    def store_values(self, store: dict) -> None:
        """``store.update(self.values())`` without building the dict in between (the FMU stores
        its outputs so every step)."""
        _store_values(self, store)


def _compiled(name: str, arguments: str, body: str):
    """A function compiled from the interface table (``values``, ``store_values``): one field read
    per output, written out, as ``dataclasses`` compiles ``__init__`` (the FMU calls them every
    step; a loop of getattr over the table costs twice as long)."""
    namespace: dict = {}
    exec(f"def {name}({arguments}):\n{body}\n", namespace)  # noqa: S102 - text from the table
    return namespace[name]


# per output: its name and the expression that reads it of an EstimatorOutput ``out``
_READS = [(s.name, f"out.{s.field}" + ("" if s.wheel is None else f"[{s.wheel}]")) for s in OUTPUTS]
_output_values = _compiled("output_values", "out",
                           "    return {" + ", ".join(f"{name!r}: {read}" for name, read in _READS) + "}")
_store_values = _compiled("store_values", "out, store",
                          "\n".join(f"    store[{name!r}] = {read}" for name, read in _READS))
