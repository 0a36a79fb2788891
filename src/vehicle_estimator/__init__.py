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
- ``road_friction``, ``cornering_stiffness``: the tire-road friction and the axles' cornering
  stiffness, identified online (beyond the thesis)
- ``integrated``: the parallel scheme (section 1.3), one step as a sequence of named stages

The fault layer in front of the blocks:

- ``input_guard``: invalid (non-finite, out of range, spike) and frozen inputs
- ``sensor_health``: inputs the other sensors contradict (analytic redundancy), noise bursts
- ``single_track_reference``, ``fault_substitution``: the stand-ins for faulty inputs and the
  lateral state taken back to where a fault found late began
- ``gyro_calibration``: the gyros' biases at standstill

And the interface: ``interface`` (every input and output, one table), ``estimator_io``
(``SensorSample``, ``EstimatorOutput``), ``estimator_parameters`` (``EstimatorParameters``) and
``flat_parameters`` (their flat FMU names).

No FMI imports; imports inside the package are relative (and of ``vehicle_common``, which the FMU
build packs beside it), so the FMU build can pack it under its own name.
"""

from .estimator_io import EstimatorOutput, SensorSample
from .estimator_parameters import EstimatorParameters
from .integrated import IntegratedEstimator
from .vehicle_data_sheet import VehicleModelParameters

__all__ = ["EstimatorOutput", "EstimatorParameters", "IntegratedEstimator", "SensorSample", "VehicleModelParameters"]
