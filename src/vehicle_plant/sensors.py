"""Sensor models sampled once per communication step (200 Hz by default), seeded and reproducible.

- IMU, body axes: specific force including gravity (a car parked on level ground
  reads az = +g) and body rates p, q, r. Each axis has white noise, a constant bias and a bias
  random walk: ``b[k+1] = b[k] + σ_rw √Δt n[k]``. Mounting and calibration (all 0 by
  default: an ideal mount at the sprung-mass COG): the IMU sits at ``r`` = ``imu_position_*_m``
  from the COG, so its accelerometers read f_COG + ω̇ × r + ω × (ω × r) (ω̇ is the backward
  difference of the body rate over the step); its axes are turned from the body's by the small
  angles ``imu_misalignment_*_rad`` (roll, pitch, yaw of the sensor frame, applied as
  Rx(x)ᵀ Ry(y)ᵀ Rz(z)ᵀ to both the specific force and the rates); each axis has a scale-factor
  error ``*_scale_*`` (fraction). ``latency_s`` delays every channel (linear interpolation
  between samples when it is not a multiple of the step).
- Wheel speeds from a toothed wheel: the sensor reports the angle of the teeth that passed since the
  previous report divided by the time between their edges (the usual ABS period measurement), with
  Gaussian jitter on each edge time; with no edge it reports at most one tooth per elapsed time, so
  a stopping wheel decays to zero. This gives quantisation at low speed and noise at high speed.
- Steering-wheel angle: encoder resolution plus white noise, plus a fixed ``steering_offset_rad``.
- Wheel torque: the net torque at the wheel with a per-wheel gain error (drawn once from the seed
  within ± ``torque_gain_error_max``) and white noise.

All random numbers come from one ``numpy.random.Generator(PCG64(seed))`` drawn in a fixed order, so
the same seed gives bit-identical measurements.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from vehicle_common.checks import check_ranges

from .interface import MEASUREMENT_NAMES
from .vehicle import VehicleTruth

__all__ = ["SensorParameters", "SensorModel", "MEASUREMENT_NAMES"]


@dataclass(frozen=True)
class SensorParameters:
    """Noise, bias and resolution of the sensor set (typical automotive grade by default)."""

    enabled: bool = True  # False: ideal sensors (measurements equal the truth)
    seed: int = 1
    accel_noise_std_m_s2: float = 0.05
    gyro_noise_std_rad_s: float = 0.002
    accel_bias_x_m_s2: float = 0.10
    accel_bias_y_m_s2: float = -0.08
    accel_bias_z_m_s2: float = 0.05
    gyro_bias_x_rad_s: float = 0.003
    gyro_bias_y_rad_s: float = -0.002
    gyro_bias_z_rad_s: float = 0.004
    accel_bias_walk_m_s2_per_sqrt_s: float = 0.002
    gyro_bias_walk_rad_s_per_sqrt_s: float = 5e-5
    wheel_teeth: int = 48
    wheel_edge_jitter_s: float = 20e-6
    steering_resolution_rad: float = math.radians(0.1)
    # A CAN signal's quantisation step (0: none): a stability-control cluster's yaw rate and a_y on
    # CAN come in steps of about 1 deg/s and 0.1 m/s².
    accel_resolution_m_s2: float = 0.0
    gyro_resolution_rad_s: float = 0.0
    steering_noise_std_rad: float = 0.0005
    torque_gain_error_max: float = 0.03
    torque_noise_std_n_m: float = 5.0
    # Mounting and calibration; 0: an ideal IMU at the sprung-mass COG.
    accel_scale_x: float = 0.0  # scale-factor error, fraction
    accel_scale_y: float = 0.0
    accel_scale_z: float = 0.0
    gyro_scale_x: float = 0.0
    gyro_scale_y: float = 0.0
    gyro_scale_z: float = 0.0
    imu_misalignment_x_rad: float = 0.0  # sensor axes turned about body x, y, z
    imu_misalignment_y_rad: float = 0.0
    imu_misalignment_z_rad: float = 0.0
    imu_position_x_m: float = 0.0  # IMU position relative to the sprung-mass COG, body axes
    imu_position_y_m: float = 0.0
    imu_position_z_m: float = 0.0
    latency_s: float = 0.0  # delay of every measurement
    steering_offset_rad: float = 0.0

    def __post_init__(self) -> None:
        ranges = (
            ("seed", 0, 2**31 - 1),
            ("accel_noise_std_m_s2", 0.0, 5.0), ("gyro_noise_std_rad_s", 0.0, 0.5),
            ("accel_bias_x_m_s2", -2.0, 2.0), ("accel_bias_y_m_s2", -2.0, 2.0), ("accel_bias_z_m_s2", -2.0, 2.0),
            ("gyro_bias_x_rad_s", -0.2, 0.2), ("gyro_bias_y_rad_s", -0.2, 0.2), ("gyro_bias_z_rad_s", -0.2, 0.2),
            ("accel_bias_walk_m_s2_per_sqrt_s", 0.0, 1.0), ("gyro_bias_walk_rad_s_per_sqrt_s", 0.0, 0.1),
            ("wheel_teeth", 4, 1000), ("wheel_edge_jitter_s", 0.0, 1e-3),
            ("steering_resolution_rad", 0.0, 0.1), ("steering_noise_std_rad", 0.0, 0.1),
            ("accel_resolution_m_s2", 0.0, 1.0), ("gyro_resolution_rad_s", 0.0, 0.1),
            ("torque_gain_error_max", 0.0, 0.5), ("torque_noise_std_n_m", 0.0, 500.0),
            ("accel_scale_x", -0.2, 0.2), ("accel_scale_y", -0.2, 0.2), ("accel_scale_z", -0.2, 0.2),
            ("gyro_scale_x", -0.2, 0.2), ("gyro_scale_y", -0.2, 0.2), ("gyro_scale_z", -0.2, 0.2),
            ("imu_misalignment_x_rad", -0.1, 0.1), ("imu_misalignment_y_rad", -0.1, 0.1),
            ("imu_misalignment_z_rad", -0.1, 0.1), ("imu_position_x_m", -3.0, 3.0),
            ("imu_position_y_m", -1.5, 1.5), ("imu_position_z_m", -1.5, 1.5), ("latency_s", 0.0, 0.1),
            ("steering_offset_rad", -0.2, 0.2),
        )
        check_ranges(self, ranges, "sensor parameter")


_N_DRAWS = 6 + 6 + 4 + 1 + 4  # white noise, bias walk, wheel jitter, steering, torque


class SensorModel:
    """Turns the plant's truth into measurements: ``reset(truth)``, then ``sample(truth, dt)``."""

    def __init__(self, params: SensorParameters) -> None:
        self.params = params
        self.rng = np.random.Generator(np.random.PCG64(params.seed))
        self.tooth_angle = 2.0 * math.pi / params.wheel_teeth

    def reset(self, truth: VehicleTruth) -> None:
        p = self.params
        self.rng = np.random.Generator(np.random.PCG64(p.seed))
        self.time = 0.0
        self.accel_bias = [p.accel_bias_x_m_s2, p.accel_bias_y_m_s2, p.accel_bias_z_m_s2]
        self.gyro_bias = [p.gyro_bias_x_rad_s, p.gyro_bias_y_rad_s, p.gyro_bias_z_rad_s]
        gains = self.rng.uniform(-p.torque_gain_error_max, p.torque_gain_error_max, 4)
        self.torque_gain = [1.0 + float(g) for g in gains] if p.enabled else [1.0] * 4
        self._steering = 0.0  # the true steering-wheel angle of the latest sample
        self._angle = list(truth.wheel_angle)
        # Reference edge per wheel: its index and time (−inf: no edge seen yet).
        self._edge_index = [math.floor(a / self.tooth_angle) for a in truth.wheel_angle]
        self._edge_time = [-math.inf] * 4
        self._speed = list(truth.omega)
        for i, w in enumerate(truth.omega):
            if abs(w) > 1e-3:  # rolling at start: back-extrapolate the last edge
                frac = truth.wheel_angle[i] - self._edge_index[i] * self.tooth_angle
                self._edge_time[i] = -frac / w if w > 0 else -(frac - self.tooth_angle) / w
        self._last_rate = tuple(truth.angular_rate)
        self._mount = _mounting(p) if p.enabled else None
        self.measurement = self._ideal(truth)
        if self._mount is not None:
            # The first sample has no noise and no bias, but is read in the sensor's own axes at
            # its mounting position like every other (ω̇ = 0: the last rate is this one).
            f, w = self._mounted(truth.specific_force, truth.angular_rate, 1.0)
            self.measurement.update(zip(MEASUREMENT_NAMES, (*f, *w)))
        self._history: deque[tuple[float, dict[str, float]]] = deque([(0.0, self.measurement)])

    def _ideal(self, truth: VehicleTruth) -> dict[str, float]:
        return dict(zip(MEASUREMENT_NAMES, (*truth.specific_force, *truth.angular_rate, *truth.omega,
                                            *truth.wheel_torque, self._steering)))


    def sample(self, truth: VehicleTruth, dt: float, steering_wheel_angle: float) -> dict[str, float]:
        """Measurements at the end of a step of ``dt`` [s]; ``steering_wheel_angle`` is the true one."""
        p = self.params
        self._steering = steering_wheel_angle
        t_prev = self.time
        self.time += dt
        if not p.enabled:
            self._angle = list(truth.wheel_angle)
            self.measurement = self._ideal(truth)
            return self.measurement
        n = self.rng.standard_normal(_N_DRAWS).tolist()
        sqrt_dt = math.sqrt(dt)
        for k in range(3):
            self.accel_bias[k] += p.accel_bias_walk_m_s2_per_sqrt_s * sqrt_dt * n[6 + k]
            self.gyro_bias[k] += p.gyro_bias_walk_rad_s_per_sqrt_s * sqrt_dt * n[9 + k]
        f, w = truth.specific_force, truth.angular_rate
        if self._mount is not None:
            f, w = self._mounted(f, w, dt)
        self._last_rate = tuple(truth.angular_rate)
        sa, sg = p.accel_noise_std_m_s2, p.gyro_noise_std_rad_s
        # in the order of MEASUREMENT_NAMES: accelerometer, gyros, wheel speeds, torques, steering
        values = [f[k] + self.accel_bias[k] + sa * n[k] for k in range(3)]
        values += [w[k] + self.gyro_bias[k] + sg * n[3 + k] for k in range(3)]
        for k, step in ((0, p.accel_resolution_m_s2), (3, p.gyro_resolution_rad_s)):
            if step > 0.0:
                values[k:k + 3] = [step * round(v / step) for v in values[k:k + 3]]
        angle = truth.wheel_angle
        values += [self._wheel_speed(i, angle[i], t_prev, dt, n[12 + i]) for i in range(4)]
        torque, gain, noise = truth.wheel_torque, self.torque_gain, p.torque_noise_std_n_m
        values += [torque[i] * gain[i] + noise * n[17 + i] for i in range(4)]
        steer = steering_wheel_angle + p.steering_offset_rad + p.steering_noise_std_rad * n[16]
        if p.steering_resolution_rad > 0.0:
            steer = p.steering_resolution_rad * round(steer / p.steering_resolution_rad)
        values.append(steer)
        m = dict(zip(MEASUREMENT_NAMES, values))
        self.measurement = self._delayed(m) if p.latency_s > 0.0 else m
        return self.measurement

    def _mounted(self, f: tuple, w: tuple, dt: float) -> tuple[tuple, tuple]:
        """What a scaled, misaligned IMU away from the COG reads of the COG's specific force ``f``
        and the body rate ``w`` (module docstring)."""
        (rx, ry, rz), rotation, (ax_s, ay_s, az_s, gx_s, gy_s, gz_s) = self._mount
        if rx or ry or rz:
            wx, wy, wz = w
            last = self._last_rate
            dx, dy, dz = (wx - last[0]) / dt, (wy - last[1]) / dt, (wz - last[2]) / dt  # ω̇
            cx, cy, cz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx  # ω × r
            f = (f[0] + dy * rz - dz * ry + wy * cz - wz * cy,
                 f[1] + dz * rx - dx * rz + wz * cx - wx * cz,
                 f[2] + dx * ry - dy * rx + wx * cy - wy * cx)
        if rotation is not None:
            f, w = _rotate(rotation, f), _rotate(rotation, w)
        return ((f[0] * (1.0 + ax_s), f[1] * (1.0 + ay_s), f[2] * (1.0 + az_s)),
                (w[0] * (1.0 + gx_s), w[1] * (1.0 + gy_s), w[2] * (1.0 + gz_s)))

    def _delayed(self, m: dict[str, float]) -> dict[str, float]:
        """The measurement of ``latency_s`` ago (linearly interpolated between samples)."""
        history = self._history
        history.append((self.time, m))
        target = self.time - self.params.latency_s
        while len(history) > 2 and history[1][0] <= target:
            history.popleft()
        (t0, m0), (t1, m1) = history[0], history[1]
        if target <= t0:
            return dict(m0)
        w = (target - t0) / (t1 - t0)
        return {k: m0[k] + w * (m1[k] - m0[k]) for k in m0}

    def _wheel_speed(self, i: int, angle: float, t_prev: float, dt: float, jitter: float) -> float:
        tooth = self.tooth_angle
        a_prev = self._angle[i]
        self._angle[i] = angle
        index = math.floor(angle / tooth)
        ref_index = self._edge_index[i]
        if index != ref_index and angle != a_prev:
            # Latest edge passed: moving forward it is the edge at `index`, backward at `index + 1`.
            edge_index = index if index > ref_index else index + 1
            edge_angle = edge_index * tooth
            frac = min(1.0, max(0.0, (edge_angle - a_prev) / (angle - a_prev)))
            edge_time = t_prev + frac * dt + self.params.wheel_edge_jitter_s * jitter
            ref_edge_angle = (ref_index if index > ref_index else ref_index + 1) * tooth
            if math.isfinite(self._edge_time[i]) and edge_time > self._edge_time[i]:
                self._speed[i] = (edge_angle - ref_edge_angle) / (edge_time - self._edge_time[i])
            self._edge_index[i] = index
            self._edge_time[i] = edge_time
            return self._speed[i]
        # No new edge: the wheel turned less than a tooth since the last edge.
        elapsed = self.time - self._edge_time[i]
        bound = tooth / elapsed if elapsed > 0.0 else math.inf
        if abs(self._speed[i]) > bound:
            self._speed[i] = math.copysign(bound, self._speed[i])
        return self._speed[i]


