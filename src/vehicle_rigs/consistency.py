"""Monte-Carlo consistency of the estimator's filters: NEES against the truth, NIS of the
innovations, averaged across runs at each time step.

A filter is consistent when its covariance is the covariance of its error. Within one run the
errors are correlated in time, so a time average has no χ² distribution; across N independent
runs of the same maneuver, at one time step k,

    N · ε̄_k = Σ_runs e_kᵀ P_k⁻¹ e_k  ~  χ²(N n)       (NEES, n states)
    Σ_runs ν_kᵀ S_k⁻¹ ν_k           ~  χ²(Σ_runs m_k)  (NIS, m_k innovations in that run's step)

(Bar-Shalom, Li, Kirubarajan, *Estimation with Applications to Tracking and Navigation*, 2001,
section 5.4.2). A filter passes when the averaged statistic lies within its two-sided 95 % χ²
interval for a given share of the time steps (``within_share``).

Each Monte-Carlo run is a fresh world draw (``worlds.draw_world``: the car's data-sheet errors,
the sensors' offsets, scale factors, mounting and noise): everything a filter's covariance claims
to cover is drawn anew, as the covariance's prior says. The seeds are the set's own
(``monte_carlo_seeds``).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from vehicle_estimator import EstimatorOutput, IntegratedEstimator, SensorSample
from vehicle_estimator.interface import INPUT_NAMES
from vehicle_estimator.parameter_names import flat_parameters, parameters_from_flat
from vehicle_plant.maneuvers import maneuver
from vehicle_plant.simulation import run_maneuver

from .worlds import draw_world

__all__ = ["CONFIDENCE", "MONTE_CARLO_BASE", "Statistic", "chi2_interval", "monte_carlo_seeds", "record_run",
           "ensemble_statistic", "filter_statistics", "velocity_filter_statistics", "OVERRIDES_ENV", "BLOCKS"]

CONFIDENCE = 0.95
# the first world seed of each set's Monte-Carlo runs: the tuning set's world seeds (100–119)
# continued upwards, the validation set's (200–219) likewise; the report set is never used to tune
MONTE_CARLO_BASE = {"tuning": 100, "validation": 200}
SKIP_S = 1.0  # the filters' start from the first sample's guess is not scored
# flat estimator parameters every run sets, "name=value;name=value" (the benchmark's ``--param``)
OVERRIDES_ENV = "VEHICLE_CONSISTENCY_PARAMS"


def monte_carlo_seeds(set_name: str, count: int) -> tuple[int, ...]:
    """``count`` world seeds of set ``set_name`` (tuning or validation)."""
    if set_name not in MONTE_CARLO_BASE:
        raise ValueError(f"Monte-Carlo runs are drawn on the tuning or validation set, not {set_name!r}")
    base = MONTE_CARLO_BASE[set_name]
    return tuple(range(base, base + count))


def chi2_interval(dof: np.ndarray | float, runs: np.ndarray | float,
                  confidence: float = CONFIDENCE) -> tuple[np.ndarray, np.ndarray]:
    """The two-sided ``confidence`` interval of a statistic averaged over ``runs`` whose sum is
    χ²(``dof``): (χ²_lo(dof), χ²_hi(dof)) / runs."""
    tail = 0.5 * (1.0 - confidence)
    return chi2.ppf(tail, dof) / runs, chi2.ppf(1.0 - tail, dof) / runs


@dataclass(frozen=True)
class Statistic:
    """An averaged NEES or NIS over the time steps where every run has a sample."""

    name: str
    average: np.ndarray  # per time step, Σ statistic / runs
    low: np.ndarray  # its 95 % interval
    high: np.ndarray
    runs: int

    @property
    def within_share(self) -> float:
        """The share of the time steps whose average lies within its interval."""
        inside = (self.average >= self.low) & (self.average <= self.high)
        return float(np.mean(inside)) if len(inside) else float("nan")

    @property
    def mean(self) -> float:
        """The average over every time step (1 for a consistent scalar statistic)."""
        return float(np.mean(self.average)) if len(self.average) else float("nan")

    def line(self) -> str:
        return (f"{self.name:<28} runs {self.runs:3d}  steps {len(self.average):5d}  mean {self.mean:6.2f}  "
                f"within {self.within_share:6.3f}  below {np.mean(self.average < self.low):6.3f}  "
                f"above {np.mean(self.average > self.high):6.3f}")


def ensemble_statistic(name: str, sums: np.ndarray, dofs: np.ndarray) -> Statistic:
    """``sums[run, step]`` of a χ² statistic with ``dofs[run, step]`` degrees of freedom, averaged
    across the runs at each step that has any degrees of freedom."""
    total_dof = dofs.sum(axis=0)
    keep = total_dof > 0
    runs = sums.shape[0]
    low, high = chi2_interval(total_dof[keep], runs)
    # the average per degree of freedom of one run: 1 when consistent, whatever each run's count
    scale = runs / total_dof[keep]
    return Statistic(name, sums.sum(axis=0)[keep] / runs * scale, low * scale, high * scale, runs)


Probe = Callable[[IntegratedEstimator, EstimatorOutput, dict, int], tuple[float, float, float, int]]


def record_run(rig: str, seed: int, probe: Probe) -> np.ndarray:
    """One world draw of catalogue rig ``rig``: the plant, then the estimator step by step;
    ``probe(estimator, output, run, k)`` returns (NEES sum, NEES dof, NIS sum, NIS dof) of sample k."""
    world = draw_world(maneuver(rig), seed)
    run = run_maneuver(world.maneuver)
    params = world.estimator
    overrides = os.environ.get(OVERRIDES_ENV)
    if overrides:
        flat = flat_parameters(params)
        for item in overrides.split(";"):
            name, value = item.split("=", 1)
            flat[name] = type(flat[name])(value)
        params = parameters_from_flat(flat)
    estimator = IntegratedEstimator(params)
    columns = [run[f"meas_{n}"] for n in INPUT_NAMES]
    rows = np.zeros((len(run["time"]), 4))
    for k in range(len(run["time"])):
        out = estimator.step(SensorSample.from_list([float(c[k]) for c in columns]), 0.005)
        rows[k] = probe(estimator, out, run, k)
    rows[run["time"] < SKIP_S] = 0.0
    return rows


def velocity_probe(estimator: IntegratedEstimator, out: EstimatorOutput, run: dict,
                   k: int) -> tuple[float, float, float, int]:
    """The velocity filter's NEES of v_x (P11, the consider parameters included) and the NIS of
    this step's wheel updates."""
    kf = estimator.longitudinal_velocity
    error = kf.vx - float(run["vx"][k])
    nis = kf.normalized_innovations
    return error * error / kf.p11, 1.0, float(sum(nis)), len(nis)


