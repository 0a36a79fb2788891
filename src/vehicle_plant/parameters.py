"""Vehicle parameter sets for the 14-DOF plant, payload cases, and their validation.

All values are SI; each field name carries its unit. ``VehicleParameters.validate()`` runs in
``__post_init__`` and raises ``ValueError`` naming the parameter and its allowed range, so no model
is ever built from an invalid set.

Sets:
- ``SUV_EQUINOX``: a mid-size SUV like the thesis's 2011 Chevrolet Equinox (Table 4.1: l_f 1.421 m,
  h_cog 0.647 m, Izz 4600 kg m²; effective radius 0.351 m of Table 5.4). The thesis does not give the
  mass, wheelbase, track or suspension: those are typical published values for that car.
- ``COMPACT_CAR``: a compact car like the thesis's 2008 Opel Corsa.
- ``LIGHT_VAN``, ``SPORTS_SEDAN``: a rear-drive light commercial van and a rear-drive sports sedan.
- ``tire_family``: each vehicle's tire as a summer, winter or worn set.

Payload cases follow thesis Table 4.1 (80 kg per person, 30 kg per bag), placed at seat and trunk
positions chosen so that the full case moves the COG back by about 0.12 m and down by about 0.03 m,
as the table reports for the Equinox.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

from vehicle_common.checks import check_ranges

from .tire import MagicFormulaCoefficients, TireTransientParameters

__all__ = [
    "VehicleParameters",
    "Payload",
    "PayloadItem",
    "SUV_EQUINOX",
    "COMPACT_CAR",
    "LIGHT_VAN",
    "SPORTS_SEDAN",
    "DRIVE_FRONT_SHARE",
    "TIRE_FAMILIES",
    "tire_family",
    "vehicle_with_tires",
    "VEHICLES",
    "PAYLOAD_CASES",
    "payload_case",
]

WHEELS = ("fl", "fr", "rl", "rr")


@dataclass(frozen=True)
class VehicleParameters:
    """Empty-vehicle parameters of the 14-DOF plant (ISO 8855 axes, SI units)."""

    name: str = "suv_equinox"
    mass_kg: float = 1900.0  # total empty mass, unsprung included
    cog_to_front_axle_m: float = 1.421  # l_f
    cog_to_rear_axle_m: float = 1.436  # l_r
    cog_lateral_offset_m: float = -0.003  # COG y (left positive)
    track_front_m: float = 1.570
    track_rear_m: float = 1.570
    cog_height_m: float = 0.647  # total-vehicle COG above ground
    roll_centre_height_front_m: float = 0.08
    roll_centre_height_rear_m: float = 0.12
    pitch_centre_height_m: float = 0.15  # anti-dive/anti-squat geometry, as one pitch centre
    sprung_roll_inertia_kg_m2: float = 750.0  # Ixx of the sprung mass about its COG
    sprung_pitch_inertia_kg_m2: float = 3300.0  # Iyy of the sprung mass about its COG
    yaw_inertia_kg_m2: float = 4600.0  # Izz of the whole vehicle
    unsprung_mass_front_kg: float = 45.0  # per corner
    unsprung_mass_rear_kg: float = 42.0
    spring_rate_front_n_per_m: float = 38000.0  # at the wheel
    spring_rate_rear_n_per_m: float = 42000.0
    damper_rate_front_n_s_per_m: float = 3600.0
    damper_rate_rear_n_s_per_m: float = 3400.0
    anti_roll_bar_front_n_per_m: float = 22000.0  # at the wheel, per unit left-right travel difference
    anti_roll_bar_rear_n_per_m: float = 10000.0
    tire_vertical_stiffness_n_per_m: float = 260000.0
    tire_vertical_damping_n_s_per_m: float = 400.0
    effective_radius_m: float = 0.351
    wheel_inertia_kg_m2: float = 1.6  # per wheel, spin axis (wheel, hub, motor rotor)
    drag_area_m2: float = 1.05  # Cd · A
    air_density_kg_m3: float = 1.205
    rolling_resistance: float = 0.012  # coefficient f0, rolling-resistance moment = f Fz R
    steering_ratio: float = 16.0  # steering-wheel angle / road-wheel angle
    # The plant's own rolling radius and rolling resistance (not the estimator's models):
    # the rolling radius of wheel i is R (1 + offset_i) − load_factor (F_z − F_z,static,i) / k_t (a
    # radial tire rolls on about a third of its extra deflection; R is the radius at the empty
    # car's static load), and f = f0 + f2 v² with the sign of ω smoothed over
    # ``rolling_resistance_smoothing_m_s`` of rolling speed. The estimator assumes a constant R_e
    # and f0 smoothed over 0.1 m/s. Per-wheel offsets are drawn in the worlds (0 here).
    rolling_radius_offset_fl: float = 0.0  # fraction of R (wear, pressure, manufacturing)
    rolling_radius_offset_fr: float = 0.0
    rolling_radius_offset_rl: float = 0.0
    rolling_radius_offset_rr: float = 0.0
    rolling_radius_load_factor: float = 1.0 / 3.0
    rolling_resistance_v2_s2_per_m2: float = 1.5e-6  # f2: +0.0014 at 30 m/s
    rolling_resistance_smoothing_m_s: float = 0.05
    tire: MagicFormulaCoefficients = field(default_factory=MagicFormulaCoefficients)
    tire_transient: TireTransientParameters = field(default_factory=TireTransientParameters)

    def __post_init__(self) -> None:
        self.validate()

    # (name, low, high): the allowed closed range of every scalar parameter.
    RANGES = (
        ("mass_kg", 100.0, 20000.0),
        ("cog_to_front_axle_m", 0.2, 5.0),
        ("cog_to_rear_axle_m", 0.2, 5.0),
        ("cog_lateral_offset_m", -0.3, 0.3),
        ("track_front_m", 0.5, 3.0),
        ("track_rear_m", 0.5, 3.0),
        ("cog_height_m", 0.1, 2.5),
        ("roll_centre_height_front_m", -0.3, 1.5),
        ("roll_centre_height_rear_m", -0.3, 1.5),
        ("pitch_centre_height_m", -0.5, 1.5),
        ("sprung_roll_inertia_kg_m2", 10.0, 1e5),
        ("sprung_pitch_inertia_kg_m2", 10.0, 1e5),
        ("yaw_inertia_kg_m2", 10.0, 1e5),
        ("unsprung_mass_front_kg", 5.0, 500.0),
        ("unsprung_mass_rear_kg", 5.0, 500.0),
        ("spring_rate_front_n_per_m", 1e3, 1e6),
        ("spring_rate_rear_n_per_m", 1e3, 1e6),
        ("damper_rate_front_n_s_per_m", 1e2, 1e5),
        ("damper_rate_rear_n_s_per_m", 1e2, 1e5),
        ("anti_roll_bar_front_n_per_m", 0.0, 1e6),
        ("anti_roll_bar_rear_n_per_m", 0.0, 1e6),
        ("tire_vertical_stiffness_n_per_m", 2e4, 2e6),
        ("tire_vertical_damping_n_s_per_m", 0.0, 1e4),
        ("effective_radius_m", 0.15, 1.0),
        ("wheel_inertia_kg_m2", 0.1, 50.0),
        ("drag_area_m2", 0.0, 20.0),
        ("air_density_kg_m3", 0.5, 2.0),
        ("rolling_resistance", 0.0, 0.1),
        ("steering_ratio", 1.0, 50.0),
        ("rolling_radius_offset_fl", -0.1, 0.1), ("rolling_radius_offset_fr", -0.1, 0.1),
        ("rolling_radius_offset_rl", -0.1, 0.1), ("rolling_radius_offset_rr", -0.1, 0.1),
        ("rolling_radius_load_factor", 0.0, 1.0),
        ("rolling_resistance_v2_s2_per_m2", 0.0, 1e-4),
        ("rolling_resistance_smoothing_m_s", 1e-3, 1.0),
    )

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first parameter outside its allowed range."""
        check_ranges(self, self.RANGES, "vehicle parameter")
        if self.cog_height_m <= max(self.roll_centre_height_front_m, self.roll_centre_height_rear_m):
            raise ValueError("vehicle parameter cog_height_m must be above both roll centre heights")
        if self.mass_kg <= 2.0 * (self.unsprung_mass_front_kg + self.unsprung_mass_rear_kg):
            raise ValueError("vehicle parameter mass_kg must exceed the four unsprung masses")

    @property
    def wheelbase_m(self) -> float:
        return self.cog_to_front_axle_m + self.cog_to_rear_axle_m

    def scalar_parameters(self) -> dict[str, float]:
        """Every scalar field (the FMU parameter set), name → value."""
        return {f.name: getattr(self, f.name) for f in fields(self) if isinstance(getattr(self, f.name), float)}

    def with_payload(self, payload: Payload) -> VehicleParameters:
        """The loaded vehicle: mass, COG position and yaw inertia with ``payload`` on board."""
        if payload.mass_kg == 0.0:
            return self
        m0, mp = self.mass_kg, payload.mass_kg
        m = m0 + mp
        dx = mp * payload.x_m / m  # COG shift forward
        dy = mp * payload.y_m / m
        h = (m0 * self.cog_height_m + mp * payload.z_m) / m
        # Parallel-axis theorem about the new COG: the old body and the payload's point mass
        # plus its own spread (items are not one point).
        izz = (
            self.yaw_inertia_kg_m2 + m0 * (dx * dx + dy * dy)
            + mp * ((payload.x_m - dx) ** 2 + (payload.y_m - dy) ** 2) + payload.spread_yaw_inertia_kg_m2
        )
        ixx = (
            self.sprung_roll_inertia_kg_m2 + m0 * ((h - self.cog_height_m) ** 2 + dy * dy)
            + mp * ((payload.z_m - h) ** 2 + (payload.y_m - dy) ** 2)
        )
        iyy = (
            self.sprung_pitch_inertia_kg_m2 + m0 * ((h - self.cog_height_m) ** 2 + dx * dx)
            + mp * ((payload.z_m - h) ** 2 + (payload.x_m - dx) ** 2)
        )
        return replace(
            self,
            mass_kg=m,
            cog_to_front_axle_m=self.cog_to_front_axle_m - dx,
            cog_to_rear_axle_m=self.cog_to_rear_axle_m + dx,
            cog_lateral_offset_m=self.cog_lateral_offset_m + dy,
            cog_height_m=h,
            yaw_inertia_kg_m2=izz,
            sprung_roll_inertia_kg_m2=ixx,
            sprung_pitch_inertia_kg_m2=iyy,
        )


