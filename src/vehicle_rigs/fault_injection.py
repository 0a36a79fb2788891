"""Sensor-fault injection for HIL-style regression runs (issue 13) and the metrics that judge them.

A ``Fault`` names an estimator input (``vehicle_estimator.interface.INPUT_NAMES``), a kind, a start
and a duration; a ``FaultInjector`` turns the clean value of each input at each step into the
faulty one. The rigs apply it between the plant's measurement and the estimator's input (the SSP
master's ``run_rig(..., faults=...)``), so the plant and the driver run exactly as in the clean run.

Kinds (``m`` is the fault's magnitude, by default the channel class's ``MAGNITUDES`` entry):

    nan           NaN for the duration
    out_of_range  + m_range (1.5 × a common automotive sensor's measuring range)
    spike         one sample of value + m_spike at the start (the duration is ignored)
    stuck         the value at the start, held (a frozen sensor, or a bus that stops updating)
    zero          0 (a disconnected sensor; a wheel at 0 rad/s while rolling)
    dropout       each sample, with probability 1/2, repeats the previously delivered one
    bias          value + m_bias (a step in the sensor's bias)
    drift         value + m_bias × (t − start) / 1 s (a bias ramp)
    scale         value × (1 + m_scale)
    noise         value + N(0, m_noise²) (a noise burst)
    intermittent  alternates 50 ms of the value and 50 ms of 0 (a loose connector)

The injector is deterministic for a given ``seed``. ``fault_metrics`` compares a faulted run with
the clean run of the same rig: detection latency (from the channel's bits in ``input_fault`` and
``input_implausible``), the largest deviation of each output from the clean run during the fault,
and the time after the fault's end until every output is back within the clean run's error band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehicle_estimator.interface import FROZEN_SHIFT, INPUT_NAMES, INPUTS
from vehicle_estimator.sensor_health import SensorHealthGains

__all__ = ["FAULT_KINDS", "MAGNITUDES", "Fault", "FaultInjector", "channel_class", "fault_metrics", "flagged_inputs",
           "summarize_faults", "DEVIATION_LIMITS", "RECOVERY_TOLERANCE", "LATENCY_TARGETS"]

FAULT_KINDS = ("nan", "out_of_range", "spike", "stuck", "zero", "dropout", "bias", "drift", "scale", "noise",
               "intermittent")

# Per channel class: (out-of-range value, spike, bias step (and drift per second), scale error, noise σ).
MAGNITUDES: dict[str, dict[str, float]] = {
    "accel": {"range": 75.0, "spike": 30.0, "bias": 0.5, "scale": 0.1, "noise": 0.5},
    "rate": {"range": 8.0, "spike": 2.0, "bias": 0.02, "scale": 0.1, "noise": 0.02},
    "wheel": {"range": 1000.0, "spike": 40.0, "bias": 2.0, "scale": 0.05, "noise": 1.0},
    "torque": {"range": 15000.0, "spike": 3000.0, "bias": 200.0, "scale": 0.1, "noise": 50.0},
    "steering": {"range": 15.0, "spike": 3.0, "bias": 0.3, "scale": 0.1, "noise": 0.02},
}

# Scored outputs and the limits on their deviation from the clean run during a fault
# (SI units: m/s, rad).
DEVIATION_LIMITS = {"vx": 0.3, "vy": 0.3, "roll": math.radians(0.5), "pitch": math.radians(0.5),
                    "road_bank": math.radians(1.0), "road_grade": math.radians(1.0)}
# An output has recovered when its error is within the clean run's error (over ±0.5 s) plus this.
RECOVERY_TOLERANCE = {"vx": 0.05, "vy": 0.05, "roll": math.radians(0.1), "pitch": math.radians(0.1),
                      "road_bank": math.radians(0.2), "road_grade": math.radians(0.2)}


# An input's class (its magnitudes and kinds of fault) by the input-guard bound of its interface row.
_CLASS_BY_LIMIT = {"accel_limit_m_s2": "accel", "rate_limit_rad_s": "rate", "wheel_speed_limit_rad_s": "wheel",
                   "torque_limit_n_m": "torque", "steering_limit_rad": "steering"}
_CLASSES = {s.name: _CLASS_BY_LIMIT[s.limit] for s in INPUTS}


def channel_class(channel: str) -> str:
    """accel | rate | wheel | torque | steering for an estimator input name."""
    try:
        return _CLASSES[channel]
    except KeyError:
        raise ValueError(f"unknown estimator input {channel!r}; known: {', '.join(INPUT_NAMES)}") from None


@dataclass(frozen=True)
class Fault:
    """One fault on one input: ``kind`` from ``start_s`` for ``duration_s`` [s]."""

    channel: str
    kind: str
    start_s: float = 8.0
    duration_s: float = 1.0
    magnitude: float | None = None  # None: MAGNITUDES of the channel's class

    def __post_init__(self) -> None:
        channel_class(self.channel)
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"unknown fault kind {self.kind!r}; known: {', '.join(FAULT_KINDS)}")
        if not (math.isfinite(self.start_s) and self.start_s >= 0.0 and math.isfinite(self.duration_s)
                and self.duration_s > 0.0):
            raise ValueError(f"fault {self.channel}/{self.kind}: start_s >= 0 and duration_s > 0 required")

    @property
    def end_s(self) -> float:
        return self.start_s + (0.0 if self.kind == "spike" else self.duration_s)

    def size(self, quantity: str) -> float:
        if self.magnitude is not None:
            return self.magnitude
        return MAGNITUDES[channel_class(self.channel)][quantity]

    def label(self) -> str:
        return f"{self.channel}:{self.kind}@{self.start_s:g}+{self.duration_s:g}"


class FaultInjector:
    """``apply(t, values)`` → the inputs (INPUT_NAMES order) as the faulty sensors deliver them at
    time ``t`` [s] (the end of the communication step whose inputs they are)."""

    def __init__(self, faults: tuple[Fault, ...] | list[Fault], seed: int = 1, dt: float = 0.005) -> None:
        self.faults = tuple(faults)
        self.index = [INPUT_NAMES.index(f.channel) for f in self.faults]
        self.seed = seed
        self.dt = dt
        self.reset()

    @property
    def channels(self) -> tuple[str, ...]:
        """The inputs the faults touch, in the order of their first fault."""
        return tuple(dict.fromkeys(f.channel for f in self.faults))

    def apply_channels(self, t: float, values: list[float]) -> list[float]:
        """``apply`` for just ``channels``' values (the master's view of one component's inputs)."""
        full = [math.nan] * len(INPUT_NAMES)
        positions = [INPUT_NAMES.index(c) for c in self.channels]
        for value, i in zip(values, positions):
            full[i] = value
        out = self.apply(t, full)
        return [out[i] for i in positions]

    def reset(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self.held = [math.nan] * len(self.faults)  # stuck: the value at the start
        self.delivered = [math.nan] * len(INPUT_NAMES)  # dropout: the last value delivered

    def apply(self, t: float, values: list[float]) -> list[float]:
        out = list(values)
        half = 0.5 * self.dt
        for j, (fault, i) in enumerate(zip(self.faults, self.index)):
            start = fault.start_s
            if fault.kind == "spike":
                if abs(t - start) < half:
                    out[i] = values[i] + fault.size("spike")
                continue
            if not (start - half <= t < fault.start_s + fault.duration_s - half):
                continue
            out[i] = self._faulty(fault, j, t, values[i], out[i])
        self.delivered = out
        return out

    def _faulty(self, fault: Fault, j: int, t: float, clean: float, current: float) -> float:
        kind = fault.kind
        if kind == "nan":
            return math.nan
        if kind == "out_of_range":
            return fault.size("range")
        if kind == "stuck":
            if self.held[j] != self.held[j]:
                previous = self.delivered[self.index[j]]
                self.held[j] = previous if previous == previous else clean
            return self.held[j]
        if kind == "zero":
            return 0.0
        if kind == "dropout":
            previous = self.delivered[self.index[j]]
            return previous if previous == previous and self.rng.random() < 0.5 else current
        if kind == "bias":
            return clean + fault.size("bias")
        if kind == "drift":
            return clean + fault.size("bias") * (t - fault.start_s)
        if kind == "scale":
            return clean * (1.0 + fault.size("scale"))
        if kind == "noise":
            return clean + fault.size("noise") * float(self.rng.standard_normal())
        if kind == "intermittent":
            return clean if int((t - fault.start_s) / 0.05) % 2 == 0 else 0.0
        raise AssertionError(kind)


def _channel_bits(channel: str) -> tuple[int, int]:
    """(input_fault mask, input_implausible mask) of one input."""
    bit = next(s.fault_bit for s in INPUTS if s.name == channel)
    return (1 << bit) | (1 << (bit + FROZEN_SHIFT)), 1 << bit


def flagged_inputs(fault_word: np.ndarray, implausible_word: np.ndarray | None = None) -> list[str]:
    """The inputs (``INPUT_NAMES``) whose ``input_fault`` bit (invalid or frozen) or
    ``input_implausible`` bit is set in any sample of the given words."""
    fault = int(np.bitwise_or.reduce(fault_word.astype(np.int64))) if len(fault_word) else 0
    implausible = (int(np.bitwise_or.reduce(implausible_word.astype(np.int64)))
                   if implausible_word is not None and len(implausible_word) else 0)
    out = []
    for name in INPUT_NAMES:
        mask_fault, mask_implausible = _channel_bits(name)
        if fault & mask_fault or implausible & mask_implausible:
            out.append(name)
    return out


def fault_metrics(clean: dict[str, np.ndarray], faulted: dict[str, np.ndarray], faults: tuple[Fault, ...],
                  prefix: str = "estimator.", truth_prefix: str = "plant.true_") -> dict:
    """Detection latency [s] (None: never flagged) of each fault, the largest deviation of each
    output from the clean run during the faults and the recovery time [s] after their end (None:
    not recovered by the end of the run), the flags raised before the first fault starts, and per
    fault the least true speed during it [m/s] (``min_speed_m_s``: issue 13's "frozen at speed")."""
    t = faulted["time"]
    start = min(f.start_s for f in faults)
    end = max(f.end_s for f in faults)
    fault_word = faulted[f"{prefix}input_fault"].astype(np.int64)
    implausible = faulted.get(f"{prefix}input_implausible")
    implausible = np.zeros_like(fault_word) if implausible is None else implausible.astype(np.int64)
    latency, min_speed = {}, {}
    speed = faulted.get(f"{truth_prefix}vx")
    for f in faults:
        if speed is not None:
            window = (t >= f.start_s - 1e-9) & (t <= f.end_s + 1e-9)
            min_speed[f.label()] = float(np.min(np.abs(speed[window]))) if window.any() else None
        mask_fault, mask_implausible = _channel_bits(f.channel)
        flagged = ((fault_word & mask_fault) != 0) | ((implausible & mask_implausible) != 0)
        hits = np.nonzero(flagged & (t >= f.start_s - 1e-9))[0]
        latency[f.label()] = float(t[hits[0]] - f.start_s) if hits.size else None
    before = t < start - 1e-9
    during = (t >= start - 1e-9) & (t <= end + 1e-9)
    deviation, recovery = {}, {}
    step = float(t[1] - t[0])
    window = max(1, int(round(0.5 / step)))
    for name in DEVIATION_LIMITS:
        est_f, est_c = faulted[prefix + name], clean[prefix + name]
        deviation[name] = float(np.max(np.abs(est_f[during] - est_c[during]))) if during.any() else 0.0
        truth = faulted[truth_prefix + name]
        err_f, err_c = np.abs(est_f - truth), np.abs(est_c - truth)
        # The clean run's error band: its largest error within ±0.5 s.
        padded = np.pad(err_c, window, mode="edge")
        band = np.max(np.lib.stride_tricks.sliding_window_view(padded, 2 * window + 1), axis=1)
        outside = np.nonzero((err_f > band + RECOVERY_TOLERANCE[name]) & (t > end))[0]
        if not outside.size:
            recovery[name] = 0.0
        elif outside[-1] == len(t) - 1:
            recovery[name] = None
        else:
            recovery[name] = float(t[outside[-1] + 1] - end)
    false_flags = bool(np.any(fault_word[before] != 0) or np.any(implausible[before] != 0))
    return {"latency_s": latency, "deviation": deviation, "recovery_s": recovery,
            "flags_before_fault": false_flags, "min_speed_m_s": min_speed}


# Issue 13's detection targets [s] by fault kind (bias steps: 1 s; frozen: 0.3 s; the same step: 0).
LATENCY_TARGETS = {"nan": 0.0, "out_of_range": 0.0, "spike": 0.0, "stuck": 0.3, "bias": 1.0}
# "At speed": the car above the plausibility tests' least speed (sensor_health) for the whole fault.
AT_SPEED_M_S = SensorHealthGains().min_speed_m_s
_UNITS = {"vx": ("m/s", 1.0), "vy": ("m/s", 1.0), "roll": ("deg", math.degrees(1.0)),
          "pitch": ("deg", math.degrees(1.0)), "road_bank": ("deg", math.degrees(1.0)),
          "road_grade": ("deg", math.degrees(1.0))}


def summarize_faults(rows: list[dict]) -> str:
    """The fault campaign's table: per fault kind, how many runs flagged the fault and how fast,
    the worst deviation of each output from the clean run during the fault (against the issue's
    limits), the slowest recovery; then the clean runs' false flags and the targets."""
    faulted = [r for r in rows if r.get("fault") and r.get("error") is None]
    clean = [r for r in rows if r.get("faults") in (None, []) and r.get("error") is None]
    lines = ["", "fault injection (issue 13): latency = first flag of the faulty input after the fault starts; "
             "deviation = largest |faulted - clean| during the fault; recovery = time after the fault until "
             "every output is back within the clean run's error band (+ tolerance)"]
    header = f"{'kind':>13} {'runs':>5} {'flagged':>8} {'latency med/max s':>18}  " + "  ".join(
        f"{name:>10}" for name in DEVIATION_LIMITS) + f"  {'recovery max s':>14}  runs over a limit"
    lines.append(header)
    kinds = sorted({f[1] for r in faulted for f in r["faults"]}, key=lambda k: FAULT_KINDS.index(k))
    for kind in kinds:
        group = [r for r in faulted if all(f[1] == kind for f in r["faults"])]
        latencies = [v for r in group for v in r["fault"]["latency_s"].values()]
        found = [v for v in latencies if v is not None]
        worst = {name: max(r["fault"]["deviation"][name] for r in group) for name in DEVIATION_LIMITS}
        recoveries = [v for r in group for v in r["fault"]["recovery_s"].values()]
        slowest = "never" if any(v is None for v in recoveries) else f"{max(recoveries):.2f}"
        over = sum(any(r["fault"]["deviation"][n] > DEVIATION_LIMITS[n] for n in DEVIATION_LIMITS) for r in group)
        lat = f"{np.median(found):.3f}/{max(found):.3f}" if found else "-"
        lines.append(f"{kind:>13} {len(group):>5} {len(found):>4}/{len(latencies):<3} {lat:>18}  " + "  ".join(
            f"{worst[n] * _UNITS[n][1]:>6.2f} {_UNITS[n][0]:<3}" for n in DEVIATION_LIMITS)
            + f"  {slowest:>14}  {over}")
    limits = ", ".join(f"{n} {DEVIATION_LIMITS[n] * _UNITS[n][1]:g} {_UNITS[n][0]}" for n in DEVIATION_LIMITS)
    lines.append(f"deviation limits: {limits}; recovery target 1 s")
    false_runs = [r["run"] for r in clean if r.get("flagged_samples", 0) > 0]
    lines.append(f"clean runs: {len(clean)}, with a false flag: {len(false_runs)}"
                 + (f" ({', '.join(false_runs[:5])})" if false_runs else ""))
    for kind, target in LATENCY_TARGETS.items():
        group = [v for r in faulted if all(f[1] == kind for f in r["faults"]) for v in r["fault"]["latency_s"].values()]
        if group:
            met = sum(v is not None and v <= target + 1e-9 for v in group)
            lines.append(f"target: {kind} flagged within {target:g} s: {met} of {len(group)}")
            if kind == "stuck":  # issue 13's target is for a frozen input at speed
                fast = [v for r in faulted if all(f[1] == kind for f in r["faults"])
                        for label, v in r["fault"]["latency_s"].items()
                        if (r["fault"].get("min_speed_m_s") or {}).get(label, 0.0) >= AT_SPEED_M_S]
                met = sum(v is not None and v <= target + 1e-9 for v in fast)
                lines.append(f"target: {kind} at speed (>= {AT_SPEED_M_S:g} m/s throughout) flagged within "
                             f"{target:g} s: {met} of {len(fast)}")
    return "\n".join(lines)
