"""The maneuver catalogue M1–M9 (thesis chapter 5) and its additions M10–M12, as data.

A ``Maneuver`` names the vehicle set, payload case, road, initial speed, driver parameters and
sensor settings; ``plant_parameters()`` and ``driver_parameters()`` give the flat FMU parameter
dictionaries a rig applies, so the same data drives the library simulation and the FMU rigs.
Amplitudes and timings were set by running each maneuver on the plant until its envelope matched
the thesis's description (``python -m vehicle_rigs envelope`` prints the comparison).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

from .driver import DriverParameters
from .gnss import GnssParameters, outages_text
from .parameters import DRIVE_FRONT_SHARE, VEHICLES, Payload, VehicleParameters, payload_case, vehicle_with_tires
from .road import Road
from .sensors import SensorParameters
from .vehicle import LoadChange

__all__ = ["Maneuver", "MANEUVERS", "maneuver", "variant", "TRACTION_CONTROL_SLIP"]

# Drive slip at which a car's traction control cuts the drive torque (ESC on every current car).
TRACTION_CONTROL_SLIP = 0.15


@dataclass(frozen=True)
class Maneuver:
    id: str
    title: str
    duration_s: float
    driver: DriverParameters
    vehicle: str = "suv_equinox"
    payload: str = "case1_driver"
    # A load change at a stop: from load_change_s on, the car carries
    # payload_after (a payload case name); empty: no change.
    payload_after: str = ""
    load_change_s: float = 0.0
    road_bank: str = "0"
    road_grade: str = "0"
    road_mu: str = "1.0"
    road_mu_right: str = ""  # friction under the right wheels if it differs (μ split)
    initial_speed_m_s: float = 0.0
    sensors: SensorParameters = field(default_factory=SensorParameters)
    gnss: GnssParameters = field(default_factory=GnssParameters)  # the GNSS receiver (default: none)
    thesis: str = ""  # the thesis's description of the envelope and results
    tire_family: str = "summer"  # parameters.TIRE_FAMILIES
    # Scalar vehicle fields changed from the set's (a drawn world: rolling-radius offsets, ...).
    vehicle_overrides: tuple[tuple[str, float], ...] = ()

    def load_change(self) -> LoadChange | None:
        return LoadChange(self.load_change_s, payload_case(self.payload_after)) if self.payload_after else None

    def road(self) -> Road:
        return Road.from_text(self.road_bank, self.road_grade, self.road_mu, self.road_mu_right)

    def vehicle_parameters(self) -> VehicleParameters:
        """The plant's vehicle: the named set on its tire family, with the overrides."""
        return replace(vehicle_with_tires(VEHICLES[self.vehicle], self.tire_family), **dict(self.vehicle_overrides))

    def on_vehicle(self, vehicle: str, tire_family: str = "summer") -> Maneuver:
        """This maneuver with another vehicle (and tire family), its driver's feedforward and drive
        layout following the car: ``<id>_<vehicle>[_<family>]``. On a car other than the maneuver's
        own, the driver gets that car's traction control (as the drawn worlds do): the catalogue's
        launch torque, meant for the SUV's four driven wheels, spun the compact car's two front
        wheels to 1035 rad/s on M1 (and the estimator then rightly flagged them out of range)."""
        v = VEHICLES[vehicle]
        suffix = vehicle if tire_family == "summer" else f"{vehicle}_{tire_family}"
        traction = self.driver.traction_control_slip
        if vehicle != self.vehicle and traction == 0.0:
            traction = TRACTION_CONTROL_SLIP
        driver = replace(self.driver, vehicle_mass_kg=v.mass_kg, wheel_radius_m=v.effective_radius_m,
                         steering_ratio=v.steering_ratio, drive_front_share=DRIVE_FRONT_SHARE[vehicle],
                         traction_control_slip=traction)
        return replace(self, id=f"{self.id}_{suffix}", vehicle=vehicle, tire_family=tire_family, driver=driver)

    def plant_parameters(self) -> dict[str, float | int | bool | str]:
        """Flat parameter set of the plant FMU for this maneuver."""
        vehicle = self.vehicle_parameters()
        out: dict[str, float | int | bool | str] = dict(vehicle.scalar_parameters())
        # The vehicle's own tire (the plant FMU builds its tire from these, not from a default set).
        for tire in (vehicle.tire, vehicle.tire_transient):
            for f in fields(tire):
                if f"tire_{f.name}" in out:
                    raise ValueError(f"plant parameter name tire_{f.name} is used twice")
                out[f"tire_{f.name}"] = getattr(tire, f.name)
        load = payload_case(self.payload)
        out.update(
            payload_mass_kg=load.mass_kg, payload_x_m=load.x_m, payload_y_m=load.y_m, payload_z_m=load.z_m,
            payload_spread_yaw_inertia_kg_m2=load.spread_yaw_inertia_kg_m2,
            road_bank_profile=self.road_bank, road_grade_profile=self.road_grade, road_mu_profile=self.road_mu,
            road_mu_right_profile=self.road_mu_right,
            initial_speed_m_s=self.initial_speed_m_s,
        )
        after = payload_case(self.payload_after) if self.payload_after else Payload()
        out.update({f"payload_after_{f.name}": getattr(after, f.name) for f in fields(Payload)})
        out.update(load_change_enabled=bool(self.payload_after), load_change_time_s=self.load_change_s)
        for f in fields(self.sensors):
            out[f"sensor_{f.name}"] = getattr(self.sensors, f.name)
        for f in fields(self.gnss):
            value = getattr(self.gnss, f.name)
            out[f"gnss_{f.name}"] = outages_text(value) if f.name == "outages" else value
        return out

    def driver_parameters(self) -> dict[str, float | str]:
        """Flat parameter set of the driver FMU for this maneuver."""
        return {f.name: getattr(self.driver, f.name) for f in fields(self.driver)}


