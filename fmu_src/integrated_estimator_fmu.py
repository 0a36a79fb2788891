"""Integrated-estimator FMU (FMI 2.0 co-simulation): a thin wrapper of ``vehicle_estimator``.

Interface: the inputs and outputs of ``vehicle_estimator.interface`` (one table, with
units, display units and descriptions). Parameters: the vehicle (``<field>``) and every gain of
every block (``<block>_<field>``), with the library's defaults, the unit their name's suffix
declares, the library's ``RANGES`` as min/max, and the library's checks when initialisation ends
(``fmi2ExitInitializationMode`` returns fmi2Error naming an invalid one); and ``sample_time_s``,
the estimator's own step: a communication step of n samples runs n estimator steps on the held
inputs, any other step is refused (``fmi2_instance``). Bad input values are the estimator's
business (flagged in ``input_fault``, outputs stay finite). The library is packed as
``vehicle_estimator_fmu_lib``, a name no other FMU uses.
"""

from __future__ import annotations

import html
import operator

from vehicle_estimator_fmu_lib.estimator_parameters import EstimatorParameters
from vehicle_estimator_fmu_lib.fmu_support import Boolean, Integer, Slave, Status, String, unit_from_name
from vehicle_estimator_fmu_lib.input_guard import InputFault
from vehicle_estimator_fmu_lib.integrated import IntegratedEstimator
from vehicle_estimator_fmu_lib.interface import (
    ALL_INPUT_NAMES,
    ALL_INPUTS,
    FROZEN_SHIFT,
    GNSS_FAULT_BIT,
    GNSS_IMPLAUSIBLE_SHIFT,
    GNSS_INPUTS,
    INPUTS,
    OUTPUTS,
    parameter_description,
)
from vehicle_estimator_fmu_lib.parameter_names import (
    flat_parameter_groups,
    flat_parameter_ranges,
    flat_parameters,
    parameters_from_flat,
)
from vehicle_estimator_fmu_lib.vehicle_common.units import SAMPLE_TIME_S

_KINDS = {bool: Boolean, int: Integer, str: String}
_inputs_of = operator.itemgetter(*ALL_INPUT_NAMES)  # the variable table → the inputs in interface order


