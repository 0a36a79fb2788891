"""Scoring of a rig run and regression checks against thresholds.

Per estimated signal (the outputs ``vehicle_estimator.interface`` marks ``scored_as="signal"``, each
against its truth connector): NRMS (thesis Eq. 4-22: RMS of truth − estimate over max |truth|, in
%), RMS and maximum absolute error in the signal's unit (angles reported in degrees). Mass: final
error in % and the convergence time, the first instant after which |m̂ − m|/m stays within a band
(3 % by default; a benchmark whose target is tighter passes its own band). Bank and grade:
the mean absolute error in degrees over the steady sections (the truth constant for ≥ 1 s, the
first second of each excluded) and the settle time: how long after the truth last changed (for
M9, when the ramp ends and the grade becomes constant — the thesis's "the constant road grade is
identified in 1.2 s") until the estimate stays within 0.5°.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from vehicle_estimator.interface import OUTPUTS

__all__ = ["SignalScore", "RigScore", "score", "format_scores", "check_thresholds", "PAIRS",
           "mass_convergence_time", "METRIC_NAMES", "REQUIRED_COLUMNS", "excitation_floor"]

# estimate connector → (truth connector, reported unit, scale to the reported unit): angles in degrees.
PAIRS = {s.name: (s.truth, "deg", math.degrees(1.0)) if s.unit == "rad" else (s.truth, s.unit, 1.0)
         for s in OUTPUTS if s.scored_as == "signal"}
CONVERGENCE_BAND = 0.03  # the default band of the convergence time
ANGLE_BAND_DEG = 0.5


@dataclass
class SignalScore:
    signal: str
    nrms_percent: float
    rms: float
    max_abs: float
    unit: str


@dataclass
class RigScore:
    rig: str
    signals: list[SignalScore]
    mass_true_kg: float
    mass_final_kg: float
    mass_error_percent: float
    mass_convergence_s: float | None  # within mass_convergence_band_percent from then on
    bank_steady_error_deg: float | None
    bank_settle_s: float | None
    grade_steady_error_deg: float | None
    grade_settle_s: float | None
    mass_convergence_band_percent: float = 100.0 * CONVERGENCE_BAND

    def as_dict(self) -> dict:
        return asdict(self)

    def metric(self, name: str) -> float | None:
        """A metric by name: ``<signal>.nrms_percent`` etc., or a RigScore field."""
        if "." in name:
            signal, field = name.split(".", 1)
            for s in self.signals:
                if s.signal == signal:
                    return getattr(s, field)
            raise KeyError(f"no signal {signal!r} in the score of {self.rig}")
        return getattr(self, name)


# Every metric a RigScore has by name (``RigScore.metric``): per signal its NRMS, RMS and largest
# error, and the scalar figures.
METRIC_NAMES = tuple(f"{signal}.{field}" for signal in PAIRS for field in ("nrms_percent", "rms", "max_abs")) + (
    "mass_final_kg", "mass_error_percent", "mass_convergence_s", "bank_steady_error_deg", "bank_settle_s",
    "grade_steady_error_deg", "grade_settle_s")
# The columns of a recorded run that ``score`` reads.
REQUIRED_COLUMNS = ("time", *(f"plant.{truth}" for truth, _, _ in PAIRS.values()), *(f"estimator.{e}" for e in PAIRS),
                    "plant.true_mass", "estimator.mass", "plant.true_road_bank", "estimator.road_bank",
                    "plant.true_road_grade", "estimator.road_grade")


def excitation_floor(signal: str) -> float:
    """Below this peak of its truth (in the reported unit) a signal is scored by its RMS error,
    not its NRMS: a near-zero denominator makes NRMS say nothing (v_y on a straight line)."""
    if signal == "vy":
        return 0.5  # m/s
    if signal == "roll":
        return 1.0  # deg
    if signal == "pitch":
        return 0.5  # deg
    if signal[:3] in ("fx_", "fy_", "fz_"):
        return 1000.0  # N
    return 0.0


def _nrms(truth: np.ndarray, estimate: np.ndarray) -> float:
    peak = float(np.max(np.abs(truth)))
    return 100.0 * float(np.sqrt(np.mean((truth - estimate) ** 2))) / peak if peak > 0.0 else math.nan


def _steady_and_settle(t: np.ndarray, truth: np.ndarray, estimate: np.ndarray) -> tuple[float | None, float | None]:
    """(mean |error| [deg] over steady sections, seconds after the truth's last change until the
    error stays within 0.5° — None if it never does)."""
    dt = float(t[1] - t[0])
    index = np.arange(len(t))
    changing = np.abs(np.diff(truth, prepend=truth[0])) > 1e-9
    last_change = np.maximum.accumulate(np.where(changing, index, -10**9))
    steady = (index - last_change) * dt >= 1.0
    error_deg = np.degrees(np.abs(estimate - truth))
    steady_error = float(np.mean(error_deg[steady])) if steady.any() else None
    reference = int(np.nonzero(changing)[0][-1]) if changing.any() else 0
    outside = np.nonzero(error_deg[reference:] > ANGLE_BAND_DEG)[0]
    if len(outside) == 0:
        return steady_error, 0.0
    if outside[-1] + reference == len(t) - 1:
        return steady_error, None
    return steady_error, float((outside[-1] + 1) * dt)


def mass_convergence_time(t: np.ndarray, mass_estimate: np.ndarray, mass_true: float,
                          band: float = CONVERGENCE_BAND) -> float | None:
    """The first time [s] after which |m̂ − m| / m stays within ``band`` (None: not by the end)."""
    outside = np.nonzero(np.abs(mass_estimate - mass_true) / mass_true > band)[0]
    if len(outside) == 0:
        return 0.0
    return None if outside[-1] == len(t) - 1 else float(t[outside[-1] + 1])


def score(rig: str, result: dict[str, np.ndarray], mass_band: float = CONVERGENCE_BAND) -> RigScore:
    """Score one rig run (``result``: ``plant.<truth>``, ``estimator.<output>`` and ``time``);
    ``mass_band`` is the relative band of the mass convergence time."""
    t = result["time"]
    signals = []
    for est, (truth, unit, scale) in PAIRS.items():
        x = result[f"plant.{truth}"]
        y = result[f"estimator.{est}"]
        err = (x - y) * scale
        signals.append(SignalScore(est, _nrms(x, y), float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err))),
                                   unit))
    m_true = float(result["plant.true_mass"][-1])
    m_est = result["estimator.mass"]
    rel = np.abs(m_est - m_true) / m_true
    convergence = mass_convergence_time(t, m_est, m_true, mass_band)
    bank_err, bank_settle = _steady_and_settle(t, result["plant.true_road_bank"], result["estimator.road_bank"])
    grade_err, grade_settle = _steady_and_settle(t, result["plant.true_road_grade"], result["estimator.road_grade"])
    return RigScore(rig, signals, m_true, float(m_est[-1]), 100.0 * float(rel[-1]), convergence,
                    bank_err, bank_settle, grade_err, grade_settle, 100.0 * mass_band)


def _fmt(value: float | None, digits: int = 2) -> str:
    return "—" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def format_scores(scores: list[RigScore]) -> str:
    lines = []
    for s in scores:
        lines.append(f"{s.rig}")
        lines.append(f"  {'signal':<8} {'NRMS %':>8} {'RMS':>10} {'max':>10}  unit")
        for sig in s.signals:
            lines.append(f"  {sig.signal:<8} {_fmt(sig.nrms_percent):>8} {_fmt(sig.rms, 3):>10} "
                         f"{_fmt(sig.max_abs, 3):>10}  {sig.unit}")
        lines.append(f"  mass: {s.mass_final_kg:.0f} kg (true {s.mass_true_kg:.0f}), error "
                     f"{s.mass_error_percent:.2f} %, within {s.mass_convergence_band_percent:g} % from "
                     f"{_fmt(s.mass_convergence_s)} s")
        lines.append(f"  bank: steady error {_fmt(s.bank_steady_error_deg)} deg, within 0.5 deg after "
                     f"{_fmt(s.bank_settle_s)} s;  grade: steady error {_fmt(s.grade_steady_error_deg)} deg, "
                     f"within 0.5 deg after {_fmt(s.grade_settle_s)} s")
    return "\n".join(lines)


def write_json(scores: list[RigScore], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps([s.as_dict() for s in scores], indent=2))
    return path


def check_thresholds(scores: list[RigScore], thresholds: dict) -> tuple[int, list[str]]:
    """(comparisons made, misses as messages). ``thresholds``: {rig: {metric: max allowed}}, metric
    as in ``RigScore.metric``; every rig of ``thresholds`` must have a score (a KeyError otherwise).
    A metric that could not be computed (None, NaN: never converged, no excitation) is a miss."""
    misses = []
    by_rig = {s.rig: s for s in scores}
    checked = 0
    for rig, limits in thresholds.items():
        for metric, limit in limits.items():
            value = by_rig[rig].metric(metric)
            checked += 1
            if value is None or (isinstance(value, float) and math.isnan(value)) or value > limit:
                misses.append(f"{rig} {metric} = {value} exceeds {limit}")
    return checked, misses
