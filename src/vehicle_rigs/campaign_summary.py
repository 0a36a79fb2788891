"""A campaign's results as a table and as text: ``write_table`` (Parquet, run × signal) and
``summarize`` (per signal and rig: median, 95th percentile, worst run; the fault and sensitivity
tables; the targets against each rig's worst run).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .campaign_runs import Campaign
from .fault_injection import summarize_faults
from .sensitivity import format_tables
from .targets import CONTROLS, targets

__all__ = ["write_table", "summarize"]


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


def summarize(rows: list[dict], campaign: Campaign) -> str:
    """Per signal and rig: median, 95th percentile and worst run — NRMS [%] where the signal is
    excited, its RMS error (m/s, deg, N) where it is not (SPEC 11); mass error [%], bank and grade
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
        if row.get("error") is not None:
            continue
        for sig in row["signals"]:
            # SPEC 11: NRMS where the signal is excited, its absolute RMS error where it is not.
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
    passed, failed = 0, 0
    lines.append("targets (half the thesis's errors) against each rig's worst run:")
    lines.append(f"  {'rig':<6} {'metric':<26} {'worst':>9} {'target':>8}")
    for target in targets():
        for rig in target.rigs:
            runs = [r for r in rows if r.get("rig") == rig and r.get("error") is None]
            if not runs or (rig, target.metric) in CONTROLS:
                continue
            values = [_metric(r, target.metric) for r in runs]
            worst = None if any(v is None for v in values) else max(values)
            ok = worst is not None and worst <= target.limit
            passed, failed = passed + ok, failed + (not ok)
            shown = "never" if worst is None else f"{worst:9.3f}"
            lines.append(f"  {rig:<6} {target.metric:<26} {shown:>9} {target.limit:8.2f}  {'pass' if ok else 'FAIL'}")
    lines.append(f"{passed} passed, {failed} failed")
    return "\n".join(lines) + "\n"


def _metric(row: dict, name: str) -> float | None:
    """A ``RigScore.metric``-style value from a run's row."""
    if "." in name:
        signal, field = name.split(".", 1)
        for sig in row["signals"]:
            if sig["signal"] == signal:
                return sig[field]
        return None
    return row.get(name)
