"""Pacing a rig to the wall clock, as a HIL bench runs it, and what that costs per step.

A real-time run releases communication step k at ``t0 + k·h`` of the wall clock (absolute
schedule: lateness never accumulates) and must finish it before the next release. For each step
``RealtimePacer`` records

- **latency**: from the step's release to the end of its work (exchange, every doStep, recording)
  — what a HIL loop sees, release jitter included;
- a **deadline miss** when the work ends after the next release (latency > h); a late step starts
  the next one late, but the schedule is not shifted: the following releases stay where they were.

Waiting sleeps until shortly before the release and spins the rest (``time.sleep`` overshoots by
tens of microseconds on Linux; a 5 ms period tolerates that, a HIL bench's scheduler would not).

``prepare()`` (before the first step) collects garbage and freezes the objects that exist then
(``gc.freeze``), as real-time Python hosts do: a full collection over the FMUs' objects took a few
milliseconds inside a step otherwise; ``finish()`` unfreezes them.
"""

from __future__ import annotations

import gc
import math
import time
from dataclasses import dataclass

__all__ = ["RealtimePacer", "RealtimeReport"]

_SPIN_S = 3e-4  # spin (not sleep) this close to a release


@dataclass(frozen=True)
class RealtimeReport:
    """Per-step latency statistics of a paced run [s]."""

    period_s: float
    steps: int
    median_s: float
    p99_s: float
    max_s: float
    deadline_misses: int
    worst_step: int

    def format(self) -> str:
        ms = 1e3
        return (f"real time at {1.0 / self.period_s:.0f} Hz over {self.steps * self.period_s:.1f} s "
                f"({self.steps} steps): latency median {self.median_s * ms:.3f} ms, p99 {self.p99_s * ms:.3f} ms, "
                f"max {self.max_s * ms:.3f} ms (step {self.worst_step}); deadline misses {self.deadline_misses} "
                f"(deadline {self.period_s * ms:.1f} ms)")


class RealtimePacer:
    """``wait(k)`` before step k's work, ``done(k)`` after it; ``report()`` at the end."""

    def __init__(self, period_s: float, clock=time.perf_counter, sleep=time.sleep) -> None:
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ValueError(f"period {period_s!r} s must be positive")
        self.period_s = period_s
        self.clock = clock
        self.sleep = sleep
        self.reset()

    def reset(self) -> None:
        self.start: float | None = None
        self.latencies: list[float] = []

    def prepare(self) -> None:
        """Before the paced loop: collect, then freeze what exists (no full collection mid-run)."""
        gc.collect()
        gc.freeze()

    def finish(self) -> None:
        gc.unfreeze()

    def release_time(self, k: int) -> float:
        return self.start + k * self.period_s

    def wait(self, k: int) -> None:
        """Block until step ``k``'s release (the first call starts the schedule)."""
        now = self.clock()
        if self.start is None:
            self.start = now
            return
        release = self.release_time(k)
        if release - now > _SPIN_S:
            self.sleep(release - now - _SPIN_S)
        while self.clock() < release:
            pass

    def done(self, k: int) -> None:
        self.latencies.append(self.clock() - self.release_time(k))

    def report(self) -> RealtimeReport:
        values = sorted(self.latencies)
        n = len(values)
        if n == 0:
            return RealtimeReport(self.period_s, 0, 0.0, 0.0, 0.0, 0, -1)
        worst = max(range(n), key=self.latencies.__getitem__)
        return RealtimeReport(
            period_s=self.period_s, steps=n, median_s=values[n // 2],
            p99_s=values[min(n - 1, math.ceil(0.99 * n) - 1)], max_s=values[-1],
            deadline_misses=sum(latency > self.period_s for latency in self.latencies), worst_step=worst)
