"""The accuracy targets: half the thesis's errors, per rig and metric.

Read by ``benchmarks/bench_accuracy.py`` (the catalogue on an evaluation set), the tuning aid and
the campaign summary (``vehicle_rigs.campaign``: the worst run of each rig against its targets).
A metric is a ``RigScore.metric`` name; ``mass_convergence_s`` is timed into ``MASS_BAND``.
"""

from __future__ import annotations

from dataclasses import dataclass

from vehicle_estimator.vehicle_data_sheet import WHEELS

__all__ = ["Target", "targets", "MASS_BAND", "CONTROLS", "PAYLOADS", "LOAD_CHANGE_RIG",
           "LOAD_CHANGE_MASS_LIMIT_PERCENT", "VY_RMS_BOUND_M_S"]

LOAD_CHANGE_RIG = "M12"  # the rig whose load changes at a stop: its mass is identified again
LOAD_CHANGE_MASS_LIMIT_PERCENT = 2.0  # its final mass error's target [%]
VY_RMS_BOUND_M_S = 0.10  # v_y's RMS error bound on every run, where v_y is barely excited and no NRMS holds
PAYLOADS = ("empty", "case1_driver", "case2_driver_1", "case3_driver_2", "case4_driver_3", "case5_driver_3_bags")


@dataclass(frozen=True)
class Target:
    rigs: tuple[str, ...]
    metric: str  # RigScore.metric name
    limit: float
    thesis: str


def targets() -> list[Target]:
    out = []
    force = {"fx": ("4.4-7.1 %", 3.5), "fz": ("1.8-7.0 %", 3.5), "fy": ("5.5-18.3 %", 9.0)}
    for q, (thesis, limit) in force.items():
        for w in WHEELS:
            out.append(Target(("M2", "M3", "M4"), f"{q}_{w}.nrms_percent", limit, thesis))
    out += [
        Target(("M5",), "vx.nrms_percent", 0.5, "0.74 %"),
        Target(("M6",), "vx.nrms_percent", 3.5, "7.43 %"),
        Target(("M7",), "vx.nrms_percent", 1.0, "1.95 %"),
        Target(("M5",), "vy.nrms_percent", 4.0, "6.29 %"),
        Target(("M6",), "vy.nrms_percent", 4.0, "8.34 %"),
        Target(("M7",), "vy.max_abs", 0.05, "< 0.05 m/s"),
        Target(("M2",), "roll.nrms_percent", 4.0, "7.88 %"),
        Target(("M1", "M2"), "pitch.nrms_percent", 4.5, "6.28 / 9.63 %"),
        Target(("M9",), "grade_steady_error_deg", 0.3, "identified"),
        # Thesis 5.4.4.2: "the constant road grade is identified in 1.2 s" - from the moment the
        # grade is constant (the ramp's end), which is where scoring measures the settle time from.
        Target(("M9",), "grade_settle_s", 1.2, "1.2 s once constant"),
        Target(("M8",), "bank_steady_error_deg", 0.5, "tracked"),
    ]
    mass_rigs = ("M2", "M3", "M4") + tuple(f"M3_{p}" for p in PAYLOADS) + ("M3_compact",)
    # mass_convergence_s is scored on the error target's band (MASS_BAND), not the 3 % default band.
    out += [Target(mass_rigs, "mass_error_percent", 1.5, "0.68-2.91 %"),
            Target(mass_rigs, "mass_convergence_s", 5.0, "< 5 s (1.5 % band)")]
    # The load changes at the stop; the mass must be within 2 % of the new
    # one (its timing, within 5 s of driving off, is tests/estimator/test_integrated.py's).
    out += [Target((LOAD_CHANGE_RIG,), "mass_error_percent", LOAD_CHANGE_MASS_LIMIT_PERCENT,
                   "(not in the thesis) re-identified, 2 %")]
    return out


MASS_BAND = 0.015  # the mass error target: convergence is timed into this band
# Variants whose truth equals the estimator's nominal data for a metric: reported as controls, not
# counted (M3_empty carries exactly the nominal mass, so its mass targets are met at t = 0).
CONTROLS = {("M3_empty", "mass_error_percent"), ("M3_empty", "mass_convergence_s")}
