"""Sensor-fault injection for HIL-style regression runs and the metrics that judge them.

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
``input_implausible``), the largest deviation of each output from the clean run from the fault's
start to ``DEVIATION_AFTER_S`` after its end (what a fault leaves behind counts, and a one-sample
spike is judged by what it does next), and the time after the fault's end until every output is
back within the clean run's error band. ``summarize_faults`` counts per input and per kind, over
all runs and over the runs at speed, the runs within every deviation limit, recovered in time and
flagged in time; a failed run counts as a failure in each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehicle_common.units import SAMPLE_TIME_S
from vehicle_estimator.interface import FROZEN_SHIFT, INPUT_NAMES, INPUTS
from vehicle_estimator.sensor_health import SensorHealthGains

__all__ = ["FAULT_KINDS", "MAGNITUDES", "Fault", "FaultInjector", "channel_class", "fault_metrics", "flagged_inputs",
           "summarize_faults", "fault_target_results", "DEVIATION_LIMITS", "RECOVERY_TOLERANCE", "LATENCY_TARGETS",
           "DEVIATION_AFTER_S", "RECOVERY_TARGET_S"]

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
# The deviation window runs from a fault's start to this long after its end [s].
DEVIATION_AFTER_S = 1.0
# An output must be back within the clean run's error band this long after the fault's end [s].
RECOVERY_TARGET_S = 1.0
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

    def __init__(self, faults: tuple[Fault, ...] | list[Fault], seed: int = 1, dt: float = SAMPLE_TIME_S) -> None:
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
    output from the clean run from the first fault's start to ``DEVIATION_AFTER_S`` after the last
    one's end, and the recovery time [s] after their end (None:
    not recovered by the end of the run), the flags raised before the first fault starts, and per
    fault the least true speed during it [m/s] (``min_speed_m_s``: the "frozen at speed")."""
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
    during = (t >= start - 1e-9) & (t <= end + DEVIATION_AFTER_S + 1e-9)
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


# Detection targets [s] by fault kind (bias steps: 1 s; frozen: 0.3 s; invalid values: the same step).
LATENCY_TARGETS = {"nan": 0.0, "out_of_range": 0.0, "spike": 0.0, "stuck": 0.3, "bias": 1.0}
# "At speed": the car above the plausibility tests' least speed (sensor_health) for the whole fault.
AT_SPEED_M_S = SensorHealthGains().min_speed_m_s
# The frozen-input target holds at speed only: a sensor frozen while the car stands is not wrong.
_TARGET_AT_SPEED_ONLY = frozenset(("stuck",))
_UNITS = {"vx": ("m/s", 1.0), "vy": ("m/s", 1.0), "roll": ("deg", math.degrees(1.0)),
          "pitch": ("deg", math.degrees(1.0)), "road_bank": ("deg", math.degrees(1.0)),
          "road_grade": ("deg", math.degrees(1.0))}


@dataclass(frozen=True)
class _FaultedRun:
    """One faulted run as the summary counts it (a failed run: every check False)."""

    run: str
    channels: tuple[str, ...]
    kinds: tuple[str, ...]
    failed: bool
    at_speed: bool | None  # None: unknown (a failed run whose window no other run measured)
    within_limits: bool
    recovered: bool
    flagged: bool  # every fault flagged at some time
    in_time: bool | None  # every fault flagged within its kind's target (None: the kind has none)
    latencies: tuple[float | None, ...]


def _window_key(row: dict, fault: list) -> tuple:
    return (row.get("rig"), row.get("vehicle"), row.get("tire_family"), row.get("world_seed"), row.get("noise_seed"),
            row.get("duration_s"), float(fault[2]), float(fault[3]), fault[1] == "spike")


