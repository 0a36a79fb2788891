"""Campaigns (SPEC 12): many rig runs described by a TOML file, run on Dask, scored, resumable.

A campaign file names its evaluation set (SPEC 11) and a Monte-Carlo grid::

    [campaign]
    name = "standard"
    set = "validation"            # tuning | validation | report  (report_seed = N for another draw)

    [grid]
    rigs = ["M1", "M3", "M10"]
    vehicles = ["suv_equinox", "light_van"]     # optional: without it each world draws its vehicle
    tire_families = ["summer", "winter"]        # optional, likewise
    worlds = 2                                  # the set's first N world draws per combination
    catalogue = true                            # also each rig as it is, on the set's noise seeds
    duration_s = 5.0                            # optional: every run cut to this length
    estimator = { vy_straight_hold_s = 0.6 }    # optional estimator parameter overrides

and/or one-at-a-time sensitivity tables (``[[sensitivity]]``, see ``vehicle_rigs.sensitivity``).

Every run is described by a ``RunSpec`` (rig, world seed or noise seed, vehicle, tire family,
overrides, duration); its digest, with the FMUs' digest, names its result, so a finished run is
not run again (resumable; a failed one is tried again) and a changed FMU runs everything again.
Runs go through the FMUs and the SSP master exactly as ``bench_accuracy`` does. ``run_campaign``
submits them to a Dask cluster — by default a ``LocalCluster`` on this machine's cores, or any
scheduler by address — with the FMUs scattered to the workers once (each worker checks their
digest before use); a run that raises (an FMU error, an invalid parameter) or exceeds its timeout
is recorded with its error and the campaign goes on; each finished run is written at once, so an
interrupted campaign keeps them.

Results (``out_dir``): ``runs/<digest>.json`` per run, ``runs.parquet`` (run × signal: NRMS, RMS,
max, with the run's description and world as columns), ``summary.txt`` (per signal and rig:
median, 95th percentile, worst run; then each rig's worst run against the targets) and
``report.html`` (``campaign_report``: distributions and the worst runs' time histories).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import time
import tomllib
import traceback
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from vehicle_plant.maneuvers import MANEUVERS

from .evaluation_sets import REPORT_SEED, evaluation_set
from .fmu_runner import DEFAULT_FMU_DIR
from .scoring import PAIRS
from .targets import CONTROLS, MASS_BAND, targets

__all__ = ["RunSpec", "Campaign", "run_campaign", "execute_run", "fmu_digest", "load_campaign", "summarize"]

FMU_FILES = ("ManeuverDriverFmu.fmu", "VehiclePlant.fmu", "IntegratedEstimatorFmu.fmu")


_ADDED_FIELDS = ("payload", "score_window_s", "faults")  # left out of the digest while unset: older results stay valid


@dataclass(frozen=True)
class RunSpec:
    """Everything that decides one run's result."""

    rig: str
    world_seed: int | None = None  # a drawn world (vehicle_rigs.worlds), or None: the catalogue rig
    noise_seed: int | None = None  # the catalogue rig's sensor-noise seed (None: its own)
    vehicle: str | None = None
    tire_family: str | None = None
    duration_s: float | None = None
    estimator_overrides: tuple[tuple[str, float | int | bool | str], ...] = ()
    payload: str | None = None  # the catalogue rig with another payload case (None: its own)
    score_window_s: tuple[float, float] | None = None  # score only this time window (None: the whole run)
    # Sensor faults injected between the plant and the estimator (issue 13): each
    # (channel, kind, start_s, duration_s, magnitude or None), see fault_injection.Fault.
    faults: tuple[tuple, ...] | None = None

    def fault_list(self) -> tuple:
        from .fault_injection import Fault

        return tuple(Fault(*f) for f in self.faults or ())

    def digest(self, fmus: str) -> str:
        described = {k: v for k, v in asdict(self).items() if v is not None or k not in _ADDED_FIELDS}
        text = json.dumps({"run": described, "fmus": fmus}, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:20]

    def label(self) -> str:
        world = f"w{self.world_seed}" if self.world_seed is not None else f"s{self.noise_seed}"
        parts = [self.rig, self.vehicle or "", self.tire_family or "", world, self.payload or ""]
        if self.estimator_overrides:  # runs that differ only in their estimator data stay apart
            parts.append("p" + hashlib.sha1(repr(self.estimator_overrides).encode()).hexdigest()[:6])
        if self.score_window_s is not None:
            parts.append(f"t{self.score_window_s[0]:g}-{self.score_window_s[1]:g}")
        if self.faults:
            parts.append("+".join(f.label() for f in self.fault_list()))
        return "_".join(p for p in parts if p)


