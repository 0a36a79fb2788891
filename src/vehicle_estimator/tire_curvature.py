"""Road friction from the curvature of the tires' force–slip relation, identified beside the
axles' cornering stiffness (not in the thesis).

A tire's lateral force bends away from its linear part C α well before its peak μ F_z. In the
Magic Formula's shape (Pacejka, *Tire and Vehicle Dynamics*, Eq. 4.49),

    F = D sin(C_y atan(x − E_y (x − atan x))),   x = B α,   K = B C_y D,   D = μ F_z,

the slip a force needs, relative to the linear slip F / K, depends only on the utilisation
u = |F| / (μ F_z) and the shape and curvature factors C_y, E_y:

    r(u) = α K / F = C_y x(u) / u,   x − E_y (x − atan x) = tan(asin(u) / C_y),        (1)

1 at u → 0, about 1.2 at u = 0.7 and 1.4–1.7 at 0.85 for a passenger tire (C_y 1.3, E_y −0.5…0).
Knowing the stiffness (the linear-range identification, ``cornering_stiffness``), the slip
difference's excess over the linear model measures u, hence μ, before any tire reaches its peak.

The regression. With the cornering block's band-passed slip difference y, its normalised axle
forces φ_f = F_y,f / W_f, φ_r = −F_y,r / W_r (W the static axle loads) and its parameters
θ = (W_f / C_f, W_r / C_r, c), the axle slips follow r:

    e := y − (θ_f φ_f + θ_r φ_r + c) = θ_f φ_f (r(u_f) − 1) + θ_r φ_r (r(u_r) − 1),      (2)
    u_k = |φ_k| ρ_k w,   ρ_k = W_k / F_z,k,   w = 1 / μ,

one parameter w for both axles (the same road), identified by recursive Gauss–Newton least
squares with forgetting: J = ∂e/∂w = Σ θ_k φ_k r'(u_k) |φ_k| ρ_k. Where the tires are linear J is
~0 and w keeps its prior; it is informed as the tires bend. Beyond ``max_utilisation`` (near and
past the peak, where (1) has no inverse) r is continued along its tangent, so that a tire past its
peak pulls μ down to its utilisation instead of leaving the fit stuck.

The stiffness is not refitted from these samples: a wrong shape would bias the stiffness that the
lateral-velocity tire path and its flag rely on. (θ is the secant stiffness of the linear range's
samples, 2–4 % below the small-slip K of (1) at their 20–50 % utilisation: the fit reads a little
less bending than there is, μ a few percent high, within the stiffnesses' σ. Carrying r(u) in the
stiffness regression removes that, but moves the stiffness the lateral-velocity tire path was
tuned on, and v_y with it.) What the stiffness leaves open enters μ instead,
through the sensitivities of the least-squares w to a relative stiffness error, to the constant c
and to the curvature factor,

    ∂w/∂q = Σ λ J ∂e/∂q / Σ λ J²,                                                        (3)

with the same weights as the fit's (each sample's measurement variance R is the residual's,
times the samples within the band-pass's correlation time: neighbouring samples are one), so that
``relative_std`` is the fit's own covariance, the stiffnesses' and the offset's σ and the shape's
(``curvature_factor_std``) in quadrature. The
tire's load sensitivity and the axle's load transfer (the axle's stiffness falls by ~3 % at
6 m/s²) are not modelled: they are part of the shape's σ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .filters import LowPass
from .vehicle_data_sheet import forgetting_per_step

__all__ = ["CurvatureModel", "slip_ratio", "CurvatureFriction"]

_SMALL_UTILISATION = 1e-4  # below it r = 1 (the series' first term is u²)


@dataclass(frozen=True)
class CurvatureModel:
    """The tire's lateral Magic Formula shape, what the fit needs of it, and the fit's settings."""

    shape_factor: float = 1.3  # C_y (Pacejka's lateral shape factor of passenger tires)
    curvature_factor: float = -0.25  # E_y: passenger tires lie between about −1 and +0.5
    curvature_factor_std: float = 0.4  # 1σ of E_y as the user knows it (a measured tire ~0.1)
    max_utilisation: float = 0.95  # beyond it r is continued along its tangent (module docstring)
    prior: float = 1.0  # μ before the tires have bent
    prior_relative_std: float = 0.5
    forgetting: float = 0.9995  # λ per 5 ms (the stiffness identification's memory)
    slip_noise_rad: float = 1e-3  # σ of e's error (the prior's weight against the samples')
    correlation_s: float = 0.16  # the band-pass's correlation time: samples within it are one
    residual_time_constant_s: float = 5.0  # of the residual's variance


def slip_ratio(u: float, shape: float, curvature: float) -> tuple[float, float, float]:
    """Eq. (1): r(u) = α K / F of a Magic Formula tire at utilisation ``u`` = |F| / (μ F_z) in
    [0, 1), and its derivatives ∂r/∂u and ∂r/∂E_y."""
    if u < _SMALL_UTILISATION:
        return 1.0, 0.0, 0.0
    phase = math.asin(min(u, 1.0 - 1e-9)) / shape
    target = math.tan(phase)
    x = target
    for _ in range(30):  # Newton on g(x) = (1 − E) x + E atan x − target (g' ≥ min(1, 1 − E) > 0)
        g = (1.0 - curvature) * x + curvature * math.atan(x) - target
        slope = (1.0 - curvature) + curvature / (1.0 + x * x)
        step = g / slope
        x -= step
        if abs(step) <= 1e-12 * (1.0 + abs(x)):
            break
    slope = (1.0 - curvature) + curvature / (1.0 + x * x)
    dtarget_du = 1.0 / (math.cos(phase) ** 2 * shape * math.sqrt(max(1.0 - u * u, 1e-18)))
    dx_du = dtarget_du / slope
    dx_de = (x - math.atan(x)) / slope
    r = shape * x / u
    return r, shape * (dx_du * u - x) / (u * u), shape * dx_de / u


class CurvatureFriction:
    """``reset()``, then ``step(...)`` for each sample of the cornering regression; ``mu`` and
    ``relative_std`` (Eq. 3)."""

    def __init__(self, model: CurvatureModel | None = None) -> None:
        self.model = model or CurvatureModel()
        self._dt: float | None = None
        self._lam = self.model.forgetting
        self.reset()

    def reset(self) -> None:
        m = self.model
        self.w = 1.0 / m.prior
        self._p_prior = (m.prior_relative_std * self.w) ** 2
        self.p = self._p_prior  # the variance of w from the fit's noise (the prior's at first)
        # Σ λ J (∂e/∂q) / R for q the front and rear stiffnesses, the offset, the curvature factor
        self._sum_front = self._sum_rear = self._sum_offset = self._sum_shape = 0.0
        self._residual = LowPass(1.0 / (2.0 * math.pi * m.residual_time_constant_s))  # of (e − ê)²
        self._residual.reset(m.slip_noise_rad ** 2)
        self.samples = 0

    @property
    def mu(self) -> float:
        return 1.0 / self.w

    def _model(self, phi: tuple[float, float], theta: tuple[float, float], load_ratio: tuple[float, float],
               w: float) -> tuple[float, float, float, list[float]]:
        """ê (Eq. 2), ∂ê/∂w, ∂ê/∂E_y and each axle's slip θ_k φ_k r(u_k) (∂e per relative
        stiffness error) at ``w``."""
        m = self.model
        prediction = jacobian = shape_slope = 0.0
        slips = []
        for phi_k, theta_k, rho in zip(phi, theta, load_ratio):
            scale = abs(phi_k) * rho
            u = scale * w
            if u <= m.max_utilisation:
                r, dr_du, dr_de = slip_ratio(u, m.shape_factor, m.curvature_factor)
            else:  # along the tangent at the limit
                r, dr_du, dr_de = slip_ratio(m.max_utilisation, m.shape_factor, m.curvature_factor)
                r += dr_du * (u - m.max_utilisation)
            linear_slip = theta_k * phi_k
            prediction += linear_slip * (r - 1.0)
            jacobian += linear_slip * dr_du * scale
            shape_slope += linear_slip * dr_de
            slips.append(linear_slip * r)
        return prediction, jacobian, shape_slope, slips

    def step(self, excess: float, phi: tuple[float, float], theta: tuple[float, float],
             load_ratio: tuple[float, float], dt: float) -> float:
        """μ̂ from the slip difference's ``excess`` e over the linear model, the normalised axle
        forces φ, the stiffness parameters θ = W / C and the load ratios ρ = W / F_z (Eq. 2)."""
        m = self.model
        if dt != self._dt:
            self._dt = dt
            self._lam = forgetting_per_step(m.forgetting, dt)
        lam = self._lam
        prediction, jacobian, shape_slope, slips = self._model(phi, theta, load_ratio, self.w)
        error = excess - prediction
        # Scalar RLS with the measurement variance R: the residual's (at least ``slip_noise_rad``'s),
        # times the samples within a correlation time (one independent sample among them)
        residual = self._residual.step(error * error, dt)
        noise = max(m.correlation_s / max(dt, 1e-9), 1.0) * max(residual, m.slip_noise_rad ** 2)
        p = self.p
        denom = lam * noise + jacobian * jacobian * p
        w = self.w + p * jacobian * error / denom
        self.w = min(max(w, 0.5), 20.0)  # μ within 0.05…2
        self.p = min((p - (p * jacobian) ** 2 / denom) / lam, self._p_prior)  # no wind-up beyond the prior
        # Eq. (3)'s moments, with the same memory and weights
        self._sum_front = lam * self._sum_front + jacobian * slips[0] / noise
        self._sum_rear = lam * self._sum_rear + jacobian * slips[1] / noise
        self._sum_offset = lam * self._sum_offset + jacobian / noise
        self._sum_shape = lam * self._sum_shape + jacobian * shape_slope / noise
        self.samples += 1
        return self.mu

    def relative_std(self, stiffness_relative_std: tuple[float, float], offset_std: float) -> float:
        """1σ of μ̂, relative (that of w): ``std_terms`` in quadrature; the prior's before any
        sample. (It can exceed the prior's: the fit's w is the least-squares one, which the bias
        terms can carry further from the truth than the prior is.)"""
        terms = self.std_terms(stiffness_relative_std, offset_std)
        if terms is None:
            return self.model.prior_relative_std
        return math.sqrt(sum(t * t for t in terms))

    def std_terms(self, stiffness_relative_std: tuple[float, float],
                  offset_std: float) -> tuple[float, float, float, float, float] | None:
        """The relative 1σ of μ̂ by its sources: the fit's noise (its covariance with the measured
        residual's variance, the samples' correlation time counted), the front and rear
        stiffnesses' relative σ, the offset's σ [rad] and the curvature factor's σ through Eq. (3);
        None before any sample."""
        m = self.model
        if self.samples == 0:
            return None
        p, w = self.p, self.w
        return (math.sqrt(p) / w, abs(p * self._sum_front * stiffness_relative_std[0]) / w,
                abs(p * self._sum_rear * stiffness_relative_std[1]) / w, abs(p * self._sum_offset * offset_std) / w,
                abs(p * self._sum_shape * m.curvature_factor_std) / w)
