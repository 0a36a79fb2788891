"""One campaign run: what decides its result (``RunSpec``), and running it through the FMUs.

A ``RunSpec`` names a rig, a world seed or noise seed, the vehicle, the tire family, estimator
overrides, the duration, a payload and injected faults; its digest with the FMUs' digest names
its result. ``simulate`` runs it through the FMUs and the SSP master (as ``bench_accuracy`` does),
``execute_run`` scores it into a result row and never raises. ``Campaign`` is the runs of one
campaign file (``campaign.load_campaign``).
"""

from __future__ import annotations

import hashlib
import json
import math
import tempfile
import time
import traceback
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.parameter_names import canonical_parameter_name, flat_parameters
from vehicle_estimator.vehicle_data_sheet import WHEELS
from vehicle_plant.maneuvers import MANEUVERS

from .calibration import flag_reliability, output_calibration, validity_bounds
from .fault_injection import flagged_inputs
from .scoring import PAIRS, excitation_floor, score
from .ssp_master import load_rig, pack_rig, run_rig
from .ssp_sources import write_rig
from .targets import MASS_BAND
from .worlds import draw_world

__all__ = ["FMU_FILES", "RunSpec", "Campaign", "execute_run", "fmu_digest", "simulate", "run_setup", "row_head",
           "score_into"]

FMU_FILES = ("ManeuverDriverFmu.fmu", "VehiclePlant.fmu", "IntegratedEstimatorFmu.fmu")


# left out of the digest while unset: older results stay valid
_ADDED_FIELDS = ("payload", "score_window_s", "faults", "sensor_set", "mounting", "gnss")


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
    # Sensor faults injected between the plant and the estimator: each
    # (channel, kind, start_s, duration_s, magnitude or None), see fault_injection.Fault.
    faults: tuple[tuple, ...] | None = None
    sensor_set: str | None = None  # the car's sensor set (vehicle_rigs.sensor_sets; None: every input)
    mounting: str | None = None  # how its IMU is mounted (vehicle_rigs.worlds.MOUNTINGS; None: as drawn)
    gnss: str | None = None  # its GNSS receiver (vehicle_rigs.worlds.GNSS_RECEIVERS; None: none)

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
        parts += [p for p in (self.sensor_set, self.mounting) if p not in (None, "full", "cluster")]
        if self.gnss is not None:
            parts.append(f"gnss_{self.gnss}")
        return "_".join(p for p in parts if p)


@dataclass(frozen=True)
class Campaign:
    name: str
    set_name: str
    runs: tuple[RunSpec, ...]
    sensitivity: tuple = ()  # vehicle_rigs.sensitivity.SensitivityTable, one per [[sensitivity]] table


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
    start = time.perf_counter()
    row = row_head(spec, digest)
    try:
        fmu_dir = _worker_fmu_dir(fmus, digest)
        maneuver, drawn, result = simulate(spec, fmu_dir, timeout_s)
        clean = None
        if spec.faults:
            clean = _clean_result(replace(spec, faults=None), fmu_dir, digest, timeout_s)
        score_into(row, spec, maneuver, drawn, result, clean)
    except Exception as error:  # a failed run is a result too
        row["error"] = f"{type(error).__name__}: {error}"
        row["traceback"] = traceback.format_exc(limit=5)
    row["wall_s"] = time.perf_counter() - start
    return row


def score_into(row: dict, spec: RunSpec, maneuver, drawn: dict, result: dict[str, np.ndarray],
               clean: dict | None = None) -> dict:
    """Fill ``row`` with the scores of one run's recorded ``result`` (``clean``: the same run
    without its faults, for a fault run); whichever engine produced the result."""
    flagged = (result["estimator.input_fault"] != 0) | (result.get("estimator.input_implausible", 0) != 0)
    if spec.faults:
        from .fault_injection import fault_metrics

        row["fault"] = fault_metrics(clean, result, spec.fault_list())
        flagged = flagged & (result["time"] < min(f.start_s for f in spec.fault_list()) - 1e-9)
    row["flagged_samples"] = int(np.count_nonzero(flagged))  # a clean run's are false alarms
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
        row["signals"].append({**asdict(sig), "truth_peak": peak, "excited": peak >= excitation_floor(sig.signal)})
    row.update(mass_error_percent=s.mass_error_percent, mass_convergence_s=s.mass_convergence_s,
               bank_steady_error_deg=s.bank_steady_error_deg, grade_steady_error_deg=s.grade_steady_error_deg,
               bank_settle_s=s.bank_settle_s, grade_settle_s=s.grade_settle_s,
               bank_rms_deg=_rms_deg(result, "road_bank"), grade_rms_deg=_rms_deg(result, "road_grade"))
    row["fx_total_nrms"] = _total_fx_nrms(result)
    if "imu_roll_rad" in drawn:  # the mounting learnt against the plant's: final error and its σ [deg]
        for axis in ("roll", "pitch", "yaw"):
            learnt = result.get(f"estimator.imu_mounting_{axis}")
            if learnt is not None:
                row[f"mounting_{axis}_error_deg"] = math.degrees(float(learnt[-1]) - drawn[f"imu_{axis}_rad"])
                row[f"mounting_{axis}_std_deg"] = math.degrees(float(result[f"estimator.imu_mounting_{axis}_std"][-1]))
    if "ax_total_offset_m_s2" in drawn:  # what a receiver lets the estimator learn, against the plant's
        _gnss_scores(row, result, drawn["ax_total_offset_m_s2"])
    row["calibration"] = output_calibration(result)
    row["flags"] = flag_reliability(result, validity_bounds(dict(spec.estimator_overrides)))
    row["error"] = None
    return row


