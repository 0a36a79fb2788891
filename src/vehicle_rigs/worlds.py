"""World draws: the car, its tires, its sensors and the data sheet the estimator is given.

A world is drawn reproducibly from one seed on top of a catalogue maneuver:

- the vehicle (SUV, compact car, light van, sports sedan) and its tire family (summer, winter,
  worn), the driver's feedforward and drive layout following the car;
- the plant's own rolling radius (per wheel ±1.5 %, load-dependent with a third of the tire's
  deflection) and rolling resistance (f2 v² term, its own sign smoothing);
- the sensors: accelerometer bias N(0, 0.1 m/s²) clipped at ±0.25 per axis, gyro bias
  N(0, 0.003 rad/s) per axis, scale factors ±1 %, misalignment ±0.5° per axis, the IMU up to
  ±0.5 m along, ±0.3 m across and ±0.3 m in height from the COG, latency 0–10 ms, wheel-torque
  gain ±3 % per wheel (drawn by the sensor model from its noise seed), steering offset ±1°;
- the data sheet: the vehicle's nominal values (``datasheet``, derived from the plant's
  parameters the way a user reads them off a spec sheet and a K&C rig) with errors: inertias
  ±10 %, COG height ±5 %, l_f ±3 % (the wheelbase kept), roll and pitch stiffness ±15 %, effective
  radius ±2 %; the payload stays unknown.

Everything drawn is data: ``World.maneuver`` carries it into the rig's ``plant.ssv`` and
``driver.ssv``, ``World.estimator`` into ``estimator.ssv``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters
from vehicle_plant.driver import DriverParameters
from vehicle_plant.gnss import GnssParameters
from vehicle_plant.maneuvers import TRACTION_CONTROL_SLIP, Maneuver
from vehicle_plant.parameters import DRIVE_FRONT_SHARE, TIRE_FAMILIES, VEHICLES, VehicleParameters
from vehicle_plant.sensors import SensorParameters

__all__ = ["World", "draw_world", "datasheet", "draw_sensors", "draw_datasheet", "MOUNTINGS", "mounted",
           "CATALOGUE_SPREAD", "GNSS_RECEIVERS", "with_gnss", "draw_gnss", "ax_total_offset"]

# What a catalogue car's data sheet leaves open, as its rigs declare it: the sheet is the plant's
# own (its rolling radius within 0.15 % at cruise, the wheels within 0.1 % of each other but for the
# load's share), the IMU sits at the COG with its axes the body's and no scale error; the payload
# stays unknown (the sheet's mass spread is kept) and so do the sensors' offsets and the torque gain.
# A world draw declares the defaults, which are its draws' spreads.
CATALOGUE_SPREAD = {
    "sheet_effective_radius_relative_std": 0.002, "sheet_wheel_radius_spread_relative_std": 0.002,
    "sheet_cog_height_relative_std": 0.01, "sheet_cog_position_relative_std": 0.01, "sheet_inertia_relative_std": 0.01,
    "sheet_roll_stiffness_relative_std": 0.03, "sheet_pitch_stiffness_relative_std": 0.03,
    "spec_accel_scale_relative_std": 0.001, "imu_position_std_m": 0.01, "imu_mounting_angle_std_rad": 0.001,
}

# How the IMU is mounted in a world: a fixed sensor cluster (its misalignment the sensor draw's
# ±0.5°, the user types nothing in), one exactly aligned (the reference a told mounting is
# compared with), or an aftermarket logger or phone turned by up to ±5° per axis,
# drawn from its own stream (the world's other draws stay the same), whose user either typed the
# measured angles in or did not (and says how unsure he is: ``imu_mounting_angle_std_rad``).
MOUNTINGS = ("cluster", "aligned", "logger_told", "logger_untold")
LOGGER_MISALIGNMENT_RAD = math.radians(5.0)
LOGGER_UNTOLD_ANGLE_STD_RAD = 0.05  # ±5° uniform is a 2.9° σ
_MOUNTING_STREAM = 0x6D6F756E74  # the logger draw's own stream, beside the world's seed

# A world's GNSS receiver: "drawn" is the world's own (drawn in its own stream, so that every
# other draw stays the same; one world in eight has none), "none" the same world without one,
# "dual_antenna" the world's own with a dual-antenna heading (its σ drawn where the world drew none).
GNSS_RECEIVERS = ("none", "drawn", "dual_antenna")
DUAL_ANTENNA_HEADING_STD_RAD = (0.003, 0.02)  # a dual-antenna heading's 1σ is drawn from this range
GNSS_NONE_SHARE = 0.125
GNSS_RATES_HZ = (1.0, 2.0, 5.0, 10.0, 20.0)
_GNSS_STREAM = 0x676E7373


@dataclass(frozen=True)
class World:
    seed: int
    maneuver: Maneuver  # the plant, driver and sensors of this world
    estimator: EstimatorParameters  # what the estimator is told (the data sheet, default gains)
    drawn: dict[str, float | str]  # the drawn quantities, for reports

    @property
    def name(self) -> str:
        return self.maneuver.id


def datasheet(v: VehicleParameters) -> VehicleModelParameters:
    """The estimator's nominal data for plant vehicle ``v``, as a user derives them: masses and
    geometry from the spec sheet, roll and pitch stiffness and damping from the springs, dampers
    and anti-roll bars at the wheel in series with the tires (a K&C rig measures the body relative
    to the road), roll and pitch centre as the axle-load-weighted mean of the axles'."""
    lf, lr = v.cog_to_front_axle_m, v.cog_to_rear_axle_m
    wheelbase = lf + lr
    tf, tr = v.track_front_m, v.track_rear_m
    kt = v.tire_vertical_stiffness_n_per_m

    def series(a: float, b: float) -> float:
        return 1.0 / (1.0 / a + 1.0 / b)

    roll = (series(v.spring_rate_front_n_per_m * tf**2 / 2 + v.anti_roll_bar_front_n_per_m * tf**2, kt * tf**2 / 2)
            + series(v.spring_rate_rear_n_per_m * tr**2 / 2 + v.anti_roll_bar_rear_n_per_m * tr**2, kt * tr**2 / 2))
    pitch = (series(2 * v.spring_rate_front_n_per_m * lf**2, 2 * kt * lf**2)
             + series(2 * v.spring_rate_rear_n_per_m * lr**2, 2 * kt * lr**2))
    roll_damping = v.damper_rate_front_n_s_per_m * tf**2 / 2 + v.damper_rate_rear_n_s_per_m * tr**2 / 2
    pitch_damping = 2 * v.damper_rate_front_n_s_per_m * lf**2 + 2 * v.damper_rate_rear_n_s_per_m * lr**2
    return VehicleModelParameters(
        mass_kg=v.mass_kg, cog_to_front_axle_m=lf, cog_to_rear_axle_m=lr, track_front_m=tf, track_rear_m=tr,
        cog_height_m=v.cog_height_m,
        roll_centre_height_m=(v.roll_centre_height_front_m * lr + v.roll_centre_height_rear_m * lf) / wheelbase,
        pitch_centre_height_m=v.pitch_centre_height_m, roll_inertia_kg_m2=v.sprung_roll_inertia_kg_m2,
        pitch_inertia_kg_m2=v.sprung_pitch_inertia_kg_m2, yaw_inertia_kg_m2=v.yaw_inertia_kg_m2,
        roll_stiffness_n_m_per_rad=roll, roll_damping_n_m_s_per_rad=roll_damping,
        pitch_stiffness_n_m_per_rad=pitch, pitch_damping_n_m_s_per_rad=pitch_damping,
        effective_radius_m=v.effective_radius_m, wheel_inertia_kg_m2=v.wheel_inertia_kg_m2,
        drag_area_m2=v.drag_area_m2, air_density_kg_m3=v.air_density_kg_m3,
        rolling_resistance_coefficient=v.rolling_resistance, steering_ratio=v.steering_ratio,
        drive_front_share=DRIVE_FRONT_SHARE[v.name], brake_front_share=DriverParameters().brake_front_share,
    )


