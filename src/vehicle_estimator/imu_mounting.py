"""The IMU's mounting: specific force at the centre of gravity from an IMU mounted elsewhere.

Every estimator block models the car's motion at its centre of gravity (thesis section 3.1: the
single-track and roll/pitch equations are written for the COG). An accelerometer rigidly mounted at
``r`` from the COG (body axes x forward, y left, z up, ISO 8855) reads the COG's specific force plus
the rigid-body terms of the rotating frame,

    f_IMU = f_COG + ω̇ × r + ω × (ω × r),

so a sensor 0.5 m ahead of the COG reads a_y + 0.5 ψ̈ in a slalom (about ±0.8 m/s² at 0.5 Hz and a
yaw-rate amplitude of 0.5 rad/s) and a_x − 0.5 ψ̇² in a curve. ``ImuMountCorrection`` inverts this
with the data sheet's mounting position ``r``:

    f_COG = f_IMU − ω̇ × r − ω × (ω × r).

ω is the bias-corrected gyro. ω̇ is its filtered ("dirty") derivative s / (τ s + 1) with
τ = ``DERIVATIVE_TIME_CONSTANT_S``: a raw backward difference of a 0.002 rad/s-noise gyro at 5 ms
would put 0.6 rad/s² of noise on ω̇ (0.3 m/s² on a_y at 0.5 m); τ = 20 ms leaves about
0.1 rad/s² (0.05 m/s², the accelerometer's own noise) at a lag of 20 ms (6 % of the ψ̈ term at 0.5 Hz).
A gyro channel its checks call bad contributes no ω̇ (a held or substituted rate is not
differentiated) and restarts its derivative when it is sound again.

An IMU whose axes are turned against the body's (a logger's bracket, a sensor cluster a degree
off) reads the body's vectors in its own axes. With its axes the body's turned by yaw ψ_m, then
pitch θ_m, then roll φ_m, a body vector v reads v_IMU = R_x(φ_m)ᵀ R_y(θ_m)ᵀ R_z(ψ_m)ᵀ v, so
``ImuMountCorrection`` turns the specific force and the rates back,

    v = R_z(ψ_m) R_y(θ_m) R_x(φ_m) v_IMU,

before the lever-arm terms (which are written in body axes). The gyro's standstill biases are
removed before, in the IMU's own axes, where they are the sensor's.

With ``r = 0`` and no mounting angle (the default: the IMU at the COG and aligned, or its mounting
unknown) the correction is the identity and costs nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .filters import FilteredDerivative

__all__ = ["ImuMountCorrection", "DERIVATIVE_TIME_CONSTANT_S", "specific_force_at_cog", "mounting_rotation"]

DERIVATIVE_TIME_CONSTANT_S = 0.02  # τ of the gyro's filtered derivative (noise against lag, above)


def specific_force_at_cog(accel: Sequence[float], rates: Sequence[float],
                          rate_derivatives: tuple[float, float, float],
                          position_m: tuple[float, float, float]) -> tuple[float, float, float]:
    """f_COG = f_IMU − ω̇ × r − ω × (ω × r) [m/s²] for an accelerometer at ``position_m`` from the
    COG (body axes), rates ω [rad/s] and their derivatives ω̇ [rad/s²] in body axes."""
    ax, ay, az = accel
    p, q, r = rates
    pd, qd, rd = rate_derivatives
    x, y, z = position_m
    cx, cy, cz = q * z - r * y, r * x - p * z, p * y - q * x  # ω × r
    return (ax - (qd * z - rd * y) - (q * cz - r * cy),
            ay - (rd * x - pd * z) - (r * cx - p * cz),
            az - (pd * y - qd * x) - (p * cy - q * cx))


def mounting_rotation(roll: float, pitch: float, yaw: float) -> tuple[tuple[float, float, float], ...]:
    """R_z(yaw) R_y(pitch) R_x(roll): the IMU's axes → body axes for a mounting turned by yaw, then
    pitch, then roll [rad] (module docstring)."""
    cx, sx, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cz, sz = math.cos(yaw), math.sin(yaw)
    return ((cy * cz, sx * sy * cz - cx * sz, cx * sy * cz + sx * sz),
            (cy * sz, sx * sy * sz + cx * cz, cx * sy * sz - sx * cz),
            (-sy, sx * cy, cx * cy))


def _turned(m: tuple[tuple[float, float, float], ...], v: Sequence[float]) -> tuple[float, float, float]:
    return (m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2])


class ImuMountCorrection:
    """The IMU's readings turned into body axes (its mounting angles) and the accelerometer's moved
    from its mounting position to the COG."""

    def __init__(self, position_m: tuple[float, float, float],
                 angles_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.position_m = (float(position_m[0]), float(position_m[1]), float(position_m[2]))
        self.active = any(self.position_m)
        roll, pitch, yaw = (float(a) for a in angles_rad)
        self.rotation = mounting_rotation(roll, pitch, yaw) if (roll or pitch or yaw) else None
        self.derivatives = tuple(FilteredDerivative(DERIVATIVE_TIME_CONSTANT_S) for _ in range(3))
        self.reset()

    def reset(self) -> None:
        for derivative in self.derivatives:
            derivative.reset()
        self.rate_derivatives = (0.0, 0.0, 0.0)  # ω̇ of the last step [rad/s²]

    def to_body(self, vector: Sequence[float]) -> Sequence[float]:
        """A vector read in the IMU's axes, in body axes (itself for an aligned IMU)."""
        return vector if self.rotation is None else _turned(self.rotation, vector)

    def step(self, accel: Sequence[float], rates: Sequence[float],
             rates_sound: tuple[bool, bool, bool], dt: float) -> Sequence[float]:
        """The specific force at the COG for the IMU's ``accel`` [m/s²] and bias-corrected
        ``rates`` [rad/s] (roll, pitch, yaw); ``rates_sound[i]`` False: that gyro is held or
        substituted this step (no derivative taken, restarted when it is sound again)."""
        if not self.active:
            return accel
        derivatives = []
        for derivative, rate, sound in zip(self.derivatives, rates, rates_sound):
            if sound:
                derivatives.append(derivative.step(rate, dt))
            else:
                derivative.reset()
                derivatives.append(0.0)
        self.rate_derivatives = (derivatives[0], derivatives[1], derivatives[2])
        return specific_force_at_cog(accel, rates, self.rate_derivatives, self.position_m)