@dataclass(frozen=True)
class PayloadItem:
    """A point mass on board; position relative to the empty vehicle's COG (x, y) and ground (z)."""

    label: str
    mass_kg: float
    x_m: float
    y_m: float
    z_m: float


@dataclass(frozen=True)
class Payload:
    """A payload lumped to one point mass (what the plant FMU takes as parameters)."""

    mass_kg: float = 0.0
    x_m: float = 0.0  # relative to the empty vehicle's COG, forward positive
    y_m: float = 0.0  # left positive
    z_m: float = 0.6  # above ground
    spread_yaw_inertia_kg_m2: float = 0.0  # yaw inertia of the items about their common centre

    def __post_init__(self) -> None:
        ranges = (
            ("mass_kg", 0.0, 5000.0), ("x_m", -4.0, 4.0), ("y_m", -1.5, 1.5),
            ("z_m", 0.0, 3.0), ("spread_yaw_inertia_kg_m2", 0.0, 1e5),
        )
        check_ranges(self, ranges, "payload parameter", prefix="payload_")

    @classmethod
    def from_items(cls, items: tuple[PayloadItem, ...]) -> Payload:
        mass = sum(i.mass_kg for i in items)
        if mass == 0.0:
            return cls()
        x = sum(i.mass_kg * i.x_m for i in items) / mass
        y = sum(i.mass_kg * i.y_m for i in items) / mass
        z = sum(i.mass_kg * i.z_m for i in items) / mass
        spread = sum(i.mass_kg * ((i.x_m - x) ** 2 + (i.y_m - y) ** 2) for i in items)
        return cls(mass, x, y, z, spread)