def _mounting(p: SensorParameters):
    """(lever arm, rotation body → sensor or None, scale factors) of ``p``'s IMU mount."""
    x, y, z = p.imu_misalignment_x_rad, p.imu_misalignment_y_rad, p.imu_misalignment_z_rad
    rotation = None
    if x or y or z:
        # Sensor axes = body axes turned by Rz(z) Ry(y) Rx(x): a body vector in sensor axes is
        # Rx(x)ᵀ Ry(y)ᵀ Rz(z)ᵀ v.
        cx, sx, cy, sy, cz, sz = math.cos(x), math.sin(x), math.cos(y), math.sin(y), math.cos(z), math.sin(z)
        rotation = ((cy * cz, cy * sz, -sy),
                    (sx * sy * cz - cx * sz, sx * sy * sz + cx * cz, sx * cy),
                    (cx * sy * cz + sx * sz, cx * sy * sz - sx * cz, cx * cy))
    scales = (p.accel_scale_x, p.accel_scale_y, p.accel_scale_z, p.gyro_scale_x, p.gyro_scale_y, p.gyro_scale_z)
    if not (x or y or z or p.imu_position_x_m or p.imu_position_y_m or p.imu_position_z_m or any(scales)):
        return None
    return (p.imu_position_x_m, p.imu_position_y_m, p.imu_position_z_m), rotation, scales


def _rotate(m: tuple, v: tuple) -> tuple[float, float, float]:
    return (m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2])
