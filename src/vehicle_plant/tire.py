"""Pacejka Magic Formula 5.2 tire forces with combined slip and load dependence.

The steady-state force model is the Magic Formula of Pacejka (Tire and Vehicle Dynamics, 2nd ed.,
section 4.3.2, "MF-Tyre 5.2"), without camber, turn slip and the user scaling factors except the
friction scaling ``lambda_mu``. Core curve (4.E1 style):

    y(x) = D sin(C atan(B x - E (B x - atan(B x))))

Pure longitudinal slip (κ, positive = driving):

    dfz = (Fz - Fz0) / Fz0
    Cx = pcx1,  Dx = (pdx1 + pdx2 dfz) λμ Fz,  Ex = (pex1 + pex2 dfz + pex3 dfz²)(1 - pex4 sgn κx)
    Kx = Fz (pkx1 + pkx2 dfz) exp(pkx3 dfz),  Bx = Kx / (Cx Dx)
    κx = κ + (phx1 + phx2 dfz),  Fx0 = y(κx) + Fz (pvx1 + pvx2 dfz)

Pure lateral slip (α, positive = positive lateral force):

    Cy = pcy1,  μy = (pdy1 + pdy2 dfz) λμ,  Dy = μy Fz,  Ey = (pey1 + pey2 dfz)(1 - pey3 sgn αy)
    Ky = pky1 Fz0 sin(2 atan(Fz / (pky2 Fz0))),  By = Ky / (Cy Dy)
    αy = α + (phy1 + phy2 dfz),  Fy0 = y(αy) + Fz (pvy1 + pvy2 dfz)

Combined slip (cosine weighting functions):

    Gxα = cos(Cxα atan(Bxα αS - Exα(Bxα αS - atan(Bxα αS)))) / (same at αS = SHxα)
    Bxα = rbx1 cos(atan(rbx2 κ)),  Cxα = rcx1,  Exα = rex1 + rex2 dfz,  αS = α + rhx1
    Gyκ analogous with Byκ = rby1 cos(atan(rby2 (α - rby3))), Cyκ = rcy1, Eyκ = rey1 + rey2 dfz,
        κS = κ + rhy1 + rhy2 dfz
    SVyκ = μy Fz (rvy1 + rvy2 dfz) cos(atan(rvy4 α)) sin(rvy5 atan(rvy6 κ))
    Fx = Gxα Fx0,   Fy = Gyκ Fy0 + SVyκ

Sign convention (ISO 8855 wheel axes): κ = (R ω - Vx) / |Vx| and α = atan(-Vy / |Vx|) for the
contact-point velocity (Vx, Vy) in the wheel frame, so a positive κ drives the car forward and a
positive α pushes it to the left. The lateral coefficients are therefore those of a tire with a
*positive* cornering stiffness ``pky1``.

Every function here is pure, scalar (``math`` only: faster than numpy for four wheels) and safe at
Fz ≤ 0 (no force) and at any finite slip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from vehicle_common.checks import check_ranges

__all__ = [
    "MagicFormulaCoefficients",
    "mf52",
    "pure_longitudinal_force",
    "pure_lateral_force",
    "combined_slip_forces",
    "cornering_stiffness",
    "peak_friction",
    "TireTransientParameters",
]

_MIN_LOAD_N = 1.0  # below this the tire is considered lifted: no force


@dataclass(frozen=True)
class MagicFormulaCoefficients:
    """MF 5.2 coefficients (dimensionless unless stated).

    Defaults: a passenger-car/SUV tire derived from the 205/60R15 example set of Pacejka's book
    (the set commonroad-vehicle-models also ships), with the asymmetric shift terms (ply-steer,
    conicity) set to zero so that a symmetric car drives straight, the peak friction normalised to
    1.0 at nominal load (so the road's ``mu`` is the peak friction coefficient), and the shape
    and stiffness factors set so that the longitudinal force peaks at κ ≈ 0.15 and a locked wheel
    keeps 92 % of the peak, the lateral force peaks near 8° and keeps 95 % at 30°, with a cornering
    stiffness of about 19 Fz per rad at nominal load: figures typical of dry asphalt.
    """

    fz_nominal_n: float = 4600.0  # Fz0 [N]
    pcx1: float = 1.30
    pdx1: float = 1.0
    pdx2: float = -0.08
    pex1: float = 0.0
    pex2: float = 0.0
    pex3: float = 0.0
    pex4: float = 0.0
    pkx1: float = 22.303
    pkx2: float = 0.48896
    pkx3: float = 0.21253
    phx1: float = 0.0
    phx2: float = 0.0
    pvx1: float = 0.0
    pvx2: float = 0.0
    rbx1: float = 13.276
    rbx2: float = -13.778
    rcx1: float = 1.2568
    rex1: float = 0.65225
    rex2: float = -0.24948
    rhx1: float = 0.0
    pcy1: float = 1.30
    pdy1: float = 0.95
    pdy2: float = -0.10
    pey1: float = -0.50
    pey2: float = 0.0
    pey3: float = 0.0
    pky1: float = 24.0
    pky2: float = 2.0012
    phy1: float = 0.0
    phy2: float = 0.0
    pvy1: float = 0.0
    pvy2: float = 0.0
    rby1: float = 7.1433
    rby2: float = 9.1916
    rby3: float = 0.0
    rcy1: float = 1.0719
    rey1: float = -0.27572
    rey2: float = 0.32802
    rhy1: float = 0.0
    rhy2: float = 0.0
    rvy1: float = 0.0
    rvy2: float = 0.0
    rvy4: float = 12.12
    rvy5: float = 1.9
    rvy6: float = -10.704

    def __post_init__(self) -> None:
        ranges = (
            ("fz_nominal_n", 100.0, 50000.0),
            ("pcx1", 0.5, 2.0),
            ("pdx1", 0.1, 3.0),
            ("pkx1", 1.0, 100.0),
            ("pcy1", 0.5, 2.0),
            ("pdy1", 0.1, 3.0),
            ("pky1", 0.1, 1e9),
            ("pky2", 0.1, 1e9),
        )
        check_ranges(self, ranges, "tire coefficient")
        ky_per_fz = self.pky1 * math.sin(2.0 * math.atan(1.0 / self.pky2))  # at Fz = Fz0
        if not (1.0 <= ky_per_fz <= 100.0):
            raise ValueError(f"tire coefficients pky1, pky2 give Ky/Fz0={ky_per_fz:.3g} 1/rad outside [1, 100]")

    @property
    def packed(self) -> tuple[float, ...]:
        """The coefficients as a tuple in declaration order (what the MF evaluation unpacks)."""
        cached = self.__dict__.get("_packed")
        if cached is None:
            cached = tuple(getattr(self, f.name) for f in fields(self))
            object.__setattr__(self, "_packed", cached)
        return cached

    def scaled_for_load(self, fz_nominal_n: float) -> MagicFormulaCoefficients:
        """The same dimensionless tire for another nominal load (a smaller or larger size)."""
        return replace(self, fz_nominal_n=fz_nominal_n)

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def mf52(kappa: float, alpha: float, fz: float, k: tuple, lambda_mu: float, combined: bool
           ) -> tuple[float, float, float]:
    """The one implementation of MF 5.2 (module docstring): (Fx, Fy, μy).

    ``k`` is ``MagicFormulaCoefficients.packed`` (the fields in declaration order, unpacked into
    locals once: this runs 4 wheels × 9 times per plant step). With ``combined`` false the pure-slip
    forces Fx0, Fy0 are returned."""
    (fz0, pcx1, pdx1, pdx2, pex1, pex2, pex3, pex4, pkx1, pkx2, pkx3, phx1, phx2, pvx1, pvx2,
     rbx1, rbx2, rcx1, rex1, rex2, rhx1, pcy1, pdy1, pdy2, pey1, pey2, pey3, pky1, pky2, phy1, phy2,
     pvy1, pvy2, rby1, rby2, rby3, rcy1, rey1, rey2, rhy1, rhy2, rvy1, rvy2, rvy4, rvy5, rvy6) = k
    atan = math.atan
    dfz = (fz - fz0) / fz0
    # Pure longitudinal slip.
    kappa_x = kappa + phx1 + phx2 * dfz
    mu_x = (pdx1 + pdx2 * dfz) * lambda_mu
    sign_x = 1.0 if kappa_x > 0.0 else (-1.0 if kappa_x < 0.0 else 0.0)
    e_x = (pex1 + pex2 * dfz + pex3 * dfz * dfz) * (1.0 - pex4 * sign_x)
    e_x = 1.0 if e_x > 1.0 else e_x
    b_x = (pkx1 + pkx2 * dfz) * math.exp(pkx3 * dfz) / (pcx1 * mu_x)  # Kx/(Cx Dx): Fz cancels
    bx = b_x * kappa_x
    fx0 = mu_x * fz * math.sin(pcx1 * atan(bx - e_x * (bx - atan(bx)))) + fz * (pvx1 + pvx2 * dfz)
    # Pure lateral slip.
    alpha_y = alpha + phy1 + phy2 * dfz
    mu_y = (pdy1 + pdy2 * dfz) * lambda_mu
    sign_y = 1.0 if alpha_y > 0.0 else (-1.0 if alpha_y < 0.0 else 0.0)
    e_y = (pey1 + pey2 * dfz) * (1.0 - pey3 * sign_y)
    e_y = 1.0 if e_y > 1.0 else e_y
    ratio = fz / (pky2 * fz0)
    ky_per_fz = pky1 * 2.0 / (pky2 * (1.0 + ratio * ratio))  # sin(2 atan r) = 2r/(1 + r²): no 1/Fz
    by = ky_per_fz / (pcy1 * mu_y) * alpha_y
    fy0 = mu_y * fz * math.sin(pcy1 * atan(by - e_y * (by - atan(by)))) + fz * (pvy1 + pvy2 * dfz)
    if not combined:
        return fx0, fy0, mu_y
    # Combined-slip weighting functions G (cosine form, normalised to 1 at zero slip). With no
    # horizontal shift (a symmetric tire: sh = 0) the normalising cosine is cos(0) = 1 exactly,
    # so it is not evaluated (4 atan and 2 cos fewer per call; the same numbers).
    b = rbx1 * math.cos(atan(rbx2 * kappa))
    e = rex1 + rex2 * dfz
    e = 1.0 if e > 1.0 else e
    xs, sh = b * (alpha + rhx1), b * rhx1
    g_x = math.cos(rcx1 * atan(xs - e * (xs - atan(xs))))
    if sh != 0.0:
        g_x /= math.cos(rcx1 * atan(sh - e * (sh - atan(sh))))
    b = rby1 * math.cos(atan(rby2 * (alpha - rby3)))
    e = rey1 + rey2 * dfz
    e = 1.0 if e > 1.0 else e
    shift = rhy1 + rhy2 * dfz
    xs, sh = b * (kappa + shift), b * shift
    g_y = math.cos(rcy1 * atan(xs - e * (xs - atan(xs))))
    if sh != 0.0:
        g_y /= math.cos(rcy1 * atan(sh - e * (sh - atan(sh))))
    if rvy1 == 0.0 and rvy2 == 0.0:  # no κ-induced side force (a symmetric tire): S_Vyκ = 0
        return g_x * fx0, g_y * fy0, mu_y
    sv_y = mu_y * fz * (rvy1 + rvy2 * dfz) * math.cos(atan(rvy4 * alpha)) * math.sin(rvy5 * atan(rvy6 * kappa))
    return g_x * fx0, g_y * fy0 + sv_y, mu_y


def cornering_stiffness(fz: float, c: MagicFormulaCoefficients) -> float:
    """K_y = ∂F_y/∂α at α = 0 [N/rad] for load ``fz`` [N]: B_y C_y D_y = pky1 Fz0 sin(2 atan(Fz / (pky2 Fz0)))
    (MF 5.2, no camber; independent of the friction scaling)."""
    if fz < _MIN_LOAD_N:
        return 0.0
    return c.pky1 * c.fz_nominal_n * math.sin(2.0 * math.atan(fz / (c.pky2 * c.fz_nominal_n)))


def peak_friction(fz: float, c: MagicFormulaCoefficients) -> float:
    """The tire's peak friction coefficient at load ``fz`` [N] on a road of μ scaling 1: the mean of
    the pure-slip peaks D_x / F_z = pdx1 + pdx2 dfz and D_y / F_z = pdy1 + pdy2 dfz (MF 5.2)."""
    dfz = (fz - c.fz_nominal_n) / c.fz_nominal_n
    return 0.5 * (c.pdx1 + c.pdx2 * dfz + c.pdy1 + c.pdy2 * dfz)


def pure_longitudinal_force(
    kappa: float, fz: float, c: MagicFormulaCoefficients, lambda_mu: float = 1.0
) -> float:
    """Fx0 [N] for longitudinal slip ``kappa`` [-] and vertical load ``fz`` [N] (MF 5.2, pure slip)."""
    if fz < _MIN_LOAD_N:
        return 0.0
    return mf52(kappa, 0.0, fz, c.packed, lambda_mu, False)[0]


def pure_lateral_force(
    alpha: float, fz: float, c: MagicFormulaCoefficients, lambda_mu: float = 1.0
) -> tuple[float, float]:
    """(Fy0 [N], μy [-]) for slip angle ``alpha`` [rad] and load ``fz`` [N] (MF 5.2, pure slip)."""
    if fz < _MIN_LOAD_N:
        return 0.0, (c.pdy1 * lambda_mu)
    _, fy0, mu_y = mf52(0.0, alpha, fz, c.packed, lambda_mu, False)
    return fy0, mu_y


def combined_slip_forces(
    kappa: float, alpha: float, fz: float, c: MagicFormulaCoefficients, lambda_mu: float = 1.0
) -> tuple[float, float]:
    """(Fx, Fy) [N] under combined slip ``kappa`` [-], ``alpha`` [rad] at load ``fz`` [N] (MF 5.2)."""
    if fz < _MIN_LOAD_N:
        return 0.0, 0.0
    fx, fy, _ = mf52(kappa, alpha, fz, c.packed, lambda_mu, True)
    return fx, fy


@dataclass(frozen=True)
class TireTransientParameters:
    """Transient (relaxation-length) behaviour of the contact patch.

    The tread deflections u (longitudinal) and w (lateral) [m] obey (Pacejka ch. 7, "stretched
    string" first-order model, written in deflection form so it stays regular at standstill):

        du/dt = (R ω - Vx) - |Vx| u / σx,     κ' = u / σx
        dw/dt = -Vy - |Vx| w / σy,            α' = atan(w / σy)

    In steady rolling κ' and α' equal the usual slips; at standstill the deflections are springs
    that hold the car on a grade or a bank. Below ``low_speed_m_s`` a tread damping force
    c·du/dt (Pacejka's low-speed damping) is added so that the parked tire-spring oscillation
    decays; it fades out linearly with speed, scales with Fz/Fz0, is zero while the tread slides
    and never takes the force beyond μ Fz. Its default keeps the stiffest wheel-tread mode well
    inside the RK4 stability limit at the default 2.5 ms sub-step.

    The deflections are bounded where the tread slides (``sliding_slip``, ``sliding_tan_slip_angle``,
    just past the force peak): beyond it the force follows the kinematic slip referred to
    max(|Vx|, 0.5 m/s), so a locked or spinning wheel gets its full-slip force without the
    contact patch storing a metre of deflection that would spring back when the car stops.
    """

    relaxation_length_x_m: float = 0.25
    relaxation_length_y_m: float = 0.50
    low_speed_m_s: float = 3.0
    damping_x_n_s_per_m: float = 6000.0
    damping_y_n_s_per_m: float = 6000.0
    sliding_slip: float = 0.25  # |κ'| at which the tread slides (just past the force peak)
    sliding_tan_slip_angle: float = 0.30  # |tan α'| at which the tread slides

    def __post_init__(self) -> None:
        ranges = (
            ("relaxation_length_x_m", 0.01, 3.0),
            ("relaxation_length_y_m", 0.01, 3.0),
            ("low_speed_m_s", 0.0, 20.0),
            ("damping_x_n_s_per_m", 0.0, 1e5),
            ("damping_y_n_s_per_m", 0.0, 1e5),
            ("sliding_slip", 0.05, 2.0),
            ("sliding_tan_slip_angle", 0.05, 2.0),
        )
        check_ranges(self, ranges, "tire transient parameter")
