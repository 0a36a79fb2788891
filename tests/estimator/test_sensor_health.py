"""Sensor faults: the input guard's spike/frozen/stale checks, the plausibility tests'
analytic cases, and the composition on a slalom with faulty sensors (library runs)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.input_guard import FROZEN_SHIFT, InputGuard
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.sensor_health import NoiseBurstTest, PlausibilityInputs, ResidualTest, SensorHealthGains
from vehicle_rigs.fault_injection import Fault, FaultInjector

DT = 0.005
YAW = INPUT_NAMES.index("yaw_rate")
AX = INPUT_NAMES.index("ax")


def test_residual_test_alarms_after_h_over_z_minus_kappa_samples_and_clears():
    g = SensorHealthGains()
    test = ResidualTest(g)
    for _ in range(400):  # a constant residual is an offset, learnt
        assert not test.step(0.3, 0.1, True, DT)
    steps = 0
    while not test.step(0.3 + 0.6, 0.1, True, DT):  # z = 6: (6 - κ) per sample
        steps += 1
        assert steps < 100
    assert steps + 1 == math.ceil(g.cusum_threshold / (6.0 - g.cusum_drift))
    cleared_after = 0
    while test.step(0.3, 0.1, True, DT):
        cleared_after += 1
    assert cleared_after * DT == pytest.approx(g.clear_s, abs=2 * DT)
    test.step(5.0, 0.1, False, DT)  # not judged while inactive
    assert not test.alarm


def test_an_offset_is_not_seeded_from_a_residual_beyond_its_bound():
    """The offset is seeded from the first judged residual and learnt only while z < κ, so a seed
    taken from an unsettled reference never leaves: the a_x test seeded +2.9 m/s² at a mid-drive start
    in a circle (M10, tuning world 105, while v̂_y was still metres per second off) and flagged a
    sound a_x for the rest of the run. A residual beyond the bound seeds nothing and judges nothing."""
    g = SensorHealthGains()
    test = ResidualTest(g, seed_limit=2.0)
    for _ in range(100):  # the reference settling: 2.9 m/s² off
        assert not test.step(2.9, 0.1, True, DT)
    assert test.learnt_s == 0.0
    for _ in range(400):  # settled: the real offset (bias and grade), 0.3 m/s²
        assert not test.step(0.3 + 0.05 * math.sin(_ / 7.0), 0.1, True, DT)
    assert test.offset == pytest.approx(0.3, abs=0.05)


def test_residual_test_clips_a_jolt():
    test = ResidualTest(SensorHealthGains())
    for _ in range(400):
        test.step(0.0, 0.1, True, DT)
    for _ in range(3):  # three samples 100 σ out: a road's jolt
        assert not test.step(10.0, 0.1, True, DT)


def test_noise_burst_is_found_and_a_jolt_is_not():
    rng = np.random.default_rng(3)
    test = NoiseBurstTest(SensorHealthGains(), floor=1e-8)
    for k in range(600):
        assert not test.step(0.05 * rng.standard_normal(), True, DT), k
    assert not any(test.step(v, True, DT) for v in (3.0, -2.0, 0.0))  # one jolt
    for _ in range(200):
        test.step(0.05 * rng.standard_normal(), True, DT)
    found = next(k for k in range(100) if test.step(0.5 * rng.standard_normal(), True, DT))
    assert found * DT < 0.1


def test_a_signal_oscillating_is_no_noise_burst_and_a_burst_on_it_still_is():
    """A noise burst is broadband: its second differences are anticorrelated (white noise: −2/3 at
    lag 1), a signal's own oscillation's are correlated. A driveline shudder under traction control
    (M4 on μ 0.4, validation world 201: ±1 m/s² at ~20 Hz on a_x) was flagged as a noise burst."""
    rng = np.random.default_rng(5)
    test = NoiseBurstTest(SensorHealthGains(), floor=1e-8)
    n = 0

    def sample(shudder: float, burst: float) -> float:
        nonlocal n
        n += 1
        return shudder * math.sin(2.0 * math.pi * 25.0 * n * DT) + 0.05 * rng.standard_normal() + (
            burst * rng.standard_normal())

    assert not any(test.step(sample(0.0, 0.0), True, DT) for _ in range(600))
    assert not any(test.step(sample(1.5, 0.0), True, DT) for _ in range(100))  # 0.5 s of shudder
    found = next((k for k in range(100) if test.step(sample(1.5, 0.5), True, DT)), None)
    assert found is not None and found * DT < 0.1


def _guard_run(column: int, value, moving: bool = True, noise: bool = True, n: int = 600):
    """The guard on n samples of a noisy (or ideal) moving car whose ``column`` is value(k, clean)."""
    rng = np.random.default_rng(1)
    guard = InputGuard()
    faults = []
    for k in range(n):
        x = [0.05 * rng.standard_normal() if noise else 0.0 for _ in INPUT_NAMES]
        x[2] += 9.81
        for w in range(6, 10):
            x[w] = (40.0 if moving else 0.0) + (0.1 * rng.standard_normal() if noise else 0.0)
        x[column] = value(k, x[column])
        out = guard.step(x, DT)
        faults.append((guard.fault, out[column]))
    return faults


def test_spike_is_flagged_on_its_step_and_held_a_real_step_is_taken():
    faults = _guard_run(AX, lambda k, v: v + (40.0 if k == 300 else 0.0))
    assert faults[300][0] & (1 << AX) and abs(faults[300][1]) < 1.0  # flagged, the last valid value held
    assert not faults[301][0] & (1 << AX)
    az = INPUT_NAMES.index("az")
    steps = _guard_run(az, lambda k, v: v + (20.0 if k >= 300 else 0.0))
    assert all(f & (1 << az) for f, _ in steps[300:303]) and not steps[303][0] & (1 << az)
    assert steps[303][1] > 29.0  # a level that stays is a step: taken after three samples
    beyond = _guard_run(AX, lambda k, v: 25.0 if k >= 300 else v)  # in the sensor's range, not a car's
    assert all(f & (1 << AX) for f, _ in beyond[300:])


def test_a_wheel_torque_spike_is_flagged_and_a_brake_step_is_not():
    """+3 kN·m for one sample is a spike (the guard let it through at 10 kN·m per sample); a 1.2 kN·m
    brake step (the catalogue's fastest, M6's lock) is taken on its step."""
    torque = INPUT_NAMES.index("torque_fl")
    spike = _guard_run(torque, lambda k, v: v + (3000.0 if k == 300 else 0.0))
    assert spike[300][0] & (1 << torque) and abs(spike[300][1]) < 1.0
    assert not any(f & (1 << torque) for f, _ in spike[301:])
    brake = _guard_run(torque, lambda k, v: v - (1200.0 if k >= 300 else 0.0))
    assert not any(f & (1 << torque) for f, _ in brake) and brake[300][1] < -1100.0


def test_frozen_channel_at_speed_within_a_tenth_of_a_second_and_an_ideal_one_is_not():
    frozen = _guard_run(YAW, lambda k, v: 0.1234 if k >= 300 else v)
    first = next(k for k, (f, _) in enumerate(frozen) if f & (1 << (YAW + FROZEN_SHIFT)))
    assert (first - 300) * DT <= 0.1 + 1e-9
    assert not any(f & (1 << (YAW + FROZEN_SHIFT)) for f, _ in frozen[:300])
    ideal = _guard_run(YAW, lambda k, v: 0.0, noise=False)  # an ideal simulated sensor: exactly 0
    assert not any(f for f, _ in ideal)
    parked = _guard_run(YAW, lambda k, v: 0.1234 if k >= 300 else v, moving=False)
    assert not any(f & (1 << (YAW + FROZEN_SHIFT)) for f, _ in parked)  # parked: cannot be told


def test_stale_channel_is_flagged():
    held = {}

    def every_other_repeated(k, v):
        if k < 300 or k % 2:
            held["v"] = v
            return v
        return held["v"]

    stale = _guard_run(YAW, every_other_repeated)
    assert any(f & (1 << (YAW + FROZEN_SHIFT)) for f, _ in stale[300:400])
    assert not any(f for f, _ in stale[:300])


@pytest.mark.parametrize("rig", ["M1", "M2"])
def test_a_wheel_frozen_below_an_edge_in_every_sample_is_found_and_a_sound_slow_one_is_not(rig):
    """A toothed wheel repeats its reading only until its next edge. The frozen rule asked for an edge
    in every sample (39 rad/s), so a wheel frozen at M2's 13.9 m/s (39.2 rad/s) was never found
    (validation set, fault campaign); below that a reading unchanged while the wheel turned two
    teeth is frozen. The plant's toothed wheels on M1 (a launch and a stop from 15 m/s) and M2 are not."""
    from vehicle_plant.maneuvers import MANEUVERS
    from vehicle_plant.simulation import run_maneuver

    r = run_maneuver(MANEUVERS[rig], DT)
    wheel = INPUT_NAMES.index("omega_fr")
    frozen_bits = sum(1 << (FROZEN_SHIFT + INPUT_NAMES.index(f"omega_{w}")) for w in ("fl", "fr", "rl", "rr"))
    samples = [[float(r[f"meas_{n}"][k]) for n in INPUT_NAMES] for k in range(len(r["time"]))]
    guard = InputGuard()
    flagged = 0
    for x in samples:
        guard.step(x, DT)
        flagged += bool(guard.fault & frozen_bits)
    assert flagged == 0
    if rig == "M2":
        start = int(8.0 / DT)
        assert 26.0 < samples[start][wheel] < guard._live_wheel_rad_s  # slower than an edge in every sample
        guard = InputGuard()
        found = None
        for k, x in enumerate(samples[: start + int(1.0 / DT)]):
            if k >= start:
                x = x.copy()
                x[wheel] = samples[start][wheel]
            guard.step(x, DT)
            if found is None and guard.fault & (1 << (FROZEN_SHIFT + wheel)):
                found = k
        assert found is not None and (found - start) * DT <= 0.3


