"""The car's own sensor set: which of the estimator's inputs it has.

Few cars carry every input: most CAN logs have no wheel torques, older stability-control clusters
have no roll or pitch rate, a CAN-only car may have no a_x or a_z. ``SensorSet`` has one Boolean
``<input>_available`` per input of the interface (``interface.INPUT_NAMES``), default true. An input
declared unavailable is ignored from the first step whatever value arrives (it is never checked, so it
raises no ``input_fault``) and the composition runs on the others with the stand-ins of the fault
layer (``fault_substitution``) as if that input were faulty throughout; the wheel torques, whose
stand-in is the measured acceleration, have their own path (``longitudinal_force_observer.
LongitudinalForceFromAcceleration``, and no mass identification). The σ of every estimate says what is
lost (``uncertainty``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

__all__ = ["SensorSet", "AVAILABLE_SUFFIX"]

AVAILABLE_SUFFIX = "_available"
_TORQUE_PREFIX = "torque_"


@dataclass(frozen=True)
class SensorSet:
    """Whether the car has each input (interface order; a test checks the names against it)."""

    ax_available: bool = True
    ay_available: bool = True
    az_available: bool = True
    roll_rate_available: bool = True
    pitch_rate_available: bool = True
    yaw_rate_available: bool = True
    omega_fl_available: bool = True
    omega_fr_available: bool = True
    omega_rl_available: bool = True
    omega_rr_available: bool = True
    torque_fl_available: bool = True
    torque_fr_available: bool = True
    torque_rl_available: bool = True
    torque_rr_available: bool = True
    steering_wheel_angle_available: bool = True

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, bool):
                raise ValueError(f"sensor-set parameter {f.name}={value!r} must be true or false")

    @property
    def unavailable(self) -> int:
        """One bit per input the car lacks, bit i for input i of the interface (as ``input_fault``;
        the fields are in the interface's order, which a test checks)."""
        return sum(1 << i for i, f in enumerate(fields(self)) if not getattr(self, f.name))

    @property
    def torques_available(self) -> bool:
        """Every wheel torque is there (the torque-based force, mass and drive-state paths need all four)."""
        return all(getattr(self, f.name) for f in fields(self) if f.name.startswith(_TORQUE_PREFIX))

    @classmethod
    def without(cls, *names: str) -> SensorSet:
        """The full set less the inputs ``names`` (interface names, e.g. ``"torque_fl"``)."""
        known = [f.name.removesuffix(AVAILABLE_SUFFIX) for f in fields(cls)]
        unknown = [n for n in names if n not in known]
        if unknown:
            raise ValueError(f"no estimator input {', '.join(map(repr, unknown))}; inputs: {', '.join(known)}")
        return cls(**{n + AVAILABLE_SUFFIX: False for n in names})