def _faulted_runs(rows: list[dict]) -> list[_FaultedRun]:
    """Every run with a fault, failed ones included, judged against the limits and targets."""
    speeds: dict[tuple, float] = {}  # the plant runs alike whatever the fault: a window's speed is shared
    for row in rows:
        if row.get("error") is None and row.get("fault"):
            for fault in row["faults"]:
                label = Fault(*fault).label()
                value = (row["fault"].get("min_speed_m_s") or {}).get(label)
                if value is not None:
                    speeds[_window_key(row, fault)] = value
    out = []
    for row in rows:
        faults = row.get("faults") or []
        if not faults:
            continue
        keys = [_window_key(row, f) for f in faults]
        known_speeds = [speeds.get(k) for k in keys]
        at_speed = None if any(v is None for v in known_speeds) else all(v >= AT_SPEED_M_S for v in known_speeds)
        kinds = tuple(f[1] for f in faults)
        channels = tuple(f[0] for f in faults)
        has_target = all(k in LATENCY_TARGETS for k in kinds)
        if row.get("error") is not None or not row.get("fault"):
            out.append(_FaultedRun(row["run"], channels, kinds, True, at_speed, False, False, False,
                                   False if has_target else None, tuple(None for _ in faults)))
            continue
        m = row["fault"]
        latencies = tuple(m["latency_s"].get(Fault(*f).label()) for f in faults)
        within = all(m["deviation"][n] <= DEVIATION_LIMITS[n] for n in DEVIATION_LIMITS)
        recovery = list(m["recovery_s"].values())
        recovered = all(v is not None and v <= RECOVERY_TARGET_S for v in recovery)
        in_time = (all(v is not None and v <= LATENCY_TARGETS[k] + 1e-9 for v, k in zip(latencies, kinds))
                   if has_target else None)
        out.append(_FaultedRun(row["run"], channels, kinds, False, at_speed, within, recovered,
                               all(v is not None for v in latencies), in_time, latencies))
    return out


def _counts(group: list[_FaultedRun]) -> str:
    """runs, failed, within limits, recovered, flagged, flagged in time (of those with a target)."""
    timed = [r for r in group if r.in_time is not None]
    in_time = f"{sum(bool(r.in_time) for r in timed)}/{len(timed)}" if timed else "-"
    return (f"{len(group):>5} {sum(r.failed for r in group):>4} {sum(r.within_limits for r in group):>6} "
            f"{sum(r.recovered for r in group):>6} {sum(r.flagged for r in group):>6} {in_time:>8}")


_COUNT_HEADER = f"{'runs':>5} {'fail':>4} {'within':>6} {'recov':>6} {'flag':>6} {'in time':>8}"


def _count_table(title: str, groups: dict[str, list[_FaultedRun]]) -> list[str]:
    lines = [title, f"  {'':<22} {_COUNT_HEADER}  | at speed: {_COUNT_HEADER}"]
    for name, group in groups.items():
        fast = [r for r in group if r.at_speed]
        lines.append(f"  {name:<22} {_counts(group)}  |           {_counts(fast)}")
    return lines


