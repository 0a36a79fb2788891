"""The plant's GNSS receiver: the speed over ground, the course, the vertical velocity and, with two
antennas, the heading, as a receiver reports them.

Frames. The receiver's earth frame is ISO 8855's with its X axis pointing north and Y west (Z up,
right-handed), so the yaw angle ψ turns counter-clockwise from north, and a course clockwise from
north is χ = −atan2(V_Y, V_X) in [0, 2π). The plant's own frame has X along the car's initial
heading, which points ``initial_course_rad`` clockwise from north: ψ = ψ_plant − χ_0.

The antenna sits at r = (x, y, z) from the COG in body axes; its velocity is the COG's plus
ω × r = (q z − r y, r x − p z, p y − q x); the component along the car, which climbs the grade γ,
is cos γ of it horizontally, and the horizontal part is turned into the earth frame by ψ.
Its vertical velocity is the car's along the road, v_x sin γ with γ the grade (positive uphill,
the car's velocity lying in the road plane), plus the lever arm's p y − q x.

Errors. The receiver's north and west velocity errors are first-order Gauss–Markov processes of
σ ``horizontal_velocity_std_m_s`` and correlation time ``velocity_error_correlation_s`` (0: white),
the vertical one likewise with ``vertical_velocity_std_m_s``; speed and course follow from the noisy
components (so the course's error is σ / v: a standing car's course is noise). A multipath episode
adds a velocity jump of ``multipath_jump_m_s`` in a random horizontal direction for
``multipath_duration_s``, starting at a rate of ``multipath_rate_per_s``. The dual-antenna heading
(when ``heading_std_rad`` > 0) is ψ turned clockwise from north with white noise of that σ.

Timing. A solution is fixed every 1 / ``rate_hz`` from t = 0 and arrives ``latency_s`` later; the
outputs hold the latest arrived solution, and ``gnss_solution_count`` counts the arrived ones
(0 before the first). In an outage (``outages``: (start, duration) pairs [s]) no solution is fixed:
the counter stops and the values hold.

Random numbers come from the receiver's own ``numpy.random.Generator(PCG64(seed))``, so a world's
other draws stay the same whether it has a receiver or not.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from vehicle_common.checks import check_ranges

__all__ = ["GnssParameters", "GnssReceiver", "GNSS_OUTPUTS", "course_from_north", "outages_from_text",
           "outages_text"]

# The receiver's outputs, as the estimator's inputs name them
GNSS_OUTPUTS = ("gnss_speed", "gnss_course", "gnss_vertical_velocity", "gnss_speed_accuracy",
                "gnss_solution_count", "gnss_heading", "gnss_heading_accuracy")


def outages_from_text(text: str) -> tuple[tuple[float, float], ...]:
    """``"start:duration, ..."`` [s] (the FMU's ``gnss_outages``) as (start, duration) pairs."""
    pairs = []
    for item in text.replace(";", ",").split(","):
        if item.strip():
            start, _, duration = item.partition(":")
            try:
                pairs.append((float(start), float(duration)))
            except ValueError:
                raise ValueError(f"GNSS outage {item.strip()!r}: write start:duration in seconds") from None
    return tuple(pairs)


def outages_text(outages: tuple[tuple[float, float], ...]) -> str:
    """``outages_from_text``'s inverse."""
    return ", ".join(f"{start:g}:{duration:g}" for start, duration in outages)


def course_from_north(v_north: float, v_west: float) -> float:
    """The course [rad], clockwise from north in [0, 2π), of an earth-frame velocity (X north, Y west)."""
    course = -math.atan2(v_west, v_north)
    return course + 2.0 * math.pi if course < 0.0 else course


@dataclass(frozen=True)
class GnssParameters:
    """A GNSS receiver (defaults: a single-antenna automotive receiver at 10 Hz)."""

    enabled: bool = False  # False: no receiver (the outputs stay 0, the counter 0)
    seed: int = 1
    rate_hz: float = 10.0
    latency_s: float = 0.1  # a solution's age when it arrives
    horizontal_velocity_std_m_s: float = 0.05  # each horizontal axis, 1σ
    vertical_velocity_std_m_s: float = 0.1
    velocity_error_correlation_s: float = 0.0  # Gauss–Markov time constant of the errors (0: white)
    reports_accuracy: bool = True  # False: gnss_speed_accuracy is 0 (many logs have none)
    antenna_position_x_m: float = 0.0  # from the COG, body axes
    antenna_position_y_m: float = 0.0
    antenna_position_z_m: float = 0.0
    heading_std_rad: float = 0.0  # dual-antenna heading's 1σ (0: a single antenna, no heading)
    multipath_rate_per_s: float = 0.0
    multipath_jump_m_s: float = 1.0
    multipath_duration_s: float = 1.0
    outages: tuple[tuple[float, float], ...] = ()  # (start, duration) [s]
    initial_course_rad: float = 0.0  # the car's initial heading, clockwise from north

    RANGES = (("rate_hz", 0.1, 100.0), ("latency_s", 0.0, 5.0), ("horizontal_velocity_std_m_s", 0.0, 10.0),
              ("vertical_velocity_std_m_s", 0.0, 10.0), ("velocity_error_correlation_s", 0.0, 1000.0),
              ("antenna_position_x_m", -10.0, 10.0), ("antenna_position_y_m", -5.0, 5.0),
              ("antenna_position_z_m", -5.0, 5.0), ("heading_std_rad", 0.0, 1.0),
              ("multipath_rate_per_s", 0.0, 10.0), ("multipath_jump_m_s", 0.0, 100.0),
              ("multipath_duration_s", 0.0, 100.0), ("initial_course_rad", -7.0, 7.0))

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "GNSS receiver")
        for start, duration in self.outages:
            if not (math.isfinite(start) and math.isfinite(duration) and duration >= 0.0):
                raise ValueError(f"GNSS outage ({start}, {duration}): start and a duration >= 0 [s]")


