"""Integrated vehicle-state, tire-force and parameter estimator (Rezaeian 2015), pure Python.

One module per block of the thesis's Figure 1.2:

- ``roll_pitch_observer``: body roll and pitch (section 3.1)
- ``longitudinal_force_observer``: F_x per wheel (section 3.2.1)
- ``vertical_force``: F_z per wheel (section 3.2.2)
- ``lateral_force_ukf``: F_y per wheel, UKF or EKF (section 3.2.3, appendix I)
- ``longitudinal_velocity_kf``: v_x and the slip-detection matrix N (section 3.3.1, appendix II)
- ``lateral_velocity``: v_y, kinematics and inverse LuGre (section 3.3.2)
- ``road_angle_observer``: bank and grade (section 4.1)
- ``mass_identification``: mass by RLS (section 4.2.2)
- ``integrated``: the parallel scheme (section 1.3); ``input_guard``: SPEC 9's fault flags

No FMI imports; imports inside the package are relative so the FMU build can pack it under its
own name.
"""

from .integrated import EstimatorOutput, EstimatorParameters, IntegratedEstimator, SensorSample
from .parameters import VehicleModelParameters

__all__ = ["EstimatorOutput", "EstimatorParameters", "IntegratedEstimator", "SensorSample", "VehicleModelParameters"]
