"""Integrated-estimator FMU (FMI 2.0 co-simulation): a thin wrapper of ``vehicle_estimator``.

Interface (SPEC 5): inputs ax, ay, az [m/s2], roll_rate, pitch_rate, yaw_rate [rad/s],
omega_fl…rr [rad/s], torque_fl…rr [N.m], steering_wheel_angle [rad]; outputs vx, vy, roll, pitch,
fx_*, fy_*, fz_*, mass, road_bank, road_grade, mass_converged, wheel_valid_*, input_fault.
Parameters: the vehicle (``<field>``) and every gain of every block (``<block>_<field>``), with the
library's defaults, units and range checks at initialisation.

Errors: pythonfmu turns a Python exception into fmi2Fatal and the host then crashes in
fmi2FreeInstance, so this slave never raises. An invalid parameter is logged as fmi2Error naming it
and its range when initialisation ends, and every doStep then returns fmi2Discard; bad input values
are the estimator's business (SPEC 9: flagged in ``input_fault``, outputs stay finite). The library
is packed as ``vehicle_estimator_fmu_lib``, a name no other FMU uses.
"""

from __future__ import annotations

from dataclasses import fields

from pythonfmu import Boolean, Integer, String
from pythonfmu.enums import Fmi2Status
from vehicle_estimator_fmu_lib.fmu_support import DescribedSlave, unit_from_name
from vehicle_estimator_fmu_lib.input_guard import INPUT_NAMES
from vehicle_estimator_fmu_lib.integrated import (
    GROUP_PREFIXES,
    EstimatorParameters,
    IntegratedEstimator,
    SensorSample,
    parameters_from_flat,
)
from vehicle_estimator_fmu_lib.parameters import WHEELS, VehicleModelParameters

UNIT_OVERRIDES = {
    "vx_process_noise_velocity": "m2/s2", "vx_process_noise_bias": "m2/s4", "vx_measurement_noise": "m2/s2",
    "vx_initial_covariance": "m2/s2", "mass_id_initial_covariance_inverse_mass": "1/kg2",
    "fx_kp": "N.m.s/rad", "fx_ki": "N.m/rad", "fx_kd": "N.m.s2/rad", "fy_initial_covariance_n2": "N2",
    "bank_kd": "1", "grade_kd": "1",
}
INPUT_UNITS = {"ax": "m/s2", "ay": "m/s2", "az": "m/s2", "roll_rate": "rad/s", "pitch_rate": "rad/s",
               "yaw_rate": "rad/s", "steering_wheel_angle": "rad"}
VEHICLE_DESCRIPTIONS = {
    "mass_kg": "nominal (empty) vehicle mass; start value of the mass identification",
    "cog_to_front_axle_m": "COG to front axle, L_f", "cog_to_rear_axle_m": "COG to rear axle, L_r",
    "track_front_m": "front track width e_f", "track_rear_m": "rear track width e_r",
    "cog_height_m": "COG height H_COG", "roll_centre_height_m": "roll centre height above ground",
    "pitch_centre_height_m": "pitch centre height above ground", "roll_inertia_kg_m2": "roll inertia Ixx",
    "pitch_inertia_kg_m2": "pitch inertia Iyy", "yaw_inertia_kg_m2": "yaw inertia Izz",
    "roll_stiffness_n_m_per_rad": "roll stiffness K_phi", "roll_damping_n_m_s_per_rad": "roll damping C_phi",
    "pitch_stiffness_n_m_per_rad": "pitch stiffness K_theta", "pitch_damping_n_m_s_per_rad": "pitch damping C_theta",
    "effective_radius_m": "tire effective radius R_e", "wheel_inertia_kg_m2": "wheel spin inertia I_w",
    "drag_area_m2": "drag area Cd*A", "air_density_kg_m3": "air density",
    "rolling_resistance": "rolling resistance coefficient gamma", "steering_ratio": "steering ratio",
}


def _input_unit(name: str) -> str:
    return "rad/s" if name.startswith("omega_") else ("N.m" if name.startswith("torque_") else INPUT_UNITS[name])


