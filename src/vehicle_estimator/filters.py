"""Small discrete-time building blocks shared by the estimator blocks.

All are scalar, pure Python (a 5 ms real-time loop cannot afford numpy's per-call overhead on
2×2 problems), with explicit state, ``reset()`` and ``step()``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

from .vehicle_data_sheet import forgetting_per_step

__all__ = ["LowPass", "HighPass", "FilteredDerivative", "MovingAverage", "RecursiveLeastSquares2", "relaxation_lag"]


class LowPass:
    """First-order low-pass ``ẏ = ω_c (u - y)``, discretised exactly for a held input:

        y[k] = y[k-1] + (1 - exp(-ω_c Δt)) (u[k] - y[k-1])

    This is the thesis's ``ż = a z + b u`` with a = -ω_c, b = ω_c (Eqs. 3-7, 3-11, 4-15, 4-20).
    """

    def __init__(self, cutoff_hz: float, initial: float = 0.0) -> None:
        if not cutoff_hz > 0.0:
            raise ValueError(f"cutoff_hz={cutoff_hz!r} must be positive")
        self.omega = 2.0 * math.pi * cutoff_hz
        self.initial = initial
        self._dt = -1.0
        self._alpha = 0.0
        self.reset()

    def reset(self, value: float | None = None) -> None:
        self.y = self.initial if value is None else value

    def coefficient(self, dt: float) -> float:
        if dt != self._dt:
            self._dt = dt
            self._alpha = 1.0 - math.exp(-self.omega * dt)
        return self._alpha

    def step(self, u: float, dt: float) -> float:
        if dt != self._dt:  # the coefficient is recomputed only when the step size changes
            self.coefficient(dt)
        self.y += self._alpha * (u - self.y)
        return self.y


class HighPass:
    """First-order high-pass x − LowPass(x) with time constant τ [s], started at the first sample
    (its output there is 0: no step from an unknown past)."""

    def __init__(self, tau_s: float) -> None:
        self.trend = LowPass(1.0 / (2.0 * math.pi * tau_s))
        self.reset()

    def reset(self) -> None:
        self.started = False

    def step(self, x: float, dt: float) -> float:
        if not self.started:
            self.trend.reset(x)
            self.started = True
            return 0.0
        return x - self.trend.step(x, dt)


def relaxation_lag(lagged: float, target: float, speed_m_s: float, length_m: float, dt: float) -> float:
    """One step of a tire's relaxation lag: ``lagged`` follows ``target`` with time constant
    σ / v_x (relaxation length σ [m]); no lag with σ = 0."""
    if length_m <= 0.0:
        return target
    return lagged + (1.0 - math.exp(-dt * speed_m_s / length_m)) * (target - lagged)


class FilteredDerivative:
    """Derivative through a first-order low-pass: ``s / (τ s + 1)`` (a "dirty derivative").

    The signal is low-passed with time constant τ and differenced; the first call after a reset
    returns 0 (no history).
    """

    def __init__(self, time_constant_s: float) -> None:
        if not time_constant_s > 0.0:
            raise ValueError(f"time_constant_s={time_constant_s!r} must be positive")
        self.filter = LowPass(1.0 / (2.0 * math.pi * time_constant_s))
        self.reset()

    def reset(self) -> None:
        self.started = False
        self.value = 0.0

    def step(self, u: float, dt: float) -> float:
        if not self.started:
            self.filter.reset(u)
            self.started = True
            self.value = 0.0
            return 0.0
        lowpass = self.filter  # LowPass.step, inlined: this runs ~15 times per estimator step
        if dt != lowpass._dt:
            lowpass.coefficient(dt)
        previous = lowpass.y
        lowpass.y = previous + lowpass._alpha * (u - previous)
        self.value = (lowpass.y - previous) / dt
        return self.value


class MovingAverage:
    """Mean of the last ``length`` samples (the window M of the slip-detection rules)."""

    def __init__(self, length: int) -> None:
        if length < 1:
            raise ValueError(f"moving-average length={length!r} must be ≥ 1")
        self.length = length
        self.reset()

    def reset(self) -> None:
        self.window: deque[float] = deque(maxlen=self.length)
        self.total = 0.0
        self.count = 0  # samples in the window

    def step(self, u: float) -> float:
        window = self.window
        if self.count == self.length:
            self.total -= window[0]
        else:
            self.count += 1
        window.append(u)
        self.total += u
        return self.total / self.count


class RecursiveLeastSquares2:
    """Two-parameter recursive least squares with exponential forgetting (Eqs. 3-73, 3-74).

        e      = y - φᵀ θ
        θ     += P φ e / (λ + φᵀ P φ)
        P      = (P - P φ φᵀ P / (λ + φᵀ P φ)) / λ

    ``p_max`` bounds the covariance trace (no wind-up without excitation; thesis section 6.2's
    "bounds on states and parameters"), ``theta_min``/``theta_max`` bound the parameters.
    ``forgetting`` is λ per sample, or, where ``step`` is given the step size ``dt``, per
    ``SAMPLE_TIME_S`` (λ^(ΔT / 5 ms) per step: the same memory in seconds
    at any sample rate).
    """

    def __init__(
        self,
        theta0: tuple[float, float],
        p0: float,
        forgetting: float,
        p_max: float = 1e12,
        theta_min: tuple[float, float] = (-math.inf, -math.inf),
        theta_max: tuple[float, float] = (math.inf, math.inf),
    ) -> None:
        if not (0.0 < forgetting <= 1.0):
            raise ValueError(f"forgetting factor {forgetting!r} must be in (0, 1]")
        if not p0 > 0.0:
            raise ValueError(f"initial covariance {p0!r} must be positive")
        self.theta0, self.p0, self.forgetting = theta0, p0, forgetting
        self.p_max, self.theta_min, self.theta_max = p_max, theta_min, theta_max
        self.reset()

    def reset(self) -> None:
        self.theta = list(self.theta0)
        self.p11, self.p12, self.p22 = self.p0, 0.0, self.p0
        self._dt: float | None = None  # the step size λ per step is for
        self._lam = self.forgetting

    def step(self, y: float, phi1: float, phi2: float, dt: float | None = None) -> tuple[float, float]:
        if dt != self._dt:
            self._dt = dt
            self._lam = self.forgetting if dt is None else forgetting_per_step(self.forgetting, dt)
        lam = self._lam
        p11, p12, p22 = self.p11, self.p12, self.p22
        pphi1 = p11 * phi1 + p12 * phi2
        pphi2 = p12 * phi1 + p22 * phi2
        denom = lam + phi1 * pphi1 + phi2 * pphi2
        error = y - (phi1 * self.theta[0] + phi2 * self.theta[1])
        t0 = self.theta[0] + pphi1 * error / denom
        t1 = self.theta[1] + pphi2 * error / denom
        self.theta[0] = min(self.theta_max[0], max(self.theta_min[0], t0))
        self.theta[1] = min(self.theta_max[1], max(self.theta_min[1], t1))
        p11 = (p11 - pphi1 * pphi1 / denom) / lam
        p12 = (p12 - pphi1 * pphi2 / denom) / lam
        p22 = (p22 - pphi2 * pphi2 / denom) / lam
        trace = p11 + p22
        if trace > self.p_max:
            scale = self.p_max / trace
            p11, p12, p22 = p11 * scale, p12 * scale, p22 * scale
        self.p11, self.p12, self.p22 = p11, p12, p22
        return self.theta[0], self.theta[1]


class RecursiveLeastSquares:
    """n-parameter recursive least squares with exponential forgetting (Eqs. 3-73, 3-74 for any n),
    pure Python for the small n of an online identification.

        e  = y − φᵀ θ,   k = P φ / (λ + φᵀ P φ),   θ += k e,   P = (P − k φᵀ P) / λ

    P is (Σ λ^(n−j) φ_j φ_jᵀ + λ^n P₀⁻¹)⁻¹: the least-squares covariance for unit measurement noise,
    with the same memory as any moment ``Σ λ^(n−j) φ_j x_j`` accumulated by ``weighted_sum``
    (which the sensitivity of θ to an error in the regressors needs: δθ = −P Σ λ φ δφᵀθ).
    ``forgetting`` is λ per ``SAMPLE_TIME_S`` where ``step`` is given the step size (the same memory
    in seconds at any sample rate); ``trace_max`` bounds tr P (no wind-up), ``theta_min`` and
    ``theta_max`` bound θ.
    """

    def __init__(self, theta0: Sequence[float], p0: Sequence[float], forgetting: float,
                 trace_max: float = math.inf, theta_min: Sequence[float] | None = None,
                 theta_max: Sequence[float] | None = None) -> None:
        if not (0.0 < forgetting <= 1.0):
            raise ValueError(f"forgetting factor {forgetting!r} must be in (0, 1]")
        if len(p0) != len(theta0) or not all(p > 0.0 for p in p0):
            raise ValueError(f"initial covariance diagonal {p0!r} must be positive, one per parameter")
        n = len(theta0)
        self.theta0, self.p0, self.forgetting, self.trace_max = tuple(theta0), tuple(p0), forgetting, trace_max
        self.theta_min = tuple(theta_min) if theta_min is not None else (-math.inf,) * n
        self.theta_max = tuple(theta_max) if theta_max is not None else (math.inf,) * n
        self.reset()

    def reset(self) -> None:
        n = len(self.theta0)
        self.theta = list(self.theta0)
        self.p = [[self.p0[i] if i == j else 0.0 for j in range(n)] for i in range(n)]
        self._dt: float | None = None
        self.lam = self.forgetting

    def weighted_sum(self, total: list[float], phi: Sequence[float], x: float) -> None:
        """``total`` ← λ ``total`` + φ x, with this step's λ (call after ``step``)."""
        lam = self.lam
        for i, value in enumerate(phi):
            total[i] = lam * total[i] + value * x

    def step(self, y: float, phi: Sequence[float], dt: float | None = None) -> list[float]:
        if dt != self._dt:
            self._dt = dt
            self.lam = self.forgetting if dt is None else forgetting_per_step(self.forgetting, dt)
        lam, p, theta = self.lam, self.p, self.theta
        n = len(theta)
        p_phi = [sum(p[i][j] * phi[j] for j in range(n)) for i in range(n)]
        denom = lam + sum(phi[i] * p_phi[i] for i in range(n))
        error = y - sum(phi[i] * theta[i] for i in range(n))
        for i in range(n):
            theta[i] = min(self.theta_max[i], max(self.theta_min[i], theta[i] + p_phi[i] * error / denom))
        for i in range(n):
            row = p[i]
            for j in range(n):
                row[j] = (row[j] - p_phi[i] * p_phi[j] / denom) / lam
        trace = sum(p[i][i] for i in range(n))
        if trace > self.trace_max:
            scale = self.trace_max / trace
            for row in p:
                for j in range(n):
                    row[j] *= scale
        return theta

    def times_covariance(self, v: Sequence[float]) -> list[float]:
        """P v."""
        return [sum(row[j] * v[j] for j in range(len(v))) for row in self.p]
