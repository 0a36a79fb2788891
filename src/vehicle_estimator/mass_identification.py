"""Vehicle mass identification by recursive least squares (thesis section 4.2.2, Eqs. 4-23…4-32).

Longitudinal dynamics (Eq. 4-23) with the front axle's lateral force from the yaw balance about
the rear axle (Eqs. 4-27, 4-28) give the regression (Eqs. 4-29…4-32):

    Y = f_x − (f_y L_r / L) tan δ
    φ = [F_xf cos δ − ((I_zz ψ̈ − F_xf sin δ L) / L) tan δ + F_xr − ½ ρ C_d A v_x²,  −g]
    Ψ = [1/m,  γ cos α + sin α]

f_x, f_y are the accelerometer's road-plane specific forces. An accelerometer measures the
non-gravitational force per unit mass, so with tire forces at the contact patch Ψ2 (grade and
rolling resistance) is close to zero; it stays in the regression as the thesis has it, so the
identification is independent of the grade estimate.

Excitation and stop rule (the thesis: "a switch ... until the changes in the identified vehicle
mass are small ... over a period of time"): the RLS runs only while |F_xf + F_xr| exceeds
``min_force_n``, |δ| is below ``max_steer_rad``, v_x is above ``min_speed_m_s`` and the slip
detector trusts at least ``min_gripping_wheels`` wheels; it stops, and
``converged`` becomes true, once it has run ``min_excited_s`` and the estimate has moved less than
``tolerance`` (relative) over the last ``window_s`` of excited time. The mass is bounded to
[``min_ratio``, ``max_ratio``] × nominal.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from .checks import check_ranges
from .filters import RecursiveLeastSquares2
from .parameters import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["MassIdentificationGains", "MassIdentification"]


@dataclass(frozen=True)
class MassIdentificationGains:
    forgetting: float = 0.9995
    initial_covariance_inverse_mass: float = 1e-7  # P0 of Ψ1 [1/kg²]
    initial_covariance_grade: float = 1e-4  # P0 of Ψ2
    min_force_n: float = 1500.0
    max_steer_rad: float = 0.05
    min_speed_m_s: float = 1.0
    min_gripping_wheels: int = 2
    max_pitch_rate_rad_s: float = 0.03
    min_excited_s: float = 1.0
    window_s: float = 1.0
    tolerance: float = 0.005
    min_ratio: float = 0.7
    max_ratio: float = 1.8
    yaw_accel_filter_s: float = 0.02

    def __post_init__(self) -> None:
        check_ranges(self, (
            ("forgetting", 0.9, 1.0), ("initial_covariance_inverse_mass", 1e-14, 1.0),
            ("initial_covariance_grade", 1e-12, 1.0), ("min_force_n", 0.0, 1e5), ("max_steer_rad", 0.0, 1.0),
            ("min_speed_m_s", 0.0, 50.0), ("min_gripping_wheels", 0, 4),
            ("max_pitch_rate_rad_s", 0.0, 10.0), ("min_excited_s", 0.0, 100.0),
            ("window_s", 0.01, 100.0),
            ("tolerance", 1e-5, 1.0), ("min_ratio", 0.1, 1.0), ("max_ratio", 1.0, 10.0),
            ("yaw_accel_filter_s", 1e-3, 1.0),
        ), "mass-identification gain")


class MassIdentification:
    def __init__(self, vehicle: VehicleModelParameters, gains: MassIdentificationGains | None = None) -> None:
        from .filters import FilteredDerivative

        self.vehicle = vehicle
        self.gains = g = gains or MassIdentificationGains()
        m0 = vehicle.mass_kg
        self.rls = RecursiveLeastSquares2(
            (1.0 / m0, 0.0), 1.0, g.forgetting,
            theta_min=(1.0 / (g.max_ratio * m0), -0.5), theta_max=(1.0 / (g.min_ratio * m0), 0.5))
        self.yaw_accel = FilteredDerivative(g.yaw_accel_filter_s)
        self.reset()

    def reset(self) -> None:
        g = self.gains
        self.rls.reset()
        self.rls.p11, self.rls.p22 = g.initial_covariance_inverse_mass, g.initial_covariance_grade
        self.yaw_accel.reset()
        self.mass = self.vehicle.mass_kg
        self.converged = False
        self.excited_time = 0.0
        self.history: deque[tuple[float, float]] = deque()

    def step(self, fx_road: float, fy_road: float, yaw_rate: float, delta: float, vx: float, fx: list[float],
             dt: float, wheels_gripping: int = 4, pitch_rate: float = 0.0) -> float:
        """Mass [kg]. ``wheels_gripping`` is how many wheels the slip detector trusts: with fewer
        than ``min_gripping_wheels`` the wheels are spinning or locked, their speeds (and hence the
        force estimates, which differentiate them) are noisy, and the RLS would be biased (errors in
        the regressor), so it does not run. Nor while the pitch gyro reads more than
        ``max_pitch_rate_rad_s``: the body or the road is pitching, and the road-plane specific force
        f_x (the accelerometer turned by the estimated pitch) is off by g times the pitch error."""
        v, g = self.vehicle, self.gains
        psi_dd = self.yaw_accel.step(yaw_rate, dt)
        if self.converged:
            return self.mass
        fxf, fxr = fx[0] + fx[1], fx[2] + fx[3]
        if not (abs(fxf + fxr) > g.min_force_n and abs(delta) < g.max_steer_rad and vx > g.min_speed_m_s
                and wheels_gripping >= g.min_gripping_wheels and abs(pitch_rate) < g.max_pitch_rate_rad_s):
            return self.mass
        wheelbase = v.wheelbase_m
        tan_d = math.tan(delta)
        y = fx_road - fy_road * v.cog_to_rear_axle_m / wheelbase * tan_d  # Eq. 4-30
        drag = 0.5 * v.air_density_kg_m3 * v.drag_area_m2 * vx * vx
        phi1 = (fxf * math.cos(delta) - (v.yaw_inertia_kg_m2 * psi_dd - fxf * math.sin(delta) * wheelbase)
                / wheelbase * tan_d + fxr - drag)  # Eq. 4-31
        inverse_mass, _ = self.rls.step(y, phi1, -GRAVITY_M_S2)
        self.mass = 1.0 / inverse_mass
        self.excited_time += dt
        self.history.append((self.excited_time, self.mass))
        while self.history and self.history[0][0] < self.excited_time - g.window_s:
            self.history.popleft()
        if self.excited_time >= g.min_excited_s + g.window_s:
            masses = [m for _, m in self.history]
            if (max(masses) - min(masses)) / self.mass < g.tolerance:
                self.converged = True  # the stop rule: the RLS is switched off for the journey
        return self.mass
