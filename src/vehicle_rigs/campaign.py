"""Campaigns: many rig runs described by a TOML file, run on Dask, scored, resumable.

A campaign file names its evaluation set and a Monte-Carlo grid::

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
    sensor_sets = ["full", "can_only"]          # optional: the cars' sensor sets (vehicle_rigs.sensor_sets)
    mountings = ["cluster", "logger_untold"]    # optional: the IMU's mounting (vehicle_rigs.worlds.MOUNTINGS)
    gnss = ["none", "drawn"]                    # optional: each world without and with its GNSS receiver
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
import math
import os
import tomllib
from collections.abc import Callable
from pathlib import Path

from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.parameter_names import flat_parameters
from vehicle_plant.maneuvers import MANEUVERS
from vehicle_plant.parameters import PAYLOAD_CASES, TIRE_FAMILIES, VEHICLES

from .campaign_report import write_report
from .campaign_runs import FMU_FILES, Campaign, RunSpec, execute_run, fmu_digest, row_head, simulate
from .campaign_summary import summarize, write_table
from .evaluation_sets import REPORT_SEED, SET_NAMES, evaluation_set
from .fault_injection import FAULT_KINDS, Fault
from .fmu_runner import DEFAULT_FMU_DIR
from .input_checks import InputError, check_keys, check_type, known
from .scoring import PAIRS
from .sensitivity import parse_tables
from .sensor_sets import SENSOR_SETS
from .ssp_sources import ssp_folder
from .worlds import GNSS_RECEIVERS, MOUNTINGS

__all__ = ["RunSpec", "Campaign", "run_campaign", "execute_run", "fmu_digest", "load_campaign", "summarize",
           "simulate", "write_table", "FMU_FILES"]

def _list_of(where: str, value, kind: str, allowed) -> list:
    """A non-empty list of names from ``allowed``."""
    if not isinstance(value, list) or not value:
        raise InputError(f"{where}: expected a non-empty list of {kind}s, found {value!r}")
    return [known(kind, v, allowed, where) for v in value]


def _number(where: str, value, positive: bool = False, integer: bool = False) -> float:
    check_type(where, value, (int,) if integer else (int, float), "an integer" if integer else "a finite number")
    if (value <= 0) if positive else (value < 0):
        raise InputError(f"{where}: {value!r} must be {'positive' if positive else 'zero or more'}")
    return value


def _overrides(where: str, table) -> None:
    """Estimator parameter overrides: known names, each of its parameter's type."""
    if not isinstance(table, dict):
        raise InputError(f"{where}: expected a table of estimator parameters, found {table!r}")
    nominal = flat_parameters(EstimatorParameters())
    for key, value in table.items():
        known("estimator parameter", key, nominal, where)
        expected = type(nominal[key])
        ok = isinstance(value, bool) if expected is bool else (
            isinstance(value, (int, float)) and not isinstance(value, bool) if expected in (int, float)
            else isinstance(value, expected))
        if not ok or (expected is int and not isinstance(value, int)):
            raise InputError(f"{where}: {key} = {value!r}: expected a {expected.__name__}")


_TOP = ("campaign", "grid", "faults", "sensitivity")
_CAMPAIGN_KEYS = ("name", "set", "report_seed")
_GRID_KEYS = ("rigs", "vehicles", "tire_families", "worlds", "catalogue", "duration_s", "estimator", "sensor_sets",
              "mountings", "gnss")
_FAULT_KEYS = ("rigs", "vehicles", "channels", "kinds", "start_s", "duration_s", "noise_seed", "run_s", "double",
               "gnss",
               "double_kinds", "worlds", "catalogue")
_TABLE_KEYS = ("table", "title", "rig", "payload", "data_sheet", "vary", "cases", "offsets", "factors", "estimator",
               "rows", "window_s", "case_labels", "note")
_ROW_KEYS = ("signal", "thesis", "label", "rig", "payload", "data_sheet", "vary", "window_s")


