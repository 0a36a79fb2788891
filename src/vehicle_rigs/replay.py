"""Replay a recorded drive through the estimator FMU: ``vehicle-rigs replay LOG --channels MAP
--vehicle VEHICLE [--reference REF] [--out DIR] [--plots] [--start S] [--end S] [--check] [--csv]``.

1. The log (CSV, Parquet or ASAM MDF 4; ``log_channels``) is read column by column, each with the
   timestamps of its own source.
2. Each mapped column is converted to the interface's SI unit and ISO 8855 axes by the channel map
   (``channel_map``) and resampled **causally** to the estimator's step: at step time t the input is
   the source's latest sample with a timestamp at or before t (its own clock plus the source's
   ``time_offset_s``), as a hardware-in-the-loop replay would present it. Every channel is held
   between its samples (zero-order hold): a continuous channel interpolated towards its next
   sample would use a value the car had not measured yet, and a quantised CAN or GNSS value is a
   step by nature. A sample older than its source's ``gap_s`` is never bridged: the input is NaN
   there, which the estimator's guard flags (``input_fault``) and its fault layer substitutes.
   A GNSS receiver's columns (the map's ``[gnss]``) feed the ``gnss_*`` inputs: every new sample
   of its speed is a new solution (``gnss_solution_count`` counts them, and stops in a gap: an
   outage), the values held between; a course in degrees or radians is wrapped to [0, 2π); an
   altitude is differentiated into the vertical velocity over ``ALTITUDE_WINDOW_S`` (causally: it
   lags half that, and the output says so).
3. The estimator FMU is stepped through fmpy on those inputs, every output, σ and flag recorded
   and written to Parquet (or CSV), and, with a reference, scored: RMS error, bias and the
   calibration of σ (2σ coverage, σ over the RMS error) per reference channel, with PNG plots.
   A log with GNSS is replayed twice, without and with it (``gnss``: "both", or "with" or
   "without" alone), and both score tables are printed.

Exit status: 0 done, 1 a reference channel's ``limit_rms`` missed, 2 bad input (one line naming the
file, column or key; nothing written).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehicle_common.units import SAMPLE_TIME_S
from vehicle_estimator.interface import GNSS_INPUTS, INPUT_NAMES, OUTPUTS
from vehicle_estimator.parameter_names import canonical_parameter_name
from vehicle_estimator.sensor_set import AVAILABLE_SUFFIX

from .channel_map import PLAUSIBLE_LIMIT, REFERENCE_CHANNELS, ChannelMap, load_channel_map
from .fmu_runner import FmuInstance
from .input_checks import InputError, check_writable_folder, known, read_toml
from .log_channels import Channel, read_channels

__all__ = ["ReplayInputs", "resample_held", "replay_inputs", "load_vehicle", "run_estimator", "score_reference",
           "replay", "gnss_inputs", "ALTITUDE_WINDOW_S", "GNSS_RUNS"]

ESTIMATOR_FMU = "IntegratedEstimatorFmu.fmu"
# a converted channel whose |value| exceeds its input's measuring range this many times in more
# than this share of its samples is in the wrong unit (degrees declared as radians, km/h as m/s)
_IMPLAUSIBLE_FACTOR, _IMPLAUSIBLE_SHARE = 1.5, 0.01
# an altitude becomes a vertical velocity over this window [s] (a receiver's altitude is noisy by
# decimetres: differenced over one 0.1 s step it is metres per second)
ALTITUDE_WINDOW_S = 1.0
GNSS_RUNS = ("both", "with", "without")
_GNSS_REALS = [s.name for s in GNSS_INPUTS if s.type == "Real"]
_GNSS_COUNT = next(s.name for s in GNSS_INPUTS if s.type == "Integer")


@dataclass
class ReplayInputs:
    """The estimator's inputs on its step grid: ``values[k]`` in interface order at ``time_s[k]``."""

    time_s: np.ndarray
    dt: float  # the estimator's sample time [s]: the step of the grid
    values: np.ndarray  # (steps, 15)
    absent: tuple[str, ...]
    gnss: dict[str, np.ndarray]
    # the receiver's inputs (``interface.GNSS_INPUTS``' order) on the grid, or None: the log has none
    gnss_values: np.ndarray | None = None
    gnss_notes: tuple[str, ...] = ()  # what replay made of the receiver's columns


