"""The GNSS reference on analytic drives: what a receiver makes observable (the rolling radius, the
a_x total offset beside the grade, the heading offset and with it v_y), the latency, the faults it
must never fuse and the outages it must ride through."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator.estimator_io import SensorSample
from vehicle_estimator.gnss_reference import (
    GNSS_COURSE,
    GNSS_SOLUTION_COUNT,
    GNSS_SPEED,
    GnssFault,
    GnssReference,
    GnssReferenceGains,
    GnssReferenceInputs,
    wrap_angle,
)
from vehicle_estimator.integrated import IntegratedEstimator
from vehicle_estimator.interface import GNSS_FAULT_BIT, GNSS_IMPLAUSIBLE_SHIFT, INPUT_NAMES
from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2

DT = 0.005
RADIUS = 0.35


def _reference(**gains) -> GnssReference:
    """The block for a receiver with white velocity noise and no latency (``_drive``'s defaults)."""
    gains.setdefault("velocity_error_correlation_s", 0.0)
    gains.setdefault("latency_s", 0.0)
    return GnssReference(GnssReferenceGains(**gains), RADIUS, 0.013, 0.15, 0.003, 2e-4)


def _drive(block: GnssReference, seconds: float, truth, estimate, rate_hz: float = 10.0, latency_s: float = 0.0,
           noise: float = 0.03, seed: int = 1, start_s: float = 0.0, count_from: int = 0, corrupt=None,
           sigma=(0.3, 0.3, 0.01), ay=None, substituted=None) -> list[dict]:
    """Step ``block`` for ``seconds``: ``truth(t)`` → (v_x, v_y, grade, ψ, r) of the car, ``estimate(t)``
    → (v̂_x, v̂_y, γ̂) the estimator gives; the receiver reports the truth of ``latency_s`` ago with
    white noise ``noise`` per axis; ``ay(t)`` the road-plane a_y, ``substituted(t)`` whether the yaw
    rate is a stand-in. Returns per-step snapshots."""
    rng = np.random.default_rng(seed)
    count = count_from
    solution = [0.0] * 7
    inputs = GnssReferenceInputs(sigma=sigma)
    snapshots = []
    period = 1.0 / rate_hz
    n = int(round(seconds / DT))
    next_fix = start_s
    for k in range(1, n + 1):
        t = start_s + k * DT
        while next_fix + latency_s <= t + 1e-9:
            vx, vy, grade, psi, _ = truth(next_fix)
            north = vx * math.cos(psi) - vy * math.sin(psi) + noise * rng.standard_normal()
            west = vx * math.sin(psi) + vy * math.cos(psi) + noise * rng.standard_normal()
            course = (-math.atan2(west, north)) % (2.0 * math.pi)
            count += 1
            solution = [math.hypot(north, west) * math.cos(grade), course,
                        vx * math.sin(grade) + 2.0 * noise * rng.standard_normal(), noise, float(count), 0.0, 0.0]
            if corrupt is not None:
                solution = corrupt(next_fix, solution)
            next_fix += period
        vx_hat, vy_hat, grade_hat = estimate(t)
        inputs.gnss = solution
        inputs.vx, inputs.vy, inputs.grade = vx_hat, vy_hat, grade_hat
        inputs.rates = (0.0, 0.0, truth(t)[4])
        inputs.straight = abs(truth(t)[4]) < 0.02
        inputs.ay = ay(t) if ay is not None else 0.0
        inputs.yaw_rate_substituted = substituted is not None and substituted(t)
        block.step(inputs, DT)
        snapshots.append({"t": t, "vx": block.vx(vx_hat), "vy": block.vy(vy_hat), "vy_std": block.vy_std(sigma[1]),
                          "grade": block.grade(grade_hat), "implausible": block.implausible,
                          "in_use": block.in_use})
    return snapshots


def test_the_rolling_radius_is_learnt_from_the_speed_over_ground():
    block = _reference()
    true_v = 20.0
    # the wheels' radius is 2 % larger than the data sheet's: the wheel-anchored v̂_x reads 2 % low
    _drive(block, 60.0, lambda t: (true_v, 0.0, 0.0, 0.3, 0.0), lambda t: (true_v / 1.02, 0.0, 0.0))
    radius, sigma = block.rolling_radius
    assert radius == pytest.approx(RADIUS * 1.02, rel=0.003)
    assert 0.0 < sigma < 0.005 * RADIUS and abs(radius - RADIUS * 1.02) < 3 * sigma
    assert block.vx(true_v / 1.02) == pytest.approx(true_v, abs=0.05)
    # its flag: true exactly when the 99 % interval lies within the bound
    assert block.flags()[0] == (2.576 * sigma / radius <= GnssReferenceGains().radius_valid_relative_error)


def test_the_flight_path_splits_the_a_x_total_offset_from_the_grade():
    block = _reference()
    grade, offset = 0.03, 0.12  # the IMU path reads the grade high by B / g
    # cruising: the grade's σ beyond the offset is the body pitch's, a few mrad
    _drive(block, 150.0, lambda t: (20.0, 0.0, grade, 0.0, 0.0),
           lambda t: (20.0, 0.0, grade + offset / GRAVITY_M_S2), sigma=(0.3, 0.05, 0.003))
    learnt, sigma = block.ax_total_offset(None, 0.1)
    assert learnt == pytest.approx(offset, abs=0.02)
    assert sigma < 0.02
    assert block.grade(grade + offset / GRAVITY_M_S2) == pytest.approx(grade, abs=0.002)


def test_the_course_less_the_integrated_yaw_gives_the_sideslip():
    block = _reference()
    course0 = 5.9  # north-north-west: the course wraps through 2π
    yaw_rate = 0.1

    def truth(t):
        """Straight (the heading offset is learnt), a gentle 1 rad bend at 10 m/s² less than the car's
        limit (no slide: it shows the gyro's scale), straight again, then a 6 s corner sliding 0.4 m/s."""
        bend = 20.0 <= t < 30.0
        corner = 50.0 <= t < 56.0
        psi = -course0 + yaw_rate * (min(max(t, 20.0), 30.0) - 20.0 + min(max(t, 50.0), 56.0) - 50.0)
        slide = 0.4 * min(1.0, (t - 50.0) / 1.0) if corner else 0.0  # builds up over a second
        return 20.0, slide, 0.0, psi, (yaw_rate if bend or corner else 0.0)

    _drive(block, 20.0, truth, lambda t: (20.0, 0.0, 0.0), sigma=(0.3, 0.01, 0.01))  # straight: v̂_y ±0.01
    offset, sigma = block.heading_offset
    assert wrap_angle(offset - (-course0)) == pytest.approx(0.0, abs=3 * sigma)
    assert sigma < 0.003
    _drive(block, 30.0, truth, lambda t: (20.0, 0.0, 0.0), sigma=(0.3, 0.01, 0.01), start_s=20.0,
           count_from=int(block.last_count))
    # the corner: the estimator says v_y = 0 (±0.3); the course says 0.4
    snapshots = _drive(block, 6.0, truth, lambda t: (20.0, 0.0, 0.0), start_s=50.0, count_from=int(block.last_count))
    corner = [s for s in snapshots if s["t"] > 52.0]
    # most of the slide: a steady slide through one corner also reads like the gyro's scale error
    # (k Δψ grows through it), which takes a share
    assert np.mean([s["vy"] for s in corner]) == pytest.approx(0.4, abs=0.15)
    assert max(s["vy_std"] for s in corner) < 0.25  # below the estimator's own 0.3


def _slalom(t: float, start_s: float = 20.0) -> tuple[float, float]:
    """a_y [m/s²] and r [rad/s] of a 0.25 Hz slalom at 20 m/s from ``start_s`` (straight before)."""
    if t < start_s:
        return 0.0, 0.0
    r = 0.2 * math.sin(2.0 * math.pi * 0.25 * (t - start_s))
    return 20.0 * r, r


def _slalom_truth(course0: float, start_s: float = 20.0):
    def truth(t):
        w = 2.0 * math.pi * 0.25
        psi = -course0 + (0.2 / w * (1.0 - math.cos(w * (t - start_s))) if t >= start_s else 0.0)
        return 20.0, 0.0, 0.0, psi, _slalom(t, start_s)[1]
    return truth


def test_a_sideslip_error_in_proportion_to_a_y_is_learnt_through_a_slalom():
    """A tire model's stiffness error makes v̂_y wrong in proportion to the cornering: the block
    learns the share c and follows the error through the slalom, with no lag."""
    block = _reference()
    course0, gain = 1.0, 0.04  # v̂_y − v_y = 0.04 s · a_y: ±0.16 m/s through the slalom
    truth = _slalom_truth(course0)

    def estimate(t):
        return 20.0, gain * _slalom(t)[0], 0.0

    snapshots = _drive(block, 80.0, truth, estimate, sigma=(0.3, 0.2, 0.01), ay=lambda t: _slalom(t)[0])
    late = [s for s in snapshots if s["t"] > 60.0]
    raw = math.sqrt(np.mean([estimate(s["t"])[1] ** 2 for s in late]))
    fused = math.sqrt(np.mean([s["vy"] ** 2 for s in late]))
    assert raw > 0.1
    assert fused < 0.25 * raw
    assert block.x[11] == pytest.approx(-gain, abs=0.01)


def test_the_estimator_s_own_sigma_bounds_the_sideslip_correction():
    """Where the estimator becomes sure of v̂_y (a straight after a corner), the correction cannot
    stay beyond that σ: what the course said goes to the heading offset instead."""
    block = _reference()
    truth = _slalom_truth(2.0, start_s=10.0)
    # a straight (h learnt), then into the slalom, where the estimator's v̂_y is 0.3 m/s off and
    # says ±0.5 m/s
    _drive(block, 10.0, truth, lambda t: (20.0, 0.0, 0.0), sigma=(0.3, 0.01, 0.01))
    _drive(block, 3.0, truth, lambda t: (20.0, -0.3 * min(1.0, t - 10.0), 0.0), sigma=(0.3, 0.5, 0.01),
           start_s=10.0, count_from=int(block.last_count))
    assert block.vy(-0.3) == pytest.approx(0.0, abs=0.1)  # the correction was learnt

    def straight(t):
        return 20.0, 0.0, 0.0, truth(13.0)[3], 0.0

    snapshots = _drive(block, 1.0, straight, lambda t: (20.0, 0.0, 0.0), sigma=(0.3, 0.01, 0.01), start_s=13.0,
                       count_from=int(block.last_count))
    assert abs(snapshots[-1]["vy"]) < 0.03
    assert snapshots[-1]["vy_std"] <= 0.01 + 1e-12


def test_a_substituted_yaw_rate_widens_the_heading_offset_s_sigma():
    """While the yaw gyro is replaced by its stand-in, ψ_int integrates the stand-in's error: the
    heading offset's σ grows by its rate error through the fault, and a sound gyro's does not."""
    sigmas = {}
    for fault in (False, True):
        block = _reference()
        truth = _slalom_truth(0.5)
        _drive(block, 20.0, truth, lambda t: (20.0, 0.0, 0.0), sigma=(0.3, 0.05, 0.01))
        before = block.heading_offset[1]
        # a 1 s fault with the receiver in an outage (nothing to re-learn h from)
        block.last_values = None
        inputs = GnssReferenceInputs(gnss=[0.0, 0.0, 0.0, 0.0, float(block.last_count), 0.0, 0.0], vx=20.0,
                                     sigma=(0.3, 0.05, 0.01), rates=(0.0, 0.0, 0.3),
                                     yaw_rate_substituted=fault)
        for _ in range(200):
            block.step(inputs, DT)
        sigmas[fault] = block.heading_offset[1] - before
    assert sigmas[False] < 0.002
    assert sigmas[True] >= 0.9 * (0.02 + 0.1 * 0.3)


def test_the_latency_is_compensated_against_the_buffered_estimates():
    def ramp(t):  # 2 m/s² on a straight: in 0.25 s the speed moves by 0.5 m/s
        return 5.0 + 2.0 * t, 0.0, 0.0, 0.0, 0.0

    told = _reference(latency_s=0.25)
    _drive(told, 10.0, ramp, lambda t: ramp(t)[:3], latency_s=0.25)
    untold = _reference(latency_s=0.0)
    _drive(untold, 10.0, ramp, lambda t: ramp(t)[:3], latency_s=0.25)
    assert told.rolling_radius[0] == pytest.approx(RADIUS, rel=0.002)
    assert abs(untold.rolling_radius[0] / RADIUS - 1.0) > 2 * abs(told.rolling_radius[0] / RADIUS - 1.0)


def test_a_multipath_jump_is_flagged_and_not_fused():
    def jump(t, solution):
        if 30.0 <= t < 31.0:
            solution[GNSS_SPEED] += 3.0
        return solution

    block = _reference()
    snapshots = _drive(block, 40.0, lambda t: (20.0, 0.0, 0.0, 0.0, 0.0), lambda t: (20.0, 0.0, 0.0), corrupt=jump)
    during = [s for s in snapshots if 30.2 <= s["t"] < 31.0]
    assert all(s["implausible"] & GnssFault.SPEED for s in during)
    assert all(abs(s["vx"] - 20.0) < 0.1 for s in during)
    assert not snapshots[-1]["implausible"]
    assert block.rolling_radius[0] == pytest.approx(RADIUS, rel=0.002)


def test_a_frozen_receiver_is_flagged_and_an_outage_is_not():
    frozen = {}

    def freeze(t, solution):
        if t >= 20.0:
            frozen.setdefault("values", list(solution))
            held = list(frozen["values"])
            held[GNSS_SOLUTION_COUNT] = solution[GNSS_SOLUTION_COUNT]  # the counter goes on
            return held
        return solution

    block = _reference()
    snapshots = _drive(block, 25.0, lambda t: (20.0, 0.0, 0.0, 0.0, 0.0), lambda t: (20.0, 0.0, 0.0), corrupt=freeze)
    assert snapshots[-1]["implausible"] & GnssFault.VELOCITY == GnssFault.VELOCITY
    assert not snapshots[-1]["in_use"]
    # an outage: the counter stops
    block = _reference()
    snapshots = _drive(block, 20.0, lambda t: (20.0, 0.0, 0.0, 0.0, 0.0), lambda t: (20.0, 0.0, 0.0))
    radius = block.rolling_radius[0]
    held = [0.0] * 7
    held[:5] = (20.0, 0.0, 0.0, 0.03, block.last_count)  # the counter stops
    inputs = GnssReferenceInputs(gnss=held, vx=20.0, sigma=(0.3, 0.3, 0.01))
    sigmas = []
    for _ in range(int(5.0 / DT)):
        block.step(inputs, DT)
        sigmas.append(block.vy_std(0.3))
    assert block.implausible == 0
    assert not block.in_use
    assert block.rolling_radius[0] == radius  # learnt states kept
    assert all(b >= a - 1e-12 for a, b in zip(sigmas, sigmas[1:]))  # σ grows during the outage
    # back towards the estimator's own (its share of v̂_y's 0.3) at the lateral error's correlation time
    assert sigmas[-1] > 1.3 * sigmas[0]
    assert sigmas[-1] > 0.9 * GnssReferenceGains().estimate_sigma_share * 0.3


def test_invalid_values_are_never_fused():
    def garbage(t, solution):
        if t >= 10.0:
            solution[GNSS_COURSE] = 7.5  # beyond 2π
        return solution

    block = _reference()
    _drive(block, 12.0, lambda t: (20.0, 0.0, 0.0, 0.0, 0.0), lambda t: (20.0, 0.0, 0.0), corrupt=garbage)
    assert block.invalid
    assert not block.in_use


def _run(estimator: IntegratedEstimator, rows: list[list[float]]) -> list:
    return [estimator.step_values(row, DT) for row in rows]


def _sensor_rows(seconds: float) -> list[list[float]]:
    """A car driving straight at 15 m/s on a level road (the wheels at R_e)."""
    omega = 15.0 / IntegratedEstimator().params.vehicle.effective_radius_m
    sample = SensorSample(az=GRAVITY_M_S2, omega=(omega,) * 4, torque=(40.0,) * 4)
    return [sample.as_list() for _ in range(int(seconds / DT))]


def test_without_a_receiver_the_outputs_are_the_estimator_s_own():
    rows = _sensor_rows(3.0)
    plain = _run(IntegratedEstimator(), rows)
    no_fix = _run(IntegratedEstimator(), [row + [0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0] for row in rows])
    for a, b in zip(plain, no_fix):
        assert (a.vx, a.vy, a.road_grade, a.vx_std, a.vy_std, a.road_grade_std) == (
            b.vx, b.vy, b.road_grade, b.vx_std, b.vy_std, b.road_grade_std)
        assert not b.gnss_in_use and b.input_fault == a.input_fault


def test_the_fault_bits_of_the_receiver():
    rows = _sensor_rows(3.0)
    estimator = IntegratedEstimator()
    rng = np.random.default_rng(3)  # a receiver's values are never exactly the same twice (that is frozen)
    outputs = _run(estimator, [row + [15.0 + 0.02 * rng.standard_normal(), 0.001 * rng.random(),
                                      0.02 * rng.standard_normal(), 0.05, k // 20 + 1, 0.0, 0.0]
                               for k, row in enumerate(rows)])
    assert outputs[-1].gnss_in_use
    assert not outputs[-1].input_fault & (1 << GNSS_FAULT_BIT)
    bad = _run(estimator, [row + [math.nan, 0.0, 0.0, 0.05, 1000 + k // 20, 0.0, 0.0] for k, row in enumerate(rows)])
    assert bad[-1].input_fault & (1 << GNSS_FAULT_BIT)
    assert math.isfinite(bad[-1].vx)
    # the sensors' own bits are untouched: 15 inputs, bits 0-14 and 16-30
    assert bad[-1].input_fault & ~(1 << GNSS_FAULT_BIT) == outputs[-1].input_fault & ~(1 << GNSS_FAULT_BIT)
    assert GNSS_IMPLAUSIBLE_SHIFT >= len(INPUT_NAMES)


def test_gains_are_range_checked():
    with pytest.raises(ValueError, match="latency_s"):
        GnssReferenceGains(latency_s=-0.1)
    assert replace(GnssReferenceGains(), latency_s=0.2).latency_s == 0.2