def check_campaign_file(data: dict, path: Path) -> None:
    """The campaign file's schema: every table and key known (a misspelt key is refused, with the
    allowed ones), every name known (rigs, vehicles, tire families, inputs, fault kinds, estimator
    parameters, signals, payload cases) and every number of the right kind."""
    check_keys(f"{path}", data, _TOP)
    head = data.get("campaign", {})
    if not isinstance(head, dict):
        raise InputError(f"{path}: [campaign] must be a table")
    check_keys(f"{path}: [campaign]", head, _CAMPAIGN_KEYS)
    if "name" in head:
        check_type(f"{path}: [campaign] name", head["name"], str, "a name")
    if "set" in head:
        known("evaluation set", head["set"], SET_NAMES, f"{path}: [campaign] set")
    if "report_seed" in head:
        _number(f"{path}: [campaign] report_seed", head["report_seed"], integer=True)
    if "grid" in data:
        grid, where = _run_table(data, "grid", _GRID_KEYS, path)
        if "duration_s" in grid:
            _number(f"{where} duration_s", grid["duration_s"], positive=True)
        if "estimator" in grid:
            _overrides(f"{where} estimator", grid["estimator"])
        if "sensor_sets" in grid:
            _list_of(f"{where} sensor_sets", grid["sensor_sets"], "sensor set", SENSOR_SETS)
        if "mountings" in grid:
            _list_of(f"{where} mountings", grid["mountings"], "IMU mounting", MOUNTINGS)
        if "gnss" in grid:
            _list_of(f"{where} gnss", grid["gnss"], "GNSS receiver", GNSS_RECEIVERS)
    if "faults" in data:
        table, where = _run_table(data, "faults", _FAULT_KEYS, path)
        if "channels" in table:
            _list_of(f"{where} channels", table["channels"], "estimator input", INPUT_NAMES)
        for key in ("kinds", "double_kinds"):
            if key in table:
                _list_of(f"{where} {key}", table[key], "fault kind", FAULT_KINDS)
        for key in ("start_s", "noise_seed"):
            if key in table:
                _number(f"{where} {key}", table[key], integer=key == "noise_seed")
        for key in ("duration_s", "run_s"):
            if key in table:
                _number(f"{where} {key}", table[key], positive=True)
        for pair in table.get("double", []):
            if not (isinstance(pair, list) and len(pair) == 2):
                raise InputError(f"{where} double: each entry is a pair of inputs, found {pair!r}")
            _list_of(f"{where} double", pair, "estimator input", INPUT_NAMES)
    if "sensitivity" in data:
        if not isinstance(data["sensitivity"], list):
            raise InputError(f"{path}: sensitivity must be an array of tables ([[sensitivity]])")
        for entry in data["sensitivity"]:
            where = f"{path}: [[sensitivity]] table {entry.get('table', '?')}"
            check_keys(where, entry, _TABLE_KEYS)
            if "rig" in entry:
                known("rig", entry["rig"], MANEUVERS, f"{where} rig")
            if "estimator" in entry:
                _overrides(f"{where} estimator", entry["estimator"])
            for row in entry.get("rows", []):
                check_keys(f"{where} row {row.get('signal', '?')}", row, _ROW_KEYS)
                if "signal" in row:
                    known("signal", row["signal"], PAIRS, f"{where} row")
                for key in ("payload", "data_sheet"):
                    if key in row:
                        known("payload case", row[key], PAYLOAD_CASES, f"{where} row {row.get('signal')}")


def _run_table(data: dict, name: str, keys: tuple[str, ...], path: Path) -> tuple[dict, str]:
    """A ``[grid]`` or ``[faults]`` table checked for what both share: a table, known keys, the
    rigs / vehicles / tire families / worlds, and ``catalogue`` a boolean. Returns it and its label."""
    table, where = data[name], f"{path}: [{name}]"
    if not isinstance(table, dict):
        raise InputError(f"{where} must be a table")
    check_keys(where, table, keys)
    _grid_values(where, table)
    if "catalogue" in table:
        check_type(f"{where} catalogue", table["catalogue"], bool, "true or false")
    return table, where


def _grid_values(where: str, table: dict) -> None:
    if "rigs" in table:
        _list_of(f"{where} rigs", table["rigs"], "rig", MANEUVERS)
    if "vehicles" in table:
        _list_of(f"{where} vehicles", table["vehicles"], "vehicle", VEHICLES)
    if "tire_families" in table:
        _list_of(f"{where} tire_families", table["tire_families"], "tire family", TIRE_FAMILIES)
    if "worlds" in table:
        _number(f"{where} worlds", table["worlds"], integer=True)


def check_estimator_overrides(campaign: Campaign, fmu_dir: Path) -> None:
    """Every estimator override of the campaign's runs within the range the estimator FMU in
    ``fmu_dir`` declares for it (checked before any run starts, not by each run failing)."""
    from fmpy import read_model_description

    overrides = {pair for spec in campaign.runs for pair in spec.estimator_overrides}
    if not overrides:
        return
    variables = {v.name: v for v in read_model_description(str(Path(fmu_dir) / FMU_FILES[2])).modelVariables}
    for key, value in sorted(overrides, key=repr):
        variable = variables.get(key)
        if variable is None or isinstance(value, (bool, str)):
            continue  # a name the file check knows but this FMU lacks fails its runs, named
        low = -math.inf if variable.min is None else float(variable.min)
        high = math.inf if variable.max is None else float(variable.max)
        if not low <= value <= high:
            raise InputError(f"campaign {campaign.name}: estimator {key} = {value:g} is outside its allowed range "
                             f"[{low:g}, {high:g}]")


