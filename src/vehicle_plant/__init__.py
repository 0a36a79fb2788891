"""Vehicle plant library: the ground truth for the integrated estimator (SPEC section 6).

Modules: ``tire`` (Magic Formula 5.2 with combined slip and relaxation), ``road`` (bank, grade and
friction along the distance), ``parameters`` (vehicle sets and payload cases), ``vehicle`` (the
14-DOF model), ``sensors`` (IMU, wheel speed, steering and torque sensors), ``driver`` (maneuver
driver), ``maneuvers`` (the catalogue M1–M9).

All imports inside this package are relative, so the FMU build can pack it under a distinct name
per FMU (the Python FMUs in one process share one interpreter and module cache).
"""

from .parameters import COMPACT_CAR, SUV_EQUINOX, VEHICLES, Payload, VehicleParameters, payload_case
from .road import Profile, Road
from .vehicle import VehicleInputs, VehicleModel, VehicleTruth

__all__ = [
    "COMPACT_CAR", "SUV_EQUINOX", "VEHICLES", "Payload", "VehicleParameters", "payload_case",
    "Profile", "Road", "VehicleInputs", "VehicleModel", "VehicleTruth",
]