def draw_sensors(rng: np.random.Generator, noise_seed: int, base: SensorParameters | None = None) -> SensorParameters:
    """The sensor imperfections drawn from ``rng`` (``noise_seed`` seeds the noise itself)."""
    base = base or SensorParameters()
    accel = np.clip(rng.normal(0.0, 0.1, 3), -0.25, 0.25)
    gyro = rng.normal(0.0, 0.003, 3)
    scale = rng.uniform(-0.01, 0.01, 6)
    misalignment = rng.uniform(-math.radians(0.5), math.radians(0.5), 3)
    position = rng.uniform((-0.5, -0.3, -0.3), (0.5, 0.3, 0.3))
    return replace(
        base, seed=noise_seed,
        accel_bias_x_m_s2=float(accel[0]), accel_bias_y_m_s2=float(accel[1]), accel_bias_z_m_s2=float(accel[2]),
        gyro_bias_x_rad_s=float(gyro[0]), gyro_bias_y_rad_s=float(gyro[1]), gyro_bias_z_rad_s=float(gyro[2]),
        accel_scale_x=float(scale[0]), accel_scale_y=float(scale[1]), accel_scale_z=float(scale[2]),
        gyro_scale_x=float(scale[3]), gyro_scale_y=float(scale[4]), gyro_scale_z=float(scale[5]),
        imu_misalignment_x_rad=float(misalignment[0]), imu_misalignment_y_rad=float(misalignment[1]),
        imu_misalignment_z_rad=float(misalignment[2]), imu_position_x_m=float(position[0]),
        imu_position_y_m=float(position[1]), imu_position_z_m=float(position[2]),
        latency_s=float(rng.uniform(0.0, 0.010)), torque_gain_error_max=0.03,
        steering_offset_rad=float(rng.uniform(-math.radians(1.0), math.radians(1.0))),
    )


