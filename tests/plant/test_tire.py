"""Magic Formula 5.2: conventions, robustness, and agreement with an independent implementation."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_plant.tire import (
    MagicFormulaCoefficients,
    combined_slip_forces,
    pure_lateral_force,
    pure_longitudinal_force,
)

tm = pytest.importorskip("vehiclemodels.utils.tire_model")
tp = pytest.importorskip("vehiclemodels.utils.tireParameters")

# commonroad-vehicle-models' tire (the 205/60R15 set of Pacejka's book, as shipped by that package).
CR = tp.TireParameters(
    p_cx1=1.6411, p_dx1=1.1739, p_dx3=0.0, p_ex1=0.46403, p_kx1=22.303, p_hx1=0.0012297, p_vx1=0.0,
    r_bx1=13.276, r_bx2=-13.778, r_cx1=1.2568, r_ex1=0.65225, r_hx1=0.0050722,
    p_cy1=1.3507, p_dy1=1.0489, p_dy3=-2.8821, p_ey1=-0.0074722, p_ky1=-21.92, p_hy1=0.0026747,
    p_hy3=0.031415, p_vy1=0.037318, p_vy3=-0.32931, r_by1=7.1433, r_by2=9.1916, r_by3=-0.027856,
    r_cy1=1.0719, r_ey1=-0.27572, r_hy1=5.7448e-06, r_vy1=-0.027825, r_vy3=-0.27568, r_vy4=12.12,
    r_vy5=1.9, r_vy6=-10.704,
)
PKY2_LINEAR = 1e4  # MF 5.2's Ky = pky1 Fz0 sin(2 atan(Fz/(pky2 Fz0))) → pky1 Fz as pky2 → ∞


def ours_for_commonroad() -> MagicFormulaCoefficients:
    """Our coefficient set equivalent to commonroad's simplified MF at zero camber.

    commonroad uses no load dependence (dfz terms absent), Ky = pky1 Fz, no lateral shifts at zero
    camber (it multiplies them by sign(γ)), and opposite signs for κ and α (positive κ brakes;
    with its negative pky1, positive α gives negative Fy). Its longitudinal functions are fed -κ,
    all of them -α, and its combined lateral function κ as ours (its SVyκ term uses the driving-
    positive κ); then the forces must agree. rby3 and rhx1 (shifts in α) change sign.
    """
    return MagicFormulaCoefficients(
        fz_nominal_n=4000.0,
        pcx1=CR.p_cx1, pdx1=CR.p_dx1, pdx2=0.0, pex1=CR.p_ex1, pex2=0.0, pex3=0.0, pex4=0.0,
        pkx1=CR.p_kx1, pkx2=0.0, pkx3=0.0, phx1=CR.p_hx1, phx2=0.0, pvx1=0.0, pvx2=0.0,
        rbx1=CR.r_bx1, rbx2=CR.r_bx2, rcx1=CR.r_cx1, rex1=CR.r_ex1, rex2=0.0, rhx1=-CR.r_hx1,
        pcy1=CR.p_cy1, pdy1=CR.p_dy1, pdy2=0.0, pey1=CR.p_ey1, pey2=0.0, pey3=0.0,
        pky1=-CR.p_ky1 * PKY2_LINEAR / 2.0, pky2=PKY2_LINEAR, phy1=0.0, phy2=0.0, pvy1=0.0, pvy2=0.0,
        rby1=CR.r_by1, rby2=CR.r_by2, rby3=-CR.r_by3, rcy1=CR.r_cy1, rey1=CR.r_ey1, rey2=0.0,
        rhy1=CR.r_hy1, rhy2=0.0, rvy1=CR.r_vy1, rvy2=0.0, rvy4=CR.r_vy4, rvy5=CR.r_vy5, rvy6=CR.r_vy6,
    )


GRID_KAPPA = np.linspace(-1.0, 1.0, 21)
GRID_ALPHA = np.radians(np.linspace(-20.0, 20.0, 17))
GRID_FZ = (1500.0, 4000.0, 7000.0)


def test_pure_longitudinal_matches_commonroad():
    ours = ours_for_commonroad()
    for fz in GRID_FZ:
        for kappa in GRID_KAPPA:
            theirs = tm.formula_longitudinal(-kappa, 0.0, fz, CR)  # their κ is ours negated
            assert pure_longitudinal_force(kappa, fz, ours) == pytest.approx(theirs, rel=1e-9, abs=1e-6)


def test_pure_lateral_matches_commonroad():
    ours = ours_for_commonroad()
    for fz in GRID_FZ:
        for alpha in GRID_ALPHA:
            theirs, mu_theirs = tm.formula_lateral(-alpha, 0.0, fz, CR)
            fy, mu = pure_lateral_force(alpha, fz, ours)
            assert fy == pytest.approx(theirs, rel=1e-6, abs=1e-3)
            assert mu == pytest.approx(mu_theirs)


def test_combined_slip_matches_commonroad():
    ours = ours_for_commonroad()
    worst = 0.0
    for fz in GRID_FZ:
        for kappa in GRID_KAPPA:
            for alpha in GRID_ALPHA:
                fx0 = tm.formula_longitudinal(-kappa, 0.0, fz, CR)
                fy0, mu_y = tm.formula_lateral(-alpha, 0.0, fz, CR)
                fx_theirs = tm.formula_longitudinal_comb(-kappa, -alpha, fx0, CR)
                fy_theirs = tm.formula_lateral_comb(kappa, -alpha, 0.0, mu_y, fz, fy0, CR)
                fx, fy = combined_slip_forces(kappa, alpha, fz, ours)
                assert fx == pytest.approx(fx_theirs, rel=1e-6, abs=1e-3)
                assert fy == pytest.approx(fy_theirs, rel=1e-6, abs=1e-3)
                worst = max(worst, abs(fy - fy_theirs))
    assert worst < 1e-3


def test_sign_conventions_and_symmetry():
    c = MagicFormulaCoefficients()
    assert pure_longitudinal_force(0.05, 4600.0, c) > 0.0  # driving slip pushes forward
    assert pure_longitudinal_force(-0.05, 4600.0, c) == pytest.approx(-pure_longitudinal_force(0.05, 4600.0, c))
    fy, _ = pure_lateral_force(0.05, 4600.0, c)
    assert fy > 0.0
    assert combined_slip_forces(0.0, 0.0, 4600.0, c) == (0.0, 0.0)  # symmetric tire: no force at zero slip


def test_friction_scaling_and_load_dependence():
    c = MagicFormulaCoefficients()
    kappas = np.linspace(0.0, 1.0, 2001)
    peak = max(pure_longitudinal_force(k, c.fz_nominal_n, c) for k in kappas)
    assert peak / c.fz_nominal_n == pytest.approx(1.0, abs=0.005)  # road mu = peak friction at Fz0
    low = max(pure_longitudinal_force(k, c.fz_nominal_n, c, lambda_mu=0.4) for k in kappas)
    assert low / peak == pytest.approx(0.4, abs=0.005)
    heavy = max(pure_longitudinal_force(k, 2 * c.fz_nominal_n, c) for k in kappas)
    assert heavy / (2 * c.fz_nominal_n) < peak / c.fz_nominal_n  # friction falls with load (pdx2 < 0)
    locked = pure_longitudinal_force(-1.0, c.fz_nominal_n, c)
    assert 0.9 < -locked / peak < 0.95


def test_zero_and_negative_load_give_no_force_and_no_nan():
    c = MagicFormulaCoefficients()
    for fz in (0.0, -100.0, 0.5):
        assert combined_slip_forces(0.3, 0.2, fz, c) == (0.0, 0.0)
    for kappa, alpha in ((1e6, 1.5), (-1e6, -1.5), (0.0, math.pi / 2 - 1e-9)):
        fx, fy = combined_slip_forces(kappa, alpha, 4000.0, c)
        assert math.isfinite(fx) and math.isfinite(fy)


def test_invalid_coefficient_is_named():
    with pytest.raises(ValueError, match="pdx1"):
        replace(MagicFormulaCoefficients(), pdx1=-1.0)


def test_cornering_stiffness_is_the_slope_at_zero_slip():
    from vehicle_plant.tire import MagicFormulaCoefficients, cornering_stiffness, pure_lateral_force

    c = MagicFormulaCoefficients()
    for fz in (2000.0, 4600.0, 7000.0):
        h = 1e-6
        slope = (pure_lateral_force(h, fz, c)[0] - pure_lateral_force(-h, fz, c)[0]) / (2 * h)
        assert cornering_stiffness(fz, c) == pytest.approx(slope, rel=1e-6)
    assert cornering_stiffness(0.5, c) == 0.0
