"""The plant's GNSS receiver on analytic cases: frames, lever arm, timing, noise, outages, faults."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_plant.gnss import GNSS_OUTPUTS, GnssParameters, GnssReceiver, course_from_north

QUIET = GnssParameters(enabled=True, latency_s=0.0, horizontal_velocity_std_m_s=0.0, vertical_velocity_std_m_s=0.0)
DT = 0.005


def _drive(params: GnssParameters, seconds: float, **truth) -> list[dict[str, float]]:
    receiver = GnssReceiver(params)
    state = dict(vx=20.0, vy=0.0, yaw_rate=0.0, heading=0.0, grade=0.0) | truth
    return [receiver.step(k * DT, **state) for k in range(round(seconds / DT) + 1)]


def test_the_course_is_clockwise_from_north():
    assert course_from_north(1.0, 0.0) == 0.0
    assert course_from_north(0.0, -1.0) == pytest.approx(math.pi / 2)  # east
    assert course_from_north(-1.0, 0.0) == pytest.approx(math.pi)
    assert course_from_north(0.0, 1.0) == pytest.approx(3 * math.pi / 2)  # west
    # ψ = +90° (ISO, counter-clockwise from north) points west; sliding left turns the course further
    west = _drive(QUIET, 0.2, heading=math.pi / 2)[-1]
    assert west["gnss_course"] == pytest.approx(3 * math.pi / 2)
    sliding = _drive(QUIET, 0.2, vy=1.0)[-1]
    assert sliding["gnss_course"] == pytest.approx(2 * math.pi - math.atan2(1.0, 20.0))
    assert sliding["gnss_speed"] == pytest.approx(math.hypot(20.0, 1.0))


def test_the_vertical_velocity_is_the_climb_along_the_grade():
    out = _drive(QUIET, 0.2, grade=0.1)[-1]
    assert out["gnss_vertical_velocity"] == pytest.approx(20.0 * math.sin(0.1))
    assert _drive(QUIET, 0.2, vx=-3.0, grade=0.1)[-1]["gnss_vertical_velocity"] < 0.0  # reversing downhill
    # the speed over ground is horizontal: a car climbing at 20 m/s moves 20 cos γ over the map
    assert out["gnss_speed"] == pytest.approx(20.0 * math.cos(0.1))
    assert math.hypot(out["gnss_speed"], out["gnss_vertical_velocity"]) == pytest.approx(20.0)


def test_an_antenna_ahead_of_the_cog_sees_the_yaw_rate():
    ahead = replace(QUIET, antenna_position_x_m=1.5)
    out = _drive(ahead, 0.2, yaw_rate=0.4)[-1]  # v_y at the antenna = ψ̇ x = 0.6 m/s to the left
    assert out["gnss_course"] == pytest.approx(2 * math.pi - math.atan2(0.6, 20.0))


def test_solutions_arrive_at_the_rate_after_their_latency_and_hold_between():
    params = replace(QUIET, rate_hz=5.0, latency_s=0.1)
    receiver = GnssReceiver(params)
    counts = []
    for k in range(round(1.0 / DT) + 1):
        t = k * DT
        out = receiver.step(t, vx=10.0 + t, vy=0.0, yaw_rate=0.0, heading=0.0, grade=0.0)  # accelerating at 1 m/s²
        counts.append(out["gnss_solution_count"])
        if t == pytest.approx(0.55):
            # the solution fixed at 0.4 s arrived at 0.5 s: its speed is the truth at 0.4 s
            assert out["gnss_speed"] == pytest.approx(10.4)
    assert counts[0] == 0.0 and counts[round(0.1 / DT)] == 1.0  # the first one arrives at 0.1 s
    assert counts[-1] == 5.0  # fixed at 0, 0.2, …, 0.8 s; arrived by 0.9 s
    assert sorted(set(counts)) == [float(n) for n in range(6)]


def test_an_outage_stops_the_counter_and_holds_the_values():
    params = replace(QUIET, outages=((1.0, 2.0),))
    receiver = GnssReceiver(params)
    seen = {}
    for k in range(round(4.0 / DT) + 1):
        t = k * DT
        seen[round(t, 3)] = receiver.step(t, vx=5.0 + t, vy=0.0, yaw_rate=0.0, heading=0.0, grade=0.0)
    assert seen[2.5]["gnss_solution_count"] == seen[1.2]["gnss_solution_count"]
    assert seen[2.5]["gnss_speed"] == pytest.approx(5.0 + 0.9)  # the last fix before the outage
    assert seen[4.0]["gnss_solution_count"] > seen[2.5]["gnss_solution_count"]


def test_the_velocity_noise_has_its_declared_sigma_and_is_reported():
    noisy = replace(QUIET, horizontal_velocity_std_m_s=0.1, vertical_velocity_std_m_s=0.2, rate_hz=20.0)
    outs = _drive(noisy, 200.0)
    solutions = {o["gnss_solution_count"]: o for o in outs if o["gnss_solution_count"] > 0}
    speed = np.array([o["gnss_speed"] for o in solutions.values()])
    up = np.array([o["gnss_vertical_velocity"] for o in solutions.values()])
    course = np.array([o["gnss_course"] for o in solutions.values()])
    course = np.where(course > math.pi, course - 2 * math.pi, course)
    assert np.std(speed - 20.0) == pytest.approx(0.1, rel=0.05)
    assert np.std(up) == pytest.approx(0.2, rel=0.05)
    assert np.std(course) == pytest.approx(0.1 / 20.0, rel=0.05)  # σ / v
    assert outs[-1]["gnss_speed_accuracy"] == 0.1
    assert _drive(replace(noisy, reports_accuracy=False), 0.5)[-1]["gnss_speed_accuracy"] == 0.0


def test_correlated_errors_keep_their_sigma_and_change_slowly():
    params = replace(QUIET, horizontal_velocity_std_m_s=0.1, velocity_error_correlation_s=5.0, rate_hz=10.0)
    outs = _drive(params, 600.0)
    solutions = {o["gnss_solution_count"]: o["gnss_speed"] - 20.0 for o in outs if o["gnss_solution_count"] > 0}
    error = np.array(list(solutions.values()))
    assert np.std(error) == pytest.approx(0.1, rel=0.2)
    lag1 = np.corrcoef(error[:-1], error[1:])[0, 1]
    assert lag1 == pytest.approx(math.exp(-0.1 / 5.0), abs=0.02)


def test_multipath_jumps_by_its_size_for_its_duration():
    params = replace(QUIET, multipath_rate_per_s=0.2, multipath_jump_m_s=2.0, multipath_duration_s=1.0)
    speeds = np.array([o["gnss_speed"] for o in _drive(params, 100.0)])
    off = np.abs(speeds - 20.0)
    assert 0.05 < np.mean(off > 0.01) < 0.4  # about 0.2 per second × 1 s
    assert off.max() <= 2.0 + 1e-9


def test_a_dual_antenna_gives_the_heading_clockwise_from_north():
    dual = replace(QUIET, heading_std_rad=0.01)
    outs = _drive(dual, 50.0, heading=0.3)
    heading = np.array([o["gnss_heading"] for o in outs[200:]])
    assert np.mean(heading) == pytest.approx(2 * math.pi - 0.3, abs=0.002)
    assert outs[-1]["gnss_heading_accuracy"] == 0.01
    assert _drive(QUIET, 0.5, heading=0.3)[-1]["gnss_heading_accuracy"] == 0.0  # one antenna: none


def test_no_receiver_reports_nothing_and_the_draws_are_reproducible():
    assert all(v == 0.0 for v in _drive(GnssParameters(), 1.0)[-1].values())
    assert set(_drive(QUIET, 0.1)[-1]) == set(GNSS_OUTPUTS)
    noisy = replace(QUIET, horizontal_velocity_std_m_s=0.1, seed=7)
    assert _drive(noisy, 2.0) == _drive(noisy, 2.0)
    assert _drive(noisy, 2.0) != _drive(replace(noisy, seed=8), 2.0)


def test_a_receiver_that_makes_no_sense_is_refused():
    with pytest.raises(ValueError):
        GnssParameters(rate_hz=0.0)
    with pytest.raises(ValueError):
        GnssParameters(outages=((1.0, -2.0),))
