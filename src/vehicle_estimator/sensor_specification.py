"""What the sensors' data sheets say, and the noise the filters take from it.

``SensorSpec`` holds the quantities a data sheet gives, in its units: an IMU's noise density,
offset, offset drift and scale-factor error; a wheel-speed sensor's tooth count and edge-timing
jitter (or a CAN signal's resolution); the wheel-torque signal's gain error. The filters'
process and measurement noises are computed from them by the functions below, not tuned.

Conversions (IEEE Std 952 terms):

- white noise of density N [unit/√Hz], sampled every Δt with the anti-alias bandwidth at the
  Nyquist frequency, has the per-sample σ = N √(1 / (2 Δt)) (``white_noise_std``); integrated
  over one step it adds the variance N² Δt / 2 (``integrated_white_noise_variance``);
- an offset random walk of density W [unit/√s] (the data sheet's "rate random walk" or "bias
  drift") adds W² Δt per step;
- a toothed wheel (n teeth, angle 2π / n) timed from edge to edge, each edge time off by
  σ_j, measures ω as the angle between the first and last edge of the interval
  T = max(2π / (n ω), Δt) over T: the two edges' timing errors give σ_ω = √2 σ_j ω / T; the
  speed is the mean over T, which lags the last edge by T / 2, itself on average half a tooth
  period old (``wheel_speed_lag_s``); from a stop it reads 0 until the wheel has turned one tooth
  (``wheel_speed_std``); a CAN signal of resolution q adds q² / 12; below the sensor's least
  resolved speed ω_min the reading is uniform in [0, ω_min]: ω_min² / 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehicle_common.checks import check_ranges

__all__ = ["SensorSpec", "white_noise_std", "integrated_white_noise_variance", "wheel_speed_lag_s", "wheel_speed_std"]


@dataclass(frozen=True)
class SensorSpec:
    """The sensors' data sheets (defaults: an automotive stability-control IMU, ABS wheels timed
    to 20 µs, a calibrated torque estimate; the tone wheel's teeth are the input guard's
    ``wheel_teeth``). ``docs/estimator.md`` turns a data sheet
    into these values for a cluster and for a phone."""

    accel_noise_density_m_s2_per_sqrt_hz: float = 0.005  # ≈ 510 µg/√Hz
    accel_offset_std_m_s2: float = 0.1  # each axis's offset over a drive (≈ 10 mg)
    accel_offset_walk_m_s2_per_sqrt_s: float = 0.002  # the offset's drift (random walk)
    accel_scale_relative_std: float = 0.006  # scale-factor error (±1 %)
    gyro_noise_density_rad_s_per_sqrt_hz: float = 2e-4  # ≈ 0.011 °/s/√Hz
    gyro_offset_std_rad_s: float = 0.003  # each gyro's offset (≈ 0.17 °/s)
    wheel_edge_jitter_s: float = 20e-6  # 1σ of one edge's time stamp
    wheel_speed_resolution_rad_s: float = 0.0  # a CAN signal's step (0: timed edges)
    # the least speed the sensor resolves: below it the edges are too far apart, and the reading
    # (held, then bounded by one tooth over the time since the last edge) says only "below this"
    wheel_speed_min_rad_s: float = 1.0
    torque_gain_relative_std: float = 0.02  # the wheel-torque signal's gain error

    RANGES = (("accel_noise_density_m_s2_per_sqrt_hz", 0.0, 1.0), ("accel_offset_std_m_s2", 0.0, 5.0),
              ("accel_offset_walk_m_s2_per_sqrt_s", 0.0, 1.0), ("accel_scale_relative_std", 0.0, 0.5),
              ("gyro_noise_density_rad_s_per_sqrt_hz", 0.0, 0.1), ("gyro_offset_std_rad_s", 0.0, 1.0),
              ("wheel_edge_jitter_s", 0.0, 1e-2),
              ("wheel_speed_resolution_rad_s", 0.0, 10.0), ("wheel_speed_min_rad_s", 0.0, 100.0),
              ("torque_gain_relative_std", 0.0, 1.0))

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "sensor specification")


def white_noise_std(density: float, dt: float) -> float:
    """The per-sample σ of white noise of ``density`` [unit/√Hz] sampled every ``dt`` [s]
    (bandwidth at the Nyquist frequency, 1 / (2 Δt))."""
    return density * math.sqrt(0.5 / dt)


def integrated_white_noise_variance(density: float, dt: float) -> float:
    """The variance [(unit·s)²] white noise of ``density`` adds to its integral over ``dt``:
    (σ Δt)² with σ = ``white_noise_std``, = N² Δt / 2."""
    return 0.5 * density * density * dt


def wheel_speed_lag_s(omega: float, teeth: int, dt: float) -> float:
    """How long ago [s] a tone-wheel reading of ``omega`` [rad/s] was true, sampled every ``dt``:
    the mean over the interval T = max(2π / (n |ω|), Δt) is the speed of its middle, T / 2 before
    the last edge, and the last edge is on average half a tooth period 2π / (n |ω|) old. A
    filter moves the reading forward by v̇ times it (``LongitudinalVelocityKF``)."""
    w = abs(omega)
    if w < 1e-6:
        return 0.0
    tooth_period = 2.0 * math.pi / (teeth * w)
    return 0.5 * max(tooth_period, dt) + 0.5 * tooth_period


def wheel_speed_std(omega: float, angular_accel: float, spec: SensorSpec, teeth: int, dt: float) -> float:
    """1σ [rad/s] of a wheel speed ``omega`` [rad/s] read from the timed edges of a tone wheel
    with ``teeth`` teeth (the input guard's ``wheel_teeth``, the one place it is set), sampled
    every ``dt``, once moved forward by its lag (``wheel_speed_lag_s``): the speed is the angle
    between the first and the last edge of the interval T = max(2π / (n |ω|), Δt) over its
    duration, so the two edges' jitter gives √2 σ_j |ω| / T; the last edge's age, uniform over a
    tooth period, leaves |ω̇| (2π / (n |ω|)) / √12 while the wheel accelerates (``angular_accel``
    [rad/s²]), at most √(2 (2π / n) |ω̇|), the speed gained over one tooth (pulling away, the
    reading stays 0 until the first edge); a CAN signal's resolution q, q / √12; below the least
    resolved speed ω_min, ω_min / √3."""
    w = abs(omega)
    tooth = 2.0 * math.pi / teeth
    dw = abs(angular_accel)
    if w > 1e-6:
        jitter = math.sqrt(2.0) * spec.wheel_edge_jitter_s * w / max(tooth / w, dt)
        age = min(dw * tooth / (w * math.sqrt(12.0)), math.sqrt(2.0 * tooth * dw))
    else:
        jitter, age = 0.0, math.sqrt(2.0 * tooth * dw)
    resolution = spec.wheel_speed_resolution_rad_s / math.sqrt(12.0)
    # below the least resolved speed: anywhere between 0 and it (uniform)
    low = spec.wheel_speed_min_rad_s / math.sqrt(3.0) if w < spec.wheel_speed_min_rad_s else 0.0
    return math.sqrt(jitter * jitter + age * age + resolution * resolution + low * low)
