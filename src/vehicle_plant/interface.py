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
           "GNSS_MEASUREMENTS", "GNSS_MEASUREMENT_NAMES",
           "TRUTH_NAMES", "REAL_TRUTH_NAMES", "VEHICLE_DESCRIPTIONS", "DRIVER_DESCRIPTIONS"]


@dataclass(frozen=True)
class Connector:
    """One FMU variable of the plant or the driver."""

    name: str
    type: str  # FMI type: "Real" | "Integer" | "Boolean"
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
) + tuple((Connector(f"omega_{w}", "Real", "rad/s", f"{w} wheel speed (for the traction control)"), f"true_omega_{w}")
          for w in WHEELS)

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
# The GNSS receiver's outputs (``gnss``), published as ``meas_<name>`` beside the sensors': the
# estimator's GNSS inputs of the same names (the counter an Integer).
GNSS_MEASUREMENTS: tuple[Connector, ...] = (
    Connector("gnss_speed", "Real", "m/s", "GNSS horizontal speed over ground"),
    Connector("gnss_course", "Real", "rad", "GNSS course over ground, clockwise from north, in [0, 2 pi)"),
    Connector("gnss_vertical_velocity", "Real", "m/s", "GNSS vertical velocity, positive up"),
    Connector("gnss_speed_accuracy", "Real", "m/s", "the receiver's 1 sigma speed accuracy (0: none reported)"),
    Connector("gnss_solution_count", "Integer", "1", "GNSS solutions arrived (0: no receiver or no fix yet)"),
    Connector("gnss_heading", "Real", "rad", "dual-antenna heading, clockwise from north (0: none)"),
    Connector("gnss_heading_accuracy", "Real", "rad", "1 sigma of the dual-antenna heading (0: none)"),
)
GNSS_MEASUREMENT_NAMES: tuple[str, ...] = tuple(c.name for c in GNSS_MEASUREMENTS)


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
        ("peak_friction", "1", "tire-road peak friction coefficient: the wheels' mean of road mu times the "
                                "tire's peak (mean of pure-slip Dx/Fz, Dy/Fz) at its static load"),
        ("distance", "m", "travelled distance"),
        ("heading", "rad", "heading angle"),
        ("position_x", "m", "position along the initial heading"),
        ("position_y", "m", "position to the left of the initial heading"),
    ]
    out = [Connector(f"true_{name}", "Real", unit, text, name) for name, unit, text in rows]
    out += [Connector(f"true_specific_force_{a}", "Real", "m/s2",
                      f"noise-free specific force at the sprung-mass COG (an ideal IMU), body {a} axis",
                      "specific_force", k) for k, a in enumerate("xyz")]
    per_wheel = (
        ("fx", "N", "longitudinal tire force, road plane, wheel frame"),
        ("fy", "N", "lateral tire force, road plane, wheel frame"),
        ("fz", "N", "vertical tire force"),
        ("mu", "1", "road friction coefficient under the wheel"),
        ("omega", "rad/s", "wheel speed"),
        ("long_slip", "1", "longitudinal slip used by the tire force"),
        ("slip_angle", "rad", "slip angle used by the tire force"),
        ("wheel_torque", "N.m", "net drive and brake torque applied to the wheel"),
        ("rolling_radius", "m", "rolling radius under the wheel's load"),
    )
    out += [Connector(f"true_{q}_{w}", "Real", unit, f"{text}, {w} wheel", q, i)
            for q, unit, text in per_wheel for i, w in enumerate(WHEELS)]
    out += [Connector(f"true_cornering_stiffness_{axle}", "Real", "N/rad",
                      f"{axle} axle's cornering stiffness at the static load (both tires' Magic Formula K_y)",
                      "cornering_stiffness", i) for i, axle in enumerate(("front", "rear"))]
    out += [Connector(f"true_wheel_locked_{w}", "Boolean", "1", f"{w} wheel held by its brake", "wheel_locked", i)
            for i, w in enumerate(WHEELS)]
    return tuple(out)


TRUTH: tuple[Connector, ...] = _truth()
TRUTH_NAMES: tuple[str, ...] = tuple(c.name for c in TRUTH)
REAL_TRUTH_NAMES: tuple[str, ...] = tuple(c.name for c in TRUTH if c.type == "Real")


