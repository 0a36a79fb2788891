"""The estimator's interface as one table: every input and output of the estimator FMU, declared once.

Each row is a ``Signal``: name, causality, FMI type, SI unit, display unit, description, and for
inputs the ``input_fault`` bit and the input-guard parameter that bounds it, for outputs the
plant's truth connector it is scored against and how. Everything that lists signals reads this
table: ``SensorSample`` and ``EstimatorOutput`` (the library), the input guard's fault flags, the
FMU wrapper (variables, units, descriptions), the rig runner and the SSP generator (connectors),
scoring and plots (truth pairs, display units) and the FMU's documentation.

Adding an output is one row here plus the block that computes it and the ``EstimatorOutput`` field
it is stored in; a test checks that every row has its field.

Parameters are the fields of ``EstimatorParameters``' dataclasses (name, type, default; the unit
is the name's suffix, the range the dataclass's ``RANGES``), flattened by
``flat_parameters``; they are not repeated here.
"""

from __future__ import annotations

from dataclasses import dataclass

from vehicle_common.units import to_display as display_value

from .parameter_descriptions import describe_parameter
from .vehicle_data_sheet import GRAVITY_M_S2, WHEELS

__all__ = ["Signal", "INPUTS", "OUTPUTS", "INPUT_NAMES", "OUTPUT_NAMES", "REAL_OUTPUT_NAMES",
           "FROZEN_SHIFT", "STD_OUTPUTS", "GNSS_INPUTS", "GNSS_INPUT_NAMES", "ALL_INPUTS", "ALL_INPUT_NAMES",
           "GNSS_FAULT_BIT", "GNSS_IMPLAUSIBLE_SHIFT",
           "signal", "to_display", "parameter_description", "INPUT_AX",
           "INPUT_AY", "INPUT_AZ", "INPUT_ROLL_RATE", "INPUT_PITCH_RATE", "INPUT_YAW_RATE", "INPUT_OMEGA",
           "INPUT_TORQUE", "INPUT_STEERING"]

# A frozen input sets its bit shifted by this (bits 16–30; bits 0–14 mean invalid).
FROZEN_SHIFT = 16
# The GNSS receiver's inputs follow the sensors' (``ALL_INPUTS``). A 32-bit Integer has no room for
# an invalid and a frozen bit of each: ``input_fault`` bit 15 says the receiver's solution holds a
# value not finite or out of range (the whole solution is ignored), and ``input_implausible``
# bit 15 + j says GNSS input j (``GNSS_INPUT_NAMES``' order) is frozen while its counter advances
# or jumped beyond its accuracy (multipath, a speed the wheels contradict), and is not used.
GNSS_FAULT_BIT = 15
GNSS_IMPLAUSIBLE_SHIFT = 15



@dataclass(frozen=True)
class Signal:
    """One FMU input or output."""

    name: str
    causality: str  # "input" | "output"
    type: str  # FMI type: "Real" | "Integer" | "Boolean"
    unit: str  # SI unit as FMI writes it ("1" dimensionless)
    description: str
    display_unit: str | None = None  # the unit's display unit in vehicle_common.units.DISPLAY_UNITS, or None
    start: float | int | bool = 0.0
    # Inputs: bit of ``input_fault`` (frozen: bit + FROZEN_SHIFT) and the InputGuardParameters field
    # bounding |value|.
    fault_bit: int | None = None
    limit: str | None = None
    # Outputs: the EstimatorOutput field (and the wheel index into it), the plant's truth connector
    # and how scoring treats it ("signal": NRMS/RMS/max; "mass"; "road_angle"; None: not scored).
    field: str | None = None
    wheel: int | None = None
    truth: str | None = None
    scored_as: str | None = None
    plot: str | None = None  # the figure of vehicle_rigs.plots it is drawn in
    std_of: str | None = None  # a ``<output>_std`` row: the output it is the 1σ of


