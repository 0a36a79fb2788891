"""The real-time pacer on a simulated clock (analytic cases), and a paced rig run end to end."""

from __future__ import annotations

import pytest

from vehicle_rigs.realtime import RealtimePacer


class FakeClock:
    """A wall clock that only moves when the code under test sleeps, spins or 'works'."""

    def __init__(self) -> None:
        self.now = 100.0
        self.slept: list[float] = []

    def __call__(self) -> float:
        self.now += 1e-6  # reading the clock takes a microsecond (so spinning ends)
        return self.now

    def sleep(self, seconds: float) -> None:
        self.slept.append(seconds)
        self.now += seconds


def test_steps_are_released_on_an_absolute_schedule_and_late_ones_count_as_misses():
    clock = FakeClock()
    pacer = RealtimePacer(0.005, clock=clock, sleep=clock.sleep)
    work = [0.001, 0.001, 0.007, 0.001, 0.001]  # step 2 overruns its 5 ms
    releases = []
    for k, busy in enumerate(work):
        pacer.wait(k)
        releases.append(clock.now)
        clock.now += busy
        pacer.done(k)
    start = releases[0]
    # steps 1, 2 start on their release; 3 starts late (step 2 ran 7 ms); 4 is back on schedule
    assert releases[1] == pytest.approx(start + 0.005, abs=1e-5)
    assert releases[2] == pytest.approx(start + 0.010, abs=1e-5)
    assert releases[3] == pytest.approx(start + 0.017, abs=1e-5)
    assert releases[4] == pytest.approx(start + 0.020, abs=1e-5)
    report = pacer.report()
    assert report.steps == 5 and report.deadline_misses == 1 and report.worst_step == 2
    assert report.max_s == pytest.approx(0.007, abs=1e-5)
    assert report.median_s == pytest.approx(0.001, abs=1e-5)
    assert "deadline misses 1" in report.format()


def test_invalid_period_is_refused():
    with pytest.raises(ValueError, match="period"):
        RealtimePacer(0.0)


def test_a_paced_rig_reports_every_step(fmu_dir, tmp_path):
    from vehicle_rigs.ssp_master import load_rig, pack_rig, run_rig
    from vehicle_rigs.ssp_sources import RIG_SOURCES

    rig = load_rig(pack_rig(RIG_SOURCES / "M2", fmu_dir, tmp_path / "M2.ssp"))
    rig.stop_time = rig.start_time + 0.5
    pacer = RealtimePacer(rig.step_size)
    result = run_rig(rig, pacer=pacer)
    report = pacer.report()
    assert report.steps == len(result["time"]) - 1 == 100
    assert 0.0 < report.median_s <= report.p99_s <= report.max_s  # no timing threshold: a shared machine
