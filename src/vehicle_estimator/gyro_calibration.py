"""Gyro zero-rate calibration at standstill (an addition to the thesis's method).

A standing car does not rotate, so its gyros read their bias plus noise. While the integrated
estimator's standstill detection holds (every wheel at rest and a steady accelerometer), each gyro
channel's reading is averaged — a running mean over the first samples, then an exponential window
of ``time_constant_s`` so that the bias's random walk is followed from one stop to the next — and
the result is removed from the rates for every block:

    b̂ ← b̂ + w (ω_m − b̂),    w = max(1 / n, ΔT / τ)    (n: standing samples so far)

Once ``settle_s`` of standing have been averaged, a channel's sample further than ``reject_rad_s`` from
its bias is not averaged: the body turning on its springs while the wheels stand (people getting in,
a load put in the boot: 0.5° of pitch in 0.2 s reads 0.04 rad/s) is no bias, and averaged over
τ = 5 s it would leave a false rate of 0.0016 rad/s, a body-angle drift of 0.1 °/s.

The thesis estimates no yaw-rate bias, and 0.004 rad/s of it is, at 10 m/s, a lateral-velocity
drift of 0.04 m/s² (the ψ̇ v_x term of the kinematic v_y model), 0.23° of bank (ψ̇ v_x in Eq. 4-13)
and, on a 15° bank, a grade drift of 0.06 °/s (Eq. 4-11 turns the yaw rate into the grade rate
with sin φ_r). Roll and pitch biases are also learnt by the body-angle observers' bias states, but
only slowly and only while the road is quiet; a standstill gives them a good start.
"""

from __future__ import annotations

from dataclasses import dataclass

from vehicle_common.checks import check_ranges

__all__ = ["GyroCalibrationGains", "StandstillGyroCalibration"]


@dataclass(frozen=True)
class GyroCalibrationGains:
    enabled: bool = True
    time_constant_s: float = 5.0  # τ of the exponential window once n ΔT > τ
    limit_rad_s: float = 0.05  # |b̂| bound (automotive gyros up to 0.005 rad/s)
    reject_rad_s: float = 0.01  # a sample this far from b̂ is the body turning (5σ of a 0.002 rad/s gyro)
    settle_s: float = 0.5  # standing time averaged before any sample is rejected

    RANGES = (
        ("time_constant_s", 1e-3, 1e4), ("limit_rad_s", 0.0, 1.0), ("reject_rad_s", 0.0, 1.0),
        ("settle_s", 0.0, 1e4)
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "gyro-calibration gain")


class StandstillGyroCalibration:
    """``reset()``, then ``step(rates, standing, dt)`` → the three biases [rad/s] (p, q, r)."""

    def __init__(self, gains: GyroCalibrationGains | None = None) -> None:
        self.gains = gains or GyroCalibrationGains()
        self.reset()

    def reset(self) -> None:
        self.bias = [0.0, 0.0, 0.0]
        self.samples = 0
        self.standing_s = 0.0

    def step(self, rates: tuple[float, float, float], standing: bool, dt: float) -> list[float]:
        g = self.gains
        if standing and g.enabled:
            self.samples += 1
            weight = max(1.0 / self.samples, dt / g.time_constant_s)
            limit = g.limit_rad_s
            self.standing_s += dt
            settled = self.standing_s > g.settle_s
            for k in range(3):
                if settled and abs(rates[k] - self.bias[k]) > g.reject_rad_s:
                    continue
                b = self.bias[k] + weight * (rates[k] - self.bias[k])
                self.bias[k] = limit if b > limit else (-limit if b < -limit else b)
        return self.bias

    @property
    def calibrated(self) -> bool:
        """Whether a standstill has calibrated the biases (else they are 0, the data sheet's)."""
        return self.samples > 0