# Seat and trunk positions for the SUV, relative to the empty COG (x forward, y left) and ground (z).
_DRIVER = PayloadItem("driver", 80.0, 0.05, 0.37, 0.55)
_FRONT_RIGHT = PayloadItem("front-right passenger", 80.0, 0.05, -0.37, 0.55)
_REAR_LEFT = PayloadItem("rear-left passenger", 80.0, -0.95, 0.40, 0.58)
_REAR_RIGHT = PayloadItem("rear-right passenger", 80.0, -0.95, -0.40, 0.58)
_BAG = PayloadItem("bag", 30.0, -2.0, 0.0, 0.65)

PAYLOAD_CASES: dict[str, tuple[PayloadItem, ...]] = {
    "empty": (),
    "case1_driver": (_DRIVER,),
    "case2_driver_1": (_DRIVER, _FRONT_RIGHT),
    "case3_driver_2": (_DRIVER, _FRONT_RIGHT, _REAR_LEFT),
    "case4_driver_3": (_DRIVER, _FRONT_RIGHT, _REAR_LEFT, _REAR_RIGHT),
    "case5_driver_3_bags": (_DRIVER, _FRONT_RIGHT, _REAR_LEFT, _REAR_RIGHT, _BAG, _BAG),
    # Thesis section 5.4.2.3: 200 kg added (as ballast on the rear seat area) with the driver.
    "plus_200kg": (_DRIVER, PayloadItem("ballast", 200.0, -0.6, 0.0, 0.5)),
}