def resample_held(channel: Channel, offset_s: float, gap_s: float, grid: np.ndarray) -> np.ndarray:
    """The channel at each grid time: its latest sample at or before it (timestamps shifted by
    ``offset_s``), NaN before its first sample and where that sample is older than ``gap_s``."""
    t = channel.time_s + offset_s
    index = np.searchsorted(t, grid, side="right") - 1
    out = np.full(len(grid), np.nan)
    seen = index >= 0
    fresh = seen.copy()
    fresh[seen] = grid[seen] - t[index[seen]] <= gap_s
    out[fresh] = channel.values[index[fresh]]
    return out


def _window(channels: dict[str, Channel], cmap: ChannelMap, start: float | None, end: float | None,
            dt: float) -> np.ndarray:
    """The step grid: from the moment every mapped input has a sample (or ``start``) to the first
    input's last sample (or ``end``)."""
    used = [(c.column, cmap.sources[c.source]) for c in cmap.inputs.values()]
    if cmap.imu is not None:
        used += [(col, cmap.sources[cmap.imu.source]) for col in (*cmap.imu.accel, *cmap.imu.gyro)]
    for column, _ in used:
        if len(channels[column].time_s) == 0:
            raise InputError(f"{cmap.path}: column {column!r} has no value in the log")
    first = max(channels[col].time_s[0] + src.time_offset_s for col, src in used)
    last = min(channels[col].time_s[-1] + src.time_offset_s for col, src in used)
    begin = first if start is None else float(start)
    stop = last if end is None else float(end)
    if not stop > begin + dt:
        raise InputError(f"{cmap.path}: the replay window {begin:.3f} … {stop:.3f} s holds no step "
                         "(check --start/--end and the sources' time offsets)")
    return begin + dt * np.arange(int(math.floor((stop - begin) / dt)) + 1)


def replay_inputs(log: Path, cmap: ChannelMap, dt: float = SAMPLE_TIME_S, start: float | None = None,
                  end: float | None = None) -> ReplayInputs:
    """Read ``log``, convert and resample every mapped channel (module docstring)."""
    channels = read_channels(log, cmap.log_columns(), cmap.time_column)
    grid = _window(channels, cmap, start, end, dt)
    values = np.zeros((len(grid), len(INPUT_NAMES)))
    for i, name in enumerate(INPUT_NAMES):
        channel = cmap.inputs.get(name)
        if channel is not None:
            source = cmap.sources[channel.source]
            values[:, i] = channel.factor * resample_held(channels[channel.column], source.time_offset_s,
                                                          source.gap_s, grid)
    if cmap.imu is not None:
        imu, source = cmap.imu, cmap.sources[cmap.imu.source]
        for columns, factor, first in ((imu.accel, imu.accel_factor, 0), (imu.gyro, imu.gyro_factor, 3)):
            device = np.column_stack([factor * resample_held(channels[c], source.time_offset_s, source.gap_s, grid)
                                      for c in columns])
            for row in range(3):  # ISO axis row = Σ rotation[row][j] · device axis j
                terms = [imu.rotation[row][j] * device[:, j] for j in range(3) if imu.rotation[row][j] != 0.0]
                values[:, first + row] = np.sum(terms, axis=0)
    _check_plausible(log, cmap, values)
    gnss = {}
    for name, channel in cmap.gnss.items():
        source = cmap.sources[channel.source]
        gnss[name] = channel.factor * resample_held(channels[channel.column], source.time_offset_s, source.gap_s,
                                                    grid)
    gnss_values, notes = gnss_inputs(channels, cmap, grid) if cmap.feeds_gnss else (None, ())
    return ReplayInputs(grid, dt, values, cmap.absent, gnss, gnss_values, notes)