@dataclass(frozen=True)
class Campaign:
    name: str
    set_name: str
    runs: tuple[RunSpec, ...]
    sensitivity: tuple = ()  # vehicle_rigs.sensitivity.SensitivityTable, one per [[sensitivity]] table


def load_campaign(path: Path, set_name: str | None = None) -> Campaign:
    """Read a campaign file; a ValueError names the file and the entry at fault. ``set_name``
    (tuning, validation, report) runs the file's grid on that evaluation set instead of its own."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise ValueError(f"{path}: {error}") from None
    head, grid = data.get("campaign", {}), data.get("grid", {"rigs": []} if "sensitivity" in data else {})
    name = head.get("name", path.stem)
    try:
        chosen = evaluation_set(set_name or head.get("set", "validation"), int(head.get("report_seed", REPORT_SEED)))
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    rigs = grid.get("rigs", list(MANEUVERS))
    unknown = [r for r in rigs if r not in MANEUVERS]
    if unknown:
        raise ValueError(f"{path}: [grid] rigs: unknown rig {unknown[0]!r}; known: {', '.join(MANEUVERS)}")
    vehicles = grid.get("vehicles", [None])
    families = grid.get("tire_families", [None])
    worlds = int(grid.get("worlds", 0))
    duration = grid.get("duration_s")
    overrides = tuple(sorted(grid.get("estimator", {}).items()))
    runs: list[RunSpec] = []
    if grid.get("catalogue", False):
        runs += [RunSpec(rig, noise_seed=seed, duration_s=duration, estimator_overrides=overrides)
                 for rig in rigs for seed in chosen.sensor_seeds]
    for rig in rigs:
        for vehicle in vehicles:
            for family in families:
                runs += [RunSpec(rig, world_seed=seed, vehicle=vehicle, tire_family=family, duration_s=duration,
                                 estimator_overrides=overrides) for seed in chosen.world_seeds[:worlds]]
    if "faults" in data:
        runs += _fault_runs(data["faults"], chosen, path)
    tables = ()
    if "sensitivity" in data:
        from .sensitivity import parse_tables

        tables = parse_tables(data["sensitivity"], chosen, path)
        known = set(runs)
        for table in tables:
            for spec in table.runs():
                if spec not in known:
                    known.add(spec)
                    runs.append(spec)
    if not runs:
        raise ValueError(f"{path}: the campaign has no runs ([grid] worlds = 0 and catalogue = false)")
    return Campaign(name, chosen.name, tuple(runs), tables)


def _fault_runs(table: dict, chosen, path: Path) -> list[RunSpec]:
    """The runs of a ``[faults]`` table: each rig × vehicle × input × kind once with one fault, the
    ``double`` pairs with both channels faulty at once (``double_kinds``), and each rig × vehicle
    clean (the false-alarm runs and the references the faulted runs are compared with)."""
    from vehicle_estimator.interface import INPUT_NAMES

    from .fault_injection import FAULT_KINDS, Fault

    rigs = table.get("rigs", ["M3"])
    vehicles = table.get("vehicles", [None])
    channels = table.get("channels", list(INPUT_NAMES))
    kinds = table.get("kinds", list(FAULT_KINDS))
    start, duration = float(table.get("start_s", 8.0)), float(table.get("duration_s", 1.0))
    seed = int(table.get("noise_seed", chosen.sensor_seeds[0]))
    run_s = table.get("run_s")  # each run cut to this length (None: the rig's own)
    try:
        for channel in channels:
            for kind in kinds:
                Fault(channel, kind, start, duration)
    except ValueError as error:
        raise ValueError(f"{path}: [faults]: {error}") from None
    runs = []
    for rig in rigs:
        if rig not in MANEUVERS:
            raise ValueError(f"{path}: [faults] rigs: unknown rig {rig!r}")
        for vehicle in vehicles:
            faulted = [((channel, kind, start, duration, None),) for channel in channels for kind in kinds]
            double_kinds = table.get("double_kinds", ["nan", "stuck", "bias"])
            faulted += [tuple((channel, kind, start, duration, None) for channel in pair)
                        for pair in table.get("double", []) for kind in double_kinds]
            runs += [RunSpec(rig, noise_seed=seed, vehicle=vehicle, duration_s=run_s, faults=faults)
                     for faults in [None, *faulted]]
    return runs


def fmu_digest(fmu_dir: Path) -> str:
    h = hashlib.sha256()
    for name in FMU_FILES:
        path = Path(fmu_dir) / name
        if not path.is_file():
            raise FileNotFoundError(f"FMU not found: {path} (run `python -m vehicle_rigs build`)")
        h.update(path.read_bytes())
    return h.hexdigest()[:20]


_WORKER_FMUS: dict[str, Path] = {}


def _worker_fmu_dir(fmus: dict[str, bytes], digest: str) -> Path:
    """The FMUs unpacked once per worker process, checked against their digest."""
    if digest not in _WORKER_FMUS:
        h = hashlib.sha256()
        for name in FMU_FILES:
            h.update(fmus[name])
        if h.hexdigest()[:20] != digest:
            raise RuntimeError(f"FMUs received do not match their digest {digest}")
        folder = Path(tempfile.mkdtemp(prefix=f"campaign_fmus_{digest}_"))
        for name in FMU_FILES:
            (folder / name).write_bytes(fmus[name])
        _WORKER_FMUS[digest] = folder
    return _WORKER_FMUS[digest]


def execute_run(spec: RunSpec, fmus: dict[str, bytes], digest: str, timeout_s: float | None = None) -> dict:
    """Run ``spec`` through the FMUs and the SSP master; the result row (never raises: an error,
    a timeout included, is recorded in the row's ``error``)."""
    from .scoring import score

    start = time.perf_counter()
    row = _row_head(spec, digest)
    try:
        fmu_dir = _worker_fmu_dir(fmus, digest)
        maneuver, drawn, result = simulate(spec, fmu_dir, timeout_s)
        flagged = (result["estimator.input_fault"] != 0) | (result.get("estimator.input_implausible", 0) != 0)
        if spec.faults:
            from .fault_injection import fault_metrics

            clean = _clean_result(replace(spec, faults=None), fmu_dir, digest, timeout_s)
            row["fault"] = fault_metrics(clean, result, spec.fault_list())
            flagged = flagged & (result["time"] < min(f.start_s for f in spec.fault_list()) - 1e-9)
        row["flagged_samples"] = int(np.count_nonzero(flagged))  # a clean run's are false alarms
        from .fault_injection import flagged_inputs

        implausible = result.get("estimator.input_implausible")
        row["flagged_inputs"] = flagged_inputs(result["estimator.input_fault"][flagged],
                                               None if implausible is None else implausible[flagged])
        if spec.score_window_s is not None:
            inside = (result["time"] >= spec.score_window_s[0]) & (result["time"] <= spec.score_window_s[1])
            result = {name: values[inside] for name, values in result.items()}
        s = score(maneuver.id, result, mass_band=MASS_BAND)
        row.update({f"world_{k}": v for k, v in drawn.items()})
        row["signals"] = []
        for sig in s.signals:
            truth = result[f"plant.{PAIRS[sig.signal][0]}"] * PAIRS[sig.signal][2]
            peak = float(np.max(np.abs(truth)))
            row["signals"].append({**asdict(sig), "truth_peak": peak, "excited": peak >= _excitation(sig.signal)})
        row.update(mass_error_percent=s.mass_error_percent, mass_convergence_s=s.mass_convergence_s,
                   bank_steady_error_deg=s.bank_steady_error_deg, grade_steady_error_deg=s.grade_steady_error_deg,
                   bank_settle_s=s.bank_settle_s, grade_settle_s=s.grade_settle_s,
                   bank_rms_deg=_rms_deg(result, "road_bank"), grade_rms_deg=_rms_deg(result, "road_grade"))
        row["error"] = None
    except Exception as error:  # a failed run is a result too (SPEC 12)
        row["error"] = f"{type(error).__name__}: {error}"
        row["traceback"] = traceback.format_exc(limit=5)
    row["wall_s"] = time.perf_counter() - start
    return row


def _row_head(spec: RunSpec, digest: str) -> dict:
    """The columns that describe a run (every row has them, finished or failed)."""
    return {"run": spec.label(), "digest": spec.digest(digest), **asdict(spec),
            "estimator_overrides": json.dumps(dict(spec.estimator_overrides))}


def simulate(spec: RunSpec, fmu_dir: Path, timeout_s: float | None = None) -> tuple:
    """(maneuver, drawn world values, recorded result) of ``spec`` through the FMUs in ``fmu_dir``."""
    from vehicle_estimator.integrated import EstimatorParameters, flat_parameters

    from .ssp_master import load_rig, pack_rig, run_rig
    from .ssp_sources import write_rig
    from .worlds import draw_world

    base = MANEUVERS[spec.rig]
    if spec.duration_s is not None:
        base = replace(base, duration_s=float(spec.duration_s))
    if spec.payload is not None:
        base = replace(base, payload=spec.payload)
    if spec.world_seed is None and spec.vehicle is not None:  # the catalogue rig on another vehicle
        base = base.on_vehicle(spec.vehicle, spec.tire_family or "summer")
    if spec.world_seed is not None:
        world = draw_world(base, spec.world_seed, spec.vehicle, spec.tire_family)
        maneuver, params, drawn = world.maneuver, world.estimator, world.drawn
    else:
        maneuver = base if spec.noise_seed is None else replace(
            base, sensors=replace(base.sensors, seed=spec.noise_seed))
        params, drawn = EstimatorParameters(), {"vehicle": base.vehicle, "tire_family": base.tire_family}
        if spec.vehicle is not None and spec.vehicle != MANEUVERS[spec.rig].vehicle:
            # The catalogue rig on another car: the estimator is given that car's data sheet.
            from vehicle_plant.parameters import VEHICLES

            from .worlds import datasheet

            params = replace(params, vehicle=datasheet(VEHICLES[spec.vehicle]))
    flat = flat_parameters(params)
    for key, value in spec.estimator_overrides:
        if key not in flat:
            raise ValueError(f"unknown estimator parameter {key!r}")
        flat[key] = value
    with tempfile.TemporaryDirectory(prefix="campaign_run_") as tmp:
        folder = write_rig(maneuver, Path(tmp) / "rig", flat)
        injector = None
        if spec.faults:
            from .fault_injection import FaultInjector

            injector = FaultInjector(spec.fault_list(), seed=maneuver.sensors.seed)
        result = run_rig(load_rig(pack_rig(folder, fmu_dir, Path(tmp) / "rig.ssp")), timeout_s=timeout_s,
                         injector=injector)
    return maneuver, drawn, result


_CLEAN_CACHE: dict[str, dict] = {}  # per worker process: the clean runs the fault runs compare with


def _clean_result(spec: RunSpec, fmu_dir: Path, digest: str, timeout_s: float | None) -> dict:
    key = spec.digest(digest)
    if key not in _CLEAN_CACHE:
        if len(_CLEAN_CACHE) >= 8:
            _CLEAN_CACHE.pop(next(iter(_CLEAN_CACHE)))
        _CLEAN_CACHE[key] = simulate(spec, fmu_dir, timeout_s)[2]
    return _CLEAN_CACHE[key]


def _excitation(signal: str) -> float:
    """SPEC 11: below this peak of its truth (in the reported unit) a signal is scored by its RMS
    error, not its NRMS (a near-zero denominator)."""
    if signal == "vy":
        return 0.5  # m/s
    if signal == "roll":
        return 1.0  # deg
    if signal == "pitch":
        return 0.5  # deg
    if signal[:3] in ("fx_", "fy_", "fz_"):
        return 1000.0  # N
    return 0.0


def _rms_deg(result: dict, name: str) -> float:
    err = result[f"estimator.{name}"] - result[f"plant.true_{name}"]
    return math.degrees(float(np.sqrt(np.mean(err**2))))


def run_campaign(campaign: Campaign, out_dir: Path, scheduler: str | None = None, fmu_dir: Path = DEFAULT_FMU_DIR,
                 workers: int | None = None, timeout_s: float = 900.0, progress: bool = True,
                 on_row: Callable[[dict], None] | None = None, report: bool = True) -> list[dict]:
    """Run every unfinished run of ``campaign`` on Dask; return all rows (finished before and now).
    ``timeout_s`` bounds each run's wall time; ``on_row`` is called with each row as it finishes."""
    from distributed import Client, LocalCluster, as_completed
    from tqdm import tqdm

    out_dir = Path(out_dir)
    runs_dir = out_dir / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    digest = fmu_digest(fmu_dir)
    pending = [spec for spec in campaign.runs if not _finished(runs_dir / f"{spec.digest(digest)}.json")]
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        if pending:
            fmus = client.scatter({name: (Path(fmu_dir) / name).read_bytes() for name in FMU_FILES}, broadcast=True)
            futures = {client.submit(execute_run, spec, fmus, digest, timeout_s, pure=False): spec for spec in pending}
            failures = 0
            bar = tqdm(total=len(pending), desc=campaign.name, unit="run", disable=not progress)
            try:
                for future in as_completed(futures):
                    spec = futures[future]
                    try:
                        row = future.result()
                    except Exception as error:  # the worker died, or the task could not be run
                        row = {**_row_head(spec, digest), "error": f"{type(error).__name__}: {error}"}
                    failures += row.get("error") is not None
                    (runs_dir / f"{row['digest']}.json").write_text(json.dumps(row, default=str))
                    if on_row is not None:
                        on_row(row)
                    bar.set_postfix(failed=failures)
                    bar.update(1)
            finally:
                bar.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    rows = [json.loads((runs_dir / f"{spec.digest(digest)}.json").read_text()) for spec in campaign.runs
            if (runs_dir / f"{spec.digest(digest)}.json").is_file()]
    write_table(rows, out_dir / "runs.parquet")
    (out_dir / "summary.txt").write_text(summarize(rows, campaign))
    if report:
        from .campaign_report import write_report

        write_report(rows, campaign, out_dir, fmu_dir)
    return rows


def _finished(path: Path) -> bool:
    """Whether the run stored at ``path`` finished: a failed run (an error, a timeout, a worker that
    died) is tried again when the campaign is resumed."""
    if not path.is_file():
        return False
    try:
        return json.loads(path.read_text()).get("error") is None
    except (OSError, ValueError):
        return False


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
        from .fault_injection import summarize_faults

        lines.append(summarize_faults(rows))
    if campaign.sensitivity:
        from .sensitivity import format_tables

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
