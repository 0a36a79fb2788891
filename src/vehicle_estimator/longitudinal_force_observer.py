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
from .vehicle_data_sheet import VehicleModelParameters, air_drag_n

__all__ = ["LongitudinalForceGains", "LongitudinalForceObserver", "LongitudinalForceFromAcceleration",
           "rolling_resistance_moment",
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
    drag = air_drag_n(vehicle, vx)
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


# Without wheel torques (``LongitudinalForceFromAcceleration``):
SLIP_VISIBLE = 0.01  # a spread of the wheels' slips beyond their speeds' noise (the radii learnt out)
SLIP_SATURATION = 0.08  # the slip over which a tire's force saturates, F ∝ F_z tanh(s / s_sat)
LAYOUT_SHARE_STD = 0.15  # 1σ of an axle's share split by the layout (ESC, engine braking, a brake event)
SLIP_SHARE_STD = 0.10  # 1σ of a wheel's share split by its slip (the tires' slip stiffness differs)
SHARE_BLEND_SPECIFIC_FORCE_M_S2 = 0.3  # the drive and brake layouts blend over ±this total specific force
MIN_SLIP_SPEED_M_S = 3.0  # below it no slip is judged (the wheel speeds' resolution)
SLIP_MIN_M_S2 = 1.0  # |total specific force| from which (fully from twice) the slips split it
COASTING_M_S2 = 0.3  # |total specific force| below which a wheel's apparent slip is its radius's offset
RADIUS_LEARNING_S = 5.0  # time constant of that offset's average
SLIP_FILTER_S = 0.1  # low-pass of the slips (the wheel speeds' tooth-timing noise)


class LongitudinalForceFromAcceleration:
    """F_x per wheel for a car whose wheel torques are not measured (not in the thesis).

    The total comes from the road-plane specific force f_x the accelerometer measures (or its
    stand-in), which is the tire and air forces over the mass (``specific_force_from_tires``
    inverted),

        Σ_front F_x cos δ + Σ_rear F_x = m f_x + ½ ρ C_dA v̂_x |v̂_x| + Σ_front F_y sin δ.

    The split between the axles: where the axles' longitudinal slips s = (v_i − v̂_x) / v̂_x (v_i a
    wheel's speed at the COG, low-passed, averaged over the axle) differ beyond ``SLIP_VISIBLE``, in
    proportion to F_z tanh(s / s_sat) (a brush tire's force against slip); where they do not, by the
    drive or brake layout (``drive_front_share``, ``brake_front_share`` of the data sheet), halved across each axle (an
    open differential and the brakes' equal pressure give each side one torque). The slips are
    used only while the tires carry a clear force (|f_x| from ``SLIP_MIN_M_S2``), with every
    wheel's share of one sign. A wheel's rolling radius differs from the data sheet's by a per cent or two,
    which reads as a slip at no force: that offset is averaged while the car coasts and taken out.
    ``shares`` and ``share_std`` say which split was used: the uncertainty turns them into each
    wheel's σ."""

    def __init__(self, vehicle: VehicleModelParameters) -> None:
        self.vehicle = vehicle
        self.reset()

    def reset(self) -> None:
        self.force = [0.0] * 4
        self.total = 0.0  # Σ F_x the acceleration gives [N]
        self.shares: tuple[float, ...] = (0.25, 0.25, 0.25, 0.25)
        self.share_std: tuple[float, ...] = (LAYOUT_SHARE_STD / 2,) * 4
        self.radius_offsets = [0.0] * 4  # each wheel's apparent slip at no force
        self.slips = [0.0] * 4  # each wheel's slip, the offset taken out, low-passed
        self._held: tuple[float, tuple[float, ...], float] = (0.0, (), 0.0)  # the last slip split, its sign

    def step(self, ax_road: float, fy: Sequence[float], delta: float, vx: float, mass_kg: float,
             fz: Sequence[float], wheel_cog: Sequence[float], dt: float) -> list[float]:
        """F̂_x per wheel [N] from the road-plane specific force ``ax_road`` [m/s²], the last lateral
        forces [N], road-wheel angle [rad], v̂_x [m/s], mass [kg], vertical forces [N] and the wheels'
        speeds at the COG [m/s]."""
        v = self.vehicle
        c, s = math.cos(delta), math.sin(delta)
        drag = air_drag_n(v, vx)
        body_total = mass_kg * ax_road + drag + (fy[0] + fy[1]) * s
        # the layout: the drive's split while the tires drive the car, the brakes' while they brake
        blend = 0.5 * (1.0 + math.tanh(body_total / (mass_kg * SHARE_BLEND_SPECIFIC_FORCE_M_S2)))
        front = blend * v.drive_front_share + (1.0 - blend) * v.brake_front_share
        layout = (0.5 * front, 0.5 * front, 0.5 * (1.0 - front), 0.5 * (1.0 - front))
        visible, slip_shares = self._slip_shares(vx, fz, wheel_cog, body_total / mass_kg, dt)
        # Across an axle the halves and a split by load (a locked differential, ESC) bracket the truth:
        # their difference is the split's own 1σ, beside the axle share's.
        front_load, rear_load = max(fz[0] + fz[1], 1.0), max(fz[2] + fz[3], 1.0)
        across = (front * abs(fz[0] / front_load - 0.5), front * abs(fz[1] / front_load - 0.5),
                  (1.0 - front) * abs(fz[2] / rear_load - 0.5), (1.0 - front) * abs(fz[3] / rear_load - 0.5))
        layout_std = tuple(math.hypot(LAYOUT_SHARE_STD / 2, a) for a in across)
        if visible > 0.0:
            shares = tuple((1.0 - visible) * a + visible * b for a, b in zip(layout, slip_shares))
            std = tuple((1.0 - visible) * a + visible * SLIP_SHARE_STD for a in layout_std)
        else:
            shares, std = layout, layout_std
        scale = body_total / ((shares[0] + shares[1]) * c + shares[2] + shares[3])
        self.total = scale
        self.shares, self.share_std = shares, std
        self.force = [share * scale for share in shares]
        return self.force

    def _slip_shares(self, vx: float, fz: Sequence[float], wheel_cog: Sequence[float], specific_force: float,
                     dt: float) -> tuple[float, tuple[float, ...]]:
        """(how visible the slips are in [0, 1], each wheel's share by its slip) for the total
        specific force ``specific_force`` [m/s²]; learns the radius offsets while the car coasts."""
        magnitude = abs(specific_force)
        if vx < MIN_SLIP_SPEED_M_S:  # too slow to judge: the split last seen, while the tires keep at it
            visible, shares, sign = self._held
            if visible > 0.0 and sign * specific_force >= SLIP_MIN_M_S2:
                return visible, shares
            self._held = (0.0, (), 0.0)
            return 0.0, ()
        coasting = magnitude < COASTING_M_S2
        offsets, slips = self.radius_offsets, self.slips
        keep = dt / (SLIP_FILTER_S + dt)
        for i in range(4):
            slips[i] += keep * ((wheel_cog[i] - vx) / vx - offsets[i] - slips[i])
        if coasting:
            weight = dt / RADIUS_LEARNING_S
            for i in range(4):
                offsets[i] += weight * slips[i]
        # per axle: one wheel's tooth-timing noise must not move the split
        front_slip, rear_slip = 0.5 * (slips[0] + slips[1]), 0.5 * (slips[2] + slips[3])
        spread = abs(front_slip - rear_slip)
        visible = min(1.0, max(0.0, (spread - SLIP_VISIBLE) / SLIP_VISIBLE),
                      max(0.0, (magnitude - SLIP_MIN_M_S2) / SLIP_MIN_M_S2))
        if visible == 0.0:
            self._held = (0.0, (), 0.0)
            return 0.0, ()
        sign = 1.0 if specific_force > 0.0 else -1.0  # a wheel slipping against the total carries none of it
        front = max(fz[0] + fz[1], 0.0) * max(0.0, sign * math.tanh(front_slip / SLIP_SATURATION))
        rear = max(fz[2] + fz[3], 0.0) * max(0.0, sign * math.tanh(rear_slip / SLIP_SATURATION))
        if front + rear <= 1e-6 * (fz[0] + fz[1] + fz[2] + fz[3]):
            self._held = (0.0, (), 0.0)
            return 0.0, ()
        front_share = front / (front + rear)
        shares = (0.5 * front_share, 0.5 * front_share, 0.5 * (1.0 - front_share), 0.5 * (1.0 - front_share))
        self._held = (visible, shares, sign)
        return visible, shares
