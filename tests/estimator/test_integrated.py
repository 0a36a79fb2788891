"""The integrated estimator end to end: parked facts, bad input, reset, step sizes."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator import EstimatorParameters, IntegratedEstimator, SensorSample
from vehicle_estimator.interface import FROZEN_SHIFT, INPUT_NAMES
from vehicle_plant import SUV_EQUINOX, Road, VehicleInputs, VehicleModel
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.road import Profile
from vehicle_plant.sensors import SensorModel, SensorParameters
from vehicle_plant.simulation import run_maneuver

DT = 0.005
from vehicle_estimator.vehicle_data_sheet import WHEELS  # noqa: E402


def parked_samples(road: Road, seconds: float, enabled: bool = False):
    plant = VehicleModel(SUV_EQUINOX, road)
    sensors = SensorModel(SensorParameters(enabled=enabled))
    sensors.reset(plant.truth)
    held = VehicleInputs(0.0, (0.0,) * 4, (2000.0,) * 4)
    for _ in range(int(seconds / DT)):
        truth = plant.step(held, DT)
        yield SensorSample.from_mapping(sensors.sample(truth, DT, 0.0)), truth


@pytest.mark.parametrize("road, grade, bank", [
    (Road(), 0.0, 0.0),
    (Road(grade=Profile.constant(math.atan(0.10))), 0.0997, 0.0),
    (Road(bank=Profile.constant(math.radians(5.0))), 0.0, 0.0873),
])
def test_parked_facts(road, grade, bank):
    est = IntegratedEstimator()
    for sample, truth in parked_samples(road, 4.0):  # noqa: B007 (the last truth is checked below)
        out = est.step(sample, DT)
    assert out.road_grade == pytest.approx(grade, abs=0.004)
    assert out.road_bank == pytest.approx(bank, abs=0.004)
    assert out.roll == pytest.approx(truth.roll, abs=0.003)
    assert out.pitch == pytest.approx(truth.pitch, abs=0.003)
    assert abs(out.vx) < 0.01 and abs(out.vy) < 0.01
    assert sum(out.fz) == pytest.approx(SUV_EQUINOX.mass_kg * 9.80665, rel=0.01)
    assert out.input_fault == 0


def maneuver_samples(name: str, seconds: float):
    r = run_maneuver(replace(MANEUVERS[name], duration_s=seconds))
    samples = []
    for k in range(len(r["time"])):
        values = {n: r[f"meas_{n}"][k] for n in INPUT_NAMES}
        samples.append(SensorSample.from_mapping(values))
    return samples, r


def run(samples, dt=DT, params=None):
    est = IntegratedEstimator(params)
    return [est.step(s, dt).values() for s in samples]


@pytest.fixture(scope="module")
def slalom():
    samples, _ = maneuver_samples("M3", 8.0)
    return samples, run(samples)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("index", range(len(INPUT_NAMES)))
@pytest.mark.parametrize("phase, start_s", [("straight", 3.0), ("slalom", 6.0)])
def test_bad_input_is_flagged_held_and_recovered(slalom, index, bad, phase, start_s):
    """Each input NaN/±Inf for 0.5 s: outputs stay finite, the input's bit is set exactly while
    it is bad, and 1 s after it returns the estimates are back with the fault-free run.

    In the slalom the lateral velocity is not compared: a 0.5 s dropout of a_y, p or r there
    leaves an offset in the kinematic integral that only the (weak) tire path removes — the
    estimate degrades gracefully instead (it holds, from substitutes, while the input is bad)."""
    samples, reference = slalom
    start, stop = int(start_s / DT), int((start_s + 0.5) / DT)
    faulty = []
    for k, s in enumerate(samples):
        values = s.as_list()
        if start <= k < stop:
            values[index] = bad
        faulty.append(SensorSample(*values[:6], tuple(values[6:10]), tuple(values[10:14]), values[14]))
    outputs = run(faulty)
    for k, out in enumerate(outputs):
        assert all(math.isfinite(float(v)) for v in out.values()), (k, INPUT_NAMES[index])
        assert bool(out["input_fault"] & (1 << index)) == (start <= k < stop)
    k = stop + int(1.0 / DT)
    ref, got = reference[k], outputs[k]
    assert got["vx"] == pytest.approx(ref["vx"], abs=0.3)
    if phase == "straight":
        assert got["vy"] == pytest.approx(ref["vy"], abs=0.1)
    assert got["roll"] == pytest.approx(ref["roll"], abs=math.radians(1.0))
    assert got["pitch"] == pytest.approx(ref["pitch"], abs=math.radians(1.0))
    for w in WHEELS:
        assert got[f"fz_{w}"] == pytest.approx(ref[f"fz_{w}"], rel=0.05)
        assert got[f"fx_{w}"] == pytest.approx(ref[f"fx_{w}"], abs=300.0)
        assert got[f"fy_{w}"] == pytest.approx(ref[f"fy_{w}"], abs=500.0)


def test_frozen_sensor_is_flagged(slalom):
    samples, _ = slalom
    frozen = [replace(s, yaw_rate=samples[100].yaw_rate) if k >= 100 else s for k, s in enumerate(samples)]
    outputs = run(frozen)
    assert outputs[-1]["input_fault"] & (1 << (FROZEN_SHIFT + INPUT_NAMES.index("yaw_rate")))
    assert not outputs[150]["input_fault"]  # not before frozen_s has passed


def test_reset_reproduces_identical_results(slalom):
    samples, reference = slalom
    est = IntegratedEstimator()
    for s in samples[:500]:
        est.step(s, DT)
    est.reset()
    again = [est.step(s, DT).values() for s in samples]
    assert again == reference


@pytest.mark.parametrize("dt", [0.001, 0.005, 0.01])
def test_step_sizes_1_to_10_ms(dt):
    m = replace(MANEUVERS["M3"], duration_s=8.0)
    r = run_maneuver(m, dt=dt)
    samples = [SensorSample.from_mapping({n: r[f"meas_{n}"][k] for n in INPUT_NAMES}) for k in range(len(r["time"]))]
    outputs = run(samples, dt)
    late = r["time"] > 3.0
    vx = np.array([o["vx"] for o in outputs])
    fz = np.array([o["fz_fl"] for o in outputs])
    assert np.all(np.isfinite(vx))
    assert np.sqrt(np.mean((vx - r["vx"])[late] ** 2)) < 0.3
    assert np.sqrt(np.mean((fz - r["fz_fl"])[late] ** 2)) < 0.06 * np.abs(r["fz_fl"]).max()


def test_invalid_gain_is_named():
    from vehicle_estimator.longitudinal_force_observer import LongitudinalForceGains

    with pytest.raises(ValueError, match="kp_ratio"):
        EstimatorParameters(longitudinal_force=LongitudinalForceGains(kp_ratio=1.5))


def test_mass_is_identified_again_after_a_stop_with_a_new_load():
    """A load change at a stop: drive, stop, three passengers and two bags get in, drive off — the
    mass RLS re-opens after the stop and is within 2 % of the new mass within 5 s of driving off
    (the thesis's identifies once per journey and would keep the old load)."""
    from dataclasses import replace

    from vehicle_estimator import IntegratedEstimator, SensorSample
    from vehicle_plant.driver import ManeuverDriver
    from vehicle_plant.maneuvers import maneuver
    from vehicle_plant.parameters import payload_case
    from vehicle_plant.sensors import SensorModel
    from vehicle_plant.simulation import build_plant
    from vehicle_plant.vehicle import VehicleInputs

    base = maneuver("M1")
    m = replace(base, duration_s=22.0, driver=replace(
        base.driver, speed_profile="0:0, 1:0, 4.6:15, 5.6:15, 8.6:0, 14:0, 17.6:15, 18.6:15, 21.6:0"))
    plant, driver, sensors = build_plant(m), ManeuverDriver(m.driver), SensorModel(m.sensors)
    sensors.reset(plant.truth)
    estimator, dt, truth = IntegratedEstimator(), 0.005, plant.truth
    drive_off, within = None, None
    for k in range(int(m.duration_s / dt)):
        t = k * dt
        if k == int(11.0 / dt):
            plant.set_payload(payload_case("case5_driver_3_bags"))
        cmd = driver.step(t, dt, truth.vx, truth.heading, truth.position_y, truth.omega)
        truth = plant.step(VehicleInputs(cmd.steering_wheel_angle, cmd.drive_torque, cmd.brake_torque), dt)
        out = estimator.step(SensorSample.from_mapping(sensors.sample(truth, dt, cmd.steering_wheel_angle)), dt)
        if t > 11.0 and drive_off is None and truth.vx > 0.1:
            drive_off = t
        error = abs(out.mass / truth.mass - 1.0)
        if t < 11.0 and t > 8.0:
            assert error < 0.02  # the first load was identified
        if drive_off is not None and within is None and error <= 0.02:
            within = t
    assert truth.mass == pytest.approx(payload_case("case5_driver_3_bags").mass_kg + 1900.0)
    assert within is not None and within - drive_off < 5.0
    assert abs(out.mass / truth.mass - 1.0) < 0.02


def test_identified_sensor_biases_are_output():
    """The identified sensor offsets (the observable part): the accelerometer x bias (mass RLS intercept,
    while driving) and the three gyro biases (standstill calibration plus the body-angle observers'
    bias states) are outputs, and on M1 they are the sensor model's biases."""
    from vehicle_estimator import IntegratedEstimator, SensorSample
    from vehicle_plant.maneuvers import maneuver
    from vehicle_plant.simulation import run_maneuver

    m = maneuver("M1")
    r = run_maneuver(m)
    estimator = IntegratedEstimator()
    for k in range(1, len(r["time"])):
        out = estimator.step(SensorSample.from_mapping({n: float(r[f"meas_{n}"][k]) for n in INPUT_NAMES}), 0.005)
    s = m.sensors
    values = out.values()
    assert values["accel_bias_x"] == pytest.approx(s.accel_bias_x_m_s2, abs=0.03)
    assert values["gyro_bias_roll"] == pytest.approx(s.gyro_bias_x_rad_s, abs=5e-4)
    assert values["gyro_bias_pitch"] == pytest.approx(s.gyro_bias_y_rad_s, abs=5e-4)
    assert values["gyro_bias_yaw"] == pytest.approx(s.gyro_bias_z_rad_s, abs=5e-4)


def _world_run(rig: str, seed: int) -> dict[str, float]:
    """RMS errors of the estimator library on a drawn world of the tuning set."""
    from vehicle_plant.maneuvers import maneuver
    from vehicle_rigs.worlds import draw_world

    world = draw_world(maneuver(rig), seed)
    return _library_errors(world.maneuver, world.estimator)


def _library_errors(m, params: EstimatorParameters) -> dict[str, float]:
    """RMS errors of v̂_x, v̂_y and the grade of the estimator library on the plant's run of ``m``."""
    r = run_maneuver(m)
    estimator = IntegratedEstimator(params)
    columns = [r[f"meas_{n}"] for n in INPUT_NAMES]
    names = ("vx", "vy", "road_grade")
    out = {n: np.zeros(len(r["time"])) for n in names}
    for k in range(len(r["time"])):
        values = estimator.step(SensorSample.from_list([float(c[k]) for c in columns]), DT).values()
        for n in names:
            out[n][k] = values[n]
    return {n: float(np.sqrt(np.mean((out[n] - r[n]) ** 2))) for n in names}


def test_no_grade_from_four_wheels_spinning_up_on_ice():
    """No observer integrates without a reference: M7 on tuning world 100, an AWD SUV
    on worn tires on ice — all four wheels spin up together, pass the fast slip rules one at a
    time, and v̂_x follows them. Their derivative is no car's acceleration: the grade's reference
    waits for wheels that agree with each other. Flat road (before: 6° RMS, the grade at its 34°
    limit)."""
    errors = _world_run("M7", 100)
    assert errors["road_grade"] < math.radians(1.0)


def test_the_wheels_come_back_after_a_hill_crest():
    """No observer integrates without a reference: the wheels are re-admitted on evidence that
    does not depend on the drifted estimate. M11 on tuning world 100. At the crest of its 6 % hill
    the grade estimate went 4° wrong, the
    velocity filter's v̇_x then read "accelerating" on a steady cruise, rule 1 kept the wheels out
    and the grade was never corrected again (before: 2.9° RMS over the 3-minute drive). Rule 1
    now also asks the wheel torques whether the car is driven."""
    errors = _world_run("M11", 100)
    assert errors["road_grade"] < math.radians(1.0)
    assert errors["vx"] < 0.35


def test_lateral_velocity_is_not_taken_from_a_stiffness_the_first_swing_made():
    """The catalogue's M6 (tuning seed 1: a slalom on μ 0.4, v_y peaking at 0.15 m/s): at the
    first swing the stiffness RLS jumps to its bound (C / W = 100 /rad) from a few samples, and
    the rear-axle path, its variance still the initial one after the acceleration, believed it —
    0.09 m/s RMS against 0.011 with the thesis's path alone. The path now uses the prior stiffness
    until the RLS has 0.5 s of excitation, and runs through the acceleration (the combined-slip
    utilisation instead of an a_x gate) so that its variance is that of a tracked v_y: 0.008."""
    m = replace(MANEUVERS["M6"], sensors=replace(MANEUVERS["M6"].sensors, seed=1))
    assert _library_errors(m, EstimatorParameters())["vy"] < 0.02


@pytest.mark.parametrize("rig, bound_m_s", [("M8", 0.15), ("M10", 0.5)])
def test_lateral_velocity_is_anchored_where_nothing_drives_straight(rig, bound_m_s):
    """On by default, the rear-axle tire path holds v_y where the kinematic
    path has no straight driving to re-anchor on — M8's 15° bank (tuning world 101: 0.32 m/s RMS
    with the thesis's path alone) and M10's circle entered at speed (0.86 m/s)."""
    assert _world_run(rig, 101)["vy"] < bound_m_s


# Each estimate's RMS error against the truth (after the first 2 s): at 2 and 10 ms within 25 % of
# the 5 ms figure plus a floor (the sensors' own noise per sample differs with the rate). v_y's floor
# is 0.01 m/s: in M3's slalom its 1 ms error is 1.5–1.7 times the 5 ms one (0.022–0.024 against
# 0.014–0.015 m/s, with and without the pitch model's scale fit), an error of a few cm/s whose sign
# differs between the rates from the slalom's second half on; its cause is not found.
_RATE_FLOORS = {"vx": 0.01, "vy": 0.01, "roll": 1e-4, "pitch": 1e-4, "fx_fl": 10.0, "fx_rl": 10.0,
                "fy_fl": 20.0, "fy_rr": 20.0, "fz_fl": 20.0, "fz_rr": 20.0, "mass": 5.0,
                "road_bank": 1e-3, "road_grade": 1e-3}


def _rms_errors(name: str, dt: float) -> tuple[dict[str, float], dict[str, int]]:
    """Each estimate's RMS error after 2 s, and how many samples each input was flagged in."""
    r = run_maneuver(MANEUVERS[name], dt)
    samples = [SensorSample.from_list([float(r[f"meas_{n}"][k]) for n in INPUT_NAMES]) for k in range(len(r["time"]))]
    outputs = run(samples, dt)
    late = r["time"] > 2.0
    errors = {s: float(np.sqrt(np.mean((np.array([o[s] for o in outputs]) - r[s])[late] ** 2))) for s in _RATE_FLOORS}
    flagged = {}
    for o in outputs:
        bits = o["input_fault"] | (o["input_fault"] >> FROZEN_SHIFT) | o["input_implausible"]
        for i, n in enumerate(INPUT_NAMES):
            if bits >> i & 1:
                flagged[n] = flagged.get(n, 0) + 1
    return errors, flagged


@pytest.mark.parametrize("name", ["M2", "M3"])
def test_equally_accurate_at_1_2_5_and_10_ms(name):
    """Every window, memory and threshold is in seconds: recorded and estimated at 1, 2 and 10 ms,
    each estimate is as accurate as at the 5 ms the gains were chosen at, and no sound input is
    flagged. (M3's script ends its slalom with a 2.3 rad steering step within one sample; faster
    than a steering wheel turns at 1 and 2 ms, it is held until three samples confirm it.)"""
    reference, _ = _rms_errors(name, 0.005)
    for dt in (0.001, 0.002, 0.01):
        errors, flagged = _rms_errors(name, dt)
        worse = {s: (round(errors[s], 5), round(reference[s], 5)) for s in _RATE_FLOORS
                 if errors[s] > 1.25 * reference[s] + _RATE_FLOORS[s]}
        assert worse == {}, f"dt = {dt}: (RMS error, at 5 ms) {worse}"
        steering = flagged.pop("steering_wheel_angle", 0)
        assert steering <= 3, f"dt = {dt}: the steering flagged in {steering} samples"
        assert flagged == {}, f"dt = {dt}: inputs flagged on a clean run (samples) {flagged}"


# -- the composition table -------------------------------------------------------------------------

class _Recorder:
    """A bus as one stage sees it: every field it reads or writes is logged under that stage."""

    def __init__(self, bus, stage: str, side: str, log: set) -> None:
        object.__setattr__(self, "_bus", bus)
        object.__setattr__(self, "_where", (stage, side))
        object.__setattr__(self, "_log", log)

    def __getattr__(self, name: str):
        self._log.add((*self._where, "read", name))
        return getattr(self._bus, name)

    def __setattr__(self, name: str, value) -> None:
        self._log.add((*self._where, "write", name))
        setattr(self._bus, name, value)


def _recorded_run(seconds: float = 12.0) -> tuple[IntegratedEstimator, set, list[set]]:
    """M12's stop with a load change and drive-off, with faults on the yaw rate (NaN), a_x (frozen)
    and a wheel (stuck), every stage's bus accesses logged; also each step's writes per stage."""
    from vehicle_estimator.integrated import COMPOSITION
    from vehicle_rigs.fault_injection import Fault, FaultInjector

    r = run_maneuver(replace(MANEUVERS["M12"], duration_s=seconds))
    injector = FaultInjector([Fault("yaw_rate", "nan", start_s=3.0, duration_s=0.5),
                              Fault("ax", "stuck", start_s=5.0, duration_s=1.0),
                              Fault("omega_rl", "stuck", start_s=8.0, duration_s=1.0)], dt=0.005)
    est = IntegratedEstimator()
    log: set = set()
    per_step: list[set] = []

    def wrap(stage, run):
        def recorded(self, now, last, dt):
            seen: set = set()
            run(self, _Recorder(now, stage.name, "now", seen), _Recorder(last, stage.name, "last", seen), dt)
            log.update(seen)
            per_step[-1].update((stage.name, n) for _, side, op, n in seen if op == "write")
        return recorded

    est._runs = tuple(wrap(stage, run) for stage, run in zip(COMPOSITION, est._runs))
    for k in range(len(r["time"])):
        values = injector.apply(float(r["time"][k]), [float(r[f"meas_{n}"][k]) for n in INPUT_NAMES])
        per_step.append(set())
        est.step(SensorSample.from_list(values), 0.005)
    return est, log, per_step


def test_every_stage_reads_and_writes_only_what_its_row_declares():
    from vehicle_estimator.integrated import COMPOSITION

    _, log, _ = _recorded_run()
    rows = {stage.name: stage for stage in COMPOSITION}
    for stage_name, side, op, name in sorted(log):
        row = rows[stage_name]
        if op == "write":
            assert side == "now" and name in row.writes, (stage_name, side, name)
        elif side == "last":
            assert name in row.reads_last, f"{stage_name} reads {name} of the last step undeclared"
        else:
            assert name in row.reads_now or name in row.writes, f"{stage_name} reads {name} of this step undeclared"


def test_every_stage_writes_all_it_owns_on_every_step():
    """The two buses are swapped after each step: a field a stage skipped would carry a value two
    steps old."""
    from vehicle_estimator.integrated import COMPOSITION

    _, _, per_step = _recorded_run(6.0)
    owned = {(stage.name, name) for stage in COMPOSITION for name in stage.writes}
    for k, written in enumerate(per_step):
        assert owned <= written, (k, sorted(owned - written)[:5])


def test_the_composition_table_is_sound_and_its_check_can_fail():
    from vehicle_estimator.integrated import COMPOSITION, Stage, composition_problems

    assert composition_problems() == []
    orphan = Stage("orphan", (), ("nothing_writes_this",), (), ())
    early = Stage("early", (), (), ("road_bank",), ())
    broken = composition_problems((early, *COMPOSITION, orphan))
    assert any("nothing_writes_this is not a field of the bus" in p for p in broken)
    assert any("early reads road_bank of this step before any stage writes it" in p for p in broken)
    twice = composition_problems((*COMPOSITION, Stage("again", (), (), (), ("vx",))))
    assert twice == ["again writes vx, which longitudinal_velocity writes too"]


def test_the_table_resets_the_blocks_of_a_stage_whose_estimate_is_not_finite():
    """A block producing NaN is reset and its estimates hold the last step's, through the table."""
    est = IntegratedEstimator()
    r = run_maneuver(replace(MANEUVERS["M3"], duration_s=3.0))
    samples = [SensorSample.from_list([float(r[f"meas_{n}"][k]) for n in INPUT_NAMES]) for k in range(len(r["time"]))]
    for s in samples[:400]:
        est.step(s, 0.005)
    held = est.output.fz
    step = est.vertical_force.step
    est.vertical_force.step = lambda *args: [math.nan] * 4  # a defect inside the block
    est.step(samples[400], 0.005)
    assert est.output.fz == held and all(math.isfinite(f) for f in est.output.fz)
    est.vertical_force.step = step
    out = est.step(samples[401], 0.005)
    assert all(math.isfinite(f) for f in out.fz) and out.fz != held


def test_stepping_on_the_inputs_in_interface_order_is_stepping_on_the_sample():
    r = run_maneuver(replace(MANEUVERS["M3"], duration_s=2.0))
    rows = [[float(r[f"meas_{n}"][k]) for n in INPUT_NAMES] for k in range(len(r["time"]))]
    by_sample, by_values = IntegratedEstimator(), IntegratedEstimator()
    for row in rows:
        a = by_sample.step(SensorSample.from_list(row), 0.005).values()
        b = by_values.step_values(tuple(row), 0.005).values()
        assert a == b