def gnss_inputs(channels: dict[str, Channel], cmap: ChannelMap, grid: np.ndarray) -> tuple[np.ndarray, tuple[str, ...]]:
    """The receiver's inputs on the grid (``GNSS_INPUTS``' order): each new sample of the speed
    is a solution, counted; every value is held until the next (a gap is an outage: the counter
    stops, nothing goes NaN); and what was made of the columns."""
    speed_channel = cmap.gnss["speed"]
    source = cmap.sources[speed_channel.source]
    solutions = channels[speed_channel.column]
    times = solutions.time_s + source.time_offset_s
    index = np.searchsorted(times, grid, side="right") - 1  # the latest solution at or before each step
    seen = index >= 0
    at = np.clip(index, 0, None)
    notes = []

    def held(name: str) -> np.ndarray:
        """The column of GNSS channel ``name`` at the speed's solution times, then on the grid."""
        channel = cmap.gnss[name]
        column = channels[channel.column]
        own = cmap.sources[channel.source].time_offset_s
        k = np.searchsorted(column.time_s + own, times + 1e-9, side="right") - 1
        value = np.where(k >= 0, column.values[np.clip(k, 0, None)], 0.0) * channel.factor
        return np.where(seen, value[at], 0.0)

    out = np.zeros((len(grid), len(GNSS_INPUTS)))
    names = [s.name.removeprefix("gnss_") for s in GNSS_INPUTS]
    out[:, names.index("speed")] = np.where(seen, solutions.values[at] * speed_channel.factor, 0.0)
    out[:, names.index("course")] = np.mod(held("course"), 2.0 * math.pi)
    if "vertical_velocity" in cmap.gnss:
        out[:, names.index("vertical_velocity")] = held("vertical_velocity")
    elif "altitude" in cmap.gnss:
        channel = cmap.gnss["altitude"]
        column = channels[channel.column]
        t = column.time_s + cmap.sources[channel.source].time_offset_s
        altitude = column.values * channel.factor
        back = np.searchsorted(t, t - ALTITUDE_WINDOW_S, side="right") - 1
        back = np.clip(back, 0, None)
        span = t - t[back]
        rate = np.where(span > 0.5 * ALTITUDE_WINDOW_S, (altitude - altitude[back]) / np.maximum(span, 1e-9), 0.0)
        k = np.searchsorted(t, times + 1e-9, side="right") - 1
        vertical = np.where(k >= 0, rate[np.clip(k, 0, None)], 0.0)
        out[:, names.index("vertical_velocity")] = np.where(seen, vertical[at], 0.0)
        notes.append(f"vertical velocity: the GNSS altitude differentiated over {ALTITUDE_WINDOW_S:g} s "
                     f"(it lags {ALTITUDE_WINDOW_S / 2:g} s)")
    else:
        notes.append("no vertical velocity or altitude: the GNSS does not see the grade")
    for name in ("speed_accuracy", "heading", "heading_accuracy"):
        if name in cmap.gnss:
            out[:, names.index(name)] = held(name)
    out[:, names.index("heading")] = np.mod(out[:, names.index("heading")], 2.0 * math.pi)
    if "speed_accuracy" not in cmap.gnss:
        notes.append("no speed accuracy in the log: gnss_speed_std_m_s is used")
    out[:, names.index("solution_count")] = np.where(seen, index + 1, 0)
    return out, tuple(notes)


def _check_plausible(log: Path, cmap: ChannelMap, values: np.ndarray) -> None:
    """A unit that cannot be right is bad input: a steering angle of 300 rad is degrees."""
    for i, name in enumerate(INPUT_NAMES):
        if name in cmap.absent:
            continue
        column = values[:, i]
        finite = column[np.isfinite(column)]
        limit = PLAUSIBLE_LIMIT[name]
        if len(finite) and np.mean(np.abs(finite) > _IMPLAUSIBLE_FACTOR * limit) > _IMPLAUSIBLE_SHARE:
            where = cmap.inputs.get(name)
            what = f"column {where.column!r} in {where.unit!r}" if where is not None else "the IMU's columns"
            raise InputError(f"{cmap.path}: {name}: {what} reaches {np.max(np.abs(finite)):.4g} in SI units, beyond "
                             f"the input's range ±{limit:g} in {np.mean(np.abs(finite) > limit) * 100:.0f} % of the "
                             f"samples of {log.name}: is the unit right?")


