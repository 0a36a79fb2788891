"""The output-band check of a run window (the mid-drive start), on synthetic runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_rigs.output_bands import check_bands, output_bands
from vehicle_rigs.scoring import PAIRS


def _run(seconds: float = 20.0, dt: float = 0.005) -> dict[str, np.ndarray]:
    """A perfect estimate of a car cornering on a flat road: roll 3°, pitch 0.1°, forces of kN."""
    t = np.arange(0.0, seconds, dt)
    truth = {"vx": 15.0 + 0 * t, "vy": 0.3 * np.sin(t), "roll": math.radians(3.0) + 0 * t,
             "pitch": math.radians(0.1) + 0 * t, "mass": 2000.0 + 0 * t, "road_bank": 0 * t, "road_grade": 0 * t}
    for name in PAIRS:
        truth.setdefault(name, 3000.0 + 0 * t)
    result = {"time": t}
    for name, x in truth.items():
        result[f"plant.true_{name}"] = x
        result[f"estimator.{name}"] = x.copy()
    return result


def _by_output(rows):
    return {r.band.output: r for r in rows}


def test_a_perfect_estimate_meets_every_band_and_unexcited_signals_are_not_judged():
    rows = _by_output(check_bands(_run()))
    assert set(rows) == {b.output for b in output_bands(True)}
    assert rows["pitch"].ok is None  # 0.1° of pitch: below 0.5° NRMS means nothing
    assert all(r.ok for name, r in rows.items() if name != "pitch")


def test_only_the_window_counts():
    """A start that is wrong for 10 s and right afterwards meets its bands from 10 s on, not before."""
    result = _run()
    early = result["time"] < 10.0
    result["estimator.vy"][early] += 1.0
    result["estimator.road_grade"][early] += math.radians(2.0)
    assert _by_output(check_bands(result, from_s=10.0))["vy"].ok
    rows = _by_output(check_bands(result, from_s=5.0))
    assert not rows["vy"].ok and not rows["road_grade"].ok
    assert rows["road_grade"].value == pytest.approx(2.0 * math.sqrt(5.0 / 15.0), rel=1e-3)  # degrees


def test_a_graded_road_gets_the_wider_angle_band_and_the_mass_its_final_error():
    result = _run()
    result["plant.true_road_grade"][:] = math.radians(5.0)
    result["estimator.road_grade"][:] = math.radians(5.4)  # 0.4°: within 0.5°, not within 0.3°
    result["estimator.mass"][-1] = 2000.0 * 1.03
    rows = _by_output(check_bands(result))
    assert rows["road_grade"].band.limit == 0.5 and rows["road_grade"].ok
    assert rows["mass"].value == pytest.approx(3.0) and not rows["mass"].ok
    result["estimator.road_grade"][:] = 0.0
    result["plant.true_road_grade"][:] = 0.0
    result["estimator.road_bank"][:] = math.radians(0.4)
    assert not _by_output(check_bands(result))["road_bank"].ok  # flat road: 0.3°


def test_a_window_past_the_end_is_refused():
    with pytest.raises(ValueError, match="ends before"):
        check_bands(_run(5.0), from_s=10.0)
