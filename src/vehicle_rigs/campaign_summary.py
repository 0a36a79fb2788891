"""A campaign's results as a table and as text: ``write_table`` (Parquet, run × signal) and
``summarize`` (per signal and rig: median, 95th percentile, worst run; the fault and sensitivity
tables; the targets against each rig's worst run).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .campaign_runs import Campaign
from .fault_injection import fault_target_results, summarize_faults
from .sensitivity import format_tables
from .targets import CONTROLS, targets

__all__ = ["write_table", "summarize", "calibration_lines", "TargetResult", "CampaignOutcome", "target_results",
           "campaign_outcome", "targeted_rigs", "checks_nothing"]

# The calibration's targets: a Gaussian's ±2σ covers 95 %; an honest σ is about the RMS error.
COVERAGE_BAND = (0.90, 0.99)  # of the median run of a rig
COVERAGE_P5_MIN = 0.80  # of its 5th-percentile run
# median σ / RMS error, median run: where a run's error is mostly a constant (a rolling radius, an
# offset drawn with the world) an honest σ has a median ratio of 1 / 0.674 = 1.48 over the runs
# (the median |e| of a Gaussian is 0.674 σ), so the band reaches 2
SHARPNESS_BAND = (0.7, 2.0)
FLAG_BEYOND_MAX = 0.01  # of a flag's valid samples, every run


def write_table(rows: list[dict], path: Path) -> Path:
    """One row per run × signal (NRMS, RMS, max) with the run's description and world as columns."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    records = []
    for row in rows:
        meta = {k: (json.dumps(v) if isinstance(v, (list, dict)) else v) for k, v in row.items()
                if k not in ("signals", "traceback")}
        for sig in row.get("signals") or [{"signal": None, "nrms_percent": None, "rms": None, "max_abs": None,
                                           "unit": None}]:
            records.append({**meta, **sig})
    columns = sorted({k for r in records for k in r})
    table = pa.table({c: [None if r.get(c) is None else str(r[c]) if not isinstance(r.get(c), (int, float, bool))
                          else r[c] for r in records] for c in columns})
    pq.write_table(table, path)
    return path


@dataclass(frozen=True)
class TargetResult:
    """One target against a campaign's runs: ``value`` is the worst run's (None: never reached)."""

    rig: str
    metric: str
    value: float | None
    limit: float
    passed: bool


@dataclass(frozen=True)
class CampaignOutcome:
    """What a campaign's exit status is decided by: its runs, failed runs and target results."""

    runs: int
    failed_runs: tuple[str, ...]
    targets: tuple[TargetResult, ...]

    @property
    def missed(self) -> tuple[TargetResult, ...]:
        return tuple(t for t in self.targets if not t.passed)

    @property
    def passed(self) -> bool:
        return self.runs > 0 and not self.failed_runs and not self.missed

    def format(self) -> str:
        verdict = "PASS" if self.passed else "FAIL"
        return (f"outcome: {verdict}: {self.runs} runs, {len(self.failed_runs)} failed; "
                f"{len(self.targets) - len(self.missed)} of {len(self.targets)} targets met")


def target_results(rows: list[dict]) -> list[TargetResult]:
    """The accuracy targets (half the thesis's errors) against each rig's worst clean run, then
    the fault campaign's detection targets. A failed run is no result; a target of a rig without
    any successful run is not evaluated (the failed run is counted against the campaign)."""
    out = []
    clean = [r for r in rows if r.get("error") is None and not r.get("faults")]
    for target in targets():
        for rig in target.rigs:
            runs = [r for r in clean if r.get("rig") == rig]
            if not runs or (rig, target.metric) in CONTROLS:
                continue
            values = [_metric(r, target.metric) for r in runs]
            worst = None if any(v is None for v in values) else max(values)
            out.append(TargetResult(rig, target.metric, worst, target.limit,
                                    worst is not None and worst <= target.limit))
    out += [TargetResult(*t) for t in fault_target_results(rows)]
    return out


def targeted_rigs(campaign: Campaign) -> list[str]:
    """The campaign's rigs (run names as the runs record them) that have an accuracy target."""
    with_targets = {rig for target in targets() for rig in target.rigs
                    if (rig, target.metric) not in CONTROLS}
    return sorted({spec.rig for spec in campaign.runs if not spec.faults} & with_targets)


def checks_nothing(campaign: Campaign) -> str | None:
    """Why ``campaign`` would judge nothing, or None: a campaign without a sensitivity table whose
    clean runs are all of rigs without an accuracy target and which injects no fault would end
    "0 of 0 targets met" whatever the estimator did."""
    if campaign.sensitivity or any(spec.faults for spec in campaign.runs) or targeted_rigs(campaign):
        return None
    rigs = sorted({spec.rig for spec in campaign.runs}, key=lambda n: (len(n), n))
    with_targets = sorted({rig for target in targets() for rig in target.rigs if rig.startswith("M")},
                          key=lambda n: (len(n), n))
    return (f"campaign {campaign.name}: checks nothing: no accuracy target for its rigs "
            f"({', '.join(rigs) or 'none'}) and no fault injected; add a rig with targets "
            f"({', '.join(with_targets)}) or a [faults] table")


