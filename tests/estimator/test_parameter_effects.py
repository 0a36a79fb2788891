"""Every estimator FMU parameter does something: perturbed on recorded inputs that exercise it, some
output moves. A parameter that does nothing would mislead a user tuning it (a review found the
eight ``grade_*`` excitation switches dead: the road observer read the bank's).

The recordings are plant runs (library, seed 1): M3 with a NaN burst on every IMU channel and on
one wheel speed (so the substitutes and the recovery gains act), M2 with frozen, biased, noisy and
stale sensors (the plausibility tests), then M1 (the mass identification
converges and stops), M7 (ice: spinning wheels), M9 (a ramp), M8 (a bank), M1 with a 5 s stop
(the mass identification re-opens) and M12 (a load changed at a stop: the body's static trim); the
``gnss_*`` parameters act on M11's first 100 s with a 10 Hz receiver (its multipath, an outage, a
frozen and an invalid solution) and are tried on that recording only. Each parameter is
tried with a few values inside its range (its bounds, ×10, ÷10, ×1.5, ÷1.5) until one moves an
output; the run stops at the first step that differs. Some parameters act only in a configuration
that is not the default; ``CONTEXT`` names it and why. ``INERT`` lists the parameters that cannot
act on these estimator equations, with the reason; a test checks that they indeed move nothing.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pytest

from vehicle_estimator import EstimatorParameters, IntegratedEstimator, SensorSample
from vehicle_estimator.interface import GNSS_INPUT_NAMES, INPUT_NAMES
from vehicle_estimator.parameter_names import flat_parameter_groups, flat_parameters, parameters_from_flat
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver

# A sweep over every parameter (about 300 runs of the recordings): the slow run's (-m slow).
pytestmark = pytest.mark.slow

DT = 0.005
DEFAULTS = flat_parameters(EstimatorParameters())

# parameter → the non-default settings under which it acts, and why it is idle by default.
CONTEXT: dict[str, dict[str, object]] = {
    # The PID observer's gains (Table 5.1): used by method="observer"; the default solves the wheel
    # model for F_x instead (README deviations).
    **{name: {"fx_method": "observer"} for name in
       ("fx_kp_n_m_s_per_rad", "fx_ki_n_m_per_rad", "fx_kd_n_m_s2_per_rad", "fx_kp_ratio")},
    # The body models' scale fit is off by default (roll_pitch_observer, deviation 7).
    **{f"{axis}_scale_{name}": {f"{axis}_scale_prior_std": 0.15} for axis in ("roll", "pitch") for name in (
        "forgetting", "min_angle_rad", "angle_noise_rad", "highpass_s", "min", "max",
        "max_cross_accel_m_s2")},
    # A change of the standing tilt beyond the bound restarts the stop's reference: on recordings
    # without a load change only the noise moves the tilt, and only with no dead band.
    **{f"{axis}_trim_max_rad": {f"{axis}_trim_deadband_rad": 0.0} for axis in ("roll", "pitch")},
    # ė's filter feeds only K_D, which is 0 by default (the thesis leaves K_D open).
    "bank_error_rate_filter_s": {"bank_kd": 0.5},
    "grade_error_rate_filter_s": {"grade_kd": 0.5},
    # The lower bound of the identified mass acts only on a car lighter than its nominal mass (every
    # recording carries a payload): a data sheet that states 2600 kg for a 1980 kg car.
    "mass_id_min_ratio": {"mass_kg": 2600.0},
    # The validity bound acts once enough excitation has been seen; the recordings' slaloms give
    # the cornering identification less than its default 3 s of linear-range samples.
    "cornering_max_relative_std": {"cornering_min_excited_s": 0.5},
    "cornering_max_unexplained_share": {"cornering_min_excited_s": 0.5, "cornering_max_relative_std": 10.0},
    # How long the identification must have been excited before it may be valid: its other gates
    # (the covariance, the unexplained share) keep it invalid on these recordings.
    "cornering_min_excited_s": {"cornering_max_relative_std": 10.0, "cornering_max_unexplained_share": 1.0},
    # The flag's bound acts only where the identification's own gates pass, which on these
    # recordings needs them as loose as the previous two.
    "valid_cornering_stiffness_relative_error": {"cornering_min_excited_s": 0.5, "cornering_max_relative_std": 10.0,
                                                 "cornering_max_unexplained_share": 1.0},
    # The drive/brake layout splits F_x only for a car without wheel torques (sensor_set).
    **{name: {f"torque_{w}_available": False for w in ("fl", "fr", "rl", "rr")}
       for name in ("drive_front_share", "brake_front_share")},
    # The road's own spread is the grade's (bank's) σ only for a car without a_x (a_y).
    "sheet_road_grade_std_rad": {"ax_available": False},
    "sheet_road_bank_std_rad": {"ay_available": False},
    # The a_x offset's bound widens by three σ of the mounting (its g θ_m is in the intercept):
    # these recordings reach the accelerometer's own bound only with the mounting known exactly.
    "mass_id_max_bias_m_s2": {"imu_mounting_angle_std_rad": 0.0},
    # The friction from the tires' curvature is the estimate only where its σ beats the prior's:
    # on these recordings (dry slaloms, the stiffness not yet known to 10 %) with a vague prior.
    **{name: {"sheet_road_friction_std": 2.0}
       for name in ("cornering_curvature_enabled", "cornering_curvature_shape_factor", "cornering_curvature_factor",
                    "cornering_curvature_factor_std", "friction_curvature_informative_share")},
    # The friction's relative lateral-excess test acts only with the cornering stiffness identified,
    # which these recordings (a lane change, slaloms beyond the linear range) leave invalid.
    **{name: {"cornering_min_excited_s": 0.5, "cornering_max_relative_std": 10.0,
              "cornering_max_unexplained_share": 1.0, "valid_cornering_stiffness_relative_error": 10.0}
       for name in ("friction_lateral_excess_share", "friction_lateral_excess_sigmas")},
    # (the share alone: the loosely identified stiffness's σ would dominate it)
    "friction_lateral_excess_share": {"cornering_min_excited_s": 0.5, "cornering_max_relative_std": 10.0,
                                      "cornering_max_unexplained_share": 1.0,
                                      "valid_cornering_stiffness_relative_error": 10.0,
                                      "friction_lateral_excess_sigmas": 0.0},
    # The friction flag's hold acts only where the flag is true: on these recordings the samples'
    # spread keeps 2.576 σ above the default 0.15 bound, a looser bound lets it through.
    "friction_valid_hold_s": {"valid_road_friction_error": 0.5},
    # The rear-axle path's brush tire is the other choice of vy_axle_tire_model (lateral_velocity.py).
    **{f"vy_axle_brush_{name}": {"vy_axle_tire_model": "brush"} for name in ("max_utilisation", "shape_error")},
    # The UKF's sigma-point parameters act only with method="ukf" (the default); the EKF has none.
    # The windowed slip rule's own limits act on the filter only with windowed_rule2 (they also
    # feed the gripping test, so they move the mass anyway).
}
# parameter → why it moves nothing.
INERT = {
    # Eq. AI-12: β weights the central sigma point's covariance term; for Eq. 3-42's linear
    # measurement and the random-walk state model the central point's deviation from the mean is
    # exactly zero, so β multiplies 0. Kept because Table 5.2 names it (the UKF code is general).
    "fy_beta": "multiplies the central sigma point's zero deviation (linear measurement, A = I)",
}
CHOICES = {"fx_method": ("inverse", "observer"), "fy_method": ("ukf", "ekf"),
           "vy_axle_tire_model": ("brush", "linear"),
           "roll_reference": ("dynamic", "static"), "pitch_reference": ("dynamic", "static")}


def _hostile_m3() -> np.ndarray:
    r = run_maneuver(MANEUVERS["M3"], DT)
    x = np.column_stack([r[f"meas_{n}"] for n in INPUT_NAMES])
    bursts = {"ax": 6.0, "ay": 8.0, "az": 9.0, "roll_rate": 10.0, "pitch_rate": 11.0, "yaw_rate": 12.0,
              "omega_rl": 13.0, "steering_wheel_angle": 14.0}
    for name, start in bursts.items():
        k = int(start / DT)
        x[k:k + int(0.5 / DT), INPUT_NAMES.index(name)] = math.nan
    return x


def _faulty_m2() -> np.ndarray:
    """M2 with the faults the plausibility tests are for: a wheel-speed bias, a frozen
    yaw rate, a noise burst on a_y, a bias step on a_x, a wheel reading zero, a stale roll rate, a pitch-rate spike, a
    yaw-rate bias on the straight before the lane change, a frozen steering wheel in it, a step
    in a_x faster than its rate limit."""
    from vehicle_rigs.fault_injection import Fault, FaultInjector

    r = run_maneuver(MANEUVERS["M2"], DT)
    faults = (Fault("omega_rr", "bias", 3.5, 1.2, 1.5), Fault("yaw_rate", "bias", 4.8, 1.1, 0.05),
              Fault("yaw_rate", "stuck", 6.5, 0.5),
              Fault("steering_wheel_angle", "stuck", 7.2, 0.8), Fault("ay", "noise", 8.5, 0.5),
              Fault("ax", "bias", 9.5, 1.0, 1.0), Fault("omega_fl", "zero", 11.0, 0.5),
              Fault("roll_rate", "dropout", 12.0, 0.5), Fault("pitch_rate", "spike", 13.0, 0.1),
              Fault("az", "bias", 14.0, 1.0, 2.0), Fault("roll_rate", "bias", 15.0, 1.0, 0.2),
              Fault("ax", "bias", 16.5, 0.3, 20.0))  # a step faster than the spike limit
    injector = FaultInjector(faults)
    return np.array([injector.apply(float(t), [float(r[f"meas_{n}"][k]) for n in INPUT_NAMES])
                     for k, t in enumerate(r["time"])])


def _recording(name: str) -> np.ndarray:
    r = run_maneuver(MANEUVERS[name], DT)
    return np.column_stack([r[f"meas_{n}"] for n in INPUT_NAMES])


def _long_stop() -> np.ndarray:
    """M1's launch, a 5 s stop, and a second launch (what re-opens the mass identification)."""
    from dataclasses import replace

    m = MANEUVERS["M1"]
    m = replace(m, duration_s=20.0, driver=replace(
        m.driver, speed_profile="0:0, 1:0, 4.6:15, 5.6:15, 8.6:0, 14:0, 17:12, 20:12"))
    r = run_maneuver(m, DT)
    return np.column_stack([r[f"meas_{n}"] for n in INPUT_NAMES])