def _driver(**kwargs) -> DriverParameters:
    base = dict(path_gain_rad_per_m=0.02, heading_gain=0.5, vehicle_mass_kg=1900.0, wheel_radius_m=0.351)
    base.update(kwargs)
    return DriverParameters(**base)


MANEUVERS: dict[str, Maneuver] = {
    m.id: m
    for m in (
        Maneuver(
            "M1", "accelerate/brake x3, straight, dry", 28.0,
            _driver(speed_profile="0:0, 1:0, 4.6:15, 5.6:15, 8.6:0, 10:0, 13.6:15, 14.6:15, 17.6:0, "
                                  "19:0, 22.6:15, 23.6:15, 26.6:0"),
            thesis="ax -5.5...+5 m/s2; pitch NRMS 6.28 %",
        ),
        Maneuver(
            "M2", "double lane change ~50 km/h, accelerate before, brake after, dry", 18.0,
            _driver(steering_profile="double_lane_change", steer_amplitude_rad=1.65, steer_frequency_hz=0.45,
                    steer_start_s=6.0, steer_dwell_s=0.6, path_gain_rad_per_m=0.0, heading_gain=0.0,
                    speed_profile="0:0, 1:0, 4.7:13.9, 13.5:13.9, 17.1:0"),
            payload="case3_driver_2",
            thesis="ax -3.91...4.60, ay -5.92...6.64 m/s2; roll 7.88 %, pitch 9.63 %, mass 0.68 %, "
                   "Fx <= 6.22 %, Fz <= 6.68 %, Fy <= 18.29 %",
        ),
        Maneuver(
            "M3", "slalom 55 km/h, accelerate first, brake 12-16 s, dry", 17.0,
            _driver(steering_profile="sine", steer_amplitude_rad=2.3, steer_frequency_hz=0.55,
                    steer_start_s=5.0, steer_cycles=3.75, path_gain_rad_per_m=0.0, heading_gain=0.0,
                    speed_profile="0:0, 1:0, 4.2:15.3, 12:15.3, 14.6:0"),
            payload="case2_driver_1",
            thesis="ax -6.05...4.75, ay -7.83...8.94 m/s2; mass 2.91 % in < 5 s, Fx <= 7.07 %, Fz <= 7.00 %, "
                   "Fy <= 13.54 %",
        ),
        Maneuver(
            "M4", "slalom 25 km/h, +200 kg, slippery (mu 0.4)", 16.0,
            _driver(steering_profile="sine", steer_amplitude_rad=2.2, steer_frequency_hz=0.5,
                    steer_start_s=6.0, steer_cycles=4.0, path_gain_rad_per_m=0.0, heading_gain=0.0,
                    speed_profile="0:0, 1.2:0, 4.5:6.94"),
            payload="plus_200kg", road_mu="0.4",
            thesis="mass 2.54 %, Fx <= 7.04 %, Fz <= 4.28 %, Fy <= 13.46 %",
        ),
        Maneuver(
            "M5", "slalom 32 km/h, front braking to stop, dry", 15.0,
            _driver(steering_profile="sine", steer_amplitude_rad=7.0, steer_frequency_hz=0.5,
                    steer_start_s=4.0, steer_cycles=3.0, path_gain_rad_per_m=0.0, heading_gain=0.0,
                    speed_profile="0:0, 1:0, 3.5:8.9, 11:8.9, 11.01:0", brake_events="11:15:1500:0"),
            road_mu="1.2",  # the thesis reached ±9.8 m/s² on its dry track
            thesis="ay +-9.8 m/s2; vx 0.74 %, vy 6.29 %",
        ),
        Maneuver(
            "M6", "slalom 43 km/h, brake at 10 s, front wheels lock, mu 0.4", 16.0,
            _driver(steering_profile="sine", steer_amplitude_rad=1.6, steer_frequency_hz=0.5,
                    steer_start_s=5.5, steer_cycles=2.0, path_gain_rad_per_m=0.0, heading_gain=0.0,
                    speed_profile="0:0, 0.5:0, 5.5:11.9, 10:11.9, 10.01:0", brake_events="10:15:2500:250"),
            road_mu="0.4", initial_speed_m_s=0.0,
            thesis="vx 7.43 %, vy 8.34 %",
        ),
        Maneuver(
            "M7", "launch 0-25 km/h, all four wheels spin, icy (mu 0.1)", 14.0,
            _driver(speed_profile="0:6.94", launch_profile="0:0, 1.0:0, 1.5:860, 4.5:860, 6.5:640, 8.4:300",
                    max_drive_torque_n_m=100.0, kp_n_m_per_m_s=600.0, ki_n_m_per_m=100.0, drive_front_share=0.45),
            road_mu="0.1", sensors=SensorParameters(accel_bias_y_m_s2=-0.18),
            thesis="all wheels spin 1.55-8.38 s; vx 1.95 % (abs err < 0.2 m/s), vy abs err < 0.05 m/s; ay bias -0.18",
        ),
        Maneuver(
            "M8", "flat (1.5 deg bank) -> transition -> 15 deg bank, dry", 20.0,
            _driver(speed_profile="0:0, 1:0, 5:10.5"),
            road_bank="0:0.0262, 40:0.0262, 80:0.2618", road_grade="0:0, 40:0, 60:0.05, 80:0",
            thesis="0-10.5 m/s, ax 0...3, ay -1.5...2.5 m/s2; bank and grade tracked",
        ),
        Maneuver(
            "M9", "uphill 9.09 deg (16 %), 4.4 -> 5.5 m/s, dry", 15.0,
            _driver(speed_profile="0:4.4, 4:4.4, 6:5.5"),
            road_grade="0:0, 8:0, 18:0.1587", initial_speed_m_s=4.4,
            thesis="grade 9.09 deg identified in 1.2 s",
        ),
        # Additions (no thesis figures): a steady-state circle entered at speed (a
        # mid-drive start: no standstill to calibrate on) and a continuous mixed drive.
        Maneuver(
            "M10", "steady-state circle at 15 m/s (radius ~45 m), started at speed, dry", 30.0,
            _driver(steering_profile="step", steer_amplitude_rad=1.3, steer_start_s=2.0, steer_ramp_s=2.0,
                    path_gain_rad_per_m=0.0, heading_gain=0.0, speed_profile="0:15"),
            initial_speed_m_s=15.0,
            thesis="(not in the thesis) ay about 5 m/s2 for 25 s, mid-drive start",
        ),
        Maneuver(
            "M11", "continuous mixed drive, 3 min: city stop-and-go, country-road curves, a hill, 2 % crown",
            180.0,
            _driver(steering_profile="table", path_gain_rad_per_m=0.0, heading_gain=0.0,
                    speed_profile="0:0, 2:0, 8:13.9, 18:13.9, 24:0, 28:0, 34:13.9, 44:13.9, 50:0, 54:0, 62:16, "
                                  "70:22, 150:22, 160:12, 170:0",
                    steer_table="0:0, 11:0, 13:0.8, 15:0.8, 17:0, 37:0, 39:-0.8, 41:-0.8, 43:0, 75:0, 78:0.3, "
                                "84:0.3, 87:0, 95:0, 98:-0.4, 104:-0.4, 107:0, 115:0, 117:0.25, 120:-0.25, "
                                "123:0.25, 126:0, 180:0"),
            road_bank="0:0.02", road_grade="0:0, 1000:0, 1100:0.06, 1400:0.06, 1500:-0.04, 1700:-0.04, 1800:0",
            thesis="(not in the thesis) stop-and-go to 50 km/h, 80 km/h curves, a 6 % hill, crowned road",
        ),
        Maneuver(
            "M12", "drive, stop, three passengers and two bags get in at 11 s, drive off at 14 s, straight, dry",
            22.0,
            _driver(speed_profile="0:0, 1:0, 4.6:15, 5.6:15, 8.6:0, 14:0, 17.6:15, 18.6:15, 21.6:0"),
            payload_after="case5_driver_3_bags", load_change_s=11.0,
            thesis="(not in the thesis) mass re-identified after a stop with a load change",
        ),
    )
}


def maneuver(name: str) -> Maneuver:
    try:
        return MANEUVERS[name.upper()]
    except KeyError:
        raise ValueError(f"unknown maneuver {name!r}; known: {', '.join(MANEUVERS)}") from None


def variant(base: Maneuver, suffix: str, **changes) -> Maneuver:
    """A variant of a maneuver (another payload, vehicle or seed), named ``<id>_<suffix>``."""
    return replace(base, id=f"{base.id}_{suffix}", **changes)