def row_head(spec: RunSpec, digest: str) -> dict:
    """The columns that describe a run (every row has them, finished or failed)."""
    return {"run": spec.label(), "digest": spec.digest(digest), **asdict(spec),
            "estimator_overrides": json.dumps(dict(spec.estimator_overrides))}


def run_setup(spec: RunSpec) -> tuple:
    """(maneuver, the estimator's flat parameters, drawn world values) of ``spec``."""
    base = MANEUVERS[spec.rig]
    if spec.duration_s is not None:
        base = replace(base, duration_s=float(spec.duration_s))
    if spec.payload is not None:
        base = replace(base, payload=spec.payload)
    if spec.world_seed is None and spec.vehicle is not None:  # the catalogue rig on another vehicle
        base = base.on_vehicle(spec.vehicle, spec.tire_family or "summer")
    catalogue_car = False
    if spec.world_seed is not None:
        world = draw_world(base, spec.world_seed, spec.vehicle, spec.tire_family)
        maneuver, params, drawn = world.maneuver, world.estimator, world.drawn
    else:
        maneuver = base if spec.noise_seed is None else replace(
            base, sensors=replace(base.sensors, seed=spec.noise_seed))
        catalogue_car = True  # its data sheet is the plant's: it declares so (``worlds.CATALOGUE_SPREAD``)
        params, drawn = EstimatorParameters(), {"vehicle": base.vehicle, "tire_family": base.tire_family}
        if spec.vehicle is not None and spec.vehicle != MANEUVERS[spec.rig].vehicle:
            # The catalogue rig on another car: the estimator is given that car's data sheet.
            from vehicle_plant.parameters import VEHICLES

            from .worlds import datasheet

            params = replace(params, vehicle=datasheet(VEHICLES[spec.vehicle]))
        catalogue_car = True
    if spec.mounting is not None:
        from .worlds import mounted

        seed = spec.world_seed if spec.world_seed is not None else maneuver.sensors.seed
        maneuver, params, angles = mounted(maneuver, params, seed, spec.mounting)
        drawn = {**drawn, "mounting": spec.mounting, **angles}
    if spec.gnss is not None:
        from .worlds import with_gnss

        seed = spec.world_seed if spec.world_seed is not None else maneuver.sensors.seed
        maneuver, params, receiver = with_gnss(maneuver, params, seed, spec.gnss)
        drawn = {**drawn, **receiver}
    flat = flat_parameters(params)
    if catalogue_car:
        from .worlds import CATALOGUE_SPREAD

        # a mounting world says itself how well its mounting is known
        flat.update({k: v for k, v in CATALOGUE_SPREAD.items()
                     if spec.mounting is None or not k.startswith("imu_mounting")})
    if spec.sensor_set is not None:
        from .sensor_sets import CAN_QUANTISATION, CAN_QUANTISED, SENSOR_SETS

        if spec.sensor_set not in SENSOR_SETS:
            raise ValueError(f"unknown sensor set {spec.sensor_set!r}; known: {', '.join(SENSOR_SETS)}")
        flat.update(SENSOR_SETS[spec.sensor_set])
        drawn = {**drawn, "sensor_set": spec.sensor_set}
        if spec.sensor_set in CAN_QUANTISED:  # what such a car's CAN signals are like
            maneuver = replace(maneuver, sensors=replace(maneuver.sensors, **CAN_QUANTISATION))
    for key, value in spec.estimator_overrides:
        key = canonical_parameter_name(key)
        if key not in flat:
            raise ValueError(f"unknown estimator parameter {key!r}")
        flat[key] = value
    return maneuver, flat, drawn


def simulate(spec: RunSpec, fmu_dir: Path, timeout_s: float | None = None) -> tuple:
    """(maneuver, drawn world values, recorded result) of ``spec`` through the FMUs in ``fmu_dir``."""
    maneuver, flat, drawn = run_setup(spec)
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


def _gnss_scores(row: dict, result: dict[str, np.ndarray], offset: float) -> None:
    """The a_x total offset's error and σ after 120 s (or at the end) and at the end [m/s²],
    whether its flag vouched for a wrong one (error beyond its bound while true) and the fused
    share of the run."""
    time = result["time"]
    learnt, sigma = result.get("estimator.ax_total_offset"), result.get("estimator.ax_total_offset_std")
    if learnt is None or sigma is None:
        return
    at = int(min(np.searchsorted(time, 120.0), len(time) - 1))
    row["ax_total_offset_error_120s"] = float(learnt[at] - offset)
    row["ax_total_offset_std_120s"] = float(sigma[at])
    row["ax_total_offset_error_end"] = float(learnt[-1] - offset)
    row["ax_total_offset_std_end"] = float(sigma[-1])
    in_use = result.get("estimator.gnss_in_use")
    row["gnss_in_use_share"] = float(np.mean(in_use)) if in_use is not None else 0.0


def _total_fx_nrms(result: dict) -> float:
    """NRMS of the four wheels' F_x summed (RMS error over max |truth|)."""
    estimate = sum(result[f"estimator.fx_{w}"] for w in WHEELS)
    truth = sum(result[f"plant.true_fx_{w}"] for w in WHEELS)
    return float(np.sqrt(np.mean((estimate - truth) ** 2)) / max(float(np.max(np.abs(truth))), 1e-9))


def _rms_deg(result: dict, name: str) -> float:
    err = result[f"estimator.{name}"] - result[f"plant.true_{name}"]
    return math.degrees(float(np.sqrt(np.mean(err**2))))
