"""What every estimator parameter does, for the FMU's modelDescription and its documentation page.

Each group of ``EstimatorParameters`` has a line saying when a user changes it (``GROUP_GUIDANCE``)
and each field a description of what it does (``FIELD_DESCRIPTIONS``); choices list their allowed
values. Units are the FMI ``unit`` attribute (the suffix of the name) and are repeated in words
where a name cannot say them. The roll and pitch channels share one set of texts, as do the bank
and grade channels: ``{angle}``, ``{gyro}`` and ``{accel}`` name the channel's quantities.
"""

from __future__ import annotations

from dataclasses import fields

from .sensor_set import AVAILABLE_SUFFIX, SensorSet

__all__ = ["GROUP_GUIDANCE", "FIELD_DESCRIPTIONS", "describe_parameter"]

# When a user changes a group (one sentence, appended to each of its parameters' descriptions).
GROUP_GUIDANCE: dict[str, str] = {
    "vehicle": "From the car's data sheet: set it for your car.",
    "sensors": "Which inputs your car has: false for every input it lacks (its value is then ignored, and the "
               "estimates that need it say so in their sigma).",
    "roll": "Roll observer gain: keep the default unless the roll response is tuned on your car's runs.",
    "pitch": "Pitch observer gain: keep the default unless the pitch response is tuned on your car's runs.",
    "longitudinal_force": "Tire longitudinal-force estimator: keep the default.",
    "lateral_force": "Axle lateral-force filter: keep the default.",
    "longitudinal_velocity": "v_x filter and wheel-slip rules: keep the default; change for much noisier wheel "
                             "speeds or an unusual drivetrain.",
    "lugre": "LuGre tire of the lateral-velocity tire path: keep the default (the identified stiffness and "
             "friction take over once learnt).",
    "lateral_velocity": "Lateral-velocity fusion: keep the default.",
    "bank": "Road-bank observer gain: keep the default.",
    "grade": "Road-grade observer gain: keep the default.",
    "road": "Shared by the bank and grade observers: keep the default.",
    "mass": "Mass identification: keep the default; disable it only to use the data-sheet mass throughout.",
    "guard": "Input guard (measuring ranges, spikes, frozen signals): set the limits to your sensors' ranges.",
    "gyro_calibration": "Gyro offset calibration at standstill: keep the default.",
    "cornering": ("Cornering-stiffness identification: keep the default, but for the tire's curvature_* shape, "
                  "which the tire's property file gives."),
    "friction": "Road-friction estimation: keep the default.",
    "health": "Sensor plausibility tests: raise the sigmas if a sound sensor is flagged, lower them for earlier "
              "detection.",
    "single_track": "Single-track reference model of the plausibility tests: keep the default.",
    "sensor_spec": "From the sensors' data sheets: set it for your IMU and torque signal.",
    "datasheet_spread": "How well your data sheet is known: set it for your car.",
    "validity": "The error a validity flag vouches for: set it to what your application tolerates.",
    "error_model": "Error-model coefficient of the _std outputs, fitted on simulated worlds: leave it unless "
                   "you refit the model.",
    "gnss": "GNSS receiver (optional): set the latency and the antenna's position for your car; keep the rest "
            "unless your receiver reports no accuracy or is unusually noisy.",
}

_BODY_ANGLE = {  # roll and pitch
    "gain_slow_per_s": "observer gain K1 pulling the {angle} towards the 1-DOF model's angle while the {accel} "
                       "changes slowly [1/s]; larger follows the model more, smaller the integrated gyro",
    "gain_fast_per_s": "observer gain K1 while the {accel} changes fast (the model lags the body) [1/s]",
    "gain_filter_per_s": "gain K2 of the low-pass filtered model-angle correction [1/s]",
    "jerk_threshold_m_s3": "rate of change of the {accel} above which the excitation counts as fast",
    "jerk_filter_s": "time constant of the filtered derivative of the {accel}",
    "filter_cutoff_hz": "cut-off frequency of the observer's low-pass filters",
    "bias_gain_per_s2": "gain of the {gyro} offset state (0: no offset estimated, the thesis's observer)",
    "bias_limit_rad_s": "largest {gyro} offset the observer may estimate",
    "angle_limit_rad": "bound on the estimated {angle}",
    "reference": "model angle the observer is pulled towards: 'dynamic' (the 1-DOF body model, Eq. 3-3) or "
                 "'static' (the quasi-static angle, Eq. 3-5)",
    "separate_road_rate": "true: the part of the {gyro} rate the body model cannot explain is taken as the road's "
                          "own rotation, not the body's",
    "road_rate_filter_s": "time constant of the low-pass of the rate the body model cannot explain",
    "road_rate_deadband_rad_s": "unexplained rate below which it is the model's error, not the road's rotation",
    "recovery_s": "after a substituted {gyro} rate, how long K1 stays at its slow-excitation value",
    "substitute_model_angle": "true: while the {gyro} is substituted, the {angle} follows the body model's angle "
                              "(led by substitute_lead_s); false: the model's rate is integrated",
    "substitute_lead_s": "lead of the model angle while the {gyro} is substituted (the model lags the body by "
                         "about this)",
    "substitute_gain_per_s": "pull towards the led model angle while the {gyro} is substituted [1/s]",
    "substitute_fit_forgetting": "forgetting factor per 5 ms of the online fit of the substitute's scale and lead "
                                 "(1: no fit)",
    "substitute_fit_min_angle_rad": "model {angle} below which a sample does not enter that fit",
    "scale_prior_std": "1σ of the data sheet's body model, relative: the model's scale for a positive and for a "
                       "negative moment is learnt from the {gyro} within it (0: the data sheet's model as it is)",
    "scale_forgetting": "forgetting factor per 5 ms of that scale's least squares",
    "scale_min_angle_rad": "high-passed model {angle} below which a sample does not enter the scale's fit",
    "scale_angle_noise_rad": "error of one sample of the scale's fit (its samples are not independent)",
    "scale_highpass_s": "time constant of the high-pass on the integrated {gyro} rate and the model {angle} the "
                        "scale is fitted on (removes the gyro's drift)",
    "scale_min": "least model scale",
    "scale_max": "largest model scale",
    "scale_max_cross_accel_m_s2": "the other axis's specific force above which no sample enters the scale's fit",
    "standstill_trim": "a change of the body's tilt while the wheels stand is the static trim of a load changed "
                       "there (the model's angle plus the trim is the reference; false: the model's alone)",
    "trim_deadband_rad": "a change of the standing tilt below this is taken for the accelerometer's noise and drift, "
                         "not a load",
    "trim_max_rad": "a change of the standing tilt beyond this is no load (the stop's first mean restarts)",
}