def lateral_force_probe(estimator: IntegratedEstimator, out: EstimatorOutput, run: dict,
                        k: int) -> tuple[float, float, float, int]:
    """The lateral-force filter's NEES of the two axle forces and the NIS of its three balances.
    Its covariance is P plus what its load-proportional first guess m f_y s (s the axles' load
    shares) takes from the mass and the a_y channel's offset and lever arm, which the filter cannot
    see (Eqs. 3-33, 3-34): ((m σ_a_y)² + (σ_m f_y)²) s sᵀ (``OutputUncertainty.lateral_accel_std``)."""
    force = estimator.lateral_force
    front, rear = force.axle
    error = (front - float(run["fy_fl"][k] + run["fy_fr"][k]), rear - float(run["fy_rl"][k] + run["fy_rr"][k]))
    fz = out.fz
    total = sum(fz)
    shares = ((fz[0] + fz[1]) / total, (fz[2] + fz[3]) / total) if total > 1.0 else (0.5, 0.5)
    bus = estimator._last  # this step's bus (the composition swaps them after a step)
    accel_std = estimator.uncertainty.lateral_accel_std(bus.imu_used.yaw_rate, bus.yaw_moment_force)
    guess = (out.mass * accel_std) ** 2 + (out.mass_std * bus.ay_road) ** 2
    p = force.filter.p
    a = p[0][0] + guess * shares[0] ** 2
    b = p[0][1] + guess * shares[0] * shares[1]
    d = p[1][1] + guess * shares[1] ** 2
    det = a * d - b * b
    nees = (d * error[0] ** 2 - 2.0 * b * error[0] * error[1] + a * error[1] ** 2) / det
    return nees, 2.0, force.filter.nis, 3


