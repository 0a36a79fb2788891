"""Road description along the travelled distance: bank, grade and friction coefficient.

Each quantity is a piecewise-linear function of the distance s [m] the car has travelled along its
path, held constant beyond the first and last breakpoint. Profiles are written as text so that a
rig can carry them as SSP/FMI String parameters:

    "s0:v0, s1:v1, ..."      e.g. bank "0:0.026, 40:0.026, 80:0.262"

A single number ("0.4") is a constant profile.

Sign conventions: bank in the roll sense, positive when the road's left edge is
higher; grade positive uphill; mu is the tire-road peak friction coefficient.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

__all__ = ["Profile", "Road", "gravity_in_road_frame", "GRAVITY_M_S2"]

GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True)
class Profile:
    """A piecewise-linear function of distance; ``distances_m`` strictly increasing."""

    distances_m: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.distances_m) == 0 or len(self.distances_m) != len(self.values):
            raise ValueError("profile needs as many distances as values, at least one")
        if any(not math.isfinite(v) for v in self.distances_m + self.values):
            raise ValueError("profile breakpoints must be finite")
        if any(b <= a for a, b in zip(self.distances_m, self.distances_m[1:])):
            raise ValueError(f"profile distances must be strictly increasing: {self.distances_m}")

    @classmethod
    def constant(cls, value: float) -> Profile:
        return cls((0.0,), (float(value),))

    @classmethod
    def parse(cls, text: str, name: str = "profile") -> Profile:
        """Parse ``"s0:v0, s1:v1, ..."`` or a single number."""
        text = text.strip()
        try:
            if ":" not in text:
                return cls.constant(float(text))
            pairs = [item.split(":") for item in text.replace(";", ",").split(",") if item.strip()]
            distances = tuple(float(p[0]) for p in pairs)
            values = tuple(float(p[1]) for p in pairs)
            if any(len(p) != 2 for p in pairs):
                raise ValueError("each breakpoint is 'distance:value'")
            return cls(distances, values)
        except (ValueError, IndexError) as error:
            raise ValueError(f"{name}: cannot parse profile {text!r}: {error}") from None

    def value_and_slope(self, s: float) -> tuple[float, float]:
        """(value, d value / ds) at distance ``s``."""
        d, v = self.distances_m, self.values
        if s <= d[0]:
            return v[0], 0.0
        if s >= d[-1]:
            return v[-1], 0.0
        i = bisect.bisect_right(d, s)
        slope = (v[i] - v[i - 1]) / (d[i] - d[i - 1])
        return v[i - 1] + slope * (s - d[i - 1]), slope

    def __call__(self, s: float) -> float:
        return self.value_and_slope(s)[0]

    def to_text(self) -> str:
        return ", ".join(f"{s:g}:{v:g}" for s, v in zip(self.distances_m, self.values))


@dataclass(frozen=True)
class Road:
    """Bank [rad], grade [rad] and friction [-] profiles along the travelled distance; ``mu_right``,
    if given, is the friction under the right-hand wheels (a μ-split road), ``mu`` then the left's.
    A crowned road is a bank: on the right half of a road with a 2 % cross slope the left edge is
    higher, bank = atan(0.02)."""

    bank: Profile = Profile.constant(0.0)
    grade: Profile = Profile.constant(0.0)
    mu: Profile = Profile.constant(1.0)
    mu_right: Profile | None = None

    def __post_init__(self) -> None:
        if any(abs(b) >= math.radians(45.0) for b in self.bank.values):
            raise ValueError("road bank must stay within ±45° (±0.785 rad)")
        if any(abs(g) >= math.radians(45.0) for g in self.grade.values):
            raise ValueError("road grade must stay within ±45° (±0.785 rad)")
        for name, profile in (("mu", self.mu), ("mu_right", self.mu_right)):
            if profile is not None and any(not (0.01 <= m <= 2.0) for m in profile.values):
                raise ValueError(f"road {name} must stay within [0.01, 2.0]")

    @classmethod
    def from_text(cls, bank: str = "0", grade: str = "0", mu: str = "1.0", mu_right: str = "") -> Road:
        """From the profile texts of the plant FMU's parameters; an empty ``mu_right``: as ``mu``."""
        return cls(
            Profile.parse(bank, "road_bank_profile"),
            Profile.parse(grade, "road_grade_profile"),
            Profile.parse(mu, "road_mu_profile"),
            Profile.parse(mu_right, "road_mu_right_profile") if mu_right.strip() else None,
        )


def gravity_in_road_frame(bank: float, grade: float, g: float = GRAVITY_M_S2) -> tuple[float, float, float]:
    """Gravity (gx, gy, gz) [m/s²] in the road-plane vehicle frame (x along heading, z road normal).

    The frame is the world frame turned by the grade (nose up on an uphill, i.e. -grade about y) and
    then by the bank (+bank about x), so gravity (0, 0, -g) becomes
    ``(-g sin grade, -g cos grade sin bank, -g cos grade cos bank)``: an uphill pulls the car back,
    a road whose left edge is higher pulls it to the right.
    """
    cg = math.cos(grade)
    return -g * math.sin(grade), -g * cg * math.sin(bank), -g * cg * math.cos(bank)