def _inputs() -> tuple[Signal, ...]:
    rows = [
        ("ax", "m/s2", None, "longitudinal specific force at the IMU, body x (including gravity)", "accel_limit_m_s2"),
        ("ay", "m/s2", None, "lateral specific force at the IMU, body y, positive left", "accel_limit_m_s2"),
        ("az", "m/s2", None, "vertical specific force at the IMU, body z (+9.81 parked level)", "accel_limit_m_s2"),
        ("roll_rate", "rad/s", "deg/s", "body roll rate p about x", "rate_limit_rad_s"),
        ("pitch_rate", "rad/s", "deg/s", "body pitch rate q about y", "rate_limit_rad_s"),
        ("yaw_rate", "rad/s", "deg/s", "body yaw rate r about z, positive turning left", "rate_limit_rad_s"),
    ]
    rows += [(f"omega_{w}", "rad/s", None, f"wheel speed, {w} wheel", "wheel_speed_limit_rad_s") for w in WHEELS]
    rows += [(f"torque_{w}", "N.m", None, f"net wheel torque (drive minus brake, positive drives forward), {w} wheel",
              "torque_limit_n_m") for w in WHEELS]
    rows += [("steering_wheel_angle", "rad", "deg", "steering-wheel angle, positive left", "steering_limit_rad")]
    return tuple(Signal(name, "input", "Real", unit, text, display, GRAVITY_M_S2 if name == "az" else 0.0,
                        fault_bit=bit, limit=limit)
                 for bit, (name, unit, display, text, limit) in enumerate(rows))


def _gnss_inputs() -> tuple[Signal, ...]:
    rows = [
        ("gnss_speed", "Real", "m/s", "km/h", "GNSS horizontal speed over ground"),
        ("gnss_course", "Real", "rad", "deg", "GNSS course over ground, clockwise from true north, in [0, 2 pi)"),
        ("gnss_vertical_velocity", "Real", "m/s", None, "GNSS vertical velocity, positive up"),
        ("gnss_speed_accuracy", "Real", "m/s", None,
         "the receiver's own 1 sigma speed accuracy; 0: none given (gnss_speed_std_m_s is used)"),
        ("gnss_solution_count", "Integer", "1", None,
         "increments with every new GNSS solution and is held between; 0: no receiver or no fix yet"),
        ("gnss_heading", "Real", "rad", "deg", "dual-antenna GNSS heading, clockwise from true north, in [0, 2 pi)"),
        ("gnss_heading_accuracy", "Real", "rad", "deg", "1 sigma of gnss_heading; 0: no dual-antenna heading"),
    ]
    return tuple(Signal(name, "input", kind, unit, text, display, 0 if kind == "Integer" else 0.0,
                        fault_bit=GNSS_IMPLAUSIBLE_SHIFT + j)
                 for j, (name, kind, unit, display, text) in enumerate(rows))


