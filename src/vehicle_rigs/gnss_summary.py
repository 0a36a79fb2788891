"""A GNSS campaign's figures: each world without its receiver, with it, and (where the campaign ran
it) with it as a dual antenna, side by side.

For the worlds whose receiver runs at 5 Hz or more, and for those at 1–2 Hz: the grade RMS (median,
worst), the share of runs with v_y RMS within 0.05 m/s, v_x NRMS (median, worst), the a_x total
offset's error after 120 s on the mixed drive (M11), the bank RMS (which a single antenna cannot
improve) and the 2σ coverage of v_x, v_y and the grade. ``gnss_tables`` gives them as Markdown
tables, ``gnss_fault_summaries`` a fault campaign's summary per receiver.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from .fault_injection import summarize_faults

__all__ = ["RECEIVER_TITLES", "figures", "gnss_tables", "gnss_fault_summaries"]

# a campaign's ``gnss`` values, as the tables name them
RECEIVER_TITLES = {"none": "without GNSS", "drawn": "with GNSS", "dual_antenna": "dual antenna"}
VY_WITHIN_M_S = 0.05


def _signal(row: dict, name: str, field: str = "rms") -> float:
    return next(s[field] for s in row["signals"] if s["signal"] == name)


def figures(runs: list[dict]) -> dict[str, str]:
    """The figures of ``runs`` (one receiver's), by name."""
    grade = [r["grade_rms_deg"] for r in runs]
    vy = [_signal(r, "vy") for r in runs]
    vx = [_signal(r, "vx", "nrms_percent") for r in runs]
    bank = [r["bank_rms_deg"] for r in runs]
    cover = {n: np.mean([r["calibration"][n]["coverage"] for r in runs]) for n in ("vx", "vy", "road_grade")}
    offsets = [abs(r["ax_total_offset_error_120s"]) for r in runs if r["rig"] == "M11"
               and "ax_total_offset_error_120s" in r]
    return {
        "runs": f"{len(runs)}",
        "grade RMS [deg] median / worst": f"{np.median(grade):.3f} / {max(grade):.3f}",
        f"v_y RMS <= {VY_WITHIN_M_S:g} m/s": f"{sum(v <= VY_WITHIN_M_S for v in vy)} of {len(vy)} "
                                             f"({100 * np.mean(np.array(vy) <= VY_WITHIN_M_S):.0f} %)",
        "v_y RMS [m/s] median / worst": f"{np.median(vy):.3f} / {max(vy):.3f}",
        "v_x NRMS [%] median / worst": f"{np.median(vx):.2f} / {max(vx):.2f}",
        "abs a_x total offset error at 120 s, M11 [m/s2] median / worst":
            f"{np.median(offsets):.3f} / {max(offsets):.3f}" if offsets else "-",
        "bank RMS [deg] median / worst": f"{np.median(bank):.3f} / {max(bank):.3f}",
        "2σ coverage v_x / v_y / grade": " / ".join(f"{cover[n]:.2f}" for n in ("vx", "vy", "road_grade")),
    }


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def gnss_tables(rows: list[dict]) -> list[str]:
    """Markdown: per receiver-rate group, the figures of the same worlds per receiver; then how
    many worlds drew no receiver."""
    pairs: dict[tuple, dict[str, dict]] = defaultdict(dict)
    for r in rows:
        pairs[(r["rig"], r["world_seed"])][r["gnss"]] = r
    with_receiver = [p for p in pairs.values() if p.get("drawn", {}).get("world_gnss") == "drawn"]
    groups = [("a receiver at 5 Hz or more", [p for p in with_receiver if p["drawn"]["world_gnss_rate_hz"] >= 5.0]),
              ("a receiver at 1–2 Hz", [p for p in with_receiver if p["drawn"]["world_gnss_rate_hz"] < 5.0])]
    lines: list[str] = []
    for title, group in groups:
        if not group:
            continue
        receivers = [k for k in RECEIVER_TITLES if all(k in p for p in group)]
        tables = [figures([p[k] for p in group]) for k in receivers]
        worlds = sorted({p["drawn"]["world_seed"] for p in group})
        counted = f"{_count(len(worlds), 'world')}, {_count(len(group), 'run')} each"
        lines += [f"Worlds with {title} ({counted}):", "",
                  "| | " + " | ".join(RECEIVER_TITLES[k] for k in receivers) + " |",
                  "|---|" + "---|" * len(receivers)]
        lines += [f"| {key} | " + " | ".join(t[key] for t in tables) + " |" for key in tables[0]]
        lines.append("")
    none = sum(1 for p in pairs.values() if p.get("drawn", {}).get("world_gnss") != "drawn")
    lines.append(f"{none} rig-world pair(s) drew no receiver (their runs are the same world without one).")
    return lines


def gnss_fault_summaries(rows: list[dict]) -> list[tuple[str, str]]:
    """(receiver title, ``summarize_faults`` text) per receiver of a fault campaign."""
    out = []
    for key, title in RECEIVER_TITLES.items():
        group = [r for r in rows if r.get("gnss") == key]
        if group:
            out.append((title, summarize_faults(group)))
    return out