@pytest.fixture(scope="module")
def m3():
    from vehicle_plant.maneuvers import MANEUVERS
    from vehicle_plant.simulation import run_maneuver

    r = run_maneuver(MANEUVERS["M3"], DT)
    samples = [[float(r[f"meas_{n}"][k]) for n in INPUT_NAMES] for k in range(len(r["time"]))]
    return r, samples


def _estimate(r, samples, faults=()):
    injector = FaultInjector(faults)
    est = IntegratedEstimator()
    out = []
    for k in range(1, len(samples)):
        values = injector.apply(float(r["time"][k]), samples[k]) if faults else samples[k]
        out.append(est.step(SensorSample.from_list(values), DT).values())
    return out


@pytest.fixture(scope="module")
def clean_m3(m3):
    return _estimate(*m3)


def test_clean_slalom_raises_no_flag(clean_m3):
    assert not any(o["input_fault"] or o["input_implausible"] or o["estimate_degraded"] for o in clean_m3)


@pytest.mark.parametrize("fault, bit, latency_s, output, limit", [
    # Frozen yaw rate in the slalom: flagged within the 0.3 s; v_y held by the single-track
    # model (it moved 6.4 m/s when the frozen value was used, 1.3 m/s substituted without the model).
    (Fault("yaw_rate", "stuck", 8.0, 1.0), YAW, 0.3, "vy", 0.45),
    # a_x at 0.9 × the old guard's limit (90 m/s², 0.5 s): out of the accelerometer's range now.
    (Fault("ax", "out_of_range", 8.0, 0.5, 45.0), AX, 0.03, "vx", 0.4),
    (Fault("ay", "nan", 8.0, 1.0), INPUT_NAMES.index("ay"), 0.0, "vy", 0.45),
])
def test_faulty_channel_is_flagged_substituted_and_bounded(m3, clean_m3, fault, bit, latency_s, output, limit):
    r, samples = m3
    out = _estimate(r, samples, (fault,))
    t = r["time"][1:]
    flagged = [(o["input_fault"] >> bit & 1) or (o["input_fault"] >> (bit + FROZEN_SHIFT) & 1)
               or (o["input_implausible"] >> bit & 1) for o in out]
    first = next(k for k in range(len(out)) if flagged[k] and t[k] >= fault.start_s - 1e-9)
    assert t[first] - fault.start_s <= latency_s + 1e-9
    during = (t >= fault.start_s) & (t <= fault.end_s)
    deviation = max(abs(out[k][output] - clean_m3[k][output]) for k in np.nonzero(during)[0])
    assert deviation < limit
    assert out[first]["estimate_degraded"] and not out[-1]["estimate_degraded"]  # and it recovers
    assert all(math.isfinite(v) for o in out for v in o.values())