def campaign_outcome(rows: list[dict], campaign: Campaign) -> CampaignOutcome:
    """The structured result the campaign command's exit status comes from. A sensitivity
    campaign has no targets (its runs vary the estimator's data on purpose): only its runs count."""
    failed = tuple(r["run"] for r in rows if r.get("error") is not None)
    missing = len(campaign.runs) - len(rows)  # runs whose result was never written
    failed += tuple(f"(no result) {i}" for i in range(missing))
    found = () if campaign.sensitivity else tuple(target_results(rows))
    return CampaignOutcome(len(campaign.runs), failed, found)


def summarize(rows: list[dict], campaign: Campaign) -> str:
    """Per signal and rig: median, 95th percentile and worst run — NRMS [%] where the signal is
    excited, its RMS error (m/s, deg, N) where it is not; mass error [%], bank and grade
    RMS [deg]. A sensitivity campaign prints its tables beside the thesis's instead."""
    lines = [f"campaign {campaign.name} on the {campaign.set_name} set: {len(rows)} runs, "
             f"{sum(r.get('error') is not None for r in rows)} failed"]
    if any("fault" in r for r in rows):
        lines.append(summarize_faults(rows))
    if campaign.sensitivity:
        lines.append(format_tables(campaign.sensitivity, rows))
        lines += [f"FAILED {row['run']}: {row['error']}" for row in rows if row.get("error") is not None]
        return "\n".join(lines) + "\n"
    by: dict[tuple[str, str], list[tuple[float, str]]] = {}
    for row in rows:
        if row.get("error") is not None or row.get("faults"):  # accuracy is the clean runs'
            continue
        for sig in row["signals"]:
            # NRMS where the signal is excited, its absolute RMS error where it is not.
            metric, value = ((f"{sig['signal']}.nrms_percent", sig["nrms_percent"]) if sig.get("excited", True)
                             else (f"{sig['signal']}.rms_{sig['unit'].replace('/', '_')}", sig["rms"]))
            if value is not None and math.isfinite(value):
                by.setdefault((row["rig"], metric), []).append((value, row["run"]))
        for key in ("mass_error_percent", "bank_rms_deg", "grade_rms_deg"):
            if row.get(key) is not None:
                by.setdefault((row["rig"], key), []).append((row[key], row["run"]))
    lines.append(f"{'rig':<6} {'metric':<24} {'runs':>5} {'median':>9} {'p95':>9} {'worst':>9}  worst run")
    for (rig, metric), values in sorted(by.items()):
        v = np.array([x for x, _ in values])
        worst = max(values)
        lines.append(f"{rig:<6} {metric:<24} {len(v):5d} {np.median(v):9.3f} {np.percentile(v, 95):9.3f} "
                     f"{worst[0]:9.3f}  {worst[1]}")
    for row in rows:
        if row.get("error") is not None:
            lines.append(f"FAILED {row['run']}: {row['error']}")
    if not any("fault" in r for r in rows):  # every run is clean: any flag is a false alarm or a real excess
        ran = [r for r in rows if r.get("error") is None and "flagged_samples" in r]
        flagged = sorted((r for r in ran if r["flagged_samples"] > 0), key=lambda r: -r["flagged_samples"])
        lines.append(f"clean runs with an input flagged (input_fault or input_implausible): {len(flagged)} of "
                     f"{len(ran)}" + ("; most samples: " if flagged else ""))
        lines += [f"  {r['run']}: {r['flagged_samples']} samples, {', '.join(r.get('flagged_inputs') or ['?'])}"
                  for r in flagged[:10]]
    lines += calibration_lines(rows)
    lines.append("targets (half the thesis's errors) against each rig's worst clean run:")
    lines.append(f"  {'rig':<6} {'metric':<26} {'worst':>9} {'target':>8}")
    results = [t for t in target_results(rows) if not t.metric.startswith("fault.")]
    for t in results:
        shown = "never" if t.value is None else f"{t.value:9.3f}"
        lines.append(f"  {t.rig:<6} {t.metric:<26} {shown:>9} {t.limit:8.2f}  {'pass' if t.passed else 'FAIL'}")
    passed = sum(t.passed for t in results)
    failed = len(results) - passed
    lines.append(f"{passed} passed, {failed} failed")
    return "\n".join(lines) + "\n"