def payload_case(name: str) -> Payload:
    """The lumped payload of a thesis Table 4.1 case (see ``PAYLOAD_CASES``)."""
    try:
        return Payload.from_items(PAYLOAD_CASES[name])
    except KeyError:
        raise ValueError(f"unknown payload case {name!r}; known: {sorted(PAYLOAD_CASES)}") from None


SUV_EQUINOX = VehicleParameters()

COMPACT_CAR = VehicleParameters(
    name="compact_corsa",
    mass_kg=1250.0,
    cog_to_front_axle_m=1.00,
    cog_to_rear_axle_m=1.51,
    cog_lateral_offset_m=0.0,
    track_front_m=1.47,
    track_rear_m=1.44,
    cog_height_m=0.54,
    roll_centre_height_front_m=0.06,
    roll_centre_height_rear_m=0.10,
    pitch_centre_height_m=0.12,
    sprung_roll_inertia_kg_m2=380.0,
    sprung_pitch_inertia_kg_m2=1500.0,
    yaw_inertia_kg_m2=1850.0,
    unsprung_mass_front_kg=35.0,
    unsprung_mass_rear_kg=30.0,
    spring_rate_front_n_per_m=28000.0,
    spring_rate_rear_n_per_m=24000.0,
    damper_rate_front_n_s_per_m=2800.0,
    damper_rate_rear_n_s_per_m=2400.0,
    anti_roll_bar_front_n_per_m=15000.0,
    anti_roll_bar_rear_n_per_m=5000.0,
    tire_vertical_stiffness_n_per_m=220000.0,
    tire_vertical_damping_n_s_per_m=300.0,
    effective_radius_m=0.300,
    wheel_inertia_kg_m2=1.1,
    drag_area_m2=0.68,
    rolling_resistance=0.011,
    steering_ratio=15.0,
    tire=MagicFormulaCoefficients(fz_nominal_n=3200.0),
)

# A light commercial van (a Transit/Sprinter-class panel van, 3.5 t gross): long wheelbase, high
# COG, rear drive on a leaf-sprung rear axle (stiff, high rear roll centre), large frontal area.
LIGHT_VAN = VehicleParameters(
    name="light_van",
    mass_kg=2300.0,
    cog_to_front_axle_m=1.45,
    cog_to_rear_axle_m=1.85,
    cog_lateral_offset_m=0.0,
    track_front_m=1.74,
    track_rear_m=1.70,
    cog_height_m=0.82,
    roll_centre_height_front_m=0.10,
    roll_centre_height_rear_m=0.38,
    pitch_centre_height_m=0.20,
    sprung_roll_inertia_kg_m2=1200.0,
    sprung_pitch_inertia_kg_m2=5200.0,
    yaw_inertia_kg_m2=5800.0,
    unsprung_mass_front_kg=55.0,
    unsprung_mass_rear_kg=80.0,
    spring_rate_front_n_per_m=48000.0,
    spring_rate_rear_n_per_m=75000.0,
    damper_rate_front_n_s_per_m=4800.0,
    damper_rate_rear_n_s_per_m=5200.0,
    anti_roll_bar_front_n_per_m=30000.0,
    anti_roll_bar_rear_n_per_m=6000.0,
    tire_vertical_stiffness_n_per_m=330000.0,
    tire_vertical_damping_n_s_per_m=500.0,
    effective_radius_m=0.355,
    wheel_inertia_kg_m2=2.2,
    drag_area_m2=2.9,
    rolling_resistance=0.010,
    steering_ratio=17.5,
    tire=MagicFormulaCoefficients(fz_nominal_n=6500.0, pky1=20.0, pdy2=-0.12),  # a C-rated van tire
)