def test_an_arithmetic_failure_inside_a_block_holds_the_outputs_instead_of_raising(m3, monkeypatch):
    """A defect that raises inside a block (a ZeroDivisionError was found in
    road_friction on an a_y fault) must not reach the host: the blocks are reset, the outputs held."""
    r, samples = m3
    est = IntegratedEstimator()
    for k in range(1, 1200):
        held = est.step(SensorSample.from_list(samples[k]), DT)

    def broken(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(est.lateral_force, "step", broken)
    out = est.step(SensorSample.from_list(samples[1200]), DT)
    assert out is held and est.arithmetic_recoveries == 1
    assert est.time == pytest.approx(1200 * DT)
    monkeypatch.undo()
    for k in range(1201, 1400):  # and it carries on from the reset
        out = est.step(SensorSample.from_list(samples[k]), DT)
    assert all(math.isfinite(float(v)) for v in out.values().values())


def test_yaw_rate_substitute_removes_the_learnt_offset_in_rad_per_s():
    """Yaw gyro = rear wheels' yaw rate + a per-metre offset c·v (a rear-wheel radius mismatch):
    once learnt, the rear wheels' substitute reads the gyro (it added c instead of c·v before)."""
    from vehicle_estimator.sensor_health import SensorHealthMonitor
    from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

    v = VehicleModelParameters()
    monitor = SensorHealthMonitor(v)
    speed, rear_yaw, per_metre_offset = 15.0, 0.02, 0.002  # a gentle curve (a_y 0.75 m/s²): the offset is learnt
    omega = speed / v.effective_radius_m
    split = rear_yaw * v.track_rear_m / v.effective_radius_m / 2.0
    gyro = rear_yaw + per_metre_offset * speed
    steer = v.steering_ratio * v.wheelbase_m * gyro / speed
    x = [0.0, gyro * speed, 9.80665, 0.0, 0.0, gyro, omega - split, omega + split, omega - split, omega + split,
         0.0, 0.0, 0.0, 0.0, steer]
    for _ in range(2000):
        monitor.step(PlausibilityInputs(x, 0, [True] * 4, [speed] * 4, [True] * 4, gyro, speed, 0.0, 0.0, 0.0,
                                        (0.0, 0.0), True), DT)
    assert monitor.implausible == 0
    assert monitor.yaw_rate_substitute == pytest.approx(gyro, abs=1e-6)


def test_a_long_curve_does_not_teach_the_yaw_test_a_false_offset():
    """In a curve the rear wheels' yaw rate differs from the gyro by a term growing with a_y (the
    load transfer changes their rolling radii). Learnt as the offset through a long curve, it raised
    an alarm on the following straight (M11 on validation world 200); learnt only on the straight,
    the curve is judged with its wider band and the straight stays clean."""
    from vehicle_estimator.sensor_health import SensorHealthMonitor
    from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

    v = VehicleModelParameters()
    monitor = SensorHealthMonitor(v)
    speed, offset_per_metre, curve_term_per_ay = 22.0, 0.0086, -0.0014  # rad/m, rad/m per m/s² (w200)
    omega = speed / v.effective_radius_m

    def sample(yaw_rate: float, ay: float) -> list[float]:
        wheels_yaw = yaw_rate - (offset_per_metre + curve_term_per_ay * ay) * speed
        split = wheels_yaw * v.track_rear_m / v.effective_radius_m / 2.0
        steer = v.steering_ratio * v.wheelbase_m * yaw_rate / speed
        return [0.0, ay, 9.80665, 0.0, 0.0, yaw_rate, omega - split, omega + split, omega - split, omega + split,
                0.0, 0.0, 0.0, 0.0, steer]

    flags = []
    # straight, a long left curve, a straight on which the test is not judged for 20 s (the slip rules
    # doubting the rear wheels, as on w200), then judged again
    for yaw_rate, seconds, gripping in ((0.0, 20.0, True), (-3.8 / speed, 8.0, True), (0.0, 20.0, False),
                                        (0.0, 20.0, True)):
        x = sample(yaw_rate, yaw_rate * speed)
        grip = [True, True, gripping, gripping]
        for _ in range(int(seconds / DT)):
            flags.append(monitor.step(PlausibilityInputs(x, 0, [True] * 4, [speed] * 4, grip, yaw_rate, speed, 0.0,
                                                         0.0, 0.0, (0.0, 0.0), True), DT))
    assert not any(f & (1 << YAW) for f in flags)


def _straight_drive(monitor, seconds: float, speed: float, wheel_speeds, gripping, rng, torque: float = 0.0):
    """A straight drive at ``speed`` with noisy sensors; ``wheel_speeds(k)`` gives the four COG speeds."""
    v = monitor.vehicle
    flags = []
    for k in range(int(seconds / DT)):
        cog = [c + 0.05 * rng.standard_normal() for c in wheel_speeds(k)]
        x = [0.02 * rng.standard_normal(), 0.02 * rng.standard_normal(), 9.80665 + 0.02 * rng.standard_normal(),
             0.001 * rng.standard_normal(), 0.001 * rng.standard_normal(), 0.001 * rng.standard_normal(),
             *(c / v.effective_radius_m for c in cog), torque, torque, torque, torque, 0.0]
        flags.append(monitor.step(PlausibilityInputs(x, 0, [True] * 4, cog, gripping(k), 0.0, speed, 0.0, 0.0, 0.0,
                                                     (0.0, 0.0), True), DT))
    return flags


def test_a_wheel_reading_zero_is_found_while_the_slip_rules_doubt_every_wheel():
    """The wheels are judged against the median of the others. While the slip rules doubt every
    wheel (a slalom, or right after one wheel has gone wrong) there were no reference wheels and a
    front wheel reading 0 at 15 m/s went unflagged (validation set, M3 on the compact car: v̂_x 2.9 m/s
    off); the usable wheels' median is then the reference for a wheel far slower than it."""
    from vehicle_estimator.sensor_health import SensorHealthMonitor
    from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

    monitor = SensorHealthMonitor(VehicleModelParameters())
    rng = np.random.default_rng(7)
    speed = 15.0
    nobody = lambda k: [False] * 4  # noqa: E731
    assert not any(_straight_drive(monitor, 3.0, speed, lambda k: [speed] * 4, nobody, rng))
    flags = _straight_drive(monitor, 1.0, speed, lambda k: [speed, 0.0, speed, speed], nobody, rng)
    bit = 1 << INPUT_NAMES.index("omega_fr")
    found = next((k for k, f in enumerate(flags) if f & bit), None)
    assert found is not None and found * DT < 0.3
    assert not any(f & ~bit for f in flags)  # nothing else is blamed


def test_one_wheel_going_wrong_does_not_make_a_sound_ax_implausible():
    """a_x is judged against the wheels' acceleration: of the gripping wheels, or of every usable one
    while the slip rules doubt them all. With one wheel reading 0 and the verdicts flickering (as
    they do in a slalom) the wheels' mean stepped by 3.75 m/s at every flicker — a huge wheel
    acceleration — and the sound a_x was found implausible, then substituted by the corrupted wheels
    (validation set, M3 on the compact car: v̂_x 2.9 m/s off); the wheels' middle does not move."""
    from vehicle_estimator.sensor_health import SensorHealthMonitor
    from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

    monitor = SensorHealthMonitor(VehicleModelParameters())
    rng = np.random.default_rng(8)
    speed = 15.0
    everyone = lambda k: [True] * 4  # noqa: E731
    torque = 600.0  # driving: the wheel test's band is wide, so the zero-reading wheel is found late
    assert not any(_straight_drive(monitor, 3.0, speed, lambda k: [speed] * 4, everyone, rng, torque))
    flags = _straight_drive(monitor, 1.0, speed, lambda k: [speed, 0.0, speed, speed],
                            lambda k: [False, False, True, True] if k % 30 < 10 else [False] * 4, rng, torque)
    assert not any(f & (1 << AX) for f in flags)


@pytest.mark.parametrize("channel, angle, road", [("roll_rate", "roll", "road_bank"),
                                                  ("pitch_rate", "pitch", "road_grade")])
def test_a_body_gyro_outage_in_the_slalom_keeps_the_angle_on_the_model_and_the_road_still(
        m3, clean_m3, channel, angle, road):
    """A roll (pitch) gyro reading NaN for 1 s in the slalom (tuning seed): the angle follows the 1-DOF
    model's, led by the model's lag, instead of integrating the model's rate (which left roll 1.5° off
    in this slalom), and the road observer does not integrate the substituted axis (the bank drifted
    0.8° during the fault). (Afterwards, while the body angle is pulled back onto the gyro, the bank
    still takes up to 0.5° of that correction; holding it then was tried and lost as much elsewhere.)"""
    r, samples = m3
    fault = Fault(channel, "nan", 8.0, 1.0)
    out = _estimate(r, samples, (fault,))
    t = r["time"][1:]
    during = np.nonzero((t >= fault.start_s) & (t <= fault.end_s))[0]
    after = np.nonzero((t >= fault.start_s) & (t <= fault.end_s + 1.0))[0]
    body = max(abs(out[k][angle] - clean_m3[k][angle]) for k in after)
    tilt = max(abs(out[k][road] - clean_m3[k][road]) for k in during)
    assert math.degrees(body) < 0.8
    assert math.degrees(tilt) < 0.2


def test_an_accelerometer_frozen_as_the_car_brakes_to_a_stop_is_found_and_stays_found():
    """The frozen test waited for a wheel above 10 rad/s, so an a_x frozen at 3 m/s while braking to
    a stop (M1 at 8 s) was never found (v̂_x 1.5 m/s off, pitch 1.1°); the IMU channels are now judged
    while the car rolls at all, and a channel found frozen stays frozen while it keeps its value,
    moving or not — until it changes."""
    rng = np.random.default_rng(2)
    guard = InputGuard()
    flags = []
    frozen_ax = None
    for k in range(600):
        wheel = max(0.0, 8.7 * (1.0 - k / 300.0))  # 3 m/s to a stop in 1.5 s, then standing
        x = [0.05 * rng.standard_normal() for _ in INPUT_NAMES]
        x[2] += 9.81
        for w in range(6, 10):
            x[w] = wheel
        if 100 <= k < 500:
            frozen_ax = x[AX] if frozen_ax is None else frozen_ax
            x[AX] = frozen_ax
        guard.step(x, DT)
        flags.append(bool(guard.fault & (1 << (AX + FROZEN_SHIFT))))
    assert not any(flags[:100])
    first = next(k for k in range(100, 600) if flags[k])
    assert (first - 100) * DT <= 0.3
    assert all(flags[first:500])  # through the stop (the wheels read 0 from sample 300)
    assert not any(flags[501:])  # it changes again: no longer frozen


def test_a_roll_gyro_found_frozen_late_is_taken_back_to_where_it_froze(m3, clean_m3):
    """A roll gyro reading 0 in the slalom is found frozen ~0.08 s later, when the body rolling at
    23°/s has left the integral 1.6° behind; the angle is then taken back to where it was when the
    channel froze plus the model's change since, instead of being pulled back from there at 5/s."""
    r, samples = m3
    fault = Fault("roll_rate", "zero", 8.0, 1.0)
    out = _estimate(r, samples, (fault,))
    t = r["time"][1:]
    found = next(k for k in range(len(out)) if t[k] >= 8.0 and out[k]["input_fault"] >> (3 + FROZEN_SHIFT) & 1)
    after = range(found, found + 40)  # the 0.2 s after it is found
    assert math.degrees(max(abs(out[k]["roll"] - clean_m3[k]["roll"]) for k in after)) < 0.6


@pytest.mark.parametrize("case", ["front_wheels_locked", "rolling_radii_differ"])
def test_the_gripping_set_changing_does_not_make_a_sound_ax_implausible(case):
    """The a_x reference is the middle of the gripping wheels' accelerations. It was the derivative
    of their middle speed, which steps whenever the set of gripping wheels changes: braking on μ 0.4
    with the front wheels locked (M6) the reference went from the mean of a locked and a rolling
    wheel (6 m/s) to the rolling wheels' speed (12 m/s) and back as the slip verdicts flickered, and
    at 15 m/s on wheels whose rolling radii differ by 2 % (M10, a mid-drive start) by 0.1 m/s — a
    sound a_x was flagged for 1100 samples (M6) and for the whole run (M10) on six validation worlds."""
    from vehicle_estimator.sensor_health import SensorHealthMonitor
    from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

    vehicle = VehicleModelParameters()
    monitor = SensorHealthMonitor(vehicle)
    rng = np.random.default_rng(11)
    if case == "front_wheels_locked":
        decel, speed0, ratios, torque = 2.6, 12.5, (0.0, 0.0, 1.0, 1.0), (-800.0, -800.0, -240.0, -240.0)
        grip_sets = ([False, False, True, True], [False] * 4)
    else:
        decel, speed0, ratios, torque = 0.0, 15.0, (1.005, 1.005, 0.986, 0.99), (100.0,) * 4
        grip_sets = ([True] * 4, [True, True, False, False], [False, False, True, True])
    flags, references = [], []
    for k in range(int(2.0 / DT)):
        speed = speed0 - decel * k * DT
        cog = [speed * r + 0.02 * rng.standard_normal() for r in ratios]
        x = [-decel + 0.05 * rng.standard_normal(), 0.02 * rng.standard_normal(),
             9.80665 + 0.02 * rng.standard_normal(), 0.001 * rng.standard_normal(),
             0.001 * rng.standard_normal(), 0.001 * rng.standard_normal(),
             *(c / vehicle.effective_radius_m for c in cog), *torque, 0.0]
        gripping = grip_sets[(k // 7) % len(grip_sets)]  # the slip verdicts flickering
        flags.append(monitor.step(PlausibilityInputs(x, 0, [True] * 4, cog, gripping, 0.0, speed, 0.0, 0.0, 0.0,
                                                     (0.0, 0.0), True), DT))
        if k * DT > 0.5 and sum(gripping) >= 2:
            references.append(monitor.wheel_acceleration)
    assert not any(f & (1 << AX) for f in flags)
    assert np.max(np.abs(np.array(references) + decel)) < 1.0  # the gripping wheels' own deceleration


def test_after_a_roll_gyro_fault_the_bank_does_not_take_the_roll_estimate_re_converging(m3, clean_m3):
    """After a substituted roll gyro the roll estimate re-converges on its model; the road observer
    (frame rate = gyro − body rate) took that correction for the road turning: a 1 s roll-gyro NaN
    in the slalom moved the bank by 0.5° in the second after the fault (tuning seed 1)."""
    r, samples = m3
    out = _estimate(r, samples, (Fault("roll_rate", "nan", 8.0, 1.0),))
    t = r["time"][1:]
    after = [k for k in range(len(out)) if 9.0 <= t[k] <= 11.0]
    assert math.degrees(max(abs(out[k]["road_bank"] - clean_m3[k]["road_bank"]) for k in after)) < 0.25


@pytest.fixture(scope="module")
def m2():
    from vehicle_plant.maneuvers import MANEUVERS
    from vehicle_plant.simulation import run_maneuver

    r = run_maneuver(MANEUVERS["M2"], DT)
    samples = [[float(r[f"meas_{n}"][k]) for n in INPUT_NAMES] for k in range(len(r["time"]))]
    return r, samples, _estimate(r, samples)


def test_the_mass_is_not_identified_while_a_wheel_is_faulty(m2):
    """A wheel whose speed reads 0 holds its force estimate; the mass RLS took the force sum with
    it and moved the mass by 115 kg and the a_x bias by 0.24 m/s² in the 1 s fault — the grade
    then 0.6° off three seconds later (M2, tuning seed 1)."""
    r, samples, clean = m2
    out = _estimate(r, samples, (Fault("omega_fl", "zero", 8.0, 1.0),))
    assert max(abs(o["mass"] - c["mass"]) for o, c in zip(out, clean)) < 10.0
    assert max(abs(o["road_grade"] - c["road_grade"]) for o, c in zip(out, clean)) < math.radians(0.1)


def test_the_rear_axle_path_keeps_correcting_the_lateral_velocity_through_an_ay_fault(m2):
    """Through an a_y fault v̂_y is predicted by the single-track model; it was overwritten with the
    model's change alone, which discarded the rear-axle path's correction: a 1 s a_y NaN in M2's
    double lane change left v̂_y 0.17 m/s off the clean run until the next straight, 2.3 s after the
    fault (tuning seed 1); with the correction it stays within 0.05 m/s."""
    r, samples, clean = m2
    out = _estimate(r, samples, (Fault("ay", "nan", 8.0, 1.0),))
    t = r["time"][1:]
    after = [k for k in range(len(out)) if 9.0 <= t[k] <= 11.0]
    assert max(abs(out[k]["vy"] - clean[k]["vy"]) for k in after) < 0.06


@pytest.mark.parametrize("rig, vehicle, tires, seed", [
    ("M6", "light_van", "winter", 200),  # a_x: the gripping set flickering with the front wheels locked
    ("M10", "suv_equinox", "summer", 200),  # a_x: the same with radii 2 % apart, at a mid-drive start
    ("M4", "sports_sedan", "summer", 201),  # a_x "noise": a 20 Hz shudder under traction control
    ("M7", "compact_corsa", "winter", 201),  # the wheels: a launch spun them past the sensor's range
])
def test_the_worlds_that_raised_false_flags_raise_none(rig, vehicle, tires, seed):
    """Clean runs of the standard campaign's validation worlds that had an input flagged (19 of 228
    before; each case's cause is in the test named on its line)."""
    from vehicle_plant.maneuvers import maneuver
    from vehicle_plant.simulation import run_maneuver
    from vehicle_rigs.worlds import draw_world

    world = draw_world(maneuver(rig), seed, vehicle, tires)
    r = run_maneuver(world.maneuver, DT)
    est = IntegratedEstimator(world.estimator)
    flagged = 0
    for k in range(len(r["time"])):
        out = est.step(SensorSample.from_list([float(r[f"meas_{n}"][k]) for n in INPUT_NAMES]), DT).values()
        flagged += bool(out["input_fault"] or out["input_implausible"])
    assert flagged == 0


def test_a_faulty_ax_is_replaced_by_the_tire_forces_specific_force(m3, clean_m3):
    """The stand-in for a faulty a_x was the wheels' acceleration, whose toothed-wheel noise through
    the derivative is 0.5–0.8 m/s² RMS; the tire forces over the mass (from the wheel torques) are
    within 0.04–0.16 m/s² (tuning seed 1): a 1 s a_x NaN in the slalom moved v_x by 0.29 m/s."""
    r, samples = m3
    out = _estimate(r, samples, (Fault("ax", "nan", 8.0, 1.0),))
    t = r["time"][1:]
    during = [k for k in range(len(out)) if 8.0 <= t[k] <= 9.0]
    assert max(abs(out[k]["vx"] - clean_m3[k]["vx"]) for k in during) < 0.22