def load_vehicle(path: Path, fmu: FmuInstance) -> dict[str, float | int | bool | str]:
    """A vehicle file: the data sheet in the estimator FMU's own parameter names (an unknown name
    is an error that names it)."""
    path = Path(path)
    try:  # a previous release's names are accepted
        data = {canonical_parameter_name(k): v for k, v in read_toml(path, "vehicle file").items()}
    except ValueError as error:
        raise InputError(f"{path}: {error}") from None
    parameters = [n for n, v in fmu.variables.items() if v.causality == "parameter"]
    for name, value in data.items():
        known("estimator parameter", name, parameters, str(path))
        if isinstance(value, (dict, list)):
            raise InputError(f"{path}: {name} must be a single value")
    return data


def run_estimator(fmu: FmuInstance, parameters: dict, inputs: ReplayInputs, progress: bool = True,
                  use_gnss: bool = True) -> dict:
    """Step the estimator FMU on ``inputs`` (with the receiver's, if it has them and ``use_gnss``);
    every output (Real, Integer, Boolean) per step."""
    from tqdm import tqdm

    dt = inputs.dt
    fmu.initialize(parameters, start_time=float(inputs.time_s[0]))
    names = {kind: [s.name for s in OUTPUTS if s.type == kind] for kind in ("Real", "Integer", "Boolean")}
    vrs = {kind: fmu.vr(n) for kind, n in names.items()}
    in_vr = fmu.vr(list(INPUT_NAMES))
    rows: dict[str, list] = {kind: [] for kind in names}
    slave = fmu.slave
    gnss = inputs.gnss_values if use_gnss else None
    if gnss is not None:
        count_column = [s.name for s in GNSS_INPUTS].index(_GNSS_COUNT)
        real_columns = [i for i, s in enumerate(GNSS_INPUTS) if s.type == "Real"]
        gnss_vr, count_vr = fmu.vr(_GNSS_REALS), fmu.vr([_GNSS_COUNT])
    for k in tqdm(range(len(inputs.time_s)), desc="replay", unit="step", disable=None if progress else True,
                  mininterval=1.0, leave=False):
        slave.setReal(in_vr, [float(v) for v in inputs.values[k]])
        if gnss is not None:
            slave.setReal(gnss_vr, [float(gnss[k, i]) for i in real_columns])
            slave.setInteger(count_vr, [int(gnss[k, count_column])])
        slave.doStep(float(inputs.time_s[k]), dt)
        rows["Real"].append(slave.getReal(vrs["Real"]))
        rows["Integer"].append(slave.getInteger(vrs["Integer"]))
        rows["Boolean"].append(slave.getBoolean(vrs["Boolean"]))
    out: dict[str, np.ndarray] = {"time_s": inputs.time_s + dt}  # an output holds at the step's end
    for kind, kind_names in names.items():
        table = np.array(rows[kind]) if rows[kind] else np.zeros((0, len(kind_names)))
        for j, name in enumerate(kind_names):
            out[name] = table[:, j]
    return out


def scored_estimate(estimates: dict, name: str) -> tuple[np.ndarray, np.ndarray]:
    """The estimate a reference channel scores and its σ, at every step: an output and its
    ``_std``, or for the sideslip β = atan2(v_y, v_x) with σ_β = √((v_x σ_vy)² + (v_y σ_vx)²) / v²."""
    output = REFERENCE_CHANNELS[name][0]
    if output is not None:
        return estimates[output], estimates[f"{output}_std"]
    vx, vy = estimates["vx"], estimates["vy"]
    speed2 = np.maximum(vx * vx + vy * vy, 1e-6)
    return np.arctan2(vy, vx), np.hypot(vx * estimates["vy_std"], vy * estimates["vx_std"]) / speed2


