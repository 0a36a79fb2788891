"""The estimator's vehicle model: nominal (empty-vehicle) parameters, SI units.

These are what a user knows of their car: masses, geometry, suspension rates, tire radius. The
payload is not known (the mass is identified, thesis section 4.2.2). Defaults describe a mid-size
SUV like the thesis's 2011 Equinox (Table 4.1: l_f 1.421 m, h_cog 0.647 m, Izz 4600 kg m²;
Table 5.4: R_e 0.351 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from vehicle_common.checks import check_ranges
from vehicle_common.units import SAMPLE_TIME_S

__all__ = ["VehicleModelParameters", "GRAVITY_M_S2", "WHEELS", "SUV_NOMINAL", "COMPACT_NOMINAL", "air_drag_n"]

GRAVITY_M_S2 = 9.80665


def forgetting_per_step(forgetting: float, dt: float) -> float:
    """The forgetting factor per step of ``dt`` seconds of ``forgetting`` given per
    ``SAMPLE_TIME_S`` (exactly ``forgetting`` at that step)."""
    return forgetting ** (dt / SAMPLE_TIME_S)


WHEELS = ("fl", "fr", "rl", "rr")


@dataclass(frozen=True)
class VehicleModelParameters:
    """Nominal vehicle parameters used by every estimator block."""

    mass_kg: float = 1900.0  # nominal (empty) mass, the mass identification's start value
    cog_to_front_axle_m: float = 1.421  # L_f
    cog_to_rear_axle_m: float = 1.436  # L_r
    track_front_m: float = 1.570  # e_f
    track_rear_m: float = 1.570  # e_r
    cog_height_m: float = 0.647  # H_COG
    roll_centre_height_m: float = 0.10  # above ground; H_RC = H_COG - this (Eq. 3-5)
    pitch_centre_height_m: float = 0.15  # above ground; H_PC = H_COG - this (Eq. 3-9)
    roll_inertia_kg_m2: float = 750.0  # Ixx
    pitch_inertia_kg_m2: float = 3300.0  # Iyy
    yaw_inertia_kg_m2: float = 4600.0  # Izz
    # K_φ, K_θ: the body's angle relative to the road, so the suspension (springs and anti-roll bars
    # at the wheel) in series with the tires' vertical stiffness — springs alone (177 and 327 kN m/rad
    # here) make the body 20 % (roll) and 15 % (pitch) stiffer than the car is.
    roll_stiffness_n_m_per_rad: float = 138500.0  # K_φ
    roll_damping_n_m_s_per_rad: float = 12000.0  # C_φ
    pitch_stiffness_n_m_per_rad: float = 283000.0  # K_θ
    pitch_damping_n_m_s_per_rad: float = 28000.0  # C_θ
    effective_radius_m: float = 0.351  # R_e (Table 5.4)
    wheel_inertia_kg_m2: float = 1.6  # I_ω
    drag_area_m2: float = 1.05  # Cd A (Q_a A_v of Eq. 4-23 with the air density below)
    air_density_kg_m3: float = 1.205
    rolling_resistance_coefficient: float = 0.012  # γ of Eq. 4-23
    steering_ratio: float = 16.0  # steering-wheel angle / road-wheel angle (parallel steering)
    # Where the IMU is mounted relative to the COG (body axes: ahead, left, up). Its accelerometers
    # read the COG's specific force plus ω̇ × r + ω × (ω × r); the estimator takes those out
    # (``imu_mounting``). 0: at the COG, or the position is not known.
    imu_position_x_m: float = 0.0
    imu_position_y_m: float = 0.0
    imu_position_z_m: float = 0.0
    # 1σ of each of those coordinates as the user knows them: a measured mounting ~0.01 m, a
    # position read off a drawing ~0.05 m, "somewhere near the middle of the car" ~0.25 m. A
    # lever-arm error δ leaves −ψ̇² δ_x − ψ̈ δ_y in a_x (the velocity filter's consider parameters).
    imu_position_std_m: float = 0.25
    # How the IMU is turned against the body: its axes are the body's turned by yaw, then pitch,
    # then roll (``imu_mounting``). 0: aligned, or the mounting is not known.
    imu_mounting_roll_rad: float = 0.0
    imu_mounting_pitch_rad: float = 0.0
    imu_mounting_yaw_rad: float = 0.0
    # 1σ of each mounting angle as the user knows it: a fixed sensor cluster's ±0.5° (a bracket ~1°,
    # a phone in a windshield holder ~3°). The online alignment (``imu_alignment``) starts from it,
    # and what it leaves open enters the σ of the body and road angles.
    imu_mounting_angle_std_rad: float = 0.005
    # How the wheels share the total longitudinal force where no wheel torque is measured
    # (``LongitudinalForceFromAcceleration``): the front axle's share of the drive (0 rear drive,
    # 1 front drive) and of the brakes (the brake balance).
    drive_front_share: float = 0.5
    brake_front_share: float = 0.65

    RANGES = (
        ("mass_kg", 100.0, 20000.0),
        ("cog_to_front_axle_m", 0.2, 5.0),
        ("cog_to_rear_axle_m", 0.2, 5.0),
        ("track_front_m", 0.5, 3.0),
        ("track_rear_m", 0.5, 3.0),
        ("cog_height_m", 0.1, 2.5),
        ("roll_centre_height_m", -0.3, 1.5),
        ("pitch_centre_height_m", -0.5, 1.5),
        ("roll_inertia_kg_m2", 10.0, 1e5),
        ("pitch_inertia_kg_m2", 10.0, 1e5),
        ("yaw_inertia_kg_m2", 10.0, 1e5),
        ("roll_stiffness_n_m_per_rad", 1e3, 1e7),
        ("roll_damping_n_m_s_per_rad", 0.0, 1e6),
        ("pitch_stiffness_n_m_per_rad", 1e3, 1e7),
        ("pitch_damping_n_m_s_per_rad", 0.0, 1e6),
        ("effective_radius_m", 0.15, 1.0),
        ("wheel_inertia_kg_m2", 0.1, 50.0),
        ("drag_area_m2", 0.0, 20.0),
        ("air_density_kg_m3", 0.5, 2.0),
        ("rolling_resistance_coefficient", 0.0, 0.1),
        ("steering_ratio", 1.0, 50.0),
        ("imu_position_x_m", -3.0, 3.0),
        ("imu_position_y_m", -1.5, 1.5),
        ("imu_position_z_m", -1.5, 1.5),
        ("imu_mounting_roll_rad", -math.pi / 2, math.pi / 2),
        ("imu_mounting_pitch_rad", -math.pi / 2, math.pi / 2),
        ("imu_mounting_yaw_rad", -math.pi, math.pi),
        ("imu_mounting_angle_std_rad", 0.0, 0.5), ("imu_position_std_m", 0.0, 5.0),
        ("drive_front_share", 0.0, 1.0),
        ("brake_front_share", 0.0, 1.0),
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "vehicle parameter")
        g = GRAVITY_M_S2
        if self.cog_height_m <= self.roll_centre_height_m:
            raise ValueError("vehicle parameter cog_height_m must be above roll_centre_height_m")
        if self.roll_stiffness_n_m_per_rad <= 1.5 * self.mass_kg * g * self.roll_arm_m:
            raise ValueError("vehicle parameter roll_stiffness_n_m_per_rad too low: the body would tip over "
                             f"(needs > {1.5 * self.mass_kg * g * self.roll_arm_m:.0f} N m/rad)")
        if self.pitch_stiffness_n_m_per_rad <= 1.5 * self.mass_kg * g * abs(self.pitch_arm_m):
            raise ValueError("vehicle parameter pitch_stiffness_n_m_per_rad too low for the pitch arm")

    @property
    def wheelbase_m(self) -> float:
        return self.cog_to_front_axle_m + self.cog_to_rear_axle_m

    @property
    def static_axle_shares(self) -> tuple[float, float]:
        """The front and rear axles' shares of the static load, l_r / L and l_f / L."""
        wheelbase = self.wheelbase_m
        return self.cog_to_rear_axle_m / wheelbase, self.cog_to_front_axle_m / wheelbase

    @property
    def roll_arm_m(self) -> float:
        """H_RC: COG height above the roll centre."""
        return self.cog_height_m - self.roll_centre_height_m

    @property
    def pitch_arm_m(self) -> float:
        """H_PC: COG height above the pitch centre."""
        return self.cog_height_m - self.pitch_centre_height_m

    def scalar_parameters(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


SUV_NOMINAL = VehicleModelParameters()

# A compact car like the thesis's 2008 Opel Corsa: spec-sheet masses and geometry, suspension rates
# summed into roll and pitch stiffness (springs k t²/2 per axle plus anti-roll bars k t²; springs
# 2 k l² per axle in pitch), each axle in series with its tires (k_t t²/2 in roll, 2 k_t l² in pitch).
COMPACT_NOMINAL = VehicleModelParameters(
    mass_kg=1250.0, cog_to_front_axle_m=1.00, cog_to_rear_axle_m=1.51, track_front_m=1.47, track_rear_m=1.44,
    cog_height_m=0.54, roll_centre_height_m=0.08, pitch_centre_height_m=0.12, roll_inertia_kg_m2=380.0,
    pitch_inertia_kg_m2=1500.0, yaw_inertia_kg_m2=1850.0, roll_stiffness_n_m_per_rad=80100.0,
    roll_damping_n_m_s_per_rad=7000.0, pitch_stiffness_n_m_per_rad=148400.0, pitch_damping_n_m_s_per_rad=15000.0,
    effective_radius_m=0.300, wheel_inertia_kg_m2=1.1, drag_area_m2=0.68, rolling_resistance_coefficient=0.011,
    steering_ratio=15.0,
)


def air_drag_n(vehicle: VehicleModelParameters, vx: float) -> float:
    """The air's drag on the car, ½ ρ C_dA v_x |v_x| [N] (Eq. 4-23's aerodynamic term), opposing v_x."""
    return 0.5 * vehicle.air_density_kg_m3 * vehicle.drag_area_m2 * vx * abs(vx)