def draw_datasheet(nominal: VehicleModelParameters, rng: np.random.Generator) -> VehicleModelParameters:
    """``nominal`` with the data-sheet errors (the wheelbase kept)."""
    def err(spread: float) -> float:
        return 1.0 + float(rng.uniform(-spread, spread))

    lf = nominal.cog_to_front_axle_m * err(0.03)
    return replace(
        nominal, cog_to_front_axle_m=lf, cog_to_rear_axle_m=nominal.wheelbase_m - lf,
        cog_height_m=nominal.cog_height_m * err(0.05),
        roll_inertia_kg_m2=nominal.roll_inertia_kg_m2 * err(0.10),
        pitch_inertia_kg_m2=nominal.pitch_inertia_kg_m2 * err(0.10),
        yaw_inertia_kg_m2=nominal.yaw_inertia_kg_m2 * err(0.10),
        roll_stiffness_n_m_per_rad=nominal.roll_stiffness_n_m_per_rad * err(0.15),
        pitch_stiffness_n_m_per_rad=nominal.pitch_stiffness_n_m_per_rad * err(0.15),
        effective_radius_m=nominal.effective_radius_m * err(0.02),
    )


def mounted(maneuver: Maneuver, params: EstimatorParameters, seed: int,
            mounting: str) -> tuple[Maneuver, EstimatorParameters, dict[str, float]]:
    """``maneuver`` and ``params`` with the IMU mounted as ``mounting`` (``MOUNTINGS``) says, the
    logger's angles drawn from ``seed``'s own stream; and the drawn angles (roll, pitch, yaw)."""
    if mounting not in MOUNTINGS:
        raise ValueError(f"unknown IMU mounting {mounting!r}; known: {', '.join(MOUNTINGS)}")
    s = maneuver.sensors
    if mounting == "cluster":
        return maneuver, params, {"imu_roll_rad": s.imu_misalignment_x_rad, "imu_pitch_rad": s.imu_misalignment_y_rad,
                                  "imu_yaw_rad": s.imu_misalignment_z_rad}
    rng = np.random.Generator(np.random.PCG64([seed, _MOUNTING_STREAM]))
    roll, pitch, yaw = (float(a) for a in rng.uniform(-LOGGER_MISALIGNMENT_RAD, LOGGER_MISALIGNMENT_RAD, 3))
    if mounting == "aligned":
        roll = pitch = yaw = 0.0
    maneuver = replace(maneuver, sensors=replace(s, imu_misalignment_x_rad=roll, imu_misalignment_y_rad=pitch,
                                                 imu_misalignment_z_rad=yaw))
    v = params.vehicle
    if mounting in ("logger_told", "aligned"):
        v = replace(v, imu_mounting_roll_rad=roll, imu_mounting_pitch_rad=pitch, imu_mounting_yaw_rad=yaw)
    else:
        v = replace(v, imu_mounting_angle_std_rad=LOGGER_UNTOLD_ANGLE_STD_RAD)
    return maneuver, replace(params, vehicle=v), {"imu_roll_rad": roll, "imu_pitch_rad": pitch, "imu_yaw_rad": yaw}


