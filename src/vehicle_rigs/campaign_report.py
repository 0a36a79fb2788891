"""A campaign's single-file HTML report: distributions per signal, the worst runs beside the truth.

``write_report(rows, campaign, out_dir, fmu_dir)`` writes ``report.html`` with every figure
embedded (PNG, base64), so the file can be mailed or attached to a CI run:

1. the summary (``campaign_summary.summarize``) and the failed runs;
2. the distribution of each headline metric over the runs, per rig (box plots): v_x, v_y RMS
   [m/s], roll, pitch RMS [deg], the four wheels' mean F_x, F_y, F_z NRMS [%], mass error [%],
   bank and grade RMS [deg];
3. for the worst run of each of v_x, v_y, roll, pitch, mass and grade, its time history with the
   estimate's ±2σ band next to the truth — re-simulated here from its description (runs are
   deterministic per seed, so this is the run the table scored).
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
from pathlib import Path

import numpy as np

from vehicle_estimator.vehicle_data_sheet import WHEELS

from .campaign_runs import RunSpec, simulate
from .campaign_summary import summarize

__all__ = ["write_report", "HEADLINES"]

# headline metric → (label, unit, signal plotted for the worst run, scale of that signal)
HEADLINES = {
    "vx_rms": ("v_x RMS", "m/s", "vx", 1.0),
    "vy_rms": ("v_y RMS", "m/s", "vy", 1.0),
    "roll_rms": ("roll RMS", "deg", "roll", math.degrees(1.0)),
    "pitch_rms": ("pitch RMS", "deg", "pitch", math.degrees(1.0)),
    "fx_nrms": ("F_x NRMS, mean of the excited wheels", "%", None, 1.0),
    "fy_nrms": ("F_y NRMS, mean of the excited wheels", "%", None, 1.0),
    "fz_nrms": ("F_z NRMS, mean of the excited wheels", "%", None, 1.0),
    "mass_error_percent": ("mass error", "%", "mass", 1.0),
    "bank_rms_deg": ("bank RMS", "deg", "road_bank", math.degrees(1.0)),
    "grade_rms_deg": ("grade RMS", "deg", "road_grade", math.degrees(1.0)),
}


def _headlines(row: dict) -> dict[str, float]:
    sig = {s["signal"]: s for s in row["signals"]}
    out = {f"{q}_rms": sig[q]["rms"] for q in ("vx", "vy", "roll", "pitch")}
    for q in ("fx", "fy", "fz"):
        # A force below 1 kN peak has no meaningful NRMS; such wheels are left out.
        excited = [sig[f"{q}_{w}"]["nrms_percent"] for w in WHEELS if sig[f"{q}_{w}"].get("excited", True)]
        out[f"{q}_nrms"] = float(np.mean(excited)) if excited else math.nan
    for key in ("mass_error_percent", "bank_rms_deg", "grade_rms_deg"):
        out[key] = row[key]
    return out


def _png(fig) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=80)
    return base64.b64encode(buffer.getvalue()).decode()


def write_report(rows: list[dict], campaign, out_dir: Path, fmu_dir: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    good = [r for r in rows if r.get("error") is None]
    values = {r["run"]: _headlines(r) for r in good}
    rigs = sorted({r["rig"] for r in good}, key=lambda x: int(x[1:]) if x[1:].isdigit() else 0)
    parts = [f"<h1>Campaign {html.escape(campaign.name)}</h1>",
             f"<p>{len(rows)} runs on the <b>{html.escape(campaign.set_name)}</b> set, "
             f"{len(rows) - len(good)} failed.</p>",
             f"<h2>Summary</h2><pre>{html.escape(summarize(rows, campaign))}</pre>"]
    if good:
        fig, axes = plt.subplots(5, 2, figsize=(12, 15))
        for ax, (key, (label, unit, _, _)) in zip(axes.flat, HEADLINES.items()):
            data = [[v for r in good if r["rig"] == rig and math.isfinite(v := values[r["run"]][key])] for rig in rigs]
            ax.boxplot(data, tick_labels=rigs, showfliers=True)
            ax.set_title(f"{label} [{unit}]", fontsize=10)
            ax.grid(True, alpha=0.3)
        fig.suptitle(f"{campaign.name}: distribution over runs, per rig")
        fig.tight_layout()
        parts.append(f'<h2>Distributions</h2><img alt="distributions" src="data:image/png;base64,{_png(fig)}">')
        plt.close(fig)
        parts.append("<h2>Worst runs</h2>")
        simulated: dict[str, dict] = {}
        for key, (label, unit, signal, scale) in HEADLINES.items():
            if signal is None:
                continue
            candidates = [r for r in good if math.isfinite(values[r["run"]][key])]
            if not candidates:
                continue
            run = max(candidates, key=lambda r: values[r["run"]][key])
            spec = RunSpec(run["rig"], run["world_seed"], run["noise_seed"], run["vehicle"], run["tire_family"],
                           run["duration_s"], tuple(json.loads(run["estimator_overrides"]).items()))
            if run["run"] not in simulated:
                simulated[run["run"]] = simulate(spec, fmu_dir)[2]
            cache = simulated[run["run"]]
            t = cache["time"]
            fig, ax = plt.subplots(figsize=(10, 2.8))
            ax.plot(t, cache[f"plant.true_{signal}"] * scale, "k-", lw=1.2, label="truth (plant)")
            estimate = cache[f"estimator.{signal}"] * scale
            ax.plot(t, estimate, "r--", lw=1.0, label="estimate")
            std = cache.get(f"estimator.{signal}_std")
            if std is not None:
                ax.fill_between(t, estimate - 2.0 * std * scale, estimate + 2.0 * std * scale, color="r",
                                alpha=0.18, lw=0, label="estimate ± 2σ")
            ax.set_xlabel("time [s]")
            ax.set_ylabel(f"{signal} [{'deg' if scale != 1.0 else unit if signal != 'mass' else 'kg'}]")
            ax.set_title(f"worst {label}: {run['run']} ({values[run['run']][key]:.3g} {unit})", fontsize=10)
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
            fig.tight_layout()
            parts.append(f'<img alt="{html.escape(run["run"])}" src="data:image/png;base64,{_png(fig)}">')
            plt.close(fig)
    failed = [r for r in rows if r.get("error") is not None]
    if failed:
        parts.append("<h2>Failed runs</h2><table><tr><th>run</th><th>error</th></tr>")
        parts += [f"<tr><td>{html.escape(r['run'])}</td><td>{html.escape(str(r['error']))}</td></tr>" for r in failed]
        parts.append("</table>")
    page = ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>Campaign "
            f"{html.escape(campaign.name)}</title><style>body{{font-family:sans-serif;margin:2em;max-width:1000px}}"
            "pre{background:#f4f4f4;padding:1em;overflow-x:auto;font-size:12px}img{max-width:100%}"
            "td,th{border:1px solid #ccc;padding:4px}</style></head><body>" + "\n".join(parts) + "</body></html>")
    path = Path(out_dir) / "report.html"
    path.write_text(page, encoding="utf-8")
    return path