_ROAD_ANGLE = {  # bank and grade
    "kp_per_s": "proportional gain K_p of the {angle} observer (Eqs. 4-14, 4-19)",
    "ki_per_s2": "integral gain K_i, which removes a slow bias of the kinematic {angle} rate",
    "kd": "derivative gain K_D on the filtered error rate (0: none)",
    "k1_per_s": "gain K_1 of the low-passed correction",
    "filter_cutoff_hz": "cut-off frequency of the observer's low-pass filters",
    "error_rate_filter_s": "time constant of the filtered error derivative that K_D acts on",
    "angle_limit_rad": "bound on the estimated {angle}",
    "integral_limit_rad_s": "bound on the integral term",
    "road_rate_quiet_rad_s": "{angle} rate below which the road counts as not changing, so that the {gyro} "
                             "offset may be learnt",
}

FIELD_DESCRIPTIONS: dict[str, dict[str, str]] = {
    "vehicle": {
        "mass_kg": "vehicle mass without payload; the mass identification starts from it",
        "cog_to_front_axle_m": "horizontal distance from the centre of gravity to the front axle, L_f",
        "cog_to_rear_axle_m": "horizontal distance from the centre of gravity to the rear axle, L_r",
        "track_front_m": "front track width (wheel centre to wheel centre), e_f",
        "track_rear_m": "rear track width, e_r",
        "cog_height_m": "height of the centre of gravity above the ground, H_COG (load transfer)",
        "roll_centre_height_m": "height of the suspension's roll centre above the ground",
        "pitch_centre_height_m": "height of the suspension's pitch centre above the ground",
        "roll_inertia_kg_m2": "sprung mass's moment of inertia about the roll (x) axis, I_xx",
        "pitch_inertia_kg_m2": "moment of inertia about the pitch (y) axis, I_yy",
        "yaw_inertia_kg_m2": "moment of inertia about the yaw (z) axis, I_zz (splits the lateral force between "
                             "the axles)",
        "roll_stiffness_n_m_per_rad": "total roll stiffness of the body relative to the road, K_phi: springs and "
                                      "anti-roll bars in series with the tires' vertical stiffness",
        "roll_damping_n_m_s_per_rad": "roll damping of the suspension, C_phi",
        "pitch_stiffness_n_m_per_rad": "pitch stiffness of the body relative to the road, K_theta (suspension in "
                                       "series with the tires)",
        "pitch_damping_n_m_s_per_rad": "pitch damping of the suspension, C_theta",
        "effective_radius_m": "tire effective rolling radius R_e (wheel speed times R_e is the wheel's speed over "
                              "ground when it does not slip)",
        "wheel_inertia_kg_m2": "spin inertia of one wheel with its brake disc and half shaft, I_w",
        "drag_area_m2": "aerodynamic drag coefficient times frontal area, C_d A",
        "air_density_kg_m3": "air density (1.205 at 20 °C, sea level)",
        "rolling_resistance_coefficient": "tire rolling-resistance coefficient (dimensionless, force per load)",
        "steering_ratio": "steering-wheel angle divided by road-wheel angle (dimensionless)",
        "imu_position_x_m": "IMU mounting position ahead of the COG (body x); its accelerometers' rotation terms "
                            "are taken out with it (0: at the COG or not known)",
        "imu_position_y_m": "IMU mounting position left of the COG (body y)",
        "imu_position_z_m": "IMU mounting position above the COG (body z)",
        "imu_mounting_roll_rad": "IMU mounting roll: its axes are the body's turned by the yaw, then the pitch, "
                                 "then this roll; its readings are turned back into body axes (0: aligned or "
                                 "not known)",
        "imu_mounting_pitch_rad": "IMU mounting pitch (nose down positive, after the yaw; see imu_mounting_roll_rad)",
        "imu_mounting_yaw_rad": "IMU mounting yaw (turned left positive; see imu_mounting_roll_rad)",
        "imu_position_std_m": "1 sigma of each IMU position coordinate as you know it (0.01 measured, 0.05 from a "
                              "drawing, 0.25 not known): the velocity filter's lever-arm uncertainty",
        "imu_mounting_angle_std_rad": "1 sigma of each IMU mounting angle as you know it (0.005 a fixed sensor "
                                      "cluster, 0.02 a logger on a bracket, 0.05 a phone in a windshield holder); "
                                      "the online alignment starts from it and what it leaves open enters the body "
                                      "and road angles' sigma",
        "drive_front_share": "the front axle's share of the drive force (0 rear drive, 1 front drive, 0.5 all-wheel "
                             "drive); splits the force between the wheels when no wheel torque is measured",
        "brake_front_share": "the front axle's share of the brake force (the brake balance); splits the force "
                             "between the wheels when no wheel torque is measured",
    },

    "roll": _BODY_ANGLE,
    "pitch": _BODY_ANGLE,
    "longitudinal_force": {
        "kp_n_m_s_per_rad": "proportional gain K_p of the wheel-speed observer (method 'observer', Table 5.1)",
        "ki_n_m_per_rad": "integral gain K_i of the observer",
        "kd_n_m_s2_per_rad": "derivative gain K_d of the observer",
        "kp_ratio": "K_p' / K_p of Eq. 3-19, between 0 and 1",
        "derivative_filter_s": "time constant of the filtered wheel acceleration (wheel-speed jitter)",
        "force_limit_n": "bound on each tire's estimated longitudinal force",
        "include_rolling_resistance": "true: the wheel model includes the rolling resistance gamma R_e F_z",
        "method": "how F_x is found from the wheel's torque balance: 'inverse' (the wheel model solved for F_x "
                  "with a filtered wheel acceleration) or 'observer' (the thesis's PID observer, Eqs. 3-15 to 3-20)",
    },
    "lateral_force": {
        "method": "filter of the axle lateral forces: 'ukf' (unscented, as the thesis) or 'ekf' (extended)",
        "alpha": "spread alpha of the unscented filter's sigma points",
        "epsilon": "secondary scaling kappa of the sigma points",
        "beta": "prior-distribution weight beta of the sigma points (2: Gaussian)",
        "axle_force_walk_n_per_sqrt_s": "how fast each axle force leaves the load-proportional split, as a random "
                                        "walk (the balances' noise comes from the sensors' data sheets)",
        "initial_covariance_n2": "initial variance of each axle force [N²]",
        "yaw_accel_filter_s": "time constant of the filtered yaw acceleration (the moment balance's input)",
        "state_limit_n": "bound on each estimated axle force",
    },
    "longitudinal_velocity": {
        "model_accel_density_m_s2_per_sqrt_hz": "white error of the road-plane specific force beyond the IMU's own "
                                                "(the pitch and grade it is corrected with), as a noise density",
        "model_accel_drift_m_s2_per_sqrt_s": "the slowly varying part of that error (the grade estimate wandering), "
                                             "the bias state's random walk beside the accelerometer's own",
        "model_accel_relative_std": "that error's part proportional to the specific force (the body's dive and squat "
                                    "turned out by the pitch model), relative: a consider parameter beside the "
                                    "accelerometer's scale error",
        "model_accel_relative_density_per_sqrt_hz": "the part of that error that changes as the body pitches "
                                                    "(the pitch model's lag, a dive's rebound), white, relative to "
                                                    "the specific force",
        "load_radius_per_accel_s2_per_m": "each wheel's rolling radius change with its load, relative per m/s² of "
                                          "|dv_x/dt| + |yaw rate v_x| (the load transfer), in its speed's variance",
        "rule3_sigmas": "slip rule 3's threshold alpha2 widened to this many sigma of v_x (0: alpha2 alone)",
        "slow_reading_correlation_s": "every wheel below its least resolved speed bounds |v_x| (a zero-velocity "
                                      "update of the bound's uniform variance), taken once per this time [s]",
        "tire_slip_stiffness_per_load": "tire's longitudinal slip stiffness per unit load, C_kappa: a gripping wheel "
                                        "rolls faster by F_x / (C_kappa F_z), taken out of its speed",
        "tire_slip_stiffness_relative_std": "1 sigma of C_kappa, relative: what is left of the slip, in the wheel "
                                            "speed's variance",
        "initial_covariance_m2_s2": "initial variance of v_x",
        "accel_threshold_m_s2": "|dv_x/dt| above which the car counts as accelerating or braking",
        "rule1_deadband_rad_s": "difference of the axles' wheel-speed sums below which slip rule 1 does not fire",
        "alpha1_rad_s": "slip rule 2 threshold alpha1 while accelerating: wheel speed above its moving average",
        "alpha1_brake_rad_s": "slip rule 2 threshold alpha1' while braking",
        "alpha2_m_s": "slip rule 3 threshold alpha2 while accelerating: wheel speed above the estimate",
        "alpha2_brake_m_s": "slip rule 3 threshold alpha2' while braking",
        "window_s": "length of slip rule 2's moving-average window",
        "alpha3_m_s2": "rule 2's relative form: wheel acceleration minus vehicle acceleration beyond which a wheel "
                       "slips",
        "rule2_noise_sigmas": "alpha3 and rule 4's deadband are raised to this many sigma of the learnt wheel-speed "
                              "noise (0: fixed thresholds)",
        "noise_time_constant_s": "time constant of the wheel-speed noise estimate",
        "noise_min_speed_m_s": "speed below which the thresholds stay fixed",
        "alpha3_slow_m_s2": "gripping test: the same relative threshold over slow_window_s",
        "slow_window_s": "window of the gripping test",
        "long_window_s": "long window of the windowed rule (a slow creep on ice)",
        "long_excess_m_s": "speed a wheel may gain beyond the vehicle's over the long window",
        "windowed_rule2": "true: the filter also uses the windowed, noise-robust form of rule 2",
        "drive_state_from_torque": "true: 'accelerating' and 'braking' also need the wheel torques to agree with "
                                   "dv_x/dt",
        "rule4_deadband_rad_s": "how far a wheel speed must be on the wrong side of its average for rule 4",
        "release_delay_s": "a wheel flagged by the slip rules stays out of the filter this long",
        "recovery_s": "when no wheel has been trusted this long and the usable wheels agree, they are taken back "
                      "(the estimate, not the wheels, has drifted)",
        "recovery_spread_per_speed": "the recovery's agreement: within the RSS of alpha2 and this share of the "
                                     "speed (the tires' rolling-radius spread)",
        "bias_limit_m_s2": "bound on the estimated accelerometer offset",
        "speed_limit_m_s": "bound on the estimated v_x",
    },
    "lugre": {
        "sigma0_per_m": "LuGre bristle stiffness sigma_0 (Table 5.4)",
        "sigma1_s_per_m": "LuGre bristle damping sigma_1",
        "k_per_m": "LuGre load-distribution factor kappa",
        "mu_coulomb": "Coulomb (sliding) friction coefficient mu_C, before the road friction is identified",
        "mu_static": "static friction coefficient mu_S",
        "stribeck_velocity_m_s": "Stribeck velocity v_s of Eq. 3-65",
    },
    "lateral_velocity": {
        "forgetting": "forgetting factor lambda per 5 ms of the tire-path least squares (Eqs. 3-73, 3-74)",
        "adhesion": "road adhesion level theta of Eq. 3-63 (1: dry)",
        "slip_velocity_limit_m_s": "bound on the tire-path's slip velocity",
        "blend_straight": "weight alpha of the tire path against the kinematic path when driving straight (0 to 1)",
        "blend_maneuver": "weight alpha of the LuGre tire path in a maneuver (0 to 1)",
        "yaw_rate_threshold_rad_s": "|yaw rate| above which the car counts as in a maneuver",
        "yaw_accel_threshold_rad_s2": "|yaw acceleration| above which the car counts as in a maneuver",
        "yaw_accel_filter_s": "time constant of the filtered yaw acceleration",
        "correction_per_s": "gain k_c at which the tire path pulls the v_y estimate",
        "min_speed_m_s": "speed below which v_y decays to zero (no side slip to speak of; the kinematics divide by "
                         "v_x)",
        "min_load_n": "wheels lighter than this are not used by the tire path",
        "straight_hold_s": "straight driving must last this long before the tire path is trusted",
        "hold_bank_in_maneuvers": "true: in a maneuver the kinematic path keeps the last bank seen on a quiet road",
        "axle_path": "true: the rear-axle tire path v_y = L_r r - v_x F_yr / C_r is fused by a Kalman filter",
        "axle_process_noise_m2_s3": "growth rate of the kinematic path's variance",
        "axle_noise_m_s": "noise floor of the rear-axle path",
        "axle_stiffness_floor": "least relative uncertainty granted to an identified cornering stiffness",
        "axle_error_correlation_s": "time scale of the rear-axle path's error (a stiffness error is a bias)",
        "axle_yaw_accel_noise_m_s_per_rad_s2": "rear-axle path's error per unit of |yaw acceleration| (tire lag, "
                                               "the force split)",
        "axle_tire_model": "the rear-axle path's tire: linear (alpha = F_yr / C_r) or brush (saturating, on the "
                           "identified cornering stiffness and road friction, used up to the limit)",
        "axle_max_utilisation": "linear tire: |F_r| / F_zr beyond which the rear-axle path is not used",
        "axle_utilisation_scale": "linear tire: utilisation u0 over which the rear-axle path's relative error "
                                  "grows as (u/u0)²",
        "axle_brush_max_utilisation": "brush tire: share of the grip left for the lateral force, "
                                      "sqrt((mu F_z)² - F_x²), beyond which the rear-axle path is not used",
        "axle_brush_shape_error": "brush tire: relative error of its saturation correction (the brush shape "
                                  "is not the real tire's)",
        "imu_lever_arm_std_m": "1σ of the IMU's distance ahead of the data sheet's imu_position_x_m, learnt by the "
                               "rear-axle path's filter (0: the data sheet's position is taken as exact)",
        "imu_lever_arm_limit_m": "bound on the learnt IMU distance ahead of the COG",
    },
    "bank": _ROAD_ANGLE,
    "grade": _ROAD_ANGLE,
    "road": {
        "yaw_rate_threshold_rad_s": "|yaw rate| above which the bank observer counts the car as cornering (Figure "
                                    "4.3)",
        "yaw_accel_threshold_rad_s2": "|yaw acceleration| above which it counts as cornering",
        "yaw_accel_filter_s": "time constant of the filtered yaw acceleration",
        "quiet_hold_s": "the cornering switch opens again only after this long below its thresholds",
        "accel_derivative_filter_s": "time constant of dv_x/dt taken from the velocity estimate (Eq. 4-18)",
        "anchor_s": "the wheels must be trusted this long before dv_x/dt is used",
        "min_grade_speed_m_s": "speed below which the grade is not corrected (unless every wheel stands still)",
        "grade_reference_accel_m_s2": "the grade's corrections are weighted by 1 / (1 + (dv_x/dt / this)²): the "
                                      "quasi-static grade errs more under acceleration (0: always full weight)",
    },
    "mass": {
        "enabled": "true: the mass is identified by recursive least squares (Eq. 4-23); false: mass_kg throughout",
        "reopen_after_stop": "true: after a stop of reopen_stop_s the identification starts again (the load may "
                             "have changed)",
        "reopen_stop_s": "how long the wheels must stand still to re-open the identification",
        "forgetting": "forgetting factor lambda per 5 ms of the least squares (0.9995: about 10 s of memory)",
        "initial_covariance_inverse_mass_per_kg2": "initial covariance of the inverse mass [1/kg²]",
        "initial_covariance_grade": "initial covariance of the grade-and-offset term (dimensionless)",
        "bias_tolerance_m_s2": "accelerometer-offset uncertainty below which the identified offset is used",
        "stop_bias_tolerance_m_s2": "offset uncertainty below which the identification may stop",
        "max_bias_m_s2": "bound on the identified accelerometer offset",
        "max_unexcited_yaw_rate_rad_s": "|yaw rate| above which low-force samples are skipped",
        "braking_excitation": "true: braking samples are used as well as driving ones",
        "transient_time_constant_s": "time constant of the low-pass of the forces for the transient gate",
        "max_transient_n": "force change from its low-pass beyond which a sample is skipped",
        "min_force_n": "total longitudinal force a sample needs",
        "max_steer_rad": "road-wheel angle above which samples are skipped",
        "min_speed_m_s": "speed below which samples are skipped",
        "min_gripping_wheels": "number of wheels without slip a sample needs (Integer, 1 to 4)",
        "max_pitch_rate_rad_s": "|pitch rate| above which samples are skipped",
        "min_excited_s": "excitation needed before the identified mass is reported and used by the vertical forces",
        "window_s": "excited time over which the stop rule watches the mass estimate",
        "tolerance": "relative change of the mass over that window below which the identification stops and "
                     "mass_converged may become true",
        "min_ratio": "lowest identified mass, as a share of mass_kg",
        "max_ratio": "highest identified mass, as a share of mass_kg",
        "yaw_accel_filter_s": "time constant of the filtered yaw acceleration",
    },
    "guard": {
        "accel_limit_m_s2": "accelerometer measuring range: a larger |value| is invalid",
        "plausible_accel_m_s2": "|a_x|, |a_y| a car on a road can reach; beyond it the value is implausible",
        "rate_limit_rad_s": "gyro measuring range",
        "wheel_speed_limit_rad_s": "wheel-speed sensor range",
        "torque_limit_n_m": "wheel-torque signal range",
        "steering_limit_rad": "steering-wheel angle range",
        "accel_rate_limit_m_s3": "change of an acceleration within one sample beyond which it is a spike",
        "gyro_rate_limit_rad_s2": "change of a body rate beyond which it is a spike",
        "wheel_rate_limit_rad_s2": "change of a wheel speed beyond which it is a spike",
        "torque_rate_limit_n_m_per_s": "change of a wheel torque beyond which it is a spike",
        "steering_rate_limit_rad_s": "change of the steering-wheel angle beyond which it is a spike",
        "frozen_s": "a signal that reads bit-identical this long (where noise or motion should change it) is frozen",
        "stale_window_s": "window of the stale-signal test",
        "stale_fraction": "share of samples in that window repeating their predecessor beyond which a signal is "
                          "stale (a bus dropping updates)",
        "noisy_window_s": "window of the noise-burst test",
        "wheel_teeth": "teeth of the wheel-speed sensors' tone wheels (Integer): above 2 pi / (teeth sample time) "
                       "a wheel speed must change every sample",
    },
    "gyro_calibration": {
        "enabled": "true: the gyro offsets are measured while the car stands still",
        "time_constant_s": "time constant of the averaging window",
        "limit_rad_s": "largest gyro offset accepted",
        "reject_rad_s": "a standing sample this far from the offset is the body turning (a load changing), not "
                        "averaged",
        "settle_s": "standing time averaged before any sample is rejected",
    },
    "cornering": {
        "initial_per_load_per_rad": "cornering stiffness per axle load before identification [1/rad]",
        "initial_relative_std": "relative uncertainty of that prior",
        "slip_noise_rad": "sigma of the slip-angle difference's error (gyro noise, steering resolution)",
        "forgetting": "forgetting factor lambda per 5 ms of the identification (about 10 s of memory)",
        "relaxation_length_m": "tire lateral relaxation length (the forces lag the slip by this over v_x)",
        "offset_prior_rad": "prior sigma of the slip difference's constant (a steering offset, the yaw-gyro bias "
                            "over v_x) the regression identifies beside the stiffnesses",
        "lowpass_hz": "cut-off of the two low-pass sections on both sides of the regression (the sensors' noise "
                      "above it would attenuate the identified parameters)",
        "regressor_noise_share": "share of the force estimates' sigma taken as white noise left in the band of the "
                                 "regression (its errors-in-variables attenuation)",
        "min_speed_m_s": "speed below which the identification pauses",
        "max_lateral_accel_m_s2": "|a_y| beyond which the tires leave their linear range: the identification pauses",
        "max_longitudinal_accel_m_s2": "|a_x| beyond which the identification pauses",
        "max_utilisation": "axle force utilisation, (|F_y| + sigma) / (F_z (mu - sigma_mu)), beyond which a tire is "
                           "not in its linear range: the identification pauses",
        "linear_hold_s": "how long the linear-range conditions must have held before a sample counts (the "
                         "low-pass's memory)",
        "min_excitation": "change of the axle forces per load over excitation_s a sample needs",
        "excitation_s": "time constant over which the axle forces' change is the excitation",
        "min_excited_s": "excitation before cornering_stiffness_valid may be true",
        "min_excited_for_use_s": "excitation before the identified stiffness replaces the prior in the v_y tire "
                                 "path",
        "max_relative_std": "relative uncertainty above which the identification is not valid",
        "max_unexplained_share": "share of the data the regression leaves unexplained above which it is not valid",
        "residual_time_constant_s": "time constant of the residual statistics",
        "curvature_enabled": ("identify the road friction from the tires' curvature as they bend towards their "
                              "peak, beside the stiffness (false: the linear-range stiffness only, no curvature)"),
        "curvature_shape_factor": "the tire's Magic Formula lateral shape factor C_y (a tire property file's PCY1)",
        "curvature_factor": "the tire's Magic Formula lateral curvature factor E_y (a tire property file's PEY1)",
        "curvature_factor_std": ("1 sigma of curvature_factor as it is known (0.4 for a typical tire, about 0.1 for "
                                 "the car's own measured tire): it enters road_friction_std"),
        "curvature_prior_relative_std": "relative 1 sigma of the friction before the tires have bent",
    },
    "friction": {
        "enabled": "true: the road friction is estimated from the tires' saturation",
        "prior": "friction coefficient reported before any tire has shown its peak (1: dry asphalt)",
        "utilisation_filter_s": "time constant of the low-pass of each wheel's force utilisation",
        "min_load_n": "a wheel lighter than this (lifted) says nothing about the friction",
        "min_speed_m_s": "speed below which no sample is taken",
        "slip_saturation": "|longitudinal slip| beyond which the tire is past its peak",
        "min_slip_speed_m_s": "and the wheel's slip speed beyond which it is",
        "max_slip": "|slip| beyond which a wheel is locked (and says nothing about the road) or spinning",
        "spin_fall": "fall from the peak friction to sliding friction: a spinning wheel's utilisation places "
                     "the peak within [u, u / (1 - spin_fall)]",
        "lock_slip_rate": "a braked wheel whose slip grows faster than this [1/s] is locking: its force estimate "
                          "is not the road's",
        "lock_hold_s": "how long after locking a wheel gives neither a friction sample nor a lower bound",
        "persist_s": "how long the saturation must hold to count",
        "min_force_utilisation": "|F_x| / F_z below which the slip is not the road's doing",
        "lateral_excess_rad": "axle slip angle beyond the linear tire's at which the axle counts as saturated",
        "lateral_excess_share": "with the cornering stiffness identified: the share of the linear slip beyond "
                                "which the axle counts as saturated",
        "lateral_excess_sigmas": "and the stiffness's relative sigmas added to that share",
        "lateral_excess_min_rad": "least slip excess that counts (the slip difference's noise)",
        "lateral_min_speed_m_s": "speed below which no lateral sample is taken",
        "lateral_highpass_s": "time constant of the high-pass of the lateral slip test",
        "lateral_peak_share": "a lateral sample is taken only above this share of the axle's peak utilisation",
        "lateral_peak_decay_per_s": "decay rate of that peak-hold",
        "relaxation_length_m": "tire lateral relaxation length (the forces lag the slip by this over v_x)",
        "fallback_stiffness_per_load_per_rad": "cornering stiffness per axle load used while it is not identified",
        "load_sensitivity": "fall of the friction with load (0.1: 10 % per 100 % of load)",
        "max_brush_correction": "largest correction of a sample by the brush tire model",
        "combined_share": "axle |F_x| / F_z above which the axle saturates in combined slip",
        "estimate_filter_s": "time constant of the friction estimate",
        "initial_sample_spread": "scatter of the samples assumed before they have shown theirs",
        "valid_hold_s": "how long road_friction_valid stays true after the last saturation sample",
        "upper_limit": "highest friction coefficient reported",
        "curvature_informative_share": ("the friction from the tires' curvature counts as evidence while an axle's "
                                        "utilisation was last at this share of the friction within valid_hold_s"),
    },
    "health": {
        "enabled": "true: the sensors are cross-checked against each other (input_implausible)",
        "cusum_drift": "CUSUM drift kappa, in sigma of each test's residual",
        "cusum_threshold": "CUSUM alarm threshold h, in sigma times 5 ms samples",
        "cusum_max_step": "largest residual one sample adds, in sigma",
        "clear_s": "an alarm clears once the residual has stayed below the drift this long",
        "offset_time_constant_s": "time constant of each residual's learnt offset (learnt only while the channel is "
                                  "sound)",
        "min_speed_m_s": "speed below which the wheel-based references are not used",
        "yaw_sigma_rad_s": "sigma of the yaw-rate reference from the wheel speeds",
        "yaw_sigma_per_ay_speed": "its growth per m/s² of |a_y| times m/s of v_x [rad/s per (m/s² m/s)]",
        "ax_sigma_m_s2": "sigma of the a_x reference",
        "ay_sigma_m_s2": "sigma of the a_y reference",
        "az_sigma_m_s2": "sigma of the a_z reference",
        "body_rate_sigma_rad_s": "sigma of the roll- and pitch-rate references",
        "body_rate_sigma_per_model": "their growth as a share of the model's own rate",
        "body_rate_sigma_per_ay_s": "their growth per m/s² of |a_y| [rad/s per m/s²]",
        "wheel_sigma_m_s": "sigma of a wheel speed against the others",
        "wheel_sigma_per_speed": "its growth as a share of v_x",
        "wheel_sigma_per_torque_m_s_per_n_m": "its growth per N m of wheel torque (slip)",
        "steering_sigma_rad_s": "sigma of the steering reference (the yaw rate it should give)",
        "steering_sigma_per_yaw": "its growth as a share of the yaw rate (understeer, low friction)",
        "excitation_hold_s": "decay time of the |a_y| envelope the sigmas grow with",
        "noise_ratio": "short-term over learnt noise level above which a signal carries a noise burst",
        "noise_clip": "each sample adds at most this many times the learnt level",
        "noise_window_s": "short window of the noise-burst test",
        "noise_learn_time_constant_s": "time constant of the learnt noise level",
    },
    "single_track": {
        "stiffness_per_load_per_rad": "cornering stiffness per axle load before identification [1/rad]",
        "yaw_gain_per_s": "gain pulling the model's yaw rate towards the measured one",
        "lateral_gain_per_s": "gain pulling the model's lateral velocity towards the estimate",
        "min_speed_m_s": "speed below which the model is reset to the measurements",
    },
    "sensor_spec": {
        "accel_noise_density_m_s2_per_sqrt_hz": "accelerometer noise density (IMU data sheet, 1 mg/sqrt(Hz) = "
                                                "0.0098): the velocity filter's process noise",
        "accel_offset_std_m_s2": "1 sigma of each accelerometer axis's offset over a drive (IMU data sheet: bias "
                                 "stability and temperature drift); road_bank_std never falls below it / g, nor "
                                 "road_grade_std until the mass identification finds it",
        "accel_offset_walk_m_s2_per_sqrt_s": "the accelerometer offset's random walk (IMU data sheet's velocity "
                                             "random walk of the bias)",
        "accel_scale_relative_std": "1 sigma of the accelerometer's scale-factor error, relative",
        "gyro_noise_density_rad_s_per_sqrt_hz": "gyro noise density (IMU data sheet's angle random walk; "
                                                "1 deg/s/sqrt(Hz) = 0.01745)",
        "wheel_edge_jitter_s": "1 sigma of one tone-wheel edge's time stamp",
        "wheel_speed_resolution_rad_s": "step of a wheel-speed CAN signal (0: timed edges)",
        "wheel_speed_min_rad_s": "least wheel speed the sensor resolves (below it the reading says only 'below')",
        "gyro_offset_std_rad_s": "1 sigma of each gyro's offset (IMU data sheet), until a standstill calibrates it",
        "torque_gain_relative_std": "1 sigma of the wheel-torque signal's gain error, relative",
    },
    "datasheet_spread": {
        "mass_relative_std": "1 sigma of the vehicle mass (the unknown payload) relative to mass_kg, until identified",
        "cog_height_relative_std": "1 sigma of cog_height_m, relative (the vertical forces' load transfer)",
        "cog_position_relative_std": "1 sigma of cog_to_front_axle_m, relative, the wheelbase kept (the static "
                                     "axle loads' split)",
        "inertia_relative_std": "1 sigma of the inertias, relative (the yaw inertia splits the axles' lateral "
                                "forces)",
        "roll_stiffness_relative_std": "1 sigma of roll_stiffness_n_m_per_rad, relative (the roll angle's scale)",
        "pitch_stiffness_relative_std": "1 sigma of pitch_stiffness_n_m_per_rad, relative (the pitch angle's scale)",
        "effective_radius_relative_std": "1 sigma of effective_radius_m, relative (v_x's and F_x's scale)",
        "wheel_radius_spread_relative_std": "1 sigma of each wheel's rolling radius about the four's mean, relative "
                                            "(tire wear, pressure)",
        "road_friction_std": "1 sigma of the road-friction prior, until a tire has shown its peak",
        "payload_position_x_std_m": "1 sigma of where the payload sits along the car about the data sheet's COG [m] "
                                    "(seats and boot: about 0.6 m)",
        "payload_item_mass_kg": "the mass of one payload item, each at its own place [kg] (an occupant: 75 kg; "
                                "their moments add in quadrature)",
        "payload_position_y_std_m": "1 sigma of where the payload sits across the car about the data sheet's COG [m] "
                                    "(seats: about 0.35 m)",
        "road_grade_std_rad": "1 sigma of the road's grade where the sensors cannot see it (a car without a_x)",
        "road_bank_std_rad": "1 sigma of the road's bank where the sensors cannot see it (a car without a_y)",
    },
    "validity": {
        "mass_relative_error": "mass_converged is true when the identification has stopped and the mass's 99 % "
                               "interval (2.576 sigma) lies within this share of the estimate",
        "cornering_stiffness_relative_error": "cornering_stiffness_valid is true when the identification is excited "
                                              "and both axles' 99 % intervals lie within this share",
        "road_friction_error": "road_friction_valid is true when a tire showed its peak lately and the friction's "
                               "99 % interval lies within this",
    },
    "error_model": {
        "vx_blind_accel_m_s2": "error of dv_x/dt's model while the velocity filter trusts no wheel (all slip), "
                               "integrated over that time into v_x's sigma",
        "vy_floor_m_s": "least sigma of v_y",
        "vy_per_accel_s": "growth of v_y's sigma per m/s² of |a_y| [s]",
        "vy_per_sideslip_accel_s": "growth of v_y's sigma per m/s² of |dv_y/dt| (transients) [s]",
        "roll_floor_rad": "least sigma of the roll angle",
        "roll_per_unexplained_rate_s": "growth of roll's sigma per rad/s of gyro rate the body model cannot explain",
        "pitch_floor_rad": "least sigma of the pitch angle",
        "pitch_per_unexplained_rate_s": "growth of pitch's sigma per rad/s of unexplained gyro rate",
        "fx_floor_n": "least sigma of each F_x",
        "fx_relative": "F_x's sigma as a share of |F_x| (the wheel model's error)",
        "fy_floor_n": "least sigma of each F_y",
        "fy_relative": "F_y's sigma as a share of the axle's |F_y|",
        "fy_per_yaw_moment": "growth of F_y's sigma per N of I_zz |yaw acceleration| / wheelbase",
        "fz_floor_n": "least sigma of each F_z",
        "fz_per_accel_kg": "growth of F_z's sigma per m/s² of |a_x| + |a_y| (suspension dynamics) [N per m/s²]",
        "fz_lateral_transfer_relative": "relative error of each axle's share of the lateral load transfer "
                                        "m H |a_y| / e (the axles' roll-stiffness split is not on the data sheet)",
        "fz_per_trim_moment": "relative error of the load a static trim's moment moves between and across the axles",
        "mass_covariance_scale": "factor on the least squares' own sigma of the mass",
        "mass_floor_relative": "least relative sigma of the mass while identifying",
        "mass_converged_floor_relative": "least relative sigma of the mass once the identification has stopped",
        "road_floor_rad": "least sigma of the bank and grade beyond the accelerometer offset's",
        "road_per_accel_rad_s2_per_m": "growth of the road angles' sigma per m/s² of road-plane specific force",
        "friction_floor": "least sigma of the friction after a saturation sample",
        "friction_per_s": "growth of the friction's sigma per second since the last saturation sample",
        "gyro_calibrated_std_rad_s": "sigma of a gyro offset found at standstill",
        "cornering_covariance_scale": "factor on the stiffness identification's own relative sigma",
        "cornering_attenuation_scale": "factor on its errors-in-variables attenuation",
        "cornering_unexplained_scale": "factor on the share of the slip difference the regression leaves",
        "cornering_floor_relative": "least relative sigma of an identified cornering stiffness",
        "cornering_young_relative_s": "relative sigma of a cornering stiffness from t seconds of remembered "
                                      "excitation, over t (an entry into a curve can throw it far off)",
        "cornering_segment_relative_sqrt_s": "relative sigma of one maneuver segment's model error, over the "
                                             "square root of the remembered excitation time",
    },
}

