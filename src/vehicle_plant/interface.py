"""The plant's and the driver's FMU interfaces as tables: every connector declared once.

- ``DRIVER_COMMANDS``: the driver FMU's outputs, which are the plant FMU's inputs.
- ``DRIVER_FEEDBACK``: the driver FMU's inputs, each fed from a plant truth output.
- ``MEASUREMENTS``: the sensor set (published by the plant as ``meas_<name>``); the estimator's
  inputs have the same names and units (``vehicle_estimator.interface``, which this library may not
  import — each FMU packs only its own library; a test checks that the two tables agree).
- ``TRUTH``: the ground truth (``true_*``), each row naming the ``VehicleTruth`` attribute (and
  wheel or axis index) it is published from.

The plant and driver FMU wrappers, ``simulation.run_maneuver``, the rig runner and the SSP
generator read these tables; adding a truth output is one row here.
"""

from __future__ import annotations

from dataclasses import dataclass

from .parameters import WHEELS

__all__ = ["Connector", "DRIVER_COMMANDS", "DRIVER_FEEDBACK", "MEASUREMENTS", "MEASUREMENT_NAMES", "TRUTH",
           "TRUTH_NAMES", "REAL_TRUTH_NAMES"]


@dataclass(frozen=True)
class Connector:
    """One FMU variable of the plant or the driver."""

    name: str
    type: str  # FMI type: "Real" | "Boolean"
    unit: str  # SI unit as FMI writes it ("1" dimensionless)
    description: str
    source: str | None = None  # VehicleTruth attribute (TRUTH), driver input or command field
    index: int | None = None  # wheel or axis index into the attribute's tuple


DRIVER_COMMANDS: tuple[Connector, ...] = (
    (Connector("steering_wheel_angle", "Real", "rad", "steering-wheel angle, positive left", "steering_wheel_angle"),)
    + tuple(Connector(f"drive_torque_{w}", "Real", "N.m", f"drive torque command, {w} wheel", "drive_torque", i)
            for i, w in enumerate(WHEELS))
    + tuple(Connector(f"brake_torque_{w}", "Real", "N.m", f"brake torque capacity command (>= 0), {w} wheel",
                      "brake_torque", i) for i, w in enumerate(WHEELS))
)

# driver input ← plant truth output
DRIVER_FEEDBACK: tuple[tuple[Connector, str], ...] = (
    (Connector("vx", "Real", "m/s", "vehicle longitudinal speed (from the plant's truth)"), "true_vx"),
    (Connector("yaw_angle", "Real", "rad", "vehicle heading (for path keeping)"), "true_heading"),
    (Connector("lateral_position", "Real", "m", "lateral position (for path keeping)"), "true_position_y"),
)

MEASUREMENTS: tuple[Connector, ...] = (
    (Connector("ax", "Real", "m/s2", "measured specific force, body x (including gravity)"),
     Connector("ay", "Real", "m/s2", "measured specific force, body y"),
     Connector("az", "Real", "m/s2", "measured specific force, body z"),
     Connector("roll_rate", "Real", "rad/s", "measured body roll rate p"),
     Connector("pitch_rate", "Real", "rad/s", "measured body pitch rate q"),
     Connector("yaw_rate", "Real", "rad/s", "measured body yaw rate r"))
    + tuple(Connector(f"omega_{w}", "Real", "rad/s", f"measured wheel speed, {w} wheel") for w in WHEELS)
    + tuple(Connector(f"torque_{w}", "Real", "N.m", f"measured net wheel torque, {w} wheel") for w in WHEELS)
    + (Connector("steering_wheel_angle", "Real", "rad", "measured steering-wheel angle"),)
)
MEASUREMENT_NAMES: tuple[str, ...] = tuple(c.name for c in MEASUREMENTS)


def _truth() -> tuple[Connector, ...]:
    rows = [
        ("vx", "m/s", "longitudinal velocity of the COG, vehicle frame"),
        ("vy", "m/s", "lateral velocity of the COG, vehicle frame"),
        ("yaw_rate", "rad/s", "yaw rate about the road normal"),
        ("roll", "rad", "body roll relative to the road plane, positive right side down"),
        ("pitch", "rad", "body pitch relative to the road plane, positive nose down"),
        ("ax", "m/s2", "kinematic longitudinal acceleration of the COG, vehicle frame"),
        ("ay", "m/s2", "kinematic lateral acceleration of the COG, vehicle frame"),
        ("mass", "kg", "actual vehicle mass including payload"),
        ("road_bank", "rad", "road bank under the car, positive left edge higher"),
        ("road_grade", "rad", "road grade under the car, positive uphill"),
        ("distance", "m", "travelled distance"),
        ("heading", "rad", "heading angle"),
        ("position_x", "m", "position along the initial heading"),
        ("position_y", "m", "position to the left of the initial heading"),
    ]
    out = [Connector(f"true_{name}", "Real", unit, text, name) for name, unit, text in rows]
    out += [Connector(f"true_specific_force_{a}", "Real", "m/s2",
                      f"noise-free specific force at the IMU, body {a} axis", "specific_force", k)
            for k, a in enumerate("xyz")]
    per_wheel = (
        ("fx", "N", "longitudinal tire force, road plane, wheel frame"),
        ("fy", "N", "lateral tire force, road plane, wheel frame"),
        ("fz", "N", "vertical tire force"),
        ("mu", "1", "road friction coefficient under the wheel"),
        ("omega", "rad/s", "wheel speed"),
        ("long_slip", "1", "longitudinal slip used by the tire force"),
        ("slip_angle", "rad", "slip angle used by the tire force"),
        ("wheel_torque", "N.m", "net drive and brake torque applied to the wheel"),
    )
    out += [Connector(f"true_{q}_{w}", "Real", unit, f"{text}, {w} wheel", q, i)
            for q, unit, text in per_wheel for i, w in enumerate(WHEELS)]
    out += [Connector(f"true_wheel_locked_{w}", "Boolean", "1", f"{w} wheel held by its brake", "wheel_locked", i)
            for i, w in enumerate(WHEELS)]
    return tuple(out)


TRUTH: tuple[Connector, ...] = _truth()
TRUTH_NAMES: tuple[str, ...] = tuple(c.name for c in TRUTH)
REAL_TRUTH_NAMES: tuple[str, ...] = tuple(c.name for c in TRUTH if c.type == "Real")