class IntegratedEstimatorFmu(DescribedSlave):
    author = "vehicle-estimator project"
    description = ("Integrated vehicle-state, tire-force and parameter estimator (Rezaeian 2015): "
                   "vx, vy, roll, pitch, Fx/Fy/Fz per wheel, mass, road bank and grade")

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        defaults = EstimatorParameters()
        for f in fields(VehicleModelParameters):
            self.real(f.name, getattr(defaults.vehicle, f.name), unit_from_name(f.name),
                      VEHICLE_DESCRIPTIONS[f.name], "parameter")
        for group, prefix in GROUP_PREFIXES.items():
            gains = getattr(defaults, group)
            for f in fields(gains):
                name = f"{prefix}_{f.name}"
                value = getattr(gains, f.name)
                text = f"{group.replace('_', ' ')} block: {f.name.replace('_', ' ')}"
                if isinstance(value, bool):
                    self.other(Boolean, name, value, text, "parameter")
                elif isinstance(value, int):
                    self.other(Integer, name, value, text, "parameter")
                elif isinstance(value, str):
                    self.other(String, name, value, text, "parameter")
                else:
                    self.real(name, value, UNIT_OVERRIDES.get(name, unit_from_name(f.name)), text, "parameter")
        for name in INPUT_NAMES:
            start = 9.80665 if name == "az" else 0.0
            self.real(name, start, _input_unit(name), f"measured {name.replace('_', ' ')} (SPEC 3 axes)", "input")
        outputs = [("vx", "m/s", "longitudinal velocity at the COG"), ("vy", "m/s", "lateral velocity at the COG"),
                   ("roll", "rad", "body roll relative to the road, positive right side down"),
                   ("pitch", "rad", "body pitch relative to the road, positive nose down")]
        for q, text in (("fx", "longitudinal"), ("fy", "lateral"), ("fz", "vertical")):
            outputs += [(f"{q}_{w}", "N", f"{text} tire force, {w} wheel") for w in WHEELS]
        outputs += [("mass", "kg", "identified vehicle mass"),
                    ("road_bank", "rad", "road bank, positive left edge higher"),
                    ("road_grade", "rad", "road grade, positive uphill")]
        for name, unit, text in outputs:
            start = defaults.vehicle.mass_kg if name == "mass" else 0.0
            self.real(name, start, unit, text, "output")
        self.other(Boolean, "mass_converged", False, "the mass identification has converged and stopped", "output")
        for w in WHEELS:
            self.other(Boolean, f"wheel_valid_{w}", True, f"{w} wheel speed used by the velocity filter (matrix N)",
                       "output")
        self.other(Integer, "input_fault", 0, "bit mask of faulty inputs (bits 0-14 invalid, 16-30 frozen; "
                   "SPEC 5 input order)", "output")
        self.estimator: IntegratedEstimator | None = None

    def parameters(self) -> EstimatorParameters:
        """The EstimatorParameters the current parameter values describe (raises ValueError)."""
        return parameters_from_flat(self.values)

    def exit_initialization_mode(self) -> None:
        try:
            self.estimator = IntegratedEstimator(self.parameters())
        except (ValueError, TypeError) as error:
            self.fail(f"{self.instance_name}: invalid parameter: {error}")
            return
        self._publish()

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.error is not None or self.estimator is None:
            return self.fail(self.error or f"{self.instance_name}: doStep before initialisation")
        v = self.values
        sample = SensorSample(v["ax"], v["ay"], v["az"], v["roll_rate"], v["pitch_rate"], v["yaw_rate"],
                              tuple(v[f"omega_{w}"] for w in WHEELS), tuple(v[f"torque_{w}"] for w in WHEELS),
                              v["steering_wheel_angle"])
        try:
            self.estimator.step(sample, step_size)
        except Exception as error:  # a defect, never the user's input: report it, keep the last outputs
            self.log(f"{self.instance_name}: t={current_time:.4f} s: estimator error {error!r}", Fmi2Status.error)
            return False
        self._publish()
        return True

    def _publish(self) -> None:
        self.values.update(self.estimator.output.values())
