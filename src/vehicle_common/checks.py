"""Parameter range checks of every parameter dataclass (the estimator's gains, the plant's
vehicle, tire, sensor and driver parameters)."""

from __future__ import annotations

import math
from collections.abc import Iterable

__all__ = ["check_ranges"]


def check_ranges(obj: object, ranges: Iterable[tuple[str, float, float]], what: str, prefix: str = "") -> None:
    """Raise ``ValueError`` naming the first field of ``obj`` outside its closed range.

    ``ranges`` holds (field name, low, high); the message reads
    ``"<what> <prefix><name>=<value> outside allowed range [low, high]"``, so a user sees the exact
    FMU parameter name (``prefix``) and what it may be.
    """
    for name, low, high in ranges:
        value = getattr(obj, name)
        if not isinstance(value, (int, float)) or not math.isfinite(value) or not (low <= value <= high):
            raise ValueError(f"{what} {prefix}{name}={value!r} outside allowed range [{low}, {high}]")
