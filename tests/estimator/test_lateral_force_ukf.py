"""The lateral-force filter (``lateral_force_ukf``, thesis 3.2.2, Appendix I) against filterpy's
reference Kalman filters, its Jacobian and its observability."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_estimator.lateral_force_ukf import (
    ExtendedKalmanFilter2,
    UnscentedKalmanFilter2,
    measurement_matrix,
    observability_rank,
)

kalman = pytest.importorskip("filterpy.kalman")


LF, LR = 1.421, 1.436


@pytest.mark.parametrize("q, r, p0, rtol", [
    (4.0, 25.0, 1e3, 1e-9),  # well-conditioned innovation covariance: identical to 1e-9
    # Table 5.2's Q = 0.1² I, R = 0.01² I: S = H P Hᵀ + R has a condition number near 1e8 (H has
    # rank 2 in 3 rows), so two correct inverses (our adjugate, filterpy's LU) agree to ~1e-8; a large
    # P0 would also cancel P − K S Kᵀ down by nine orders, leaving neither P meaningful.
    (0.1**2, 0.01**2, 1.0, 1e-7),
])
def test_ukf_matches_filterpy_merwe_points(q, r, p0, rtol):
    alpha, beta, eps = 0.5, 2.0, 0.1  # Table 5.2
    rng = np.random.default_rng(4)
    ours = UnscentedKalmanFilter2(alpha, beta, eps, q, [r] * 3, [0.0, 0.0], p0)
    points = kalman.MerweScaledSigmaPoints(2, alpha=alpha, beta=beta, kappa=eps)
    delta = {"value": 0.0}

    def hx(x):
        c, s = math.cos(delta["value"]), math.sin(delta["value"])
        return np.array([-x[0] * s, x[0] * c + x[1], x[0] * c * LF - x[1] * LR])

    theirs = kalman.UnscentedKalmanFilter(dim_x=2, dim_z=3, dt=0.005, hx=hx, fx=lambda x, dt: x, points=points)
    theirs.x = np.zeros(2)
    theirs.P = np.eye(2) * p0
    theirs.Q = np.eye(2) * q
    theirs.R = np.eye(3) * r
    for _ in range(300):
        delta["value"] = rng.uniform(-0.6, 0.6)
        y = rng.normal(0.0, 500.0, 3)
        ours.predict()
        ours.update(list(y), lambda x: list(hx(x)))
        theirs.predict()
        theirs.update(y)
        assert np.allclose(ours.x, theirs.x, rtol=rtol, atol=1e-9)
        assert np.allclose(ours.p, theirs.P, rtol=rtol * 100, atol=1e-9 * p0)


def test_ekf_equals_ukf_for_the_linear_measurement():
    rng = np.random.default_rng(5)
    ukf = UnscentedKalmanFilter2(0.5, 2.0, 0.1, 1.0, [4.0] * 3, [0.0, 0.0], 100.0)
    ekf = ExtendedKalmanFilter2(1.0, [4.0] * 3, [0.0, 0.0], 100.0)
    for _ in range(100):
        d = rng.uniform(-0.6, 0.6)
        c = measurement_matrix(d, LF, LR)

        def h(x, c=c):
            return [row[0] * x[0] + row[1] * x[1] for row in c]

        y = list(rng.normal(0, 100, 3))
        ukf.predict()
        ukf.update(y, h)
        ekf.predict()
        ekf.update(y, h, c)
        assert np.allclose(ukf.x, ekf.x, rtol=1e-9, atol=1e-9)


def test_measurement_matrix_is_the_body_equations_jacobian():
    # H re-derived: synthetic loads that satisfy Eqs. 3-36…3-38 exactly (true axle F_y, F_x, drag,
    # the left-right F_x yaw moment) give y = C(δ) (F_y − F_y,temp). A row built from F_y instead
    # of F̂_yf,temp (the printed Eq. 3-41) or a wrong sign in C breaks the identity.
    from vehicle_estimator.lateral_force_ukf import measurement_residual
    from vehicle_estimator.vehicle_data_sheet import SUV_NOMINAL as v

    rng = np.random.default_rng(3)
    lf, lr, mass = v.cog_to_front_axle_m, v.cog_to_rear_axle_m, 2100.0
    for _ in range(50):
        delta, vx = rng.uniform(-0.6, 0.6), rng.uniform(-5.0, 40.0)
        fx = list(rng.uniform(-3000, 3000, 4))
        fyf, fyr = rng.uniform(-8000, 8000, 2)
        c, s = math.cos(delta), math.sin(delta)
        fxf, fxr = fx[0] + fx[1], fx[2] + fx[3]
        drag = 0.5 * v.air_density_kg_m3 * v.drag_area_m2 * vx * abs(vx)
        ax = (fxf * c - fyf * s + fxr - drag) / mass  # Eq. 3-36
        ay = (fyf * c + fxf * s + fyr) / mass  # Eq. 3-37
        moment_x = 0.5 * v.track_front_m * (fx[1] - fx[0]) * c + 0.5 * v.track_rear_m * (fx[3] - fx[2])
        yaw_accel = ((fyf * c + fxf * s) * lf - fyr * lr + moment_x) / v.yaw_inertia_kg_m2  # Eq. 3-38
        temp = rng.uniform(-8000, 8000, 2)
        y = measurement_residual(v, ax, ay, yaw_accel, delta, vx, fx, mass, temp[0], temp[1])
        expected = np.array(measurement_matrix(delta, lf, lr)) @ (np.array([fyf, fyr]) - temp)
        assert np.allclose(y, expected, rtol=0, atol=1e-6)


def test_observability_for_steering_across_plus_minus_0_6_rad():
    # The state model is a random walk (A = I), so O = [C; C A] has the rank of C(δ): both states
    # are observable when C's columns are independent. observability_rank is checked on analytic
    # cases first (it must see a rank loss), then over the steering range with a margin: the
    # smallest singular value of C stays well away from 0.
    assert observability_rank(0.3, 1.4, 1.4) == 2
    assert observability_rank(0.0, -1.0, 1.0) == 1  # C = [[0, 0], [1, 1], [-1, -1]]: F_yf, F_yr inseparable
    for delta in np.linspace(-0.6, 0.6, 121):
        assert observability_rank(float(delta), LF, LR) == 2
        singular = np.linalg.svd(np.array(measurement_matrix(float(delta), LF, LR)), compute_uv=False)
        assert singular[-1] > 0.5, delta


def test_the_yaw_acceleration_noise_is_the_gyro_noise_through_the_filtered_derivative():
    from vehicle_estimator.filters import FilteredDerivative
    from vehicle_estimator.lateral_force_ukf import derivative_noise_std

    rng = np.random.default_rng(5)
    derivative = FilteredDerivative(0.02)
    out = [derivative.step(float(u), 0.005) for u in rng.normal(0.0, 0.002, 40000)]
    assert np.std(out[100:]) == pytest.approx(derivative_noise_std(0.002, 0.02, 0.005), rel=0.03)


def test_the_balances_noise_follows_the_data_sheet():
    """A noisier accelerometer widens the filter's covariance of the axle forces; R is not a
    tuning constant."""
    from vehicle_estimator.lateral_force_ukf import LateralForceEstimator, LateralForceNoise
    from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

    def axle_std(density: float) -> float:
        noise = LateralForceNoise(accel_noise_density_m_s2_per_sqrt_hz=density)
        est = LateralForceEstimator(VehicleModelParameters(), noise=noise)
        for _ in range(400):
            est.step((0.0, 3.0), 0.2, 0.02, 15.0, [0.0] * 4, [4500.0] * 4, 1900.0, 0.005)
        return est.axle_force_std[0] + est.axle_force_std[1]

    # a random walk observed through R: the steady σ grows as (q R)^(1/4), here through two of the
    # three balances (the yaw moment's noise is the gyro's)
    assert axle_std(0.02) > 1.3 * axle_std(0.005)