def _with_receiver() -> np.ndarray:
    """M11's first 100 s (city stop-and-go, then 80 km/h curves) with a 10 Hz receiver that has
    multipath, a 5 s outage, reports no accuracy, and delivers a frozen and an invalid solution."""
    from dataclasses import replace

    from vehicle_plant.gnss import GnssParameters

    gnss = GnssParameters(enabled=True, rate_hz=10.0, latency_s=0.1, horizontal_velocity_std_m_s=0.05,
                          velocity_error_correlation_s=1.0, reports_accuracy=False, antenna_position_x_m=0.5,
                          antenna_position_z_m=0.8, multipath_rate_per_s=0.05, multipath_jump_m_s=1.5,
                          outages=((70.0, 5.0),), initial_course_rad=1.0)
    r = run_maneuver(replace(MANEUVERS["M11"], duration_s=100.0, gnss=gnss), DT)
    x = np.column_stack([r[f"meas_{n}"] for n in INPUT_NAMES + GNSS_INPUT_NAMES])
    speed, count = (len(INPUT_NAMES) + GNSS_INPUT_NAMES.index(n) for n in ("gnss_speed", "gnss_solution_count"))
    t = r["time"]
    frozen = (t >= 40.0) & (t < 42.0)  # the counter goes on, the values do not
    first = int(np.argmax(frozen))
    x[frozen, len(INPUT_NAMES):count] = x[first, len(INPUT_NAMES):count]
    x[frozen, count + 1:] = x[first, count + 1:]
    x[(t >= 55.0) & (t < 55.3), speed] = math.nan
    return x


