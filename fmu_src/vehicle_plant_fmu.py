"""Vehicle-plant FMU (FMI 2.0 co-simulation): a thin wrapper of the ``vehicle_plant`` library.

Inputs are the driver's commands; outputs are the sensor measurements (``meas_*``, what the
estimator sees) and the ground truth (``true_*``, what it is scored against). Parameters are the
vehicle, tire, payload, road and sensor settings; all are checked when initialisation ends
(``fmi2ExitInitializationMode`` returns fmi2Error naming an invalid one and its range). A NaN or
infinite input refuses the step (fmi2Discard with a message); the state is kept, never NaN. Any
positive step size is integrated (RK4 sub-steps of at most ``max_substep_s``).

The library is packed into this FMU's resources as ``vehicle_plant_fmu_lib`` (see vehicle_fmus.build),
a name no other FMU uses.
"""

from __future__ import annotations

import functools
from dataclasses import fields, replace

from vehicle_plant_fmu_lib.fmu_support import AUTO, Boolean, Integer, Slave, Status, String, unit_from_name
from vehicle_plant_fmu_lib.gnss import GNSS_OUTPUTS, GnssParameters, GnssReceiver, outages_from_text
from vehicle_plant_fmu_lib.interface import (
    DRIVER_COMMANDS,
    GNSS_MEASUREMENTS,
    MEASUREMENTS,
    TRUTH,
    VEHICLE_DESCRIPTIONS,
)
from vehicle_plant_fmu_lib.parameters import SUV_EQUINOX, Payload
from vehicle_plant_fmu_lib.road import Road
from vehicle_plant_fmu_lib.sensors import SensorModel, SensorParameters
from vehicle_plant_fmu_lib.tire import MagicFormulaCoefficients, TireTransientParameters
from vehicle_plant_fmu_lib.vehicle import LoadChange, VehicleInputs, VehicleModel, warm_up