def score_reference(estimates: dict, reference: dict[str, Channel], cmap: ChannelMap) -> list[dict]:
    """Per reference channel: the estimate at each reference time (its latest step at or before
    it), RMS error, bias, largest error, 2σ coverage and σ / RMS error."""
    t = estimates["time_s"]
    scores = []
    for name, ref in cmap.reference.items():
        channel = reference[ref.column]
        inside = (channel.time_s >= t[0]) & (channel.time_s <= t[-1])
        times, truth = channel.time_s[inside], channel.values[inside] * ref.factor
        index = np.searchsorted(t, times, side="right") - 1
        value, sigma = (v[index] for v in scored_estimate(estimates, name))
        error = value - truth
        rms = float(np.sqrt(np.mean(error ** 2))) if len(error) else math.nan
        scores.append({
            "channel": name, "column": ref.column, "samples": int(len(error)), "rms": rms,
            "bias": float(np.mean(error)) if len(error) else math.nan,
            "max_abs": float(np.max(np.abs(error))) if len(error) else math.nan,
            "coverage_2sigma": float(np.mean(np.abs(error) <= 2.0 * sigma)) if len(error) else math.nan,
            "sharpness": float(np.median(sigma) / rms) if len(error) and rms > 0.0 else math.nan,
            "limit_rms": ref.limit_rms, "passed": ref.limit_rms is None or rms <= ref.limit_rms,
            "unit": "m/s" if name in ("vx", "vy") else "rad"})
    return scores


def format_scores(log: Path, scores: list[dict], title: str = "") -> str:
    lines = [f"{log.name}: estimates against the reference{title}",
             f"  {'channel':<11} {'samples':>7} {'RMS':>9} {'bias':>9} {'max':>9} {'2σ cover':>8} {'σ/RMS':>6}"
             f" {'limit':>8}  unit"]
    for s in scores:
        shown = (lambda v: math.degrees(v)) if s["unit"] == "rad" else (lambda v: v)
        unit = "deg" if s["unit"] == "rad" else s["unit"]
        limit = "" if s["limit_rms"] is None else f"{shown(s['limit_rms']):8.3f}"
        verdict = "" if s["limit_rms"] is None else ("  pass" if s["passed"] else "  FAIL")
        lines.append(f"  {s['channel']:<11} {s['samples']:7d} {shown(s['rms']):9.3f} {shown(s['bias']):9.3f} "
                     f"{shown(s['max_abs']):9.3f} {s['coverage_2sigma']:8.2f} {s['sharpness']:6.2f} {limit:>8}  "
                     f"{unit}{verdict}")
    return "\n".join(lines)


def write_estimates(estimates: dict, gnss: dict, path: Path, csv: bool) -> Path:
    import pyarrow as pa
    import pyarrow.csv as pa_csv
    import pyarrow.parquet as pq

    columns = {**estimates, **{f"gnss_{k}": v for k, v in gnss.items()}}
    table = pa.table({k: pa.array(np.asarray(v)) for k, v in columns.items()})
    if csv:
        pa_csv.write_csv(table, path)
    else:
        pq.write_table(table, path)
    return path