# name → how the recording is made, in the order the sweep tries them
RECORDING_SOURCES = {"M3 hostile": _hostile_m3, "M2 faulty": _faulty_m2,
                     **{m: partial(_recording, m) for m in ("M1", "M7", "M9", "M8")},
                     "M1 long stop": _long_stop, "M12": partial(_recording, "M12"), "M11 receiver": _with_receiver}
RECORDINGS = tuple(RECORDING_SOURCES)
GNSS_RECORDING = RECORDINGS.index("M11 receiver")

# Where a parameter's block is exercised first (a name prefix → a recording): the sweep tries that
# recording before the others, which it still tries, in order, before it fails. A recording on
# which a parameter cannot act is otherwise run to its end once per candidate value.
TRY_FIRST = {
    # the identification needs the lateral excitation of the lane change
    "cornering_": "M2 faulty", "error_model_cornering_": "M2 faulty", "valid_cornering_": "M2 faulty",
    "friction_lateral_": "M2 faulty", "bank_angle_limit_rad": "M2 faulty", "grade_angle_limit_rad": "M2 faulty",
    # the plausibility tests need the faults injected into the lane change
    "guard_noisy_window_s": "M2 faulty", "guard_frozen_s": "M2 faulty",
    # the longitudinal slip's friction needs spinning wheels (ice)
    "friction_min_slip_speed_m_s": "M7", "friction_max_slip": "M7", "friction_min_force_utilisation": "M7",
    "friction_lock_slip_rate": "M7", "friction_spin_fall": "M7", "health_steering_sigma_rad_s": "M7",
    "vx_recovery_spread_per_speed": "M7",
    # the static trim's axle loads and the gyro calibration's settling need a load changed at a stop
    "error_model_fz_per_trim_moment": "M12", "gyro_cal_settle_s": "M12",
    # the standing tilt's reference and the mass's re-opening need a second stop
    "roll_trim_": "M1 long stop", "pitch_trim_": "M1 long stop", "mass_id_reopen_after_stop": "M1 long stop",
    # the converged mass's floor and flag need the identification to converge
    "error_model_mass_": "M1", "valid_mass_relative_error": "M1",
}


