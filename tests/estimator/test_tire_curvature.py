"""The friction from the tires' curvature: the Magic Formula's slip ratio and the fit (analytic cases)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_estimator.tire_curvature import CurvatureFriction, CurvatureModel, slip_ratio

DT = 0.005


def magic_formula(alpha: float, stiffness: float, peak: float, shape: float, curvature: float) -> float:
    x = stiffness / (shape * peak) * alpha
    return peak * math.sin(shape * math.atan(x - curvature * (x - math.atan(x))))


@pytest.mark.parametrize("shape, curvature", [(1.3, -0.5), (1.3, 0.0), (1.5, -1.0), (1.2, 0.5)])
def test_the_slip_ratio_inverts_the_magic_formula(shape, curvature):
    """At r(u) times the linear slip the Magic Formula gives u of its peak; r → 1 at small u, and
    the derivatives are the finite differences'."""
    stiffness, peak = 80e3, 4000.0
    assert slip_ratio(0.0, shape, curvature) == (1.0, 0.0, 0.0)
    assert slip_ratio(1e-3, shape, curvature)[0] == pytest.approx(1.0, abs=1e-5)
    for u in (0.2, 0.5, 0.7, 0.85, 0.95):
        r, dr_du, dr_de = slip_ratio(u, shape, curvature)
        alpha = r * u * peak / stiffness
        assert magic_formula(alpha, stiffness, peak, shape, curvature) == pytest.approx(u * peak, rel=1e-9)
        h = 1e-6
        assert dr_du == pytest.approx((slip_ratio(u + h, shape, curvature)[0]
                                       - slip_ratio(u - h, shape, curvature)[0]) / (2 * h), rel=1e-5)
        assert dr_de == pytest.approx((slip_ratio(u, shape, curvature + h)[0]
                                       - slip_ratio(u, shape, curvature - h)[0]) / (2 * h), rel=1e-5)
    # more curved (larger E) needs more slip at the same utilisation
    assert slip_ratio(0.7, shape, curvature + 0.3)[0] > slip_ratio(0.7, shape, curvature)[0]


def _fit(mu: float, peak_share: float, seconds: float = 10.0, model: CurvatureModel | None = None,
         stiffness_error: float = 0.0, stiffness_std: float = 0.0, noise_rad: float = 0.0) -> CurvatureFriction:
    """A front axle swinging to ``peak_share`` of μ W and a rear to 60 % of that share (θ = W / C
    the axles' own, the block's θ_f off by ``stiffness_error``); the excess over the linear model
    as the cornering block would hand it over, with white noise of ``noise_rad`` low-passed as
    its band-pass would leave it."""
    fit = CurvatureFriction(model)
    rng = np.random.default_rng(3)
    noise = 0.0
    m = fit.model
    theta_true = (1.0 / 15.0, 1.0 / 18.0)
    theta = (theta_true[0] * (1.0 + stiffness_error), theta_true[1])
    for k in range(int(seconds / DT)):
        share = peak_share * math.sin(2.0 * math.pi * 0.4 * k * DT)
        u = (abs(share), 0.6 * abs(share))
        phi = (share * mu, -0.6 * share * mu)  # φ = F / W, the rear's sign that of the regression
        slips = [theta_true[i] * phi[i] * slip_ratio(u[i], m.shape_factor, m.curvature_factor)[0] for i in range(2)]
        noise += 0.06 * (noise_rad * 4.0 * rng.normal() - noise)  # ~2 Hz, σ ≈ noise_rad
        excess = sum(slips) - (theta[0] * phi[0] + theta[1] * phi[1]) + noise
        fit.step(excess, phi, theta, (1.0, 1.0), DT)
        fit.last_std = fit.relative_std((stiffness_std, stiffness_std), 0.0)
    return fit


@pytest.mark.parametrize("mu", [0.3, 0.6, 1.0])
def test_an_axle_bending_to_70_percent_gives_the_friction(mu):
    fit = _fit(mu, 0.7)
    assert fit.mu == pytest.approx(mu, rel=0.02)  # the prior's μ 1 ± 0.5 pulls a little
    # exact data: what is left of σ is the shape's
    assert fit.last_std < 0.1


def test_a_linear_drive_leaves_the_prior():
    """Tires at 10 % of their limit with the slip difference's noise: the excess says nothing of μ
    (the fit's J is ~0), σ stays near the prior's; the same noise at 80 % leaves μ within 5 %."""
    fit = _fit(0.5, 0.1, noise_rad=3e-4)
    assert fit.last_std > 0.3
    fit = _fit(0.5, 0.8, noise_rad=3e-4)
    assert fit.mu == pytest.approx(0.5, rel=0.05) and fit.last_std < 0.1


def test_a_stiffness_error_is_carried_in_sigma():
    """θ_f 5 % off shifts μ; the σ that the stiffness's 5 % gives covers the shift."""
    fit = _fit(0.6, 0.7, stiffness_error=0.05, stiffness_std=0.05)
    error = abs(fit.mu / 0.6 - 1.0)
    assert error > 0.02
    assert error < 2.576 * fit.last_std
    # and near the peak the same stiffness error costs less
    near_peak = _fit(0.6, 0.9, stiffness_error=0.05, stiffness_std=0.05)
    assert abs(near_peak.mu / 0.6 - 1.0) < error


def test_a_wrong_shape_is_carried_in_sigma():
    """The block told E_y −0.25 ± 0.4 on a tire of E_y −0.75: the μ error within 2.576 σ."""
    truth = CurvatureModel(curvature_factor=-0.75)
    fit = CurvatureFriction(CurvatureModel(curvature_factor=-0.25, curvature_factor_std=0.4))
    theta = (1.0 / 15.0, 1.0 / 18.0)
    mu = 0.5
    for k in range(int(10.0 / DT)):
        share = 0.8 * math.sin(2.0 * math.pi * 0.4 * k * DT)
        phi = (share * mu, -0.6 * share * mu)
        u = (abs(share), 0.6 * abs(share))
        excess = sum(theta[i] * phi[i] * (slip_ratio(u[i], truth.shape_factor, truth.curvature_factor)[0] - 1.0)
                     for i in range(2))
        fit.step(excess, phi, theta, (1.0, 1.0), DT)
    std = fit.relative_std((0.0, 0.0), 0.0)
    error = abs(fit.mu / mu - 1.0)
    assert 0.01 < error < 2.576 * std


def test_a_tire_past_its_peak_pulls_the_friction_to_its_utilisation():
    """Beyond the peak the slip grows while the force does not: r continues along its tangent
    and μ̂ comes down to about the force's share, not stuck at the prior."""
    fit = CurvatureFriction()
    theta = (1.0 / 15.0, 1.0 / 18.0)
    for k in range(int(6.0 / DT)):
        share = 0.4 * math.sin(2.0 * math.pi * 0.4 * k * DT)  # F / W of a μ-0.4 road at its peak
        phi = (share, -0.3 * share)
        excess = theta[0] * phi[0] * 1.5  # the front needs 2.5 times its linear slip: past its peak
        fit.step(excess, phi, theta, (1.0, 1.0), DT)
    assert 0.35 < fit.mu < 0.5