def _outputs() -> tuple[Signal, ...]:
    def real(name, unit, text, display=None, truth=None, scored_as="signal", plot="states", field=None, wheel=None):
        return Signal(name, "output", "Real", unit, text, display, field=field or name, wheel=wheel,
                      truth=truth if truth is not None else f"true_{name}", scored_as=scored_as, plot=plot)

    rows = [
        real("vx", "m/s", "longitudinal velocity at the COG, body frame", "km/h"),
        real("vy", "m/s", "lateral velocity at the COG, body frame, positive left"),
        real("roll", "rad", "body roll relative to the road, positive right side down", "deg"),
        real("pitch", "rad", "body pitch relative to the road, positive nose down", "deg"),
    ]
    for q, text in (("fx", "longitudinal tire force, wheel frame"), ("fy", "lateral tire force, wheel frame"),
                    ("fz", "vertical tire force")):
        rows += [real(f"{q}_{w}", "N", f"{text}, {w} wheel", plot=f"{q}_forces", field=q, wheel=i)
                 for i, w in enumerate(WHEELS)]
    rows += [
        real("mass", "kg", "identified vehicle mass", scored_as="mass"),
        real("road_bank", "rad", "road bank, positive left edge higher", "deg", scored_as="road_angle"),
        real("road_grade", "rad", "road grade, positive uphill", "deg", scored_as="road_angle"),
        Signal("mass_converged", "output", "Boolean", "1",
               "the mass identification has stopped and the mass's 99 % interval (±2.576 mass_std) lies "
               "within valid_mass_relative_error of the estimate",
               start=False, field="mass_converged"),
    ]
    rows += [Signal(f"wheel_valid_{w}", "output", "Boolean", "1",
                    f"{w} wheel speed used by the velocity filter (slip-detection matrix N)", start=True,
                    field="wheel_valid", wheel=i) for i, w in enumerate(WHEELS)]
    rows += [real(f"cornering_stiffness_{axle}", "N/rad",
                  f"{axle} axle cornering stiffness (both tires), identified while cornering in the linear range",
                  scored_as=None, plot="identified", field="cornering_stiffness", wheel=i)
             for i, axle in enumerate(("front", "rear"))]
    rows += [Signal("cornering_stiffness_valid", "output", "Boolean", "1",
                    "the cornering stiffnesses are identified (enough excitation, relative std below the bound)",
                    start=False, field="cornering_stiffness_valid")]
    rows += [real("road_friction", "1", "tire-road peak friction coefficient, identified where a tire reaches "
                  "its peak (a lower bound, or the prior, otherwise)", truth="true_peak_friction", scored_as=None,
                  plot="identified"),
             Signal("road_friction_valid", "output", "Boolean", "1",
                    "road_friction was identified from a tire at its peak within the last friction_valid_hold_s",
                    start=False, field="road_friction_valid")]
    rows += [real(name, unit, text, display, truth="", scored_as=None, plot=None, field="sensor_biases", wheel=i)
             for i, (name, unit, display, text) in enumerate((
                 ("accel_bias_x", "m/s2", None, "identified accelerometer x bias (the mass identification's "
                  "intercept while driving; 0 until identified), removed from a_x for every block"),
                 ("gyro_bias_roll", "rad/s", "deg/s", "identified roll-rate gyro bias (standstill calibration plus "
                  "the roll observer's bias state, learnt while driving)"),
                 ("gyro_bias_pitch", "rad/s", "deg/s", "identified pitch-rate gyro bias (standstill calibration "
                  "plus the pitch observer's bias state, learnt while driving)"),
                 ("gyro_bias_yaw", "rad/s", "deg/s", "identified yaw-rate gyro bias (standstill calibration)"),
             ))]
    rows += [real(f"imu_mounting_{axis}", "rad", f"IMU mounting {axis} (yaw, then pitch, then roll, as "
                  "imu_mounting_*_rad): the data sheet's plus what the online alignment learnt", "deg", truth="",
                  scored_as=None, plot=None, field="imu_mounting", wheel=i)
             for i, axis in enumerate(("roll", "pitch", "yaw"))]
    rows += [
        real("rolling_radius", "m", "the wheels' rolling radius: the data sheet's effective radius, learnt from the "
             "GNSS speed while the wheels anchor v_x", truth="", scored_as=None, plot=None),
        real("heading_offset", "rad", "GNSS heading offset: the yaw angle from north (counter-clockwise) less the "
             "integrated yaw rate, learnt from the course (or the dual-antenna heading); gives v_y", "deg",
             truth="", scored_as=None, plot=None),
        real("ax_total_offset", "m/s2", "the a_x channel's total offset: the accelerometer's plus g times the "
             "pitch misalignment (the GNSS flight-path angle splits it from the grade; without one, the mass "
             "identification's intercept)", truth="", scored_as=None, plot=None),
        Signal("rolling_radius_valid", "output", "Boolean", "1", "rolling_radius is learnt: its 99 % interval lies "
               "within gnss_radius_valid_relative_error", start=False, field="rolling_radius_valid"),
        Signal("heading_offset_valid", "output", "Boolean", "1", "heading_offset is learnt: its 99 % interval lies "
               "within gnss_heading_valid_error_rad", start=False, field="heading_offset_valid"),
        Signal("ax_total_offset_valid", "output", "Boolean", "1", "ax_total_offset is learnt: its 99 % interval lies "
               "within gnss_offset_valid_error_m_s2", start=False, field="ax_total_offset_valid"),
        Signal("gnss_in_use", "output", "Boolean", "1", "a GNSS solution was fused within gnss_timeout_s (v_x, v_y "
               "and the grade carry it)", start=False, field="gnss_in_use"),
    ]
    rows += [Signal("input_fault", "output", "Integer", "1",
                    f"bit mask of faulty inputs: bit i (0-14) input i not finite, out of its range or a spike, "
                    f"bit i+{FROZEN_SHIFT} input i frozen or stale; inputs in interface order; bit {GNSS_FAULT_BIT}: "
                    "the GNSS solution holds a value not finite or out of range", start=0,
                    field="input_fault"),
             Signal("input_implausible", "output", "Integer", "1",
                    "bit mask of inputs that disagree with the other sensors (analytic redundancy) or carry a noise "
                    "burst: bit i (0-14) input i, interface order; bit 15+j: GNSS input j (gnss_speed, gnss_course, "
                    "...) frozen while its counter advances, or a jump beyond its accuracy", start=0,
             field="input_implausible"),
             Signal("estimate_degraded", "output", "Boolean", "1",
                    "some input is faulty or implausible and is being substituted from the other sensors",
                    start=False, field="estimate_degraded")]
    # The 1σ of every estimate (vehicle_estimator.uncertainty), after the table's other rows.
    estimates = [s for s in rows if s.type == "Real"]
    rows += [Signal(f"{s.name}_std", "output", "Real", s.unit, f"1 sigma of {s.name} (its standard deviation: the "
                    "filters' covariances, the error models and what the sensors and the data sheet leave open)",
                    s.display_unit, field=f"{s.field}_std" if s.field != "sensor_biases" else "sensor_bias_std",
                    wheel=s.wheel, truth="", std_of=s.name) for s in estimates]
    return tuple(rows)