def draw_gnss(seed: int, duration_s: float) -> GnssParameters:
    """The receiver of world ``seed`` (its own stream): none in one world of eight; else a rate of
    1–20 Hz, latency 0.05–0.25 s, velocity errors of 0.02–0.15 m/s per horizontal axis (vertical
    1.5–2.5 times that) correlated over 0–3 s, the accuracy reported in seven of ten, the antenna
    on the roof (x −1.5…0.8 m, y ±0.4 m, z 0.4–1.0 m from the COG), a dual-antenna heading in three
    of ten, multipath jumps of 0.5–3 m/s at up to one per 50 s, up to two outages of 2–10 s, and the
    car's initial course anywhere from north."""
    rng = np.random.Generator(np.random.PCG64([seed, _GNSS_STREAM]))
    has = rng.random() >= GNSS_NONE_SHARE
    rate = float(GNSS_RATES_HZ[int(rng.integers(len(GNSS_RATES_HZ)))])
    horizontal = float(rng.uniform(0.02, 0.15))
    dual = rng.random() < 0.3
    outages = []
    for _ in range(int(rng.integers(0, 3))):
        start = float(rng.uniform(0.2, 0.9) * duration_s)
        outages.append((round(start, 2), round(float(rng.uniform(2.0, 10.0)), 2)))
    return GnssParameters(
        enabled=bool(has), seed=int(rng.integers(1, 2**31 - 1)), rate_hz=rate, latency_s=float(rng.uniform(0.05, 0.25)),
        horizontal_velocity_std_m_s=horizontal, vertical_velocity_std_m_s=horizontal * float(rng.uniform(1.5, 2.5)),
        velocity_error_correlation_s=float(rng.uniform(0.0, 3.0)), reports_accuracy=bool(rng.random() < 0.7),
        antenna_position_x_m=float(rng.uniform(-1.5, 0.8)), antenna_position_y_m=float(rng.uniform(-0.4, 0.4)),
        antenna_position_z_m=float(rng.uniform(0.4, 1.0)),
        heading_std_rad=float(rng.uniform(*DUAL_ANTENNA_HEADING_STD_RAD)) if dual else 0.0,
        multipath_rate_per_s=float(rng.uniform(0.0, 0.02)), multipath_jump_m_s=float(rng.uniform(0.5, 3.0)),
        multipath_duration_s=float(rng.uniform(0.5, 3.0)), outages=tuple(outages),
        initial_course_rad=float(rng.uniform(0.0, 2.0 * math.pi)))


def with_gnss(maneuver: Maneuver, params: EstimatorParameters, seed: int,
              receiver: str) -> tuple[Maneuver, EstimatorParameters, dict[str, float | str]]:
    """``maneuver`` with world ``seed``'s GNSS receiver (``receiver`` "drawn"), that receiver with a
    dual-antenna heading ("dual_antenna") or none ("none"), the estimator told the receiver's
    latency and antenna position as its user measured them (to within 3 cm) and, for a receiver
    that reports no accuracy, its data sheet's σ; and what was drawn."""
    if receiver not in GNSS_RECEIVERS:
        raise ValueError(f"unknown GNSS receiver {receiver!r}; known: {', '.join(GNSS_RECEIVERS)}")
    drawn_receiver = draw_gnss(seed, maneuver.duration_s)
    gnss = drawn_receiver if receiver != "none" else replace(drawn_receiver, enabled=False)
    if receiver == "dual_antenna" and gnss.heading_std_rad == 0.0:
        heading = np.random.Generator(np.random.PCG64([seed, _GNSS_STREAM, 2]))
        gnss = replace(gnss, heading_std_rad=float(heading.uniform(*DUAL_ANTENNA_HEADING_STD_RAD)))
    rng = np.random.Generator(np.random.PCG64([seed, _GNSS_STREAM, 1]))
    told = rng.normal(0.0, 0.03, 3)
    params = replace(params, gnss=replace(
        params.gnss, latency_s=gnss.latency_s,
        antenna_position_x_m=gnss.antenna_position_x_m + float(told[0]),
        antenna_position_y_m=gnss.antenna_position_y_m + float(told[1]),
        antenna_position_z_m=gnss.antenna_position_z_m + float(told[2]), antenna_position_std_m=0.05,
        speed_std_m_s=gnss.horizontal_velocity_std_m_s, vertical_velocity_std_m_s=gnss.vertical_velocity_std_m_s,
        velocity_error_correlation_s=max(gnss.velocity_error_correlation_s, 1e-3)))
    drawn: dict[str, float | str] = {"gnss": receiver if gnss.enabled else "none", "gnss_rate_hz": gnss.rate_hz,
                                     "gnss_latency_s": gnss.latency_s,
                                     "gnss_speed_std_m_s": gnss.horizontal_velocity_std_m_s,
                                     "gnss_dual_antenna": float(gnss.heading_std_rad > 0.0),
                                     "gnss_outage_s": float(sum(d for _, d in gnss.outages)),
                                     "ax_total_offset_m_s2": ax_total_offset(maneuver.sensors, params.vehicle)}
    return replace(maneuver, gnss=gnss), params, drawn


