"""A load changed while the car stands: the body's static trim from the accelerometer's tilt, the
gyro calibration that does not take the body's turning for a bias, and the catalogue's load-change
rig (M12) end to end on the libraries."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator import EstimatorParameters, IntegratedEstimator, SensorSample
from vehicle_estimator.gyro_calibration import StandstillGyroCalibration
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.roll_pitch_observer import StandstillTrim
from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2 as G
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.simulation import run_maneuver

DT = 0.005


def _stand(trim: StandstillTrim, accel: float, seconds: float, standing: bool = True,
           stopped: bool = True) -> float:
    for _ in range(int(round(seconds / DT))):
        angle = trim.step(accel, stopped, standing, DT)
    return angle


def test_the_trim_is_the_tilt_change_of_a_standing_car():
    """Pitch (sign −1): a_x 0.08 m/s² higher after the load is 0.08 / g nose up; it holds when the
    car drives on and the next stop starts from it."""
    trim = StandstillTrim(-1.0, deadband_rad=0.002, max_rad=0.035)
    assert _stand(trim, 0.30, 2.0) == 0.0  # the stop's reference (on a grade: a_x 0.3 m/s²)
    assert _stand(trim, 0.30, 0.5, standing=False) == 0.0  # people getting in rock the body
    assert _stand(trim, 0.38, 2.0) == pytest.approx(-0.08 / G, rel=1e-9)
    assert _stand(trim, 1.5, 3.0, standing=False, stopped=False) == pytest.approx(-0.08 / G)  # driving
    _stand(trim, 0.10, 2.0)  # another stop, on another grade: its own reference
    assert _stand(trim, 0.02, 2.0) == pytest.approx(-0.08 / G + 0.08 / G, abs=1e-12)  # unloaded again


def test_the_trim_ignores_drift_and_what_no_load_does():
    trim = StandstillTrim(-1.0, deadband_rad=0.002, max_rad=0.035)
    _stand(trim, 0.0, 2.0)
    assert _stand(trim, 0.015, 2.0) == 0.0  # 0.09°: the accelerometer's noise and drift, below the dead band
    # 3.5° after a break of the standstill test (its steady-a_x band keeps a standing car's tilt
    # from moving that far): no load; that level becomes the reference (the first was a slide's)
    _stand(trim, 0.6, 0.3, standing=False)
    assert _stand(trim, 0.6, 2.0) == 0.0
    assert _stand(trim, 0.65, 2.0) == pytest.approx(-0.05 / G)


def test_the_trim_is_a_steady_second_before_the_last_quarter():
    """The last 0.25 s before the standstill test fails may hold a launch's first pitch."""
    trim = StandstillTrim(-1.0, deadband_rad=0.002, max_rad=0.035)
    _stand(trim, 0.0, 2.0)
    assert _stand(trim, 0.1, 0.2) == 0.0  # still within the delay
    assert _stand(trim, 0.1, 0.55) == pytest.approx(-0.05 / G, rel=0.05)  # half the window is new
    assert _stand(trim, 0.1, 0.5) == pytest.approx(-0.1 / G)  # 1.25 s in: the window is all new


def test_the_gyro_calibration_does_not_take_the_body_turning_for_a_bias():
    """Standing at a 0.003 rad/s bias, then the body pitches 0.5° in 0.2 s (0.044 rad/s): the bias
    stays; averaged over τ = 5 s it would have moved by 0.0017 rad/s."""
    calibration = StandstillGyroCalibration()
    for _ in range(400):
        calibration.step((0.0, 0.003, 0.0), True, DT)
    for _ in range(40):
        calibration.step((0.0, 0.003 + math.radians(0.5) / 0.2, 0.0), True, DT)
    assert calibration.bias[1] == pytest.approx(0.003, abs=1e-6)


@pytest.fixture(scope="module")
def load_change_run():
    """M12: a stop, three passengers and two bags get in at 11 s, driving off at 14 s."""
    return run_maneuver(MANEUVERS["M12"])


def _estimate(run: dict, params: EstimatorParameters) -> dict[str, np.ndarray]:
    estimator = IntegratedEstimator(params)
    rows = [estimator.step(SensorSample.from_mapping({n: run[f"meas_{n}"][k] for n in INPUT_NAMES}), DT).values()
            for k in range(len(run["time"]))]
    return {name: np.array([row[name] for row in rows]) for name in ("pitch", "fz_rl", "fz_rr", "fz_fl", "fz_fr")}


def test_after_a_load_change_the_pitch_and_the_axle_loads_follow_the_payload(load_change_run):
    """The payload behind the COG pitches the SUV 0.45° nose up and loads its rear axle 2.3 kN, of
    which the data sheet's split gives 1.5 kN. On the drive after the stop (15.5–22 s, the mass
    re-identified) the pitch error is a third of the model-only one and the rear axle's error
    less than half."""
    run = load_change_run
    defaults = EstimatorParameters()
    no_trim = replace(defaults, roll=replace(defaults.roll, standstill_trim=False),
                      pitch=replace(defaults.pitch, standstill_trim=False))
    after = run["time"] >= 15.5

    def errors(estimate: dict[str, np.ndarray]) -> tuple[float, float]:
        pitch = np.sqrt(np.mean((estimate["pitch"][after] - run["pitch"][after]) ** 2))
        rear = estimate["fz_rl"] + estimate["fz_rr"] - run["fz_rl"] - run["fz_rr"]
        return math.degrees(pitch), float(np.sqrt(np.mean(rear[after] ** 2)))

    pitch_trim, rear_trim = errors(_estimate(run, defaults))
    pitch_model, rear_model = errors(_estimate(run, no_trim))
    assert pitch_model > 0.3  # degrees
    assert pitch_trim < pitch_model / 3
    assert rear_trim < 0.5 * rear_model