def body_angle_probe(estimator: IntegratedEstimator, out: EstimatorOutput, run: dict,
                     k: int) -> tuple[float, float, float, int]:
    """The roll and pitch observers' NEES against their output σ (they carry no covariance of
    their own: the σ is the 1-DOF model's error model); no innovation statistic."""
    roll = (out.roll - float(run["roll"][k])) / out.roll_std
    pitch = (out.pitch - float(run["pitch"][k])) / out.pitch_std
    return roll * roll + pitch * pitch, 2.0, 0.0, 0


def mass_probe(estimator: IntegratedEstimator, out: EstimatorOutput, run: dict,
               k: int) -> tuple[float, float, float, int]:
    """The mass identification's NEES against ``mass_std`` (its RLS's σ_e √P scaled, and floors)
    while it reports its own estimate (after the first identification, not after a stop that may
    have changed the load); no innovation statistic."""
    blocks = estimator._last
    if not blocks.mass_identified or blocks.load_may_change:
        return 0.0, 0.0, 0.0, 0
    error = (out.mass - float(run["mass"][k])) / out.mass_std
    return error * error, 1.0, 0.0, 0


def vertical_force_probe(estimator: IntegratedEstimator, out: EstimatorOutput, run: dict,
                         k: int) -> tuple[float, float, float, int]:
    """The vertical forces' NEES against their output σ (Eqs. 3-21…3-27 are algebraic: the σ is
    the data sheet's and the offsets' carried through them, and the suspension's dynamics), the
    four wheels taken as independent; no innovation statistic."""
    nees = sum(((out.fz[w] - float(run[f"fz_{name}"][k])) / out.fz_std[w]) ** 2
               for w, name in enumerate(("fl", "fr", "rl", "rr")))
    return nees, 4.0, 0.0, 0


def cornering_probe(estimator: IntegratedEstimator, out: EstimatorOutput, run: dict,
                    k: int) -> tuple[float, float, float, int]:
    """The cornering-stiffness identification's NEES against its output σ while it is in use (its
    RLS's covariance, the errors-in-variables attenuation, the share of the slip difference it
    leaves unexplained, the model's and the data sheet's errors); the prior's σ before is not
    scored; no innovation statistic."""
    if estimator._last.cornering_terms is None:
        return 0.0, 0.0, 0.0, 0
    nees = sum(((estimate - float(run[f"cornering_stiffness_{axle}"][k])) / std) ** 2
               for estimate, std, axle in zip(out.cornering_stiffness, out.cornering_stiffness_std,
                                              ("front", "rear")))
    return nees, 2.0, 0.0, 0


BLOCKS = {"velocity": (velocity_probe, "v_x NEES", "wheel-speed NIS"),
          "lateral_force": (lateral_force_probe, "axle F_y NEES", "balance NIS"),
          "body_angles": (body_angle_probe, "roll/pitch NEES", "(no innovations)"),
          "mass": (mass_probe, "mass NEES", "(no innovations)"),
          "vertical_force": (vertical_force_probe, "F_z NEES", "(no innovations)"),
          "cornering": (cornering_probe, "cornering NEES", "(no innovations)")}


def filter_statistics(block: str, rig: str, seeds: Sequence[int],
                      pool_map: Callable = map) -> tuple[Statistic, Statistic]:
    """(NEES, NIS) of ``block``'s filter (``BLOCKS``) on ``rig`` over the world draws ``seeds``
    (``pool_map``: a process pool's ``map`` to spread the runs)."""
    _, nees_name, nis_name = BLOCKS[block]
    rows = list(pool_map(_job, [(block, rig, s) for s in seeds]))
    steps = min(len(r) for r in rows)
    data = np.stack([r[:steps] for r in rows])
    return (ensemble_statistic(f"{rig} {nees_name}", data[:, :, 0], data[:, :, 1]),
            ensemble_statistic(f"{rig} {nis_name}", data[:, :, 2], data[:, :, 3]))


def velocity_filter_statistics(rig: str, seeds: Sequence[int],
                               pool_map: Callable = map) -> tuple[Statistic, Statistic]:
    """(NEES, NIS) of the longitudinal-velocity filter (``filter_statistics``)."""
    return filter_statistics("velocity", rig, seeds, pool_map)


def _job(job: tuple[str, str, int]) -> np.ndarray:
    block, rig, seed = job
    return record_run(rig, seed, BLOCKS[block][0])