class VehiclePlant(Slave):
    description = "14-DOF vehicle plant with Magic Formula tires, road profiles and 200 Hz sensors"

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        for name, value in SUV_EQUINOX.scalar_parameters().items():
            self.real(name, value, unit_from_name(name), VEHICLE_DESCRIPTIONS[name], "parameter")
        for f in fields(MagicFormulaCoefficients):
            self.real(f"tire_{f.name}", f.default, unit_from_name(f.name),
                      f"Magic Formula 5.2 coefficient {f.name} (Pacejka 2006, section 4.3.2)", "parameter")
        for f in fields(TireTransientParameters):
            self.real(f"tire_{f.name}", f.default, unit_from_name(f.name),
                      f"tire transient: {f.name.replace('_', ' ')}", "parameter")
        payload = Payload()
        for f in fields(Payload):
            self.real(f"payload_{f.name}", getattr(payload, f.name), unit_from_name(f.name),
                      f"lumped payload: {f.name.replace('_', ' ')} (position relative to the empty COG)", "parameter")
        for f in fields(Payload):
            self.real(f"payload_after_{f.name}", getattr(payload, f.name), unit_from_name(f.name),
                      f"payload after the load change: {f.name.replace('_', ' ')}", "parameter")
        self.other(Boolean, "load_change_enabled", False, "change the payload to payload_after_* at "
                   "load_change_time_s (people getting in or out at a stop)", "parameter")
        self.real("load_change_time_s", 0.0, "s", "time of the load change", "parameter")
        self.other(String, "road_bank_profile", "0", "bank [rad] along distance [m], 's:v, ...'", "parameter")
        self.other(String, "road_grade_profile", "0", "grade [rad] along distance [m], 's:v, ...'", "parameter")
        self.other(String, "road_mu_profile", "1.0", "friction coefficient along distance [m], 's:v, ...'",
                   "parameter")
        self.other(String, "road_mu_right_profile", "", "friction under the right wheels (mu split), "
                   "'s:v, ...'; empty: as road_mu_profile", "parameter")
        self.real("initial_speed_m_s", 0.0, "m/s", "initial forward speed", "parameter")
        self.real("max_substep_s", 2.5e-3, "s", "largest RK4 sub-step inside a communication step", "parameter")
        self._parameters_of(SensorParameters, "sensor", "sensor model")
        # the GNSS receiver (vehicle_plant.gnss); its outages as text
        self.other(String, "gnss_outages", "", "GNSS outages 'start:duration, ...' [s]", "parameter")
        self._parameters_of(GnssParameters, "gnss", "GNSS receiver", skip=("outages",))
        # Inputs, measurements and truth: the interface tables (vehicle_plant.interface).
        for c in DRIVER_COMMANDS:
            self.real(c.name, 0.0, c.unit, c.description, "input")
        for c in MEASUREMENTS:
            self.real(f"meas_{c.name}", 0.0, c.unit, c.description, "output", display_unit=_display(c.name))
        for c in GNSS_MEASUREMENTS:
            if c.type == "Integer":
                self.other(Integer, f"meas_{c.name}", 0, c.description, "output")
            else:
                self.real(f"meas_{c.name}", 0.0, c.unit, c.description, "output", display_unit=_display(c.name))
        for c in TRUTH:
            if c.type == "Real":
                self.real(c.name, 0.0, c.unit, c.description, "output", display_unit=_display(c.name))
            else:
                self.other(Boolean, c.name, False, c.description, "output")
        self._inputs = [c.name for c in DRIVER_COMMANDS]
        self._measurements = [(f"meas_{c.name}", c.name) for c in MEASUREMENTS]
        self.model: VehicleModel | None = None
        self.sensors: SensorModel | None = None
        self.receiver: GnssReceiver | None = None
        self.time = 0.0

    def _parameters_of(self, cls, prefix: str, label: str, skip: tuple[str, ...] = ()) -> None:
        """A parameter ``<prefix>_<field>`` per field of the dataclass ``cls``, of its type."""
        for f in fields(cls):
            if f.name in skip:
                continue
            name, text = f"{prefix}_{f.name}", f"{label}: {f.name.replace('_', ' ')}"
            if f.type in ("bool", bool):
                self.other(Boolean, name, f.default, text, "parameter")
            elif f.type in ("int", int):
                self.other(Integer, name, f.default, text, "parameter")
            else:
                self.real(name, f.default, unit_from_name(f.name), text, "parameter")

    def initialize(self) -> None:
        v = self.values
        try:
            tire = MagicFormulaCoefficients(**{f.name: v[f"tire_{f.name}"] for f in fields(MagicFormulaCoefficients)})
            transient = TireTransientParameters(
                **{f.name: v[f"tire_{f.name}"] for f in fields(TireTransientParameters)})
            vehicle = replace(SUV_EQUINOX, name="fmu", tire=tire, tire_transient=transient,
                              **{k: v[k] for k in SUV_EQUINOX.scalar_parameters()})
            payload = Payload(**{f.name: v[f"payload_{f.name}"] for f in fields(Payload)})
            road = Road.from_text(v["road_bank_profile"], v["road_grade_profile"], v["road_mu_profile"],
                                  v["road_mu_right_profile"])
            sensor_params = SensorParameters(**{f.name: v[f"sensor_{f.name}"] for f in fields(SensorParameters)})
            gnss_params = GnssParameters(**{f.name: (outages_from_text(v["gnss_outages"]) if f.name == "outages"
                                                     else v[f"gnss_{f.name}"]) for f in fields(GnssParameters)})
            change = None
            if v["load_change_enabled"]:
                after = Payload(**{f.name: v[f"payload_after_{f.name}"] for f in fields(Payload)})
                change = LoadChange(v["load_change_time_s"], after)
            self.model = VehicleModel(vehicle, road, payload, max_substep_s=v["max_substep_s"],
                                      initial_speed_m_s=v["initial_speed_m_s"], load_change=change)
        except ArithmeticError as error:
            raise ValueError(str(error)) from None
        _warm_up_once()
        self.sensors = SensorModel(sensor_params)
        self.sensors.reset(self.model.truth)
        self.receiver = GnssReceiver(gnss_params)
        self.time = 0.0
        self._publish(self.model.truth, self.sensors.measurement)

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.refuse_nonfinite_inputs(current_time, self._inputs):
            return False
        v = self.values
        x = [v[name] for name in self._inputs]  # DRIVER_COMMANDS' order
        inputs = VehicleInputs(x[0], tuple(x[1:5]), tuple(x[5:9]))
        try:
            truth = self.model.step(inputs, step_size)
        except (ValueError, FloatingPointError) as error:
            self.log(f"t={current_time:.4f} s: {error}", Status.ERROR)
            return False
        self.time = current_time + step_size
        self._publish(truth, self.sensors.sample(truth, step_size, inputs.steering_wheel_angle))
        return True

    def _publish(self, truth, measurement) -> None:
        v = self.values
        for key, name in self._measurements:
            v[key] = measurement[name]
        gnss = self.receiver.step(self.time, truth.vx, truth.vy, truth.yaw_rate, truth.heading, truth.road_grade,
                                        truth.angular_rate[0], truth.angular_rate[1])
        for name in GNSS_OUTPUTS:
            v[f"meas_{name}"] = gnss[name]
        v["meas_gnss_solution_count"] = int(gnss["gnss_solution_count"])
        _PUBLISH_TRUTH(v, truth)


def _truth_publisher():
    """``publish(values, truth)`` writing every TRUTH output from a ``VehicleTruth``, compiled from
    the interface table into one function of plain assignments (it runs every 5 ms)."""
    lines = ["def publish(v, t):"]
    for c in TRUTH:
        source = f"t.{c.source}" if c.index is None else f"t.{c.source}[{c.index}]"
        lines.append(f"    v[{c.name!r}] = {'bool' if c.type == 'Boolean' else 'float'}({source})")
    namespace: dict = {}
    exec("\n".join(lines), namespace)  # noqa: S102 - generated from our own interface table
    return namespace["publish"]


_PUBLISH_TRUTH = _truth_publisher()  # module level: an FMU state holds no generated function


def _display(name: str) -> str | None:
    """Wheel spin speeds are shown in rad/s; other rates in deg/s, speeds in km/h, angles in deg."""
    return None if "omega" in name else AUTO


@functools.cache
def _warm_up_once() -> None:
    """Load the compiled kernels during initialisation, not in the first doStep: their first call
    (numba's dispatch, loading its cache) takes about 10 ms, two real-time deadlines of a 5 ms step.
    Once per process (``functools.cache``)."""
    warm_up()