class GnssReceiver:
    """``reset()``, then ``step(time, vx, vy, yaw_rate, heading, grade)`` every plant step: the
    outputs (``GNSS_OUTPUTS``) at ``time`` [s] from the car's truth at that time."""

    def __init__(self, params: GnssParameters) -> None:
        self.params = params
        self.reset()

    def reset(self) -> None:
        p = self.params
        self.rng = np.random.Generator(np.random.PCG64(p.seed))
        self.fixes = 0  # solutions fixed (or skipped in an outage) so far: the next is at fixes / rate
        self.pending: deque[tuple[float, dict[str, float]]] = deque()  # (arrival time, solution)
        self.error = [0.0, 0.0, 0.0]  # north, west, up velocity errors [m/s]
        self.multipath_until_s = -math.inf
        self.multipath = (0.0, 0.0)
        self.count = 0
        self.outputs = dict.fromkeys(GNSS_OUTPUTS, 0.0)

    def in_outage(self, time: float) -> bool:
        return any(start <= time < start + duration for start, duration in self.params.outages)

    def step(self, time: float, vx: float, vy: float, yaw_rate: float, heading: float,
             grade: float, roll_rate: float = 0.0, pitch_rate: float = 0.0) -> dict[str, float]:
        """The receiver's outputs at ``time`` (body-axis v_x, v_y [m/s], yaw rate [rad/s], the
        plant's yaw angle from the initial heading, counter-clockwise, and the road grade [rad]; the
        body's roll and pitch rates [rad/s] for the antenna's lever arm)."""
        p = self.params
        if not p.enabled:
            return dict(self.outputs)
        heading -= p.initial_course_rad  # from north
        period = 1.0 / p.rate_hz
        while self.fixes / p.rate_hz <= time + 1e-9:
            fix_s = self.fixes / p.rate_hz  # no accumulated rounding: the grid stays on its times
            self.fixes += 1
            if self.in_outage(fix_s):
                continue
            self.pending.append((fix_s + p.latency_s, self._solution(fix_s, (vx, vy, yaw_rate, roll_rate, pitch_rate),
                                                                     heading, grade, period)))
        while self.pending and self.pending[0][0] <= time + 1e-9:
            self.outputs = self.pending.popleft()[1]
            self.count += 1
            self.outputs["gnss_solution_count"] = float(self.count)
        return dict(self.outputs)

    def _solution(self, fix_s: float, motion: tuple[float, float, float, float, float], heading: float, grade: float,
                  period: float) -> dict[str, float]:
        p = self.params
        rng = self.rng
        vx, vy, yaw_rate, roll_rate, pitch_rate = motion
        x, y, z = p.antenna_position_x_m, p.antenna_position_y_m, p.antenna_position_z_m
        # the antenna's velocity: the COG's plus ω × r; along the car it is inclined by the grade,
        # so its horizontal part is cos γ of it; turned into the earth frame by ψ
        ax_body = (vx + pitch_rate * z - yaw_rate * y) * math.cos(grade)
        ay_body = vy + yaw_rate * x - roll_rate * z
        c, s = math.cos(heading), math.sin(heading)
        v_north, v_west = c * ax_body - s * ay_body, s * ax_body + c * ay_body
        v_up = vx * math.sin(grade) + roll_rate * y - pitch_rate * x
        # Gauss–Markov errors (white when the correlation time is 0)
        tau = p.velocity_error_correlation_s
        keep = math.exp(-period / tau) if tau > 0.0 else 0.0
        fresh = math.sqrt(1.0 - keep * keep)
        stds = (p.horizontal_velocity_std_m_s, p.horizontal_velocity_std_m_s, p.vertical_velocity_std_m_s)
        draws = rng.standard_normal(3)
        self.error = [keep * e + fresh * std * n for e, std, n in zip(self.error, stds, draws)]
        # multipath: a jump in a random horizontal direction while an episode lasts
        start, direction = rng.random(), rng.uniform(0.0, 2.0 * math.pi)
        if fix_s >= self.multipath_until_s and start < p.multipath_rate_per_s * period:
            self.multipath_until_s = fix_s + p.multipath_duration_s
            self.multipath = (p.multipath_jump_m_s * math.cos(direction), p.multipath_jump_m_s * math.sin(direction))
        jump = self.multipath if fix_s < self.multipath_until_s else (0.0, 0.0)
        north = v_north + self.error[0] + jump[0]
        west = v_west + self.error[1] + jump[1]
        heading_noise = rng.standard_normal()
        solution = {
            "gnss_speed": math.hypot(north, west),
            "gnss_course": course_from_north(north, west),
            "gnss_vertical_velocity": v_up + self.error[2],
            "gnss_speed_accuracy": p.horizontal_velocity_std_m_s if p.reports_accuracy else 0.0,
            "gnss_solution_count": 0.0,
            "gnss_heading": 0.0,
            "gnss_heading_accuracy": 0.0,
        }
        if p.heading_std_rad > 0.0:
            solution["gnss_heading"] = (-heading + p.heading_std_rad * heading_noise) % (2.0 * math.pi)
            solution["gnss_heading_accuracy"] = p.heading_std_rad
        return solution