# The campaign files shipped with the package (standard, faults, thesis_sensitivity): ssp/campaigns/
SHIPPED_CAMPAIGNS = ssp_folder() / "campaigns"


def shipped_campaigns() -> list[str]:
    """The names of the shipped campaign files."""
    return sorted(p.stem for p in SHIPPED_CAMPAIGNS.glob("*.toml"))


def resolve_campaign(name: str | Path) -> Path:
    """A campaign file by path, or a shipped one by name (``standard``: the package's
    ``campaigns/standard.toml``); an InputError naming both choices otherwise."""
    path = Path(name)
    if path.is_file():
        return path
    shipped = SHIPPED_CAMPAIGNS / f"{path.stem}.toml"
    if path.parent == Path(".") and shipped.is_file():
        return shipped
    raise InputError(f"campaign {str(name)!r}: no such file, and not a shipped campaign "
                     f"({', '.join(shipped_campaigns())})")


def load_campaign(path: Path, set_name: str | None = None) -> Campaign:
    """Read and check a campaign file (``check_campaign_file``); an InputError (a ValueError)
    names the file and the entry at fault. ``set_name`` (tuning, validation, report) runs the
    file's grid on that evaluation set instead of its own."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise InputError(f"{path}: {error}") from None
    check_campaign_file(data, path)
    head, grid = data.get("campaign", {}), data.get("grid", {"rigs": []} if "sensitivity" in data else {})
    name = head.get("name", path.stem)
    try:
        chosen = evaluation_set(set_name or head.get("set", "validation"), int(head.get("report_seed", REPORT_SEED)))
    except ValueError as error:
        raise InputError(f"{path}: {error}") from None
    rigs = grid.get("rigs", list(MANEUVERS))
    vehicles = grid.get("vehicles", [None])
    families = grid.get("tire_families", [None])
    worlds = int(grid.get("worlds", 0))
    duration = grid.get("duration_s")
    overrides = tuple(sorted(grid.get("estimator", {}).items()))
    # the car's sensor set and IMU mounting ("full" and "cluster" are the runs without them)
    cars = [(None if s == "full" else s, None if m == "cluster" else m, r)
            for s in grid.get("sensor_sets", ["full"]) for m in grid.get("mountings", ["cluster"])
            for r in grid.get("gnss", [None])]
    runs: list[RunSpec] = []
    if grid.get("catalogue", False):
        runs += [RunSpec(rig, noise_seed=seed, duration_s=duration, estimator_overrides=overrides, sensor_set=s,
                         mounting=m, gnss=r) for rig in rigs for seed in chosen.sensor_seeds for s, m, r in cars]
    for rig in rigs:
        for vehicle in vehicles:
            for family in families:
                runs += [RunSpec(rig, world_seed=seed, vehicle=vehicle, tire_family=family, duration_s=duration,
                                 estimator_overrides=overrides, sensor_set=s, mounting=m, gnss=r)
                         for seed in chosen.world_seeds[:worlds] for s, m, r in cars]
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
        raise InputError(f"{path}: the campaign has no runs ([grid] worlds = 0 and catalogue = false)")
    return Campaign(name, chosen.name, tuple(runs), tables)


def _fault_runs(table: dict, chosen, path: Path) -> list[RunSpec]:
    """The runs of a ``[faults]`` table: for each rig × vehicle on the catalogue rig (with the
    set's first noise seed; ``catalogue = false`` leaves it out) and on each of the set's first
    ``worlds`` world draws (the world draws its vehicle when ``vehicles`` is not given): each input
    × kind once with one fault, the ``double`` pairs with both channels faulty at once
    (``double_kinds``), and the run clean (the false-alarm runs and the references the faulted
    runs are compared with)."""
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
    worlds = int(table.get("worlds", 0))
    faulted = [((channel, kind, start, duration, None),) for channel in channels for kind in kinds]
    double_kinds = table.get("double_kinds", ["nan", "stuck", "bias"])
    faulted += [tuple((channel, kind, start, duration, None) for channel in pair)
                for pair in table.get("double", []) for kind in double_kinds]
    receivers = table.get("gnss", [None])  # each world without and with its GNSS receiver, if named
    if receivers != [None]:
        _list_of(f"{path} [faults] gnss", receivers, "GNSS receiver", GNSS_RECEIVERS)
    runs = []
    for rig in rigs:
        for vehicle in vehicles:
            for gnss in receivers:
                if table.get("catalogue", True):
                    runs += [RunSpec(rig, noise_seed=seed, vehicle=vehicle, duration_s=run_s, faults=faults, gnss=gnss)
                             for faults in [None, *faulted]]
                for world in chosen.world_seeds[:worlds]:
                    runs += [RunSpec(rig, world_seed=world, vehicle=vehicle, duration_s=run_s, faults=faults,
                                     gnss=gnss) for faults in [None, *faulted]]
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