def plot_scores(estimates: dict, reference: dict[str, Channel], cmap: ChannelMap, folder: Path) -> list[Path]:
    """One PNG per reference channel: the estimate with its ±2σ band and the reference."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    t = estimates["time_s"]
    for name, ref in cmap.reference.items():
        value, sigma = scored_estimate(estimates, name)
        scale, unit = (math.degrees(1.0), "deg") if name not in ("vx", "vy") else (1.0, "m/s")
        figure, axis = plt.subplots(figsize=(10, 4))
        axis.fill_between(t, scale * (value - 2 * sigma), scale * (value + 2 * sigma), alpha=0.25, label="±2σ")
        axis.plot(t, scale * value, label="estimate")
        channel = reference[ref.column]
        axis.plot(channel.time_s, scale * ref.factor * channel.values, label=f"reference ({ref.column})")
        axis.set_xlabel("time [s]")
        axis.set_ylabel(f"{name} [{unit}]")
        axis.legend(loc="best")
        figure.tight_layout()
        path = folder / f"{name}.png"
        figure.savefig(path, dpi=110)
        plt.close(figure)
        paths.append(path)
    return paths


def replay(log: Path, channels: Path, vehicle: Path, fmu_path: Path, out: Path | None = None,
           reference: Path | None = None, plots: bool = False, start: float | None = None, end: float | None = None,
           check: bool = False, csv: bool = False, gnss: str = "both") -> int:
    """The command (module docstring); returns the exit status."""
    if gnss not in GNSS_RUNS:
        raise InputError(f"--gnss {gnss!r}: one of {', '.join(GNSS_RUNS)}")
    log, cmap = Path(log), load_channel_map(Path(channels))
    ref_file = Path(reference) if reference is not None else (cmap.reference_file or log)
    fmu = FmuInstance(Path(fmu_path), "replay")
    try:
        parameters = load_vehicle(Path(vehicle), fmu)
        dt = float(parameters.get("sample_time_s", SAMPLE_TIME_S))
        inputs = replay_inputs(log, cmap, dt, start, end)
        ref = (read_channels(ref_file, [r.column for r in cmap.reference.values()], cmap.reference_time or
                             cmap.time_column) if cmap.reference else {})
        folder = Path(out) if out is not None else Path("results") / "replay" / log.stem
        if check:
            print(f"{log}: {len(inputs.time_s)} steps of {dt * 1e3:g} ms from {inputs.time_s[0]:.3f} s, "
                  f"{len(cmap.log_columns())} columns mapped, {len(cmap.reference)} reference channels: "
                  "the map fits the log (nothing written)")
            return 0
        check_writable_folder(folder)
        if inputs.absent:
            print(f"inputs the car does not have, declared unavailable: {', '.join(inputs.absent)}")
        # the log's missing inputs declared to the FMU (its values are then ignored); the vehicle
        # file may not claim the car has one the log lacks
        claimed = [a for a in inputs.absent if parameters.get(f"{a}{AVAILABLE_SUFFIX}") is True]
        if claimed:
            raise InputError(f"{vehicle}: {', '.join(f'{a}{AVAILABLE_SUFFIX}' for a in claimed)} = true, but "
                             f"{channels} lists {'it' if len(claimed) == 1 else 'them'} in absent")
        parameters = {**parameters, **{f"{a}{AVAILABLE_SUFFIX}": False for a in inputs.absent}}
        # the runs: with and without the receiver where the log has one (the last is the one judged)
        runs = [False, True] if gnss == "both" else [gnss == "with"]
        if inputs.gnss_values is None:
            runs = [False]
        for note in inputs.gnss_notes:
            print(f"GNSS: {note}")
        results = {}
        for use in runs:
            try:
                results[use] = run_estimator(fmu, parameters, inputs, use_gnss=use)
            except ValueError as error:  # the FMU refused a data-sheet value at initialisation, naming it
                raise InputError(f"{vehicle}: {str(error).splitlines()[0]}") from None
    finally:
        fmu.close()
    folder.mkdir(parents=True, exist_ok=True)
    suffix = ".csv" if csv else ".parquet"
    for use, estimates in results.items():
        name = "estimates" if use or len(results) == 1 else "estimates_without_gnss"
        written = write_estimates(estimates, inputs.gnss, folder / f"{name}{suffix}", csv)
        print(f"{log}: {len(inputs.time_s)} steps replayed{' with GNSS' if use else ''} -> {written}")
    if not cmap.reference:
        return 0
    all_scores = {}
    for use, estimates in results.items():
        scores = all_scores["with_gnss" if use else "without_gnss"] = score_reference(estimates, ref, cmap)
        title = "" if inputs.gnss_values is None else (", with GNSS" if use else ", without GNSS")
        print(format_scores(log, scores, title))
    if cmap.reference_note:
        print(f"  reference: {cmap.reference_note}")
    (folder / "scores.json").write_text(json.dumps(all_scores if len(all_scores) > 1 else scores, indent=1))
    if plots:
        for path in plot_scores(results[runs[-1]], ref, cmap, folder):
            print(f"  plot {path}")
    return 0 if all(s["passed"] for s in scores) else 1

