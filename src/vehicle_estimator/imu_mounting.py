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

With ``r = 0`` (the default: the IMU at the COG, or its position unknown) the correction is the
identity and costs nothing.
"""

from __future__ import annotations

from collections.abc import Sequence

from .filters import FilteredDerivative

__all__ = ["ImuMountCorrection", "DERIVATIVE_TIME_CONSTANT_S", "specific_force_at_cog"]

DERIVATIVE_TIME_CONSTANT_S = 0.02  # τ of the gyro's filtered derivative (noise against lag, above)


def specific_force_at_cog(accel: Sequence[float], rates: tuple[float, float, float],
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


class ImuMountCorrection:
    """The accelerometer's reading moved from the IMU's mounting position to the COG."""

    def __init__(self, position_m: tuple[float, float, float]) -> None:
        self.position_m = (float(position_m[0]), float(position_m[1]), float(position_m[2]))
        self.active = any(self.position_m)
        self.derivatives = tuple(FilteredDerivative(DERIVATIVE_TIME_CONSTANT_S) for _ in range(3))
        self.reset()

    def reset(self) -> None:
        for derivative in self.derivatives:
            derivative.reset()
        self.rate_derivatives = (0.0, 0.0, 0.0)  # ω̇ of the last step [rad/s²]

    def step(self, accel: Sequence[float], rates: tuple[float, float, float],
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