class IntegratedEstimatorFmu(Slave):
    description = ("Integrated vehicle-state, tire-force and parameter estimator (Rezaeian 2015): "
                   "vx, vy, roll, pitch, Fx/Fy/Fz per wheel, mass, road bank and grade")
    sample_time_parameter = "sample_time_s"

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        defaults = EstimatorParameters()
        ranges = flat_parameter_ranges()
        # Parameters: every field of EstimatorParameters, flattened; the unit is the name's suffix.
        for (name, value), (group, field_name) in zip(flat_parameters(defaults).items(),
                                                      flat_parameter_groups().values()):
            text = parameter_description(group, field_name)
            kind = _KINDS.get(type(value))
            if kind is None:
                low, high = ranges.get(name, (None, None))
                self.real(name, value, unit_from_name(field_name), text, "parameter", low, high)
            else:
                self.other(kind, name, value, text, "parameter")
        self.real("sample_time_s", SAMPLE_TIME_S, "s", "the estimator's sample time: a communication step must be "
                  "a whole multiple of it (n samples: n estimator steps on the held inputs)", "parameter", 1e-4, 0.1)
        # Inputs and outputs: the interface table.
        for s in ALL_INPUTS + OUTPUTS:
            if s.type == "Real":
                start = defaults.vehicle.mass_kg if s.name == "mass" else s.start
                self.real(s.name, start, s.unit, s.description, s.causality, display_unit=s.display_unit)
            else:
                self.other(s.type, s.name, s.start, s.description, s.causality)
        self.estimator: IntegratedEstimator | None = None

    def parameters(self) -> EstimatorParameters:
        """The EstimatorParameters the current parameter values describe (raises ValueError)."""
        return parameters_from_flat(self.values)

    def initialize(self) -> None:
        self.estimator = IntegratedEstimator(self.parameters())
        self._publish()

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            self.estimator.step_values(_inputs_of(self.values), step_size)
        except Exception as error:  # a defect, never the user's input: report it, keep the last outputs
            self.log(f"t={current_time:.4f} s: estimator error {error!r}", Status.ERROR)
            return False
        self._publish()
        return True

    def _publish(self) -> None:
        self.estimator.output.store_values(self.values)

    def documentation_sections(self) -> list[tuple[str, str]]:
        conventions = (
            "<ul><li>Axes: ISO 8855 (x forward, y left, z up), SI units; angles in rad (shown in deg).</li>"
            "<li>Roll positive right side down; pitch positive nose down; road bank positive left edge higher; "
            "road grade positive uphill.</li>"
            "<li>Accelerometer inputs are specific force (parked level: a_z = +9.81 m/s²).</li>"
            "<li>Wheel order fl, fr, rl, rr; torques are net (drive minus brake), positive driving forward.</li>"
            f"<li>Sample time <code>sample_time_s</code> (default {SAMPLE_TIME_S} s): communication steps must be "
            "whole multiples of it; any other step returns fmi2Discard.</li></ul>")
        rows = "".join(
            f"<tr><td>{s.fault_bit}</td><td>{s.fault_bit + FROZEN_SHIFT}</td>"
            f"<td><code>{html.escape(s.name)}</code></td>"
            f"<td><code>InputFault.{InputFault(1 << s.fault_bit).name}</code></td></tr>" for s in INPUTS)
        faults = (
            "<p><code>input_fault</code>: bit i — input i is not finite, outside its measuring range, or a spike "
            f"(the value is not used, the last valid one is held); bit i+{FROZEN_SHIFT} — input i is frozen or "
            "stale. <code>input_implausible</code>: bit i — input i disagrees with the other sensors (analytic "
            "redundancy) or carries a noise burst. <code>estimate_degraded</code>: some input is being substituted."
            "</p><table><thead><tr><th>invalid bit</th><th>frozen bit</th><th>input</th><th>name</th></tr></thead>"
            f"<tbody>{rows}</tbody></table>"
            f"<p>GNSS: <code>input_fault</code> bit {GNSS_FAULT_BIT} — the receiver's solution holds a value not "
            "finite or out of range (the solution is not used). <code>input_implausible</code> bit "
            f"{GNSS_IMPLAUSIBLE_SHIFT}+j — GNSS input j ("
            + ", ".join(f"{j}: <code>{s.name}</code>" for j, s in enumerate(GNSS_INPUTS))
            + ") is frozen while the solution counter advances, or jumped beyond its accuracy (multipath, a speed "
            "the wheels contradict); it is not used. A counter that stops is an outage, not a fault.</p>")
        gnss = (
            "<p>A GNSS receiver is optional. Connect <code>gnss_speed</code>, <code>gnss_course</code> (clockwise "
            "from north), <code>gnss_vertical_velocity</code>, <code>gnss_speed_accuracy</code> (0 if the receiver "
            "gives none) and <code>gnss_solution_count</code> (incremented with every new solution; leave it 0 "
            "without a receiver), and a dual-antenna heading with its accuracy if there is one. Set "
            "<code>gnss_latency_s</code> and the antenna's position from the COG, "
            "<code>gnss_antenna_position_x_m</code>, <code>_y_m</code>, <code>_z_m</code>.</p>"
            "<p>With it the estimator learns the wheels' rolling radius (<code>rolling_radius</code>), the a_x "
            "channel's total offset, which splits a pitch misalignment from the grade "
            "(<code>ax_total_offset</code>), and a heading offset that turns the course into a sideslip "
            "(<code>heading_offset</code>); v_x, v_y and <code>road_grade</code> carry them, with their sigma. "
            "Each has a flag that turns true when its sigma is within its bound. A single antenna says nothing "
            "about roll: the bank and the a_y offset stay summed, as without it. In an outage the corrections fade "
            "with <code>gnss_*_correlation_s</code> and the sigma grows back to the estimator's own; what was learnt "
            "is kept. <code>gnss_in_use</code> says whether a solution was fused lately.</p>")
        uncertainty = (
            "<p>Every estimate <code>x</code> has an output <code>x_std</code>: its 1&sigma; in the same unit, from "
            "the filters' covariances, error models through the blocks that have none, and what the sensors and "
            "the data sheet leave open. Set those from your data sheets: <code>spec_accel_offset_std_m_s2</code>, "
            "<code>spec_gyro_offset_std_rad_s</code>, <code>spec_torque_gain_relative_std</code> (sensors), "
            "<code>sheet_*_relative_std</code> (mass, COG height, inertias, roll and pitch stiffness, effective "
            "radius) and <code>sheet_road_friction_std</code>. With an IMU and wheel speeds only, a constant a_y "
            "offset and a constant bank read the same: <code>road_bank_std</code> never falls below "
            "<code>spec_accel_offset_std_m_s2</code> / g. The <code>std_*</code> parameters are the error models' "
            "coefficients, fitted on simulated worlds; leave them unless you refit them.</p>"
            "<p>Validity flags: <code>mass_converged</code>, <code>cornering_stiffness_valid</code> and "
            "<code>road_friction_valid</code> are true only while the estimate's 99 % interval "
            "(&plusmn;2.576&sigma;) lies within the bound you declare (<code>valid_mass_relative_error</code>, "
            "<code>valid_cornering_stiffness_relative_error</code>, <code>valid_road_friction_error</code>) and "
            "the identification's own gates hold.</p>")
        start_up = (
            "<ul><li><b>A standstill</b> of about a second (every wheel still, a steady a_x) calibrates the gyros' "
            "zero rates (<code>gyro_cal_*</code>). A start at speed works: the body angles and the bank then carry "
            "the gyro offset's &sigma; (<code>spec_gyro_offset_std_rad_s</code>) until the first stop.</li>"
            "<li><b>A launch or a brake</b> on a straight road identifies the mass and the accelerometer's x offset "
            "(<code>mass_id_*</code>): until then <code>mass</code> is <code>mass_kg</code> with "
            "<code>sheet_mass_relative_std</code> as its &sigma;. It converges within a few seconds of "
            "longitudinal excitation (<code>mass_converged</code>) and opens again after every stop of "
            "<code>mass_id_reopen_stop_s</code>.</li>"
            "<li><b>Cornering</b> below about 3 m/s&sup2; of lateral acceleration identifies the cornering "
            "stiffness (<code>cornering_stiffness_valid</code> after a few seconds of it); the road friction "
            "needs a tire at its limit and stays at <code>friction_prior</code> until one is.</li>"
            "<li><b>The data sheet</b> as parameters: mass, axle distances, track widths, COG height, roll and "
            "pitch centre heights, inertias, roll and pitch stiffness and damping, effective radius, steering "
            "ratio. Set <code>sheet_*</code> to how well you know them: the outputs' &sigma; follow.</li>"
            "<li>Inputs must be finite before the first step; an input that is not (NaN, out of range, frozen) "
            "is flagged in <code>input_fault</code> and its last valid value held.</li></ul>")
        sensors = (
            "<p>Every input has a Boolean parameter <code>&lt;input&gt;_available</code> (true by default). Set it "
            "false for an input your car does not have: its value is ignored from the first step and never flagged, "
            "the estimator runs on the others, and the sigma of what needs it says what is lost. Without wheel "
            "torques the mass stays <code>mass_kg</code> and F_x comes from the measured acceleration, split by the "
            "axles' slip or by <code>drive_front_share</code> and <code>brake_front_share</code>. A CAN-only car "
            "(wheel speeds, steering, yaw rate, a_y) sets <code>ax_available</code>, <code>az_available</code>, "
            "<code>roll_rate_available</code>, <code>pitch_rate_available</code> and the four "
            "<code>torque_*_available</code> false.</p>"
            "<p>The IMU's mounting: <code>imu_mounting_roll_rad</code>, <code>imu_mounting_pitch_rad</code>, "
            "<code>imu_mounting_yaw_rad</code> (its axes the body's turned by yaw, then pitch, then roll) and how "
            "sure you are of them, <code>imu_mounting_angle_std_rad</code>: 0.005 for the car's own sensor cluster, "
            "0.02 for a logger on a bracket, 0.05 for a phone in a windshield holder. A mounting pitch and the road's "
            "grade read alike (a_x − dv_x/dt sees g(grade + pitch)): the grade's sigma carries what you declare. "
            "The outputs <code>imu_mounting_roll</code>, <code>_pitch</code>, <code>_yaw</code> report what the "
            "driving reveals of the angles, with their sigma, for you to type in for the next drive.</p>")
        return [("Conventions", conventions), ("What the estimator needs at start-up", start_up),
                ("The car's sensors and the IMU's mounting", sensors), ("Uncertainty and validity", uncertainty),
                ("GNSS receiver (optional)", gnss), ("Fault bits", faults)]