# A sports sedan: low COG, stiff springs and anti-roll bars, wide low-profile tires with a high
# cornering stiffness and peak friction (a BMW 3-series/Audi A4-class car).
SPORTS_SEDAN = VehicleParameters(
    name="sports_sedan",
    mass_kg=1600.0,
    cog_to_front_axle_m=1.38,
    cog_to_rear_axle_m=1.47,
    cog_lateral_offset_m=0.0,
    track_front_m=1.58,
    track_rear_m=1.60,
    cog_height_m=0.50,
    roll_centre_height_front_m=0.05,
    roll_centre_height_rear_m=0.10,
    pitch_centre_height_m=0.10,
    sprung_roll_inertia_kg_m2=520.0,
    sprung_pitch_inertia_kg_m2=2500.0,
    yaw_inertia_kg_m2=2900.0,
    unsprung_mass_front_kg=40.0,
    unsprung_mass_rear_kg=42.0,
    spring_rate_front_n_per_m=45000.0,
    spring_rate_rear_n_per_m=50000.0,
    damper_rate_front_n_s_per_m=4000.0,
    damper_rate_rear_n_s_per_m=3800.0,
    anti_roll_bar_front_n_per_m=30000.0,
    anti_roll_bar_rear_n_per_m=15000.0,
    tire_vertical_stiffness_n_per_m=310000.0,
    tire_vertical_damping_n_s_per_m=350.0,
    effective_radius_m=0.330,
    wheel_inertia_kg_m2=1.4,
    drag_area_m2=0.62,
    rolling_resistance=0.010,
    steering_ratio=14.0,
    tire=MagicFormulaCoefficients(fz_nominal_n=4200.0, pky1=30.0, pkx1=26.0, pdx1=1.10, pdy1=1.05),
)

VEHICLES: dict[str, VehicleParameters] = {v.name: v for v in (SUV_EQUINOX, COMPACT_CAR, LIGHT_VAN, SPORTS_SEDAN)}

# The drive layout of each vehicle (the driver FMU's drive_front_share: 0 RWD, 1 FWD).
DRIVE_FRONT_SHARE = {"suv_equinox": 0.5, "compact_corsa": 1.0, "light_van": 0.0, "sports_sedan": 0.0}

# Tire families: each vehicle's own set is its "summer" tire; a "winter" tire has 30 %
# less cornering and slip stiffness, 10 % less peak friction and a stronger fall of the friction
# with load; a "worn" summer tire (little tread) is 15 % stiffer with 5 % less peak friction.
TIRE_FAMILIES = ("summer", "winter", "worn")


def tire_family(tire: MagicFormulaCoefficients, family: str) -> MagicFormulaCoefficients:
    """``tire`` (a vehicle's summer set) as the named family's tire."""
    if family == "summer":
        return tire
    if family == "winter":
        return replace(tire, pky1=0.7 * tire.pky1, pkx1=0.7 * tire.pkx1, pdx1=0.9 * tire.pdx1, pdy1=0.9 * tire.pdy1,
                       pdx2=1.5 * tire.pdx2, pdy2=1.5 * tire.pdy2)
    if family == "worn":
        return replace(tire, pky1=1.15 * tire.pky1, pkx1=1.15 * tire.pkx1, pdx1=0.95 * tire.pdx1,
                       pdy1=0.95 * tire.pdy1)
    raise ValueError(f"unknown tire family {family!r}; known: {', '.join(TIRE_FAMILIES)}")


def vehicle_with_tires(vehicle: VehicleParameters, family: str) -> VehicleParameters:
    """``vehicle`` on its tire set of ``family``."""
    return replace(vehicle, tire=tire_family(vehicle.tire, family))
