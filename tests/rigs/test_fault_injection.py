"""Fault injection: the injector's kinds, the metrics, the campaign file, and a faulted
run through the FMUs and the SSP master as a campaign runs it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_estimator.interface import FROZEN_SHIFT, INPUT_NAMES
from vehicle_rigs.campaign import SHIPPED_CAMPAIGNS
from vehicle_rigs.fault_injection import FAULT_KINDS, Fault, FaultInjector, fault_metrics, summarize_faults

DT = 0.005
YAW = INPUT_NAMES.index("yaw_rate")


def _inject(kind: str, clean=lambda t: 1.0 + t, seconds: float = 3.0, **kw) -> tuple[np.ndarray, np.ndarray]:
    fault = Fault("yaw_rate", kind, 1.0, 1.0, **kw)
    injector = FaultInjector((fault,))
    t = np.arange(1, int(seconds / DT) + 1) * DT
    out = []
    for tk in t:
        values = [0.0] * len(INPUT_NAMES)
        values[YAW] = clean(tk)
        out.append(injector.apply(float(tk), values)[YAW])
    return t, np.array(out)


@pytest.mark.parametrize("kind", FAULT_KINDS)
def test_each_kind_changes_only_its_window(kind):
    t, y = _inject(kind)
    clean = 1.0 + t
    window = (t >= 1.0 - 1e-9) & (t < 2.0 - 1e-9) if kind != "spike" else np.isclose(t, 1.0)
    assert np.array_equal(y[~window], clean[~window])
    changed = ~np.isclose(y[window], clean[window], equal_nan=False) | np.isnan(y[window])
    assert changed.any(), kind


def test_kinds_do_what_they_say():
    t, y = _inject("stuck")
    inside = (t >= 1.0) & (t < 2.0)
    assert np.all(y[inside] == pytest.approx(1.0 + 1.0 - DT))  # the last value delivered before
    _, y = _inject("bias", magnitude=0.5)
    assert y[inside] == pytest.approx(1.0 + t[inside] + 0.5)
    _, y = _inject("drift", magnitude=0.5)
    assert y[inside] == pytest.approx(1.0 + t[inside] + 0.5 * (t[inside] - 1.0))
    _, y = _inject("scale", magnitude=0.1)
    assert y[inside] == pytest.approx(1.1 * (1.0 + t[inside]))
    _, y = _inject("intermittent")
    assert np.count_nonzero(y[inside] == 0.0) == pytest.approx(inside.sum() / 2, abs=2)
    _, y = _inject("dropout")
    repeats = np.count_nonzero(np.diff(y[inside]) == 0.0)
    assert 0.3 * inside.sum() < repeats < 0.7 * inside.sum()
    with pytest.raises(ValueError, match="unknown fault kind"):
        Fault("yaw_rate", "melted")
    with pytest.raises(ValueError, match="unknown estimator input"):
        Fault("yaw", "nan")


def test_metrics_on_a_synthetic_run():
    t = np.arange(0, 10, DT)
    truth = {f"plant.true_{n}": np.zeros_like(t) for n in ("vx", "vy", "roll", "pitch", "road_bank", "road_grade")}
    clean = {"time": t, **truth, **{f"estimator.{n}": np.zeros_like(t) for n in
                                    ("vx", "vy", "roll", "pitch", "road_bank", "road_grade")},
             "estimator.input_fault": np.zeros_like(t), "estimator.input_implausible": np.zeros_like(t)}
    faulted = {k: v.copy() for k, v in clean.items()}
    during = (t >= 4.0) & (t < 5.0)
    faulted["estimator.vy"][during] = 0.4
    faulted["estimator.vy"][(t >= 5.0) & (t < 5.5)] = 0.2  # back within 0.5 s
    faulted["estimator.input_implausible"][t >= 4.1] = 1 << YAW
    m = fault_metrics(clean, faulted, (Fault("yaw_rate", "bias", 4.0, 1.0),))
    assert m["latency_s"]["yaw_rate:bias@4+1"] == pytest.approx(0.1, abs=DT)
    assert m["deviation"]["vy"] == pytest.approx(0.4) and m["deviation"]["vx"] == 0.0
    assert m["recovery_s"]["vy"] == pytest.approx(0.5, abs=DT) and m["recovery_s"]["vx"] == 0.0
    assert not m["flags_before_fault"]
    row = {"run": "x", "faults": [["yaw_rate", "bias", 4.0, 1.0, None]], "fault": m, "error": None}
    text = summarize_faults([row, {"run": "c", "faults": None, "error": None, "flagged_samples": 3}])
    assert "with a false flag: 1 (c)" in text
    # runs, failed, within limits (vy deviated 0.4 > 0.3), recovered, flagged, in time
    assert _count_row(text, "per fault kind:", "bias") == ["1", "0", "0", "1", "1", "1/1"]
    assert "target fault.bias.not_flagged_within_1_s: 0 (limit 0) pass" in text
    assert "target fault.clean_runs_with_a_false_flag_or_failed: 1 (limit 0) FAIL" in text


def _count_row(text: str, table: str, name: str, at_speed: bool = False) -> list[str]:
    """The counts of row ``name`` in ``table`` of a fault summary (the at-speed half with ``at_speed``)."""
    lines = text.splitlines()
    start = lines.index(table)
    row = next(line for line in lines[start + 2:] if line.split()[0] == name)
    left, right = row.split("|")
    return (right if at_speed else left).split()[0 if at_speed else 1:]


def test_what_a_fault_leaves_behind_counts_and_a_spike_is_judged_by_its_aftermath():
    """The deviation window runs from the fault's start to 1 s after its end: a spike's one sample
    cannot hide the estimate it knocks off, and an error that lingers after the fault counts."""
    t = np.arange(0, 10, DT)
    names = ("vx", "vy", "roll", "pitch", "road_bank", "road_grade")
    clean = {"time": t, **{f"plant.true_{n}": np.zeros_like(t) for n in names},
             **{f"estimator.{n}": np.zeros_like(t) for n in names},
             "estimator.input_fault": np.zeros_like(t), "estimator.input_implausible": np.zeros_like(t)}
    faulted = {k: v.copy() for k, v in clean.items()}
    faulted["estimator.vx"][(t > 4.0 + DT / 2) & (t < 4.8)] = 0.5  # after the spike's only sample
    spike = Fault("ax", "spike", 4.0, 1.0)
    assert fault_metrics(clean, faulted, (spike,))["deviation"]["vx"] == pytest.approx(0.5)
    lingering = {k: v.copy() for k, v in clean.items()}
    lingering["estimator.vy"][(t > 5.2) & (t < 5.6)] = 0.4  # after a 1 s fault ended at 5 s
    assert fault_metrics(clean, lingering, (Fault("ay", "bias", 4.0, 1.0),))["deviation"]["vy"] == pytest.approx(0.4)
    beyond = {k: v.copy() for k, v in clean.items()}
    beyond["estimator.vy"][t > 6.5] = 0.4  # more than 1 s after: recovery's business, not deviation's
    m = fault_metrics(clean, beyond, (Fault("ay", "bias", 4.0, 1.0),))
    assert m["deviation"]["vy"] == 0.0 and m["recovery_s"]["vy"] is None


def test_a_failed_fault_run_counts_as_a_failure_everywhere():
    t = np.arange(0, 10, DT)
    names = ("vx", "vy", "roll", "pitch", "road_bank", "road_grade")
    clean = {"time": t, **{f"plant.true_{n}": np.full_like(t, 20.0 if n == "vx" else 0.0) for n in names},
             **{f"estimator.{n}": np.full_like(t, 20.0 if n == "vx" else 0.0) for n in names},
             "estimator.input_fault": np.zeros_like(t), "estimator.input_implausible": np.zeros_like(t)}
    faulted = {k: v.copy() for k, v in clean.items()}
    faulted["estimator.input_fault"][t >= 4.0] = 1 << YAW
    fault = ["yaw_rate", "nan", 4.0, 1.0, None]
    good = {"run": "good", "rig": "M1", "noise_seed": 2, "faults": [fault], "error": None,
            "fault": fault_metrics(clean, faulted, (Fault(*fault),))}
    failed = {"run": "failed", "rig": "M1", "noise_seed": 2, "faults": [["ay", "nan", 4.0, 1.0, None]],
              "error": "TimeoutError: run exceeded 900 s"}
    text = summarize_faults([good, failed])
    assert _count_row(text, "per fault kind:", "nan") == ["2", "1", "1", "1", "1", "1/2"]
    # the failed run's window was measured by the good one (the plant runs alike): it is at speed
    assert _count_row(text, "per fault kind:", "nan", at_speed=True) == ["2", "1", "1", "1", "1", "1/2"]
    assert _count_row(text, "per input:", "ay") == ["1", "1", "0", "0", "0", "0/1"]
    assert "target fault.nan.not_flagged_within_0_s: 1 (limit 0) FAIL" in text


def test_frozen_faults_are_counted_at_speed_too():
    """The frozen target is "at speed": the summary also counts the stuck faults during which
    the car never went below 5 m/s (a wheel frozen while the car stops is not that case)."""
    t = np.arange(0, 10, DT)
    names = ("vx", "vy", "roll", "pitch", "road_bank", "road_grade")
    base = {"time": t, **{f"plant.true_{n}": np.zeros_like(t) for n in names},
            **{f"estimator.{n}": np.zeros_like(t) for n in names},
            "estimator.input_fault": np.zeros_like(t), "estimator.input_implausible": np.zeros_like(t)}
    rows = []
    for speed, flagged_at in ((15.0, 4.05), (15.0, None), (3.0, None)):
        clean = {k: v.copy() for k, v in base.items()}
        clean["plant.true_vx"][:] = speed
        faulted = {k: v.copy() for k, v in clean.items()}
        if flagged_at is not None:
            faulted["estimator.input_fault"][t >= flagged_at] = 1 << (YAW + FROZEN_SHIFT)
        fault = Fault("yaw_rate", "stuck", 4.0, 1.0)
        m = fault_metrics(clean, faulted, (fault,))
        assert m["min_speed_m_s"][fault.label()] == pytest.approx(speed)
        rows.append({"run": f"r{len(rows)}", "noise_seed": len(rows), "faults": [["yaw_rate", "stuck", 4.0, 1.0, None]],
                     "fault": m, "error": None})
    text = summarize_faults(rows)
    assert _count_row(text, "per fault kind:", "stuck") == ["3", "0", "3", "3", "1", "1/3"]
    assert _count_row(text, "per fault kind:", "stuck", at_speed=True) == ["2", "0", "2", "2", "1", "1/2"]
    assert "target fault.stuck_at_speed.not_flagged_within_0.3_s: 1 (limit 0) FAIL" in text


def test_the_shipped_fault_campaign():
    from vehicle_rigs.campaign import load_campaign
    from vehicle_rigs.evaluation_sets import VALIDATION

    c = load_campaign(SHIPPED_CAMPAIGNS / "faults.toml")
    assert len(c.runs) == 3 * 2 * (1 + 15 * 11 + 3)  # 3 rigs x (catalogue + 1 world) x (clean + faults)
    assert len({r.digest("x") for r in c.runs}) == len(c.runs)
    assert {len(r.faults or ()) for r in c.runs} == {0, 1, 2}
    assert c.set_name == "validation"
    assert {r.noise_seed for r in c.runs if r.world_seed is None} == {VALIDATION.sensor_seeds[0]}
    assert {r.world_seed for r in c.runs if r.world_seed is not None} == {VALIDATION.world_seeds[0]}


def test_a_campaign_file_runs_on_another_evaluation_set():
    """``load_campaign(path, "report")`` (the CLI's ``--set report``): the same grid on the report
    set's first noise seed, which no other set uses; an unknown set is an error naming the file."""
    from vehicle_rigs.campaign import load_campaign
    from vehicle_rigs.evaluation_sets import TUNING, VALIDATION, report_set

    path = SHIPPED_CAMPAIGNS / "faults.toml"
    own, report = load_campaign(path), load_campaign(path, "report")
    assert report.set_name == "report" and len(report.runs) == len(own.runs)
    seeds = {r.noise_seed for r in report.runs if r.world_seed is None}
    assert seeds == {report_set().sensor_seeds[0]}
    assert {r.world_seed for r in report.runs if r.world_seed is not None} == {report_set().world_seeds[0]}
    assert not seeds & set(TUNING.sensor_seeds + VALIDATION.sensor_seeds)
    assert not {r.digest("x") for r in report.runs} & {r.digest("x") for r in own.runs}
    with pytest.raises(ValueError, match="faults.toml"):
        load_campaign(path, "holdout")


def test_a_faulted_run_through_the_fmus(fmu_dir):
    """As the campaign runs it: the master corrupts the estimator FMU's yaw-rate input; the row
    carries the metrics against the clean run (computed in the same worker)."""
    from vehicle_rigs.campaign import FMU_FILES, RunSpec, execute_run, fmu_digest

    fmus = {n: (fmu_dir / n).read_bytes() for n in FMU_FILES}
    digest = fmu_digest(fmu_dir)
    spec = RunSpec("M3", noise_seed=2, duration_s=10.0, faults=(("yaw_rate", "stuck", 7.0, 1.0, None),))
    row = execute_run(spec, fmus, digest)
    assert row["error"] is None, row.get("traceback")
    m = row["fault"]
    assert m["latency_s"]["yaw_rate:stuck@7+1"] <= 0.3
    assert not m["flags_before_fault"] and row["flagged_samples"] == 0
    assert all(math.isfinite(v) for v in m["deviation"].values())
    assert m["deviation"]["vy"] < 0.6  # 6.4 m/s when the frozen value was used


def test_flagged_inputs_names_every_bit_that_was_set():
    from vehicle_rigs.fault_injection import flagged_inputs

    ax, wheel = INPUT_NAMES.index("ax"), INPUT_NAMES.index("omega_fl")
    fault = np.array([0, 1 << ax, 0, 1 << (wheel + FROZEN_SHIFT)])
    implausible = np.array([1 << YAW, 0, 0, 0])
    assert flagged_inputs(fault, implausible) == ["ax", "yaw_rate", "omega_fl"]
    assert flagged_inputs(np.zeros(3), None) == [] and flagged_inputs(np.zeros(0), np.zeros(0)) == []


def test_a_clean_campaign_lists_its_runs_with_flags():
    """In a campaign without faults every flag is either a false alarm or a real excess (a wheel
    spinning beyond the sensor's range): the summary counts those runs and names the inputs."""
    from vehicle_rigs.campaign import Campaign, summarize

    rows = [{"run": "M1_a", "rig": "M1", "error": None, "signals": [], "flagged_samples": 0, "flagged_inputs": []},
            {"run": "M7_b", "rig": "M7", "error": None, "signals": [], "flagged_samples": 120,
             "flagged_inputs": ["omega_fl", "omega_fr"]}]
    text = summarize(rows, Campaign("c", "validation", ()))
    assert "clean runs with an input flagged (input_fault or input_implausible): 1 of 2" in text
    assert "M7_b: 120 samples, omega_fl, omega_fr" in text