def calibration_lines(rows: list[dict]) -> list[str]:
    """The uncertainty's calibration per output and rig (coverage of ±2σ: median and
    5th-percentile run; sharpness, median σ / RMS error, and the RMS ratio, RMS σ / RMS error:
    median run), and per flag the share of valid samples beyond its bound (worst run)."""
    good = [r for r in rows if r.get("error") is None and r.get("calibration")]
    if not good:
        return []
    by: dict[tuple[str, str], list[tuple[float, float, float]]] = {}
    for row in good:
        for name, c in row["calibration"].items():
            by.setdefault((name, row["rig"]), []).append((c["coverage"], c["sharpness"],
                                                          c.get("rms_ratio", math.nan)))
    lines = ["uncertainty calibration (coverage: share of samples with |error| <= 2 sigma; sharpness: "
             "median sigma / RMS error; RMS ratio: RMS sigma / RMS error):",
             f"  {'output':<26} {'rig':<5} {'runs':>4} {'cov med':>8} {'cov p5':>7} {'sharp med':>9} {'rms med':>8}"]
    met = {"median": 0, "p5": 0, "sharpness": 0, "rms_ratio": 0}

    def median_shown(values: list[float], width: int) -> tuple[float, str]:
        finite = np.array([v for v in values if math.isfinite(v)])
        if not len(finite):
            return math.nan, f"{'-':>{width}}"
        return float(np.median(finite)), f"{np.median(finite):{width}.2f}"

    for (name, rig), values in sorted(by.items(), key=lambda kv: (kv[0][0], _rig_order(kv[0][1]))):
        cov = np.array([c for c, _, _ in values])
        sharp, shown = median_shown([h for _, h, _ in values], 9)
        ratio, ratio_shown = median_shown([r for _, _, r in values], 8)
        lines.append(f"  {name:<26} {rig:<5} {len(cov):4d} {np.median(cov):8.3f} {np.percentile(cov, 5):7.3f} "
                     f"{shown} {ratio_shown}")
        met["median"] += bool(COVERAGE_BAND[0] <= np.median(cov) <= COVERAGE_BAND[1])
        met["p5"] += bool(np.percentile(cov, 5) >= COVERAGE_P5_MIN)
        met["sharpness"] += bool(SHARPNESS_BAND[0] <= sharp <= SHARPNESS_BAND[1])
        met["rms_ratio"] += bool(SHARPNESS_BAND[0] <= ratio <= SHARPNESS_BAND[1])
    lines.append(f"  of {len(by)} (output, rig) pairs: median-run coverage in {COVERAGE_BAND[0]}-{COVERAGE_BAND[1]}: "
                 f"{met['median']}; 5th-percentile run >= {COVERAGE_P5_MIN}: {met['p5']}; median sharpness in "
                 f"{SHARPNESS_BAND[0]}-{SHARPNESS_BAND[1]}: {met['sharpness']}; RMS ratio in "
                 f"{SHARPNESS_BAND[0]}-{SHARPNESS_BAND[1]}: {met['rms_ratio']}")
    lines.append("validity flags (valid: share of samples true; beyond: share of the valid samples whose error "
                 "exceeds the flag's bound):")
    lines.append(f"  {'flag':<26} {'runs valid':>10} {'valid':>7} {'beyond, all':>11} {'worst run':>9}  worst run")
    for flag in sorted({f for r in good for f in r.get("flags", {})}):
        stats = [(r["flags"][flag], r["run"]) for r in good if flag in r.get("flags", {})]
        valid = sum(s["valid_samples"] for s, _ in stats)
        samples = sum(s["samples"] for s, _ in stats)
        beyond = sum(s["beyond_bound"] * s["valid_samples"] for s, _ in stats)
        worst = max(stats, key=lambda x: x[0]["beyond_bound"])
        runs_valid = sum(s["valid_samples"] > 0 for s, _ in stats)
        over = sum(s["beyond_bound"] > FLAG_BEYOND_MAX for s, _ in stats)
        lines.append(f"  {flag:<26} {runs_valid:5d}/{len(stats):<4d} {valid / samples if samples else 0.0:7.3f} "
                     f"{beyond / valid if valid else 0.0:11.4f} {worst[0]['beyond_bound']:9.4f}  "
                     f"{worst[1] if worst[0]['beyond_bound'] > 0 else '-'}; runs above {FLAG_BEYOND_MAX:.0%}: {over}")
    return lines


def _rig_order(rig: str) -> int:
    return int(rig[1:]) if rig[1:].isdigit() else 0


def _metric(row: dict, name: str) -> float | None:
    """A ``RigScore.metric``-style value from a run's row."""
    if "." in name:
        signal, field = name.split(".", 1)
        for sig in row["signals"]:
            if sig["signal"] == signal:
                return sig[field]
        return None
    return row.get(name)
