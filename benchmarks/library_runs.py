"""The estimator library on a plant library recording: what the library tuning aids share.

A recording is ``vehicle_plant.simulation.run_maneuver``'s dictionary: ``time``, the sensors as
``meas_<input>`` and the truth under its own names. ``estimator_outputs`` steps the estimator on
the recorded sensors (through a fault injector when faults are given) at the rigs' 5 ms step and
returns every output by its interface name; each aid pairs them with the truth as its scoring
expects.
"""

from __future__ import annotations

import numpy as np

from vehicle_estimator import IntegratedEstimator, SensorSample
from vehicle_estimator.estimator_parameters import EstimatorParameters
from vehicle_estimator.interface import INPUT_NAMES, OUTPUTS

__all__ = ["DT", "apply_overrides", "estimator_outputs"]

DT = 0.005  # the rigs' communication step [s]


def apply_overrides(flat: dict, overrides: dict[str, str]) -> None:
    """Set ``overrides`` (flat parameter name → the value as typed) in ``flat``, each converted to
    its parameter's type; an unknown name ends the program with its name."""
    for key, value in overrides.items():
        if key not in flat:
            raise SystemExit(f"unknown estimator parameter {key!r}")
        current = flat[key]
        flat[key] = (value in ("1", "true", "True")) if isinstance(current, bool) else type(current)(value)


def estimator_outputs(run: dict, params: EstimatorParameters, faults: tuple | None = None,
                      seed: int = 0) -> dict[str, np.ndarray]:
    """Every estimator output [interface units] over the recording ``run``'s samples, the sensors
    first passed through ``FaultInjector(faults, seed)`` when ``faults`` is given."""
    estimator = IntegratedEstimator(params)
    injector = None
    if faults:
        from vehicle_rigs.fault_injection import FaultInjector

        injector = FaultInjector(faults, seed=seed)
    columns = [run[f"meas_{n}"] for n in INPUT_NAMES]
    time = run["time"]
    rows = []
    for k in range(len(time)):
        values = [float(c[k]) for c in columns]
        if injector is not None:
            values = injector.apply(float(time[k]), values)
        rows.append(estimator.step(SensorSample.from_list(values), DT).values())
    return {s.name: np.array([row[s.name] for row in rows], dtype=float) for s in OUTPUTS}