# The plant FMU's vehicle parameters (``VehicleParameters.scalar_parameters``), described.
VEHICLE_DESCRIPTIONS = {
    "mass_kg": "empty vehicle mass including unsprung masses",
    "cog_to_front_axle_m": "longitudinal distance COG to front axle (l_f), empty",
    "cog_to_rear_axle_m": "longitudinal distance COG to rear axle (l_r), empty",
    "cog_lateral_offset_m": "lateral COG position, left positive, empty",
    "track_front_m": "front track width",
    "track_rear_m": "rear track width",
    "cog_height_m": "COG height above ground, empty",
    "roll_centre_height_front_m": "front roll centre height",
    "roll_centre_height_rear_m": "rear roll centre height",
    "pitch_centre_height_m": "pitch centre height (anti-dive/anti-squat geometry)",
    "sprung_roll_inertia_kg_m2": "sprung-mass roll inertia about its COG",
    "sprung_pitch_inertia_kg_m2": "sprung-mass pitch inertia about its COG",
    "yaw_inertia_kg_m2": "whole-vehicle yaw inertia",
    "unsprung_mass_front_kg": "unsprung mass per front corner",
    "unsprung_mass_rear_kg": "unsprung mass per rear corner",
    "spring_rate_front_n_per_m": "front spring rate at the wheel",
    "spring_rate_rear_n_per_m": "rear spring rate at the wheel",
    "damper_rate_front_n_s_per_m": "front damper rate at the wheel",
    "damper_rate_rear_n_s_per_m": "rear damper rate at the wheel",
    "anti_roll_bar_front_n_per_m": "front anti-roll bar rate at the wheel",
    "anti_roll_bar_rear_n_per_m": "rear anti-roll bar rate at the wheel",
    "tire_vertical_stiffness_n_per_m": "tire vertical stiffness",
    "tire_vertical_damping_n_s_per_m": "tire vertical damping",
    "effective_radius_m": "tire effective rolling radius",
    "wheel_inertia_kg_m2": "wheel spin inertia per wheel",
    "drag_area_m2": "aerodynamic drag area Cd*A",
    "air_density_kg_m3": "air density",
    "rolling_resistance": "rolling resistance coefficient f0",
    "rolling_radius_offset_fl": "rolling radius offset of the fl wheel, fraction of the effective radius",
    "rolling_radius_offset_fr": "rolling radius offset of the fr wheel, fraction of the effective radius",
    "rolling_radius_offset_rl": "rolling radius offset of the rl wheel, fraction of the effective radius",
    "rolling_radius_offset_rr": "rolling radius offset of the rr wheel, fraction of the effective radius",
    "rolling_radius_load_factor": "share of the tire's extra vertical deflection the rolling radius loses (about 1/3)",
    "rolling_resistance_v2_s2_per_m2": "speed term f2 of the rolling resistance f = f0 + f2 v^2",
    "rolling_resistance_smoothing_m_s": "rolling speed over which the rolling resistance's sign is smoothed",
    "steering_ratio": "steering-wheel angle / road-wheel angle",
}

# The driver FMU's parameters (``DriverParameters``), described.
DRIVER_DESCRIPTIONS = {
    "steering_profile": "steering profile: straight, step, sine, double_lane_change or table",
    "steer_amplitude_rad": "steering-wheel angle amplitude",
    "steer_frequency_hz": "steering frequency (sine, double lane change)",
    "steer_start_s": "start time of the steering profile",
    "steer_cycles": "number of sine periods",
    "steer_ramp_s": "ramp time of the step profile",
    "steer_dwell_s": "straight dwell between the two lane changes",
    "steer_table": "steering-wheel angle [rad] over time [s], 't:d, ...' (the table profile)",
    "steering_ratio": "steering-wheel angle / road-wheel angle (for path keeping)",
    "path_gain_rad_per_m": "path keeping: road-wheel angle per metre of lateral offset (0 = off)",
    "heading_gain": "path keeping: road-wheel angle per radian of heading (0 = off)",
    "speed_profile": "target speed [m/s] over time [s], 't:v, ...'",
    "kp_n_m_per_m_s": "speed PI proportional gain (total wheel torque per m/s)",
    "ki_n_m_per_m": "speed PI integral gain (total wheel torque per m)",
    "vehicle_mass_kg": "mass used for the torque feedforward",
    "wheel_radius_m": "wheel radius used for the torque feedforward",
    "drive_front_share": "share of drive torque on the front axle (0 RWD, 1 FWD)",
    "brake_front_share": "share of brake torque on the front axle",
    "max_drive_torque_n_m": "largest drive torque per wheel from the speed controller",
    "max_brake_torque_n_m": "largest brake torque per wheel from the speed controller",
    "brake_events": "brake events 't0:t1:front:rear, ...' (torque per wheel, N.m)",
    "launch_profile": "open-loop launch: total drive torque [N.m] over time [s], 't:T, ...'",
    "hold_torque_n_m": "parking hold brake torque per wheel",
    "drive_lag_s": "time constant of the drive torque",
    "traction_control_slip": "drive slip above which a wheel's drive torque is cut (0: no traction control)",
    "brake_lag_s": "time constant of the brake torque",
}
