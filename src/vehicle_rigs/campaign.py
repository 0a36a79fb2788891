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

Every run is described by a ``RunSpec`` (``campaign_runs``: rig, world seed or noise seed,
vehicle, tire family, overrides, duration); its digest, with the FMUs' digest, names its result, so a finished run is
not run again (resumable; a failed one is tried again) and a changed FMU runs everything again.
Runs go through the FMUs and the SSP master exactly as ``bench_accuracy`` does. ``run_campaign``
submits them to a Dask cluster — by default a ``LocalCluster`` on this machine's cores, or any
scheduler by address — with the FMUs scattered to the workers once (each worker checks their
digest before use); a run that raises (an FMU error, an invalid parameter) or exceeds its timeout
is recorded with its error and the campaign goes on; each finished run is written at once, so an
interrupted campaign keeps them.

Results (``out_dir``): ``runs/<digest>.json`` per run, ``runs.parquet`` (run × signal: NRMS, RMS,
max, with the run's description and world as columns), ``summary.txt`` (``campaign_summary``:
per signal and rig: median, 95th percentile, worst run; then each rig's worst run against the
targets) and
``report.html`` (``campaign_report``: distributions and the worst runs' time histories).
"""

from __future__ import annotations

import json
import os
import tomllib
from collections.abc import Callable
from pathlib import Path

from vehicle_estimator.interface import INPUT_NAMES
from vehicle_plant.maneuvers import MANEUVERS

from .campaign_report import write_report
from .campaign_runs import FMU_FILES, Campaign, RunSpec, execute_run, fmu_digest, row_head, simulate
from .campaign_summary import summarize, write_table
from .evaluation_sets import REPORT_SEED, evaluation_set
from .fault_injection import FAULT_KINDS, Fault
from .fmu_runner import DEFAULT_FMU_DIR
from .sensitivity import parse_tables

__all__ = ["RunSpec", "Campaign", "run_campaign", "execute_run", "fmu_digest", "load_campaign", "summarize",
           "simulate", "write_table", "FMU_FILES"]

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
                        row = {**row_head(spec, digest), "error": f"{type(error).__name__}: {error}"}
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