INPUTS: tuple[Signal, ...] = _inputs()
OUTPUTS: tuple[Signal, ...] = _outputs()
INPUT_NAMES: tuple[str, ...] = tuple(s.name for s in INPUTS)
GNSS_INPUTS: tuple[Signal, ...] = _gnss_inputs()
GNSS_INPUT_NAMES: tuple[str, ...] = tuple(s.name for s in GNSS_INPUTS)
# every input of the FMU: the sensors', then the receiver's (``step_values`` takes either)
ALL_INPUTS: tuple[Signal, ...] = INPUTS + GNSS_INPUTS
ALL_INPUT_NAMES: tuple[str, ...] = INPUT_NAMES + GNSS_INPUT_NAMES
OUTPUT_NAMES: tuple[str, ...] = tuple(s.name for s in OUTPUTS)
REAL_OUTPUT_NAMES: tuple[str, ...] = tuple(s.name for s in OUTPUTS if s.type == "Real")
# Each estimate's 1σ output: estimate name → its ``<name>_std`` output.
STD_OUTPUTS: dict[str, str] = {s.std_of: s.name for s in OUTPUTS if s.std_of is not None}
# Each input's position in INPUT_NAMES: ``SensorSample.as_list``'s order and its ``input_fault`` bit.
INPUT_AX, INPUT_AY, INPUT_AZ, INPUT_ROLL_RATE, INPUT_PITCH_RATE, INPUT_YAW_RATE = (
    INPUT_NAMES.index(name) for name in ("ax", "ay", "az", "roll_rate", "pitch_rate", "yaw_rate"))
INPUT_OMEGA: tuple[int, ...] = tuple(INPUT_NAMES.index(f"omega_{w}") for w in WHEELS)  # fl, fr, rl, rr
INPUT_TORQUE: tuple[int, ...] = tuple(INPUT_NAMES.index(f"torque_{w}") for w in WHEELS)
INPUT_STEERING = INPUT_NAMES.index("steering_wheel_angle")
_BY_NAME = {s.name: s for s in ALL_INPUTS + OUTPUTS}


def signal(name: str) -> Signal:
    """The row of ``name`` (KeyError naming it if there is none)."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"the estimator has no input or output {name!r}") from None


def to_display(name: str, value: float) -> tuple[float, str]:
    """``value`` of signal ``name`` in its display unit (or its SI unit when it has none)."""
    s = signal(name)
    if s.display_unit is None:
        return value, s.unit
    return display_value(value, s.unit, s.display_unit), s.display_unit


def parameter_description(group: str, field_name: str) -> str:
    """The description of parameter ``field_name`` of ``EstimatorParameters.<group>``."""
    return describe_parameter(group, field_name)
