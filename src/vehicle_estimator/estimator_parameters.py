"""The estimator's parameter set: the vehicle's data sheet and the gains of every block.

``EstimatorParameters`` groups one frozen dataclass per block (each checks its own ranges); the
FMU and the rigs' parameter files address its fields by the flat names of ``flat_parameters``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .cornering_stiffness import CorneringStiffnessGains
from .gnss_reference import GnssReferenceGains
from .gyro_calibration import GyroCalibrationGains
from .input_guard import InputGuardParameters
from .lateral_force_ukf import LateralForceGains
from .lateral_velocity import LateralVelocityGains, LuGreParameters
from .longitudinal_force_observer import LongitudinalForceGains
from .longitudinal_velocity_kf import LongitudinalVelocityGains
from .mass_identification import MassIdentificationGains
from .road_angle_observer import RoadAngleGains, RoadExcitationGains
from .road_friction import RoadFrictionGains
from .roll_pitch_observer import ROLL_GAINS, BodyAngleGains
from .sensor_health import SensorHealthGains
from .sensor_set import SensorSet
from .single_track_reference import SingleTrackGains
from .uncertainty import DatasheetSpread, ErrorModelGains, SensorSpec, ValidityBounds
from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["EstimatorParameters", "static_wheel_loads"]


@dataclass(frozen=True)
class EstimatorParameters:
    """The vehicle and the gains of every block (defaults: thesis Tables 5.1–5.4 where it gives
    numbers, values chosen from plant runs where it does not)."""

    vehicle: VehicleModelParameters = field(default_factory=VehicleModelParameters)
    sensors: SensorSet = field(default_factory=SensorSet)  # which inputs the car has
    roll: BodyAngleGains = ROLL_GAINS
    pitch: BodyAngleGains = field(default_factory=BodyAngleGains)
    longitudinal_force: LongitudinalForceGains = field(default_factory=LongitudinalForceGains)
    lateral_force: LateralForceGains = field(default_factory=LateralForceGains)
    longitudinal_velocity: LongitudinalVelocityGains = field(default_factory=LongitudinalVelocityGains)
    lugre: LuGreParameters = field(default_factory=LuGreParameters)
    lateral_velocity: LateralVelocityGains = field(default_factory=LateralVelocityGains)
    bank: RoadAngleGains = field(default_factory=RoadAngleGains)
    grade: RoadAngleGains = field(default_factory=RoadAngleGains)
    road: RoadExcitationGains = field(default_factory=RoadExcitationGains)
    mass: MassIdentificationGains = field(default_factory=MassIdentificationGains)
    guard: InputGuardParameters = field(default_factory=InputGuardParameters)
    gyro_calibration: GyroCalibrationGains = field(default_factory=GyroCalibrationGains)
    cornering: CorneringStiffnessGains = field(default_factory=CorneringStiffnessGains)
    friction: RoadFrictionGains = field(default_factory=RoadFrictionGains)
    health: SensorHealthGains = field(default_factory=SensorHealthGains)
    single_track: SingleTrackGains = field(default_factory=SingleTrackGains)
    # What the sensors' and the vehicle's data sheets leave open, the flags' bounds, the error models
    sensor_spec: SensorSpec = field(default_factory=SensorSpec)
    datasheet_spread: DatasheetSpread = field(default_factory=DatasheetSpread)
    validity: ValidityBounds = field(default_factory=ValidityBounds)
    error_model: ErrorModelGains = field(default_factory=ErrorModelGains)
    gnss: GnssReferenceGains = field(default_factory=GnssReferenceGains)  # an optional receiver



def static_wheel_loads(v: VehicleModelParameters) -> tuple[float, float, float, float]:
    """F_z of each wheel (fl, fr, rl, rr) [N] of the nominal car standing on a level road."""
    weight = v.mass_kg * GRAVITY_M_S2 / v.wheelbase_m / 2.0
    front, rear = weight * v.cog_to_rear_axle_m, weight * v.cog_to_front_axle_m
    return front, front, rear, rear