FIELD_DESCRIPTIONS["gnss"] = {
    "latency_s": "age of a GNSS solution when it arrives [s]: it is compared with the estimates of that time",
    "antenna_position_x_m": "GNSS antenna position from the COG along the car (body x, forward) [m]",
    "antenna_position_y_m": "GNSS antenna position from the COG across the car (body y, left) [m]",
    "antenna_position_z_m": "GNSS antenna position from the COG in height (body z, up) [m]",
    "antenna_position_std_m": "1 sigma of each antenna coordinate [m]",
    "speed_std_m_s": "1 sigma of the GNSS speed and of the velocity across the track (the course's sigma is this "
                     "over the speed) where the receiver reports no accuracy [m/s]",
    "vertical_velocity_std_m_s": "1 sigma of the GNSS vertical velocity [m/s]",
    "velocity_error_correlation_s": "correlation time of the receiver's velocity errors [s]: the solutions within it "
                                    "count as one (0: independent solutions)",
    "course_min_speed_m_s": "least GNSS speed at which the course is used (a standing car's course is noise)",
    "flight_path_min_speed_m_s": "least GNSS speed at which the vertical velocity tells the grade (slower, its "
                                 "sigma over the speed is degrees)",
    "innovation_gate": "a GNSS value further than this many sigma from the estimate is a jump (multipath), "
                       "flagged in input_implausible and not used",
    "robust_sigmas": "a GNSS value further than this many sigma from the estimate (but within innovation_gate) "
                     "counts for less: its variance grows in proportion (Huber's weight)",
    "reanchor_s": "a GNSS quantity rejected this long on end re-opens the estimate it measures (the estimator, "
                  "not the receiver, may be what is wrong) [s]",
    "frozen_solutions": "this many new solutions with the very same velocity on a moving car: the receiver is "
                        "frozen (flagged, not used)",
    "timeout_s": "no GNSS solution fused for this long: gnss_in_use turns false (an outage) [s]",
    "radius_walk_relative_per_sqrt_s": "random walk of the rolling radius (wear, pressure, temperature), "
                                       "relative [1/sqrt(s)]",
    "speed_error_correlation_s": "correlation time of v_x's error beyond the rolling radius [s]",
    "lateral_error_correlation_s": "correlation time of v_y's error: how long a GNSS correction of v_y lasts "
                                   "into an outage [s]",
    "lateral_error_gain_std_s": "prior 1 sigma of the share of v_y's error that follows the lateral "
                                "acceleration (a tire stiffness error), learnt from the GNSS course [m/s per m/s^2]",
    "grade_error_correlation_s": "correlation time of the grade's error beyond the a_x offset [s]",
    "straight_yaw_rate_rad_s": "below this yaw rate (and straight_lateral_accel_m_s2) the car drives straight: "
                               "the heading offset is first set there",
    "straight_lateral_accel_m_s2": "below this lateral acceleration (and straight_yaw_rate_rad_s) the car "
                                   "drives straight",
    "steady_accel_m_s2": "below this longitudinal acceleration the car drives at a steady speed: the a_x total "
                         "offset is learnt there (while it accelerates, the grade's error is transient)",
    "estimate_sigma_share": "the estimator's own v_x, v_y and grade errors as a share of their sigma (which are "
                            "made to cover): the prior the GNSS is weighed against",
    "radius_valid_relative_error": "rolling_radius_valid is true when the radius's 99 % interval lies within this "
                                   "share of it",
    "heading_valid_error_rad": "heading_offset_valid is true when the heading offset's 99 % interval lies within this",
    "offset_valid_error_m_s2": "ax_total_offset_valid is true when the a_x total offset's 99 % interval lies "
                               "within this",
}

# one per input (``sensor_set``): <input>_available
FIELD_DESCRIPTIONS["sensors"] = {
    f.name: f"the car has the input {f.name.removesuffix(AVAILABLE_SUFFIX)} (false: its value is ignored from the "
            "first step and never flagged)" for f in fields(SensorSet)}

_CHANNEL_WORDS = {
    "roll": {"angle": "roll angle", "gyro": "roll-rate gyro", "accel": "lateral acceleration"},
    "pitch": {"angle": "pitch angle", "gyro": "pitch-rate gyro", "accel": "longitudinal acceleration"},
    "bank": {"angle": "road bank", "gyro": "roll-rate gyro"},
    "grade": {"angle": "road grade", "gyro": "pitch-rate gyro"},
}


def describe_parameter(group: str, field_name: str) -> str:
    """The FMU description of field ``field_name`` of ``EstimatorParameters.<group>``: what it does,
    then when to change it. KeyError when either has no text (a new field must be described)."""
    text = FIELD_DESCRIPTIONS[group][field_name].format(**_CHANNEL_WORDS.get(group, {}))
    return f"{text[0].upper()}{text[1:]}. {GROUP_GUIDANCE[group]}"
