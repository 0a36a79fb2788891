"""Longitudinal tire force observer per wheel (thesis section 3.2.1, Eqs. 3-13…3-20, Table 5.1).

Wheel dynamics (Eq. 3-13, with net torque T = T_d − T_b, positive driving forward):

    I_ω ω̇ = T − R_e F_x − M_rr,     M_rr = γ R_e F_z sgn(ω)  (rolling resistance, see below)

The observer (Eq. 3-15) copies the wheel with a PID correction on ω̃ = ω_m − ω̂ (Eq. 3-16), and
the force estimate is (Eq. 3-20)

    F̂_x = F_x0 − (1/R_e) (K_p' ω̃ + K_i' ∫ω̃ + K_d' dω̃/dt)

with the Lyapunov conditions of Eq. 3-19: 0 < K_p' < K_p, K_i' = K_i, K_d' = K_d + I_ω, checked
when the gains are built. dω̃/dt passes through the low-pass 1/(Ts + 1) of Eq. 3-14.

Implementation choice (documented deviation): the observer's wheel model is driven by its own
force estimate, I_ω ω̂̇ = T − R_e F̂_x − M_rr, which is Eq. 3-15 with the correction written
through Eq. 3-20. The error then obeys (I_ω + K_d') ω̃̈ + K_p' ω̃̇ + K_i' ω̃ = −R_e Ḟ_x and
F̂_x − F_x = (I_ω + K_d') ω̃̇ / R_e, so the force converges at the fast pole K_p'/(I_ω + K_d')
(≈ 28 1/s with Table 5.1) whatever the slow pole K_i'/K_p' is; the literal Eq. 3-15 with K ≠ K'
leaves a bias (1 − K_p'/K_p) ΔF that decays only at K_i/K_p = 0.01 1/s.

Rolling resistance: the thesis neglects it (section 3.2.1); it is 1 % of F_z and the thesis names
it as an error source (section 5.4.2.1), so the known coefficient γ is used with the vertical
force estimate of the previous step.

F_x0 (the thesis's initial value) is the first net torque divided by R_e.

Default method (deviation, ``method="inverse"``): Eq. 3-13 solved for the force,

    F̂_x = (T − I_ω ω̇_f − M_rr) / R_e,      ω̇_f: ω differentiated through 1/(T s + 1)

The observer's force follows the true one through its fast pole (≈ 36 ms): with ideal sensors it
lags a slalom's force by about 12 ms, most of its error in the torque ramps. Solving the
wheel model directly takes the measured torque as it is and filters only the inertial term, which
is small (I_ω ω̇ / R_e ≈ 70 N at 5 m/s² against T / R_e ≈ 2.5 kN), so the filter that tames the
wheel-speed sensor's tooth-timing noise costs almost no lag. ``method="observer"`` is the
thesis's PID observer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from vehicle_common.checks import check_ranges

from .filters import FilteredDerivative
from .vehicle_data_sheet import VehicleModelParameters

__all__ = ["LongitudinalForceGains", "LongitudinalForceObserver", "rolling_resistance_moment",
           "specific_force_from_tires"]


@dataclass(frozen=True)
class LongitudinalForceGains:
    """Table 5.1 PID gains (K_p, K_i, K_d) and the choices Eq. 3-19 leaves open."""

    kp_n_m_s_per_rad: float = 100.0  # K_p
    ki_n_m_per_rad: float = 1.0  # K_i
    kd_n_m_s2_per_rad: float = 0.001  # K_d
    kp_ratio: float = 0.9  # K_p' / K_p, in (0, 1) by Eq. 3-19
    derivative_filter_s: float = 0.1  # T of Eq. 3-14 (filters the wheel-speed sensor jitter)
    force_limit_n: float = 30000.0  # |F̂_x| bound
    include_rolling_resistance: bool = True  # include γ R_e F_z in the wheel model (deviation, see module doc)
    method: str = "inverse"  # "inverse" (the wheel model solved for F_x, deviation) or "observer" (Eqs. 3-15…3-20)

    RANGES = (("kp_n_m_s_per_rad", 1e-6, 1e6), ("ki_n_m_per_rad", 0.0, 1e6), ("kd_n_m_s2_per_rad", 0.0, 1e3),
              ("kp_ratio", 1e-6, 1.0), ("derivative_filter_s", 1e-4, 1.0), ("force_limit_n", 1.0, 1e6))

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "longitudinal-force gain")
        if not (0.0 < self.kp_ratio < 1.0):
            raise ValueError(f"longitudinal-force gain kp_ratio={self.kp_ratio!r}: Eq. 3-19 needs 0 < K_p' < K_p, "
                             "i.e. kp_ratio in (0, 1)")
        if self.method not in ("observer", "inverse"):
            raise ValueError(f"longitudinal-force gain method={self.method!r} must be 'observer' or 'inverse'")

    def primed(self, wheel_inertia: float) -> tuple[float, float, float]:
        """(K_p', K_i', K_d') of Eq. 3-19."""
        return self.kp_n_m_s_per_rad * self.kp_ratio, self.ki_n_m_per_rad, self.kd_n_m_s2_per_rad + wheel_inertia


ROLLING_SIGN_SPEED_M_S = 0.1  # rolling speed over which sgn(ω) of the rolling resistance is smoothed


def rolling_resistance_moment(gamma: float, radius: float, fz: float, omega: float) -> float:
    """M_rr = γ R_e F_z sgn(ω) [N m] (module doc), the sign smoothed over ±ROLLING_SIGN_SPEED_M_S."""
    return gamma * radius * max(fz, 0.0) * math.tanh(omega * radius / ROLLING_SIGN_SPEED_M_S)


def specific_force_from_tires(vehicle: VehicleModelParameters, fx: Sequence[float], fy: Sequence[float], delta: float,
                              vx: float, mass_kg: float) -> float:
    """The longitudinal specific force the tire forces give, in the road plane [m/s²] (not in the
    thesis; the composition's stand-in for a faulty a_x):

        f_x = (Σ_front (F_x cos δ − F_y sin δ) + Σ_rear F_x − ½ ρ C_dA v_x |v_x|) / m

    Gravity needs no term: an accelerometer measures the specific force, which on a grade is the
    tire and air forces over the mass. F_x comes from the wheel torques (``LongitudinalForceObserver``:
    the measured torque less a filtered inertial term), so it carries none of the toothed wheels'
    timing noise that differentiating their speeds does (it is several times closer to the true
    specific force than the wheels' acceleration). Not valid at a standstill, where a held brake torque meets no
    wheel acceleration and no ground force."""
    c, s = math.cos(delta), math.sin(delta)
    total = (fx[0] + fx[1]) * c - (fy[0] + fy[1]) * s + fx[2] + fx[3]
    drag = 0.5 * vehicle.air_density_kg_m3 * vehicle.drag_area_m2 * vx * abs(vx)
    return (total - drag) / mass_kg


class LongitudinalForceObserver:
    """Four wheel observers; ``step`` takes the measured speeds and net torques of fl, fr, rl, rr."""

    def __init__(self, vehicle: VehicleModelParameters, gains: LongitudinalForceGains | None = None) -> None:
        self.vehicle = vehicle
        self.gains = gains or LongitudinalForceGains()
        self.kp1, self.ki1, self.kd1 = self.gains.primed(vehicle.wheel_inertia_kg_m2)
        self.wheel_accel = [FilteredDerivative(self.gains.derivative_filter_s) for _ in range(4)]
        self.reset()

    def reset(self) -> None:
        self.started = False
        self.omega_hat = [0.0] * 4
        self.integral = [0.0] * 4
        self.error_filtered = [0.0] * 4
        self.fx0 = [0.0] * 4
        self.force = [0.0] * 4
        for d in self.wheel_accel:
            d.reset()

    def step(self, omega: Sequence[float], torque: Sequence[float], fz: Sequence[float], dt: float,
             valid: Sequence[bool] | None = None) -> list[float]:
        """F̂_x per wheel [N]; a wheel whose inputs are not ``valid`` holds its estimate."""
        v, g = self.vehicle, self.gains
        radius, inertia = v.effective_radius_m, v.wheel_inertia_kg_m2
        if not self.started:
            self.started = True
            for i in range(4):
                self.omega_hat[i] = omega[i]
                self.fx0[i] = torque[i] / radius  # the thesis's initial value
                self.force[i] = self.fx0[i]
        alpha = dt / (g.derivative_filter_s + dt)
        limit = g.force_limit_n
        gamma = v.rolling_resistance_coefficient if g.include_rolling_resistance else 0.0
        inverse = g.method == "inverse"
        for i in range(4):
            if valid is not None and not valid[i]:
                self.omega_hat[i] = omega[i] if math.isfinite(omega[i]) else self.omega_hat[i]
                # restarted when the wheel is valid again: differentiated across the fault, the
                # held and the returned speed made a force spike (the mass RLS took it)
                self.wheel_accel[i].reset()
                continue
            if inverse:  # Eq. 3-13 solved for F_x with a filtered ω̇ (deviation, see module doc)
                m_rr = rolling_resistance_moment(gamma, radius, fz[i], omega[i])
                force = (torque[i] - inertia * self.wheel_accel[i].step(omega[i], dt) - m_rr) / radius
                self.force[i] = min(max(force, -limit), limit)
                self.omega_hat[i] = omega[i]
                continue
            error = omega[i] - self.omega_hat[i]  # Eq. 3-16
            self.integral[i] += error * dt
            previous = self.error_filtered[i]
            self.error_filtered[i] = previous + alpha * (error - previous)  # 1/(Ts+1), Eq. 3-14
            d_error = (self.error_filtered[i] - previous) / dt
            force = self.fx0[i] - (self.kp1 * error + self.ki1 * self.integral[i] + self.kd1 * d_error) / radius
            if force > limit:  # bound the estimate and stop the integral winding up beyond it
                force = limit
                self.integral[i] -= error * dt
            elif force < -limit:
                force = -limit
                self.integral[i] -= error * dt
            self.force[i] = force  # Eq. 3-20
            m_rr = rolling_resistance_moment(gamma, radius, fz[i], self.omega_hat[i])
            self.omega_hat[i] += dt * (torque[i] - radius * force - m_rr) / inertia  # Eq. 3-15
        return self.force