def summarize_faults(rows: list[dict]) -> str:
    """The fault campaign's summary. Per fault kind and per input, over all runs and over the runs
    at speed: runs, failed runs, runs within every deviation limit, recovered within the recovery
    target, flagged, flagged within the kind's latency target; the same overall; the worst
    deviation of each output per kind; the clean runs' false flags; the targets."""
    judged = _faulted_runs(rows)
    clean = [r for r in rows if not r.get("faults") and r.get("error") is None]
    limits = ", ".join(f"{n} {DEVIATION_LIMITS[n] * _UNITS[n][1]:g} {_UNITS[n][0]}" for n in DEVIATION_LIMITS)
    lines = ["", "fault injection: within = every output's largest |faulted - clean| from the fault's start to "
             f"{DEVIATION_AFTER_S:g} s after its end within its limit ({limits}); recov = every output back "
             f"within the clean run's error band (+ tolerance) {RECOVERY_TARGET_S:g} s after the fault; "
             "flag = the faulty input flagged (input_fault or input_implausible) after the fault starts; "
             "in time = within the kind's latency target ("
             + ", ".join(f"{k} {v:g} s" for k, v in LATENCY_TARGETS.items())
             + f"); at speed = true v_x >= {AT_SPEED_M_S:g} m/s throughout the fault; a failed run fails every check"]
    kinds = sorted({k for r in judged for k in r.kinds}, key=FAULT_KINDS.index)
    by_kind = {kind: [r for r in judged if set(r.kinds) == {kind}] for kind in kinds}
    channels = sorted({c for r in judged for c in r.channels}, key=INPUT_NAMES.index)
    by_input = {c: [r for r in judged if c in r.channels] for c in channels}
    lines += _count_table("per fault kind:", by_kind)
    lines += _count_table("per input:", by_input)
    lines += _count_table("overall:", {"single faults": [r for r in judged if len(r.channels) == 1],
                                       "double faults": [r for r in judged if len(r.channels) > 1],
                                       "all faulted runs": judged})
    ran = [r for r in rows if r.get("faults") and r.get("error") is None and r.get("fault")]
    lines.append("worst deviation per kind (successful runs) and the slowest recovery [s]:")
    lines.append(f"  {'kind':>13} {'latency med/max s':>18}  " + "  ".join(f"{n:>10}" for n in DEVIATION_LIMITS)
                 + f"  {'recovery':>9}")
    for kind in kinds:
        group = [r for r in ran if all(f[1] == kind for f in r["faults"])]
        if not group:
            continue
        found = [v for r in group for v in r["fault"]["latency_s"].values() if v is not None]
        worst = {n: max(r["fault"]["deviation"][n] for r in group) for n in DEVIATION_LIMITS}
        recoveries = [v for r in group for v in r["fault"]["recovery_s"].values()]
        slowest = "never" if any(v is None for v in recoveries) else f"{max(recoveries):.2f}"
        lat = f"{np.median(found):.3f}/{max(found):.3f}" if found else "-"
        lines.append(f"  {kind:>13} {lat:>18}  " + "  ".join(
            f"{worst[n] * _UNITS[n][1]:>6.2f} {_UNITS[n][0]:<3}" for n in DEVIATION_LIMITS) + f"  {slowest:>9}")
    false_runs = [r["run"] for r in clean if r.get("flagged_samples", 0) > 0]
    lines.append(f"clean runs: {len(clean)}, with a false flag: {len(false_runs)}"
                 + (f" ({', '.join(false_runs[:5])})" if false_runs else ""))
    for _scope, metric, value, limit, passed in fault_target_results(rows):
        shown = "-" if value is None else f"{value:g}"
        lines.append(f"target {metric}: {shown} (limit {limit:g}) {'pass' if passed else 'FAIL'}")
    return "\n".join(lines)


def fault_target_results(rows: list[dict]) -> list[tuple[str, str, float | None, float, bool]]:
    """The fault campaign's targets as (scope, metric, value, limit, passed): per kind with a
    latency target, the runs not flagged in time (the frozen-input target over the runs at speed);
    over every faulted run, the runs outside a deviation limit and the runs not recovered in
    time; over the clean runs, those with a false flag. A failed run misses every target it is in."""
    judged = _faulted_runs(rows)
    if not judged:
        return []
    out = []
    for kind, target in LATENCY_TARGETS.items():
        group = [r for r in judged if set(r.kinds) == {kind}]
        if kind in _TARGET_AT_SPEED_ONLY:
            group = [r for r in group if r.at_speed is not False]
        if group:
            late = sum(not r.in_time for r in group)
            scope = " at speed" if kind in _TARGET_AT_SPEED_ONLY else ""
            out.append(("faults", f"fault.{kind}{scope.replace(' ', '_')}.not_flagged_within_{target:g}_s",
                        float(late), 0.0, late == 0))
    outside = sum(not r.within_limits for r in judged)
    late = sum(not r.recovered for r in judged)
    out.append(("faults", "fault.runs_outside_deviation_limits", float(outside), 0.0, outside == 0))
    out.append(("faults", f"fault.runs_not_recovered_within_{RECOVERY_TARGET_S:g}_s", float(late), 0.0, late == 0))
    clean = [r for r in rows if not r.get("faults")]
    false = sum(r.get("error") is not None or r.get("flagged_samples", 0) > 0 for r in clean)
    out.append(("faults", "fault.clean_runs_with_a_false_flag_or_failed", float(false), 0.0, false == 0))
    return out
