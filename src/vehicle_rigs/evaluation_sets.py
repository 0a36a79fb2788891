"""The evaluation protocol's three sets, defined here and nowhere else.

- **tuning**: the noise seeds and world draws defaults are chosen on;
- **validation**: disjoint from it, used to accept or reject a change;
- **report**: disjoint from both, drawn from ``REPORT_SEED`` (a campaign file may name another), used
  for nothing but the report. A change kept because the report set improved makes that report set
  a validation set: then change ``REPORT_SEED`` and say so in the change.

Each set names the sensor-noise seeds of the catalogue rigs (``sensor_seeds``) and the seeds of
the world draws (``world_seeds``: vehicle, tire family, sensor imperfections, data-sheet
errors, start and road, see ``vehicle_rigs.worlds``). Seed 1 is the seed the catalogue was tuned
on; seeds 2–4 have always been used to accept design changes, so they are validation seeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["EvaluationSet", "TUNING", "VALIDATION", "REPORT_SEED", "report_set", "evaluation_set", "SET_NAMES"]

REPORT_SEED = 20261225  # this release's report draw; change it (and say so) once a report figure chose anything
_REPORT_RANGE = (1_000_000, 2**31 - 1)  # report seeds are drawn from here: disjoint from the others by range


@dataclass(frozen=True)
class EvaluationSet:
    name: str
    sensor_seeds: tuple[int, ...]
    world_seeds: tuple[int, ...]
    purpose: str

    def describe(self) -> str:
        return (f"{self.name} set (sensor seeds {', '.join(map(str, self.sensor_seeds))}; "
                f"{len(self.world_seeds)} world draws): {self.purpose}")


TUNING = EvaluationSet("tuning", (1,), tuple(range(100, 120)), "defaults are chosen on it")
VALIDATION = EvaluationSet("validation", (2, 3, 4), tuple(range(200, 220)), "changes are accepted or rejected on it")


def report_set(seed: int = REPORT_SEED, sensor_draws: int = 3, world_draws: int = 20) -> EvaluationSet:
    """The report set drawn from ``seed``: seeds from a range no other set uses."""
    rng = np.random.Generator(np.random.PCG64(seed))
    drawn: list[int] = []
    while len(drawn) < sensor_draws + world_draws:
        s = int(rng.integers(*_REPORT_RANGE))
        if s not in drawn:
            drawn.append(s)
    seeds = tuple(drawn)
    return EvaluationSet("report", seeds[:sensor_draws], seeds[sensor_draws:],
                         f"drawn from seed {seed}; reported, never used to choose anything")


SET_NAMES = ("tuning", "validation", "report")


def evaluation_set(name: str, report_seed: int = REPORT_SEED) -> EvaluationSet:
    """The set called ``name`` (``tuning``, ``validation`` or ``report``)."""
    if name == "tuning":
        return TUNING
    if name == "validation":
        return VALIDATION
    if name == "report":
        return report_set(report_seed)
    raise ValueError(f"unknown evaluation set {name!r}; choose one of {', '.join(SET_NAMES)}")