def _recording_order(name: str) -> list[int]:
    first = [RECORDINGS.index(r) for prefix, r in TRY_FIRST.items() if name.startswith(prefix)][:1]
    return first + [i for i in range(len(RECORDINGS)) if i not in first]


@pytest.fixture(scope="module")
def recordings() -> list[list[SensorSample]]:
    return [[SensorSample.from_list(list(map(float, row))) for row in make()] for make in RECORDING_SOURCES.values()]


def _run(values: dict, samples: list[SensorSample], reference: list[dict] | None = None) -> list[dict] | bool:
    """The outputs of a run (no ``reference``), or whether any output differs from ``reference``."""
    est = IntegratedEstimator(parameters_from_flat(values))
    out = []
    for k, s in enumerate(samples):
        o = est.step(s, DT).values()
        if reference is None:
            out.append(o)
        elif o != reference[k]:
            return True
    return out if reference is None else False


def _candidates(name: str, value):
    if isinstance(value, bool):
        return [not value]
    if isinstance(value, str):
        return [c for c in CHOICES[name] if c != value]
    if isinstance(value, int):
        return [value - 1, value + 1]
    lo = hi = None
    group, field_name = flat_parameter_groups()[name]
    cls = type(getattr(EstimatorParameters(), group))
    for n, a, b in getattr(cls, "RANGES", ()):
        if n == field_name:
            lo, hi = a, b
    # The bounds and the decades first: a gate or a limit acts only once a value crosses what the
    # recording reaches, and a value that moves an output at all moves it from the step it is used.
    base = [value * 10.0, value / 10.0, value * 1.5, value / 1.5] if value != 0.0 else [1.0, 0.1, 0.01]
    return [v for v in (lo, hi) if v is not None and v != value] + base


@pytest.fixture(scope="module")
def baselines(recordings):
    cache: dict[tuple, list[dict]] = {}

    def get(index: int, context: dict) -> list[dict]:
        key = (index, tuple(sorted(context.items())))
        if key not in cache:
            cache[key] = _run({**DEFAULTS, **context}, recordings[index])
        return cache[key]

    return get


@pytest.mark.parametrize("name", sorted(DEFAULTS))
def test_parameter_moves_an_output(name, recordings, baselines):
    if name in INERT:
        pytest.skip(f"inert: {INERT[name]} (checked by test_inert_parameters_move_nothing)")
    context = CONTEXT.get(name, {})
    tried = []
    for index in _recording_order(name):
        if (index == GNSS_RECORDING) != name.startswith("gnss_"):
            continue  # the receiver's parameters act on its recording only; the others do not need it
        samples, reference = recordings[index], baselines(index, context)
        for candidate in _candidates(name, DEFAULTS[name]):
            values = {**DEFAULTS, **context, name: candidate}
            try:
                parameters_from_flat(values)
            except ValueError:
                continue  # outside its range, or against a cross-check: try the next value
            tried.append(candidate)
            if _run(values, samples, reference):
                return
    pytest.fail(f"{name}: no output moved on any recording with values {tried} (context {context})")


def test_every_first_recording_names_a_recording_and_parameters():
    for prefix, recording in TRY_FIRST.items():
        assert recording in RECORDINGS, prefix
        assert any(name.startswith(prefix) for name in DEFAULTS), prefix


@pytest.mark.parametrize("name", sorted(INERT))
def test_inert_parameters_move_nothing(name, recordings, baselines):
    # If one of them starts to act, it belongs in the main test, and its documentation is wrong.
    for candidate in _candidates(name, DEFAULTS[name]):
        values = {**DEFAULTS, name: candidate}
        try:
            parameters_from_flat(values)
        except ValueError:
            continue
        assert not _run(values, recordings[0], baselines(0, {})), (name, candidate)
