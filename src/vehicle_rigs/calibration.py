"""How honest a run's uncertainty outputs are: coverage and sharpness of every σ, and how often a
validity flag vouches for an estimate beyond its bound.

Per estimate with a truth connector and a ``<name>_std`` output (``interface.STD_OUTPUTS``), over
the scored samples (every sample of the run, or its score window):

- **coverage**: the share of samples with |estimate − truth| ≤ 2σ (a Gaussian error gives 0.954);
- **sharpness**: the median σ over the RMS error (≈ 1 for an honest σ, ≫ 1 for a padded one, ≪ 1
  for an overconfident one).

Per validity flag (``FLAGS``): the share of samples it is true, and the share of those whose error
exceeds the flag's declared bound (``ValidityBounds``, relative to the estimate where the bound is
relative); an honest flag keeps that at or below 1 %.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import fields

import numpy as np

from vehicle_estimator.interface import OUTPUTS, STD_OUTPUTS, signal
from vehicle_estimator.uncertainty import ValidityBounds

__all__ = ["FLAGS", "COVERAGE_SIGMAS", "output_calibration", "flag_reliability", "validity_bounds",
           "calibrated_outputs", "format_calibration"]

COVERAGE_SIGMAS = 2.0
# flag → (the estimates it vouches for, the ValidityBounds field, whether that bound is relative)
FLAGS = {
    "mass_converged": (("mass",), "mass_relative_error", True),
    "cornering_stiffness_valid": (("cornering_stiffness_front", "cornering_stiffness_rear"),
                                  "cornering_stiffness_relative_error", True),
    "road_friction_valid": (("road_friction",), "road_friction_error", False),
}


def calibrated_outputs() -> tuple[str, ...]:
    """The estimates whose σ can be scored: a ``_std`` output and a truth connector."""
    return tuple(s.name for s in OUTPUTS if s.name in STD_OUTPUTS and s.truth)


def validity_bounds(overrides: Mapping[str, object] = ()) -> ValidityBounds:
    """The run's flag bounds: the defaults with its estimator overrides (flat names ``valid_*``)."""
    overrides = dict(overrides)
    return ValidityBounds(**{f.name: float(overrides.get(f"valid_{f.name}", getattr(ValidityBounds(), f.name)))
                             for f in fields(ValidityBounds)})


def _series(result: Mapping[str, np.ndarray], name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(estimate, σ, truth) of output ``name`` in a recorded rig result, None if one is missing."""
    keys = (f"estimator.{name}", f"estimator.{STD_OUTPUTS[name]}", f"plant.{signal(name).truth}")
    if not all(k in result for k in keys):
        return None
    return tuple(np.asarray(result[k], dtype=float) for k in keys)


def output_calibration(result: Mapping[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """Per scored estimate: coverage, sharpness (median σ / RMS error), the RMS ratio (RMS σ / RMS
    error: 1 for an honest σ however it varies, E[e²] = E[σ²], where the median σ of a σ that widens
    in transients sits below the RMS error), RMS error and median σ (in the output's unit)."""
    out = {}
    for name in calibrated_outputs():
        series = _series(result, name)
        if series is None or len(series[0]) == 0:
            continue
        estimate, sigma, truth = series
        error = np.abs(estimate - truth)
        rms = float(np.sqrt(np.mean(error * error)))
        median_sigma = float(np.median(sigma))
        out[name] = {"coverage": float(np.mean(error <= COVERAGE_SIGMAS * sigma)),
                     "sharpness": median_sigma / rms if rms > 0.0 else math.inf,
                     "rms_ratio": float(np.sqrt(np.mean(sigma * sigma))) / rms if rms > 0.0 else math.inf,
                     "rms": rms, "median_std": median_sigma}
    return out


def flag_reliability(result: Mapping[str, np.ndarray], bounds: ValidityBounds) -> dict[str, dict[str, float]]:
    """Per flag: the share of samples it is true, how many, and the share of those whose error (on
    any estimate it vouches for) exceeds its bound."""
    out = {}
    for flag, (names, field, relative) in FLAGS.items():
        key = f"estimator.{flag}"
        if key not in result:
            continue
        valid = np.asarray(result[key]) != 0
        beyond = np.zeros_like(valid)
        bound = getattr(bounds, field)
        for name in names:
            series = _series(result, name)
            if series is None:
                break
            estimate, _, truth = series
            limit = bound * np.abs(estimate) if relative else bound
            beyond |= np.abs(estimate - truth) > limit
        else:
            n_valid = int(np.count_nonzero(valid))
            out[flag] = {"valid_share": float(np.mean(valid)) if len(valid) else 0.0, "valid_samples": n_valid,
                         "samples": int(len(valid)),
                         "beyond_bound": float(np.count_nonzero(beyond & valid)) / n_valid if n_valid else 0.0}
    return out


def format_calibration(rig: str, calibration: Mapping[str, Mapping[str, float]],
                       flags: Mapping[str, Mapping[str, float]]) -> str:
    """A run's calibration as text: per output coverage, sharpness, RMS error and median σ (SI
    units); per flag the share of samples valid and the share of those beyond its bound."""
    lines = [f"{rig} uncertainty (coverage: |error| <= 2 sigma; sharpness: median sigma / RMS error)",
             f"  {'output':<26} {'coverage':>8} {'sharpness':>9} {'RMS error':>11} {'median std':>11}  unit"]
    for name, c in calibration.items():
        lines.append(f"  {name:<26} {c['coverage']:8.3f} {c['sharpness']:9.2f} {c['rms']:11.4g} "
                     f"{c['median_std']:11.4g}  {signal(name).unit}")
    for flag, f in flags.items():
        lines.append(f"  {flag:<26} valid {f['valid_share']:6.3f} of the samples, "
                     f"{f['beyond_bound']:6.4f} of those beyond its bound")
    return "\n".join(lines)