def ax_total_offset(sensors: SensorParameters, told: VehicleModelParameters) -> float:
    """The a_x channel's total offset [m/s²] as the estimator sees it: what the plant's sensor model
    reads on a car standing level, with neither noise nor drift, turned into the body by the
    mounting the estimator is told (the offset plus g times the pitch misalignment left)."""
    from vehicle_estimator.imu_mounting import mounting_rotation
    from vehicle_plant.interface import MEASUREMENT_NAMES
    from vehicle_plant.sensors import SensorModel
    from vehicle_plant.vehicle import VehicleTruth

    quiet = replace(sensors, accel_noise_std_m_s2=0.0, gyro_noise_std_rad_s=0.0, accel_bias_walk_m_s2_per_sqrt_s=0.0,
                    gyro_bias_walk_rad_s_per_sqrt_s=0.0, latency_s=0.0, accel_resolution_m_s2=0.0)
    truth = VehicleTruth(specific_force=(0.0, 0.0, 9.80665))
    model = SensorModel(quiet)
    model.reset(truth)
    reading = model.sample(truth, 0.005, 0.0)
    accel = [reading[name] for name in MEASUREMENT_NAMES[:3]]  # the accelerometer's x, y, z
    rotation = mounting_rotation(told.imu_mounting_roll_rad, told.imu_mounting_pitch_rad, told.imu_mounting_yaw_rad)
    return float(sum(rotation[0][k] * accel[k] for k in range(3)))


def draw_world(base: Maneuver, seed: int, vehicle: str | None = None, tire_family: str | None = None) -> World:
    """The world of ``seed`` on maneuver ``base`` (``vehicle``/``tire_family`` fix those choices)."""
    rng = np.random.Generator(np.random.PCG64(seed))
    names = sorted(VEHICLES)
    vehicle = vehicle or names[int(rng.integers(len(names)))]
    tire_family = tire_family or TIRE_FAMILIES[int(rng.integers(len(TIRE_FAMILIES)))]
    m = base.on_vehicle(vehicle, tire_family)
    offsets = rng.uniform(-0.015, 0.015, 4)
    overrides = (
        ("rolling_radius_offset_fl", float(offsets[0])), ("rolling_radius_offset_fr", float(offsets[1])),
        ("rolling_radius_offset_rl", float(offsets[2])), ("rolling_radius_offset_rr", float(offsets[3])),
        ("rolling_radius_load_factor", 1.0 / 3.0),
        ("rolling_resistance_v2_s2_per_m2", float(rng.uniform(0.5e-6, 3e-6))),
        ("rolling_resistance_smoothing_m_s", float(rng.uniform(0.02, 0.2))),
    )
    sensors = draw_sensors(rng, noise_seed=seed % (2**31 - 1), base=base.sensors)
    # Traction control, as on every car with ESC: a robot driver's PI launch would otherwise spin a
    # 2WD car's wheels to thousands of rad/s on μ 0.4 (measured: 2200 rad/s on M4's compact car).
    driver = replace(m.driver, traction_control_slip=TRACTION_CONTROL_SLIP)
    m = replace(m, id=f"{m.id}_w{seed}", sensors=sensors, vehicle_overrides=overrides, driver=driver)
    sheet = draw_datasheet(datasheet(VEHICLES[vehicle]), rng)
    drawn: dict[str, float | str] = {"vehicle": vehicle, "tire_family": tire_family, **dict(overrides)}
    drawn.update({f"sensor_{k}": getattr(sensors, k) for k in (
        "accel_bias_x_m_s2", "accel_bias_y_m_s2", "gyro_bias_z_rad_s", "imu_position_x_m", "latency_s",
        "steering_offset_rad")})
    drawn.update({f"datasheet_{k}": getattr(sheet, k) for k in ("cog_height_m", "roll_stiffness_n_m_per_rad",
                                                                 "effective_radius_m")})
    return World(seed, m, replace(EstimatorParameters(), vehicle=sheet), drawn)
