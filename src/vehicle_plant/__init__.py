"""Vehicle plant library: the ground truth for the integrated estimator.

Modules: ``tire`` (Magic Formula 5.2 with combined slip and relaxation), ``road`` (bank, grade and
friction along the distance), ``parameters`` (vehicle sets and payload cases), ``dynamics`` (the
14-DOF equations, compiled), ``vehicle`` (the model around them), ``sensors`` (IMU, wheel speed,
steering and torque sensors), ``driver`` (maneuver driver), ``maneuvers`` (the catalogue M1–M12),
``interface`` (the driver's commands, the measurements and the truth, one table each).

All imports inside this package are relative (and of ``vehicle_common``, which the FMU build packs
beside it), so the FMU build can pack it under a distinct name per FMU (the Python FMUs in one
process share one interpreter and module cache).
"""

from .parameters import COMPACT_CAR, SUV_EQUINOX, VEHICLES, Payload, VehicleParameters, payload_case
from .road import Profile, Road
from .vehicle import VehicleInputs, VehicleModel, VehicleTruth

__all__ = [
    "COMPACT_CAR", "SUV_EQUINOX", "VEHICLES", "Payload", "VehicleParameters", "payload_case",
    "Profile", "Road", "VehicleInputs", "VehicleModel", "VehicleTruth",
]
