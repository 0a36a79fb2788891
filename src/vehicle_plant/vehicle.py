"""14-DOF vehicle model: the ground truth the estimator is scored against.

Degrees of freedom: the sprung mass in 6 DOF (longitudinal u, lateral v and yaw r of the whole car
in the road plane; heave z, roll φ and pitch θ of the body relative to the road plane), the
vertical motion of the four unsprung masses, and the spin of the four wheels. Added states: the
longitudinal and lateral tread deflections of each tire (relaxation length), travelled distance,
heading, position and wheel rotation angles (for the wheel-speed sensors).

Frames (ISO 8855, SPEC section 3): the *vehicle frame* has x along the heading in the road plane,
y to the left in the road plane, z along the road normal. Roll is right-handed about x (positive =
right side down), pitch right-handed about y (positive = nose down), both relative to the road.

Equations (classic 14-DOF form, e.g. Shim & Ghike 2007, with roll and pitch about their centres):

    m (u̇ - v r)  = Σ Fx_i^V - F_drag + m gx
    m (v̇ + u r)  = Σ Fy_i^V + m gy
    Izz ṙ        = Σ (x_i Fy_i^V - y_i Fx_i^V)
    m_s z̈        = Σ Fs_i - m_s gn
    Ixx φ̈        = Σ y_i Fs_i + m_s h_roll (f_y cos φ + gn sin φ)
    Iyy θ̈        = -Σ x_i Fs_i + m_s h_pitch (-f_x cos θ + gn sin θ)
    m_u,i z̈_u,i  = Fz_i - Fs_i - Fgeo_i - m_u,i gn
    Iw ω̇_i       = T_drive,i + T_brake,i - R Fx_i - M_rr,i

with (gx, gy, -gn) gravity in the vehicle frame (road bank and grade), f = a - g the specific
force, Fs_i the suspension (spring, damper, anti-roll bar) force on the body at corner i, and
Fgeo_i the vertical link force of the roll-/pitch-centre geometry: the lateral force of an axle
acting at its roll centre transfers Fy_axle h_rc / track between its wheels without passing
through the springs, and the total longitudinal force transfers X h_pc / L between the axles.

Deliberate simplifications (each is an error source the estimator must live with, as on a real
car): no camber or steering compliance; the inertial coupling of body roll/pitch accelerations
into the in-plane equations is dropped; the inertial (centripetal) terms of the road frame's own
rotation over a changing bank or grade are dropped (the gyro still sees that rotation).

Rolling radius and resistance: wheel i rolls on R_i = R (1 + offset_i) − c_R (F_z,i − F_z,static,i) / k_t
(``rolling_radius_*``; constant R by default) and resists with M_rr = (f0 + f2 v_x²) F_z R_i
tanh(ω R_i / v_s) (f2 = 0, v_s = 0.1 m/s by default).

Integration: classic RK4 with fixed sub-steps inside each communication step. Brakes are Coulomb
friction with stiction: a wheel whose speed would cross zero under braking is locked (ω = 0
exactly) and stays locked while the brake can hold the other torques on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .parameters import WHEELS, Payload, VehicleParameters
from .road import GRAVITY_M_S2, Road, gravity_in_road_frame
from .tire import mf52

__all__ = ["VehicleModel", "VehicleInputs", "VehicleTruth", "STATE_NAMES"]

# State layout.
U, V, R_YAW, Z, ZD, PHI, PHID, THETA, THETAD = range(9)
ZU = 9  # 4 unsprung vertical positions (relative to design position)
ZUD = 13  # 4 unsprung vertical velocities
OMEGA = 17  # 4 wheel speeds
DEFL_X = 21  # 4 longitudinal tread deflections
DEFL_Y = 25  # 4 lateral tread deflections
DIST, PSI, POS_X, POS_Y = 29, 30, 31, 32
WHEEL_ANGLE = 33  # 4 wheel rotation angles
N_STATES = 37

_SLIP_SPEED_FLOOR = 0.5  # [m/s] speed below which kinematic slip is referred to this speed


_SLIDING_FRICTION_RATIO = 0.9  # full-slide friction / peak friction (the MF gives 0.92 at κ = -1)


def _clip(value: float, limit: float) -> float:
    return limit if value > limit else (-limit if value < -limit else value)

STATE_NAMES = (
    ["vx", "vy", "yaw_rate", "heave", "heave_rate", "roll", "roll_rate", "pitch", "pitch_rate"]
    + [f"z_unsprung_{w}" for w in WHEELS] + [f"z_unsprung_rate_{w}" for w in WHEELS]
    + [f"omega_{w}" for w in WHEELS] + [f"tread_deflection_x_{w}" for w in WHEELS]
    + [f"tread_deflection_y_{w}" for w in WHEELS]
    + ["distance", "heading", "position_x", "position_y"] + [f"wheel_angle_{w}" for w in WHEELS]
)


@dataclass
class VehicleInputs:
    """Actuator inputs held over one communication step."""

    steering_wheel_angle: float = 0.0  # [rad], positive left
    drive_torque: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # [N m] per wheel
    brake_torque: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # [N m] capacity, ≥ 0

    def check(self) -> None:
        """Raise ``ValueError`` naming a non-finite or negative input."""
        if not math.isfinite(self.steering_wheel_angle):
            raise ValueError(f"non-finite input steering_wheel_angle={self.steering_wheel_angle!r}")
        for w, t in zip(WHEELS, self.drive_torque):
            if not math.isfinite(t):
                raise ValueError(f"non-finite input drive_torque_{w}={t!r}")
        for w, t in zip(WHEELS, self.brake_torque):
            if not math.isfinite(t) or t < 0.0:
                raise ValueError(f"brake_torque_{w}={t!r} must be finite and ≥ 0")


class CornerOutputs(NamedTuple):
    """Side outputs of one derivative evaluation, per corner (fl, fr, rl, rr)."""

    fx_vehicle: list[float]  # tire force in the vehicle frame [N]
    fy_vehicle: list[float]
    fz: list[float]  # tire load [N]
    tire_force: list[tuple[float, float]]  # (F_x, F_y) in the wheel frame [N]
    force_slip: list[tuple[float, float]]  # (κ, tan α) the force was computed with
    brake_torque: list[float]  # friction torque the brake applies [N m]
    rolling_radius: list[float]  # the wheel's rolling radius under its load [m]


@dataclass
class VehicleTruth:
    """Ground truth after a step (SPEC section 6), plus what the sensors need."""

    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    fx: tuple = (0.0,) * 4  # road plane, wheel frame [N]
    fy: tuple = (0.0,) * 4
    fz: tuple = (0.0,) * 4
    mass: float = 0.0
    road_bank: float = 0.0
    road_grade: float = 0.0
    mu: tuple = (1.0,) * 4
    omega: tuple = (0.0,) * 4
    wheel_angle: tuple = (0.0,) * 4
    wheel_torque: tuple = (0.0,) * 4  # net torque applied by drive and brake [N m]
    wheel_locked: tuple = (False,) * 4
    long_slip: tuple = (0.0,) * 4  # transient κ'
    slip_angle: tuple = (0.0,) * 4  # transient α' [rad]
    rolling_radius: tuple = (0.0,) * 4  # under the wheel's load [m]
    specific_force: tuple = (0.0, 0.0, 0.0)  # at the sprung-mass COG, body axes [m/s²]
    angular_rate: tuple = (0.0, 0.0, 0.0)  # body axes p, q, r [rad/s]
    ax: float = 0.0  # kinematic acceleration in the vehicle frame [m/s²]
    ay: float = 0.0
    distance: float = 0.0
    heading: float = 0.0
    position_x: float = 0.0
    position_y: float = 0.0


class VehicleModel:
    """The 14-DOF plant: ``reset()``, then ``step(inputs, dt)`` once per communication step."""

    def __init__(
        self,
        params: VehicleParameters,
        road: Road | None = None,
        payload: Payload | None = None,
        max_substep_s: float = 2.5e-3,
        initial_speed_m_s: float = 0.0,
    ) -> None:
        if not (1e-4 <= max_substep_s <= 0.01):
            raise ValueError(f"max_substep_s={max_substep_s!r} outside allowed range [0.0001, 0.01]")
        if not (math.isfinite(initial_speed_m_s) and 0.0 <= initial_speed_m_s <= 70.0):
            raise ValueError(f"initial_speed_m_s={initial_speed_m_s!r} outside allowed range [0, 70]")
        self.empty = params
        self.payload = payload or Payload()
        self.params = params.with_payload(self.payload)
        self.road = road or Road()
        self.max_substep_s = max_substep_s
        self.initial_speed_m_s = initial_speed_m_s
        self._derive_constants()
        self._brake_sign = [0.0] * 4  # direction of the brake torque, frozen per sub-step
        self.reset()

    # ------------------------------------------------------------------ set-up
    def _derive_constants(self) -> None:
        p, e = self.params, self.empty
        g = GRAVITY_M_S2
        self.g = g
        lf, lr = p.cog_to_front_axle_m, p.cog_to_rear_axle_m
        wheelbase = lf + lr
        yc = p.cog_lateral_offset_m
        # Corner positions relative to the (loaded) COG.
        self.corner_x = (lf, lf, -lr, -lr)
        self.corner_y = (p.track_front_m / 2 - yc, -p.track_front_m / 2 - yc,
                         p.track_rear_m / 2 - yc, -p.track_rear_m / 2 - yc)
        self.m_unsprung = (p.unsprung_mass_front_kg,) * 2 + (p.unsprung_mass_rear_kg,) * 2
        self.m_total = p.mass_kg
        self.m_sprung = p.mass_kg - sum(self.m_unsprung)
        r0 = p.effective_radius_m
        h_sprung = (p.mass_kg * p.cog_height_m - sum(self.m_unsprung) * r0) / self.m_sprung
        h_rc = (p.roll_centre_height_front_m * lr + p.roll_centre_height_rear_m * lf) / wheelbase
        self.h_roll = h_sprung - h_rc  # sprung COG above the roll axis
        self.h_pitch = h_sprung - p.pitch_centre_height_m  # sprung COG above the pitch centre
        self.k_spring = (p.spring_rate_front_n_per_m,) * 2 + (p.spring_rate_rear_n_per_m,) * 2
        self.c_damper = (p.damper_rate_front_n_s_per_m,) * 2 + (p.damper_rate_rear_n_s_per_m,) * 2
        # Spring preloads: the design (zero-deflection) position is the *empty* car at rest on a
        # level road, so a payload makes the body sink and tilt as on a real car.
        e_lf, e_lr = e.cog_to_front_axle_m, e.cog_to_rear_axle_m
        e_sprung = e.mass_kg - sum(self.m_unsprung)
        front_share = e_lr / (e_lf + e_lr)
        self.preload = (
            e_sprung * g * front_share / 2, e_sprung * g * front_share / 2,
            e_sprung * g * (1 - front_share) / 2, e_sprung * g * (1 - front_share) / 2,
        )
        self.tire_static = tuple(pl + mu * g for pl, mu in zip(self.preload, self.m_unsprung))
        self.wheelbase = wheelbase
        self.rolling_radius = tuple(r0 * (1.0 + off) for off in (
            p.rolling_radius_offset_fl, p.rolling_radius_offset_fr, p.rolling_radius_offset_rl,
            p.rolling_radius_offset_rr))  # at the empty car's static load

    def reset(self) -> None:
        """Put the car at rest (or rolling at ``initial_speed_m_s``) in static equilibrium."""
        x = [0.0] * N_STATES
        x[U] = self.initial_speed_m_s
        for i in range(4):
            x[OMEGA + i] = self.initial_speed_m_s / self.rolling_radius[i]
        self.time = 0.0
        self.locked = [False] * 4
        # Solve the rest position with the wheels held; the first step's inputs decide whether
        # the car then stays (brakes on) or starts to roll.
        self.inputs = VehicleInputs(brake_torque=(1e6,) * 4)
        self.state = self._static_equilibrium(x)
        self.inputs = VehicleInputs()
        self.truth = self._make_truth(self.state, *self._derivative(self.state))

    def _static_equilibrium(self, x: list[float]) -> list[float]:
        """Solve for heave, roll, pitch, unsprung positions and tread deflections at rest.

        Newton iteration on the accelerations with a finite-difference Jacobian; the tread
        deflections are common to the four tires (a parked car's tires share the load in
        proportion to their stiffness, which is nearly equal).
        """
        moving = x[U] != 0.0
        vertical = [Z, PHI, THETA, ZU, ZU + 1, ZU + 2, ZU + 3]
        residual_index = [ZD, PHID, THETAD, ZUD, ZUD + 1, ZUD + 2, ZUD + 3]
        unknowns = 7 if moving else 9
        self.locked = [not moving] * 4

        def apply(xs: list[float], q: list[float]) -> list[float]:
            y = list(xs)
            for k, idx in enumerate(vertical):
                y[idx] = q[k]
            if not moving:
                for i in range(4):
                    y[DEFL_X + i] = q[7]
                    y[DEFL_Y + i] = q[8]
            return y

        def residual(q: list[float]) -> list[float]:
            d, _ = self._derivative(apply(x, q))
            res = [d[k] for k in residual_index]
            if not moving:
                res += [d[U], d[V]]
            return res

        q = [0.0] * unknowns
        for _ in range(20):
            f0 = residual(q)
            if max(abs(v) for v in f0) < 1e-9:
                break
            jac = []
            for j in range(unknowns):
                step = 1e-6
                qj = list(q)
                qj[j] += step
                fj = residual(qj)
                jac.append([(a - b) / step for a, b in zip(fj, f0)])
            dq = np.linalg.solve(np.array(jac).T, -np.array(f0))
            q = [qi + float(dqi) for qi, dqi in zip(q, dq)]
        return apply(x, q)

    # ------------------------------------------------------------------ dynamics
    def _derivative(self, x: list[float]) -> tuple[list[float], CornerOutputs]:
        """State derivative for the inputs held in ``self.inputs`` and the sub-step's brake state
        (``locked``, ``_brake_sign``, frozen by ``_rk4``), and the corners' side outputs (tire
        forces, slips, brake torques, loads) the truth and the lock logic read. Pure: it writes no
        state. Split by subsystem: suspension (corner forces), each corner's tire, tread and wheel
        spin, then the body (in-plane, heave/roll/pitch, unsprung masses, kinematics)."""
        p = self.params
        phi, theta = x[PHI], x[THETA]
        sphi, cphi, sth, cth = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
        s = x[DIST]
        bank, _ = self.road.bank.value_and_slope(s)
        grade, _ = self.road.grade.value_and_slope(s)
        gravity = gravity_in_road_frame(bank, grade, self.g)
        delta = self.inputs.steering_wheel_angle / p.steering_ratio
        cd, sd = math.cos(delta), math.sin(delta)
        mu_profile = self.road.mu
        mu_constant = mu_profile.values[0] if len(mu_profile.values) == 1 and self.road.mu_right is None else None

        dx = [0.0] * N_STATES
        fs = self._suspension_forces(x, sphi, cphi, sth, cth)
        if mu_constant is not None:
            mu = (mu_constant,) * 4
        else:
            mu = tuple(self.road.mu_under(s + self.corner_x[i], i % 2 == 1) for i in range(4))
        corners = self._corners(x, cd, sd, mu, dx)
        self._body(x, dx, fs, corners, gravity, sphi, cphi, sth, cth)
        return dx, corners

    def _suspension_forces(self, x: list[float], sphi: float, cphi: float, sth: float, cth: float) -> list[float]:
        """Spring, damper and anti-roll-bar force at each corner [N] (positive pushes the body up)."""
        p = self.params
        corner_x, corner_y = self.corner_x, self.corner_y
        k_spring, c_damper, preload = self.k_spring, self.c_damper, self.preload
        ext = [0.0] * 4
        ext_rate = [0.0] * 4
        for i in range(4):
            xi, yi = corner_x[i], corner_y[i]
            # Suspension extension (body corner above its design position relative to the wheel).
            ext[i] = x[Z] + yi * sphi - xi * sth - x[ZU + i]
            ext_rate[i] = x[ZD] + yi * cphi * x[PHID] - xi * cth * x[THETAD] - x[ZUD + i]
        arb_f = p.anti_roll_bar_front_n_per_m * (ext[0] - ext[1])
        arb_r = p.anti_roll_bar_rear_n_per_m * (ext[2] - ext[3])
        arb = (-arb_f, arb_f, -arb_r, arb_r)
        return [preload[i] - k_spring[i] * ext[i] - c_damper[i] * ext_rate[i] + arb[i] for i in range(4)]

    def _corners(self, x: list[float], cd: float, sd: float, mu: tuple[float, ...], dx: list[float]) -> CornerOutputs:
        """Each corner: tire load, contact-patch velocity, Magic Formula force with the sliding and
        low-speed extensions, tread deflection rates and wheel spin with the Coulomb brake (road
        friction ``mu`` per corner). Writes the corners' derivatives into ``dx``; returns their side
        outputs. (One loop over the four corners: this runs 16 times per 5 ms step.)"""
        p = self.params
        tt, tire = p.tire_transient, p.tire
        rolling_radius = self.rolling_radius
        radius_load = p.rolling_radius_load_factor / p.tire_vertical_stiffness_n_per_m
        rr_v2, rr_smoothing = p.rolling_resistance_v2_s2_per_m2, p.rolling_resistance_smoothing_m_s
        sigma_x, sigma_y = tt.relaxation_length_x_m, tt.relaxation_length_y_m
        v_low = tt.low_speed_m_s
        slip_max_x, slip_max_y = tt.sliding_slip, tt.sliding_tan_slip_angle
        u, v, r = x[U], x[V], x[R_YAW]
        corner_x, corner_y, tire_static = self.corner_x, self.corner_y, self.tire_static
        k_tire, c_tire = p.tire_vertical_stiffness_n_per_m, p.tire_vertical_damping_n_s_per_m
        tire_k, pdx1, fz_nominal = tire.packed, tire.pdx1, tire.fz_nominal_n
        damping_x, damping_y = tt.damping_x_n_s_per_m, tt.damping_y_n_s_per_m
        rolling, wheel_inertia = p.rolling_resistance, p.wheel_inertia_kg_m2
        drive_torque, brake_torque = self.inputs.drive_torque, self.inputs.brake_torque
        locked_wheels, brake_sign = self.locked, self._brake_sign
        out = CornerOutputs([0.0] * 4, [0.0] * 4, [0.0] * 4, [(0.0, 0.0)] * 4, [(0.0, 0.0)] * 4, [0.0] * 4,
                            [0.0] * 4)
        fz_out, fx_vehicle, fy_vehicle = out.fz, out.fx_vehicle, out.fy_vehicle
        tire_force, force_slip, brake_out = out.tire_force, out.force_slip, out.brake_torque
        radius_out = out.rolling_radius
        for i in range(4):
            mu_road = mu[i]
            xi, yi = corner_x[i], corner_y[i]
            fzi = tire_static[i] - k_tire * x[ZU + i] - c_tire * x[ZUD + i]
            if fzi < 0.0:
                fzi = 0.0  # wheel lift-off: the tire cannot pull
            fz_out[i] = fzi
            radius = rolling_radius[i] - radius_load * (fzi - tire_static[i])
            radius_out[i] = radius
            # Contact-point velocity in the vehicle frame, then in the wheel frame.
            vcx_v = u - r * yi
            vcy_v = v + r * xi
            if i < 2:
                vcx = vcx_v * cd + vcy_v * sd
                vcy = -vcx_v * sd + vcy_v * cd
            else:
                vcx, vcy = vcx_v, vcy_v
            abs_vcx = abs(vcx)
            omega = x[OMEGA + i]
            ux, uy = x[DEFL_X + i], x[DEFL_Y + i]
            kappa = ux / sigma_x
            tan_alpha = uy / sigma_y
            slip_vx = radius * omega - vcx
            # While the tread slides (deflection at its bound) the force follows the kinematic
            # slip, so a locked wheel brakes with F(κ = -1) without storing a deflection of σ.
            kappa_force, tan_alpha_force = kappa, tan_alpha
            v_ref = abs_vcx if abs_vcx > _SLIP_SPEED_FLOOR else _SLIP_SPEED_FLOOR
            if abs(kappa) >= slip_max_x:
                kinematic = slip_vx / v_ref
                if kinematic * kappa > 0.0 and abs(kinematic) > abs(kappa):
                    kappa_force = kinematic
            if abs(tan_alpha) >= slip_max_y:
                kinematic = -vcy / v_ref
                if kinematic * tan_alpha > 0.0 and abs(kinematic) > abs(tan_alpha):
                    tan_alpha_force = kinematic
            if fzi >= 1.0:
                fxw, fyw, _ = mf52(kappa_force, math.atan(tan_alpha_force), fzi, tire_k, mu_road, True)
            else:
                fxw = fyw = 0.0  # lifted wheel
            spin = abs(kappa_force) - 1.0
            if spin > 0.0:
                # Beyond κ = ±1 (the Magic Formula's fitted range) the cosine weighting turns the
                # side force negative; a fully sliding patch instead pushes against its slip
                # velocity (brush-model limit), so blend to that over 1 < |κ| < 2.
                slip_speed = math.hypot(slip_vx, vcy)
                if slip_speed > 1e-9:
                    weight = spin if spin < 1.0 else 1.0
                    sliding = _SLIDING_FRICTION_RATIO * mu_road * pdx1 * fzi / slip_speed
                    fxw += weight * (sliding * slip_vx - fxw)
                    fyw += weight * (-sliding * vcy - fyw)
            # Tread deflection dynamics; the tread slides (stops deflecting) beyond its bound.
            dux = slip_vx - abs_vcx * kappa
            if (kappa >= slip_max_x and dux > 0.0) or (kappa <= -slip_max_x and dux < 0.0):
                dux = 0.0
            duy = -vcy - abs_vcx * tan_alpha
            if (tan_alpha >= slip_max_y and duy > 0.0) or (tan_alpha <= -slip_max_y and duy < 0.0):
                duy = 0.0
            if abs_vcx < v_low and fzi > 0.0:
                # Low-speed tread damping c·(du/dt) (Kelvin-Voigt contact patch): it vanishes
                # while the tread slides and is clipped so the force never exceeds friction.
                fade = (1.0 - abs_vcx / v_low) * fzi / fz_nominal
                limit = mu_road * fzi * pdx1
                fxw = _clip(fxw + damping_x * fade * dux, limit)
                fyw = _clip(fyw + damping_y * fade * duy, limit)
            dx[DEFL_X + i] = dux
            dx[DEFL_Y + i] = duy
            if i < 2:
                fx_vehicle[i] = fxw * cd - fyw * sd
                fy_vehicle[i] = fxw * sd + fyw * cd
            else:
                fx_vehicle[i] = fxw
                fy_vehicle[i] = fyw
            # Wheel spin with rolling resistance and Coulomb brake with stiction.
            m_rr = -(rolling + rr_v2 * vcx * vcx) * fzi * radius * math.tanh(omega * radius / rr_smoothing)
            t_other = drive_torque[i] - radius * fxw + m_rr
            t_cap = brake_torque[i]
            sign_i = brake_sign[i]
            locked = locked_wheels[i]
            if locked:
                t_brake = -t_other if abs(t_other) <= t_cap else math.copysign(t_cap, -t_other)
            elif sign_i != 0.0:
                t_brake = -sign_i * t_cap
            else:
                t_brake = -t_other if abs(t_other) <= t_cap else math.copysign(t_cap, -t_other)
            brake_out[i] = t_brake
            dx[OMEGA + i] = (t_other + t_brake) / wheel_inertia
            if locked and abs(t_other) <= t_cap:
                dx[OMEGA + i] = 0.0
            tire_force[i] = (fxw, fyw)
            force_slip[i] = (kappa_force, tan_alpha_force)
        return out

    def _body(self, x: list[float], dx: list[float], fs: list[float], corners: CornerOutputs,
              gravity: tuple[float, float, float], sphi: float, cphi: float, sth: float, cth: float) -> None:
        """The body's derivatives into ``dx``: in-plane u, v, r of the car; heave, roll and pitch of
        the sprung mass on the suspension forces ``fs``; the unsprung masses on tire load, spring
        and the roll/pitch-centre link forces; travelled distance, heading and position."""
        p = self.params
        gx, gy, gz = gravity
        gn = -gz
        u, v, r = x[U], x[V], x[R_YAW]
        fx_v, fy_v, fz = corners.fx_vehicle, corners.fy_vehicle, corners.fz
        total_fx = fx_v[0] + fx_v[1] + fx_v[2] + fx_v[3]
        # Roll- and pitch-centre geometry: link forces pressing the wheels down (Fgeo).
        fy_front = fy_v[0] + fy_v[1]
        fy_rear = fy_v[2] + fy_v[3]
        geo_f = fy_front * p.roll_centre_height_front_m / p.track_front_m
        geo_r = fy_rear * p.roll_centre_height_rear_m / p.track_rear_m
        geo_pitch = total_fx * p.pitch_centre_height_m / self.wheelbase / 2.0
        geo = (-geo_f - geo_pitch, geo_f - geo_pitch, -geo_r + geo_pitch, geo_r + geo_pitch)

        m = self.m_total
        drag = 0.5 * p.air_density_kg_m3 * p.drag_area_m2 * u * abs(u)
        sum_fy = fy_v[0] + fy_v[1] + fy_v[2] + fy_v[3]
        yaw_moment = 0.0
        for i in range(4):
            yaw_moment += self.corner_x[i] * fy_v[i] - self.corner_y[i] * fx_v[i]
        du = (total_fx - drag) / m + gx + v * r
        dv = sum_fy / m + gy - u * r
        dx[U] = du
        dx[V] = dv
        dx[R_YAW] = yaw_moment / p.yaw_inertia_kg_m2
        f_x = du - v * r - gx  # specific force in the vehicle frame
        f_y = dv + u * r - gy
        ms = self.m_sprung
        sum_fs = fs[0] + fs[1] + fs[2] + fs[3]
        roll_moment = 0.0
        pitch_moment = 0.0
        for i in range(4):
            roll_moment += self.corner_y[i] * fs[i]
            pitch_moment -= self.corner_x[i] * fs[i]
        dx[Z] = x[ZD]
        dx[ZD] = sum_fs / ms - gn
        dx[PHI] = x[PHID]
        dx[PHID] = (roll_moment + ms * self.h_roll * (f_y * cphi + gn * sphi)) / p.sprung_roll_inertia_kg_m2
        dx[THETA] = x[THETAD]
        dx[THETAD] = (pitch_moment + ms * self.h_pitch * (-f_x * cth + gn * sth)) / p.sprung_pitch_inertia_kg_m2
        for i in range(4):
            dx[ZU + i] = x[ZUD + i]
            dx[ZUD + i] = (fz[i] - fs[i] - geo[i]) / self.m_unsprung[i] - gn
            dx[WHEEL_ANGLE + i] = x[OMEGA + i]
        psi = x[PSI]
        cpsi, spsi = math.cos(psi), math.sin(psi)
        dx[DIST] = u
        dx[PSI] = r
        dx[POS_X] = u * cpsi - v * spsi
        dx[POS_Y] = u * spsi + v * cpsi

    # ------------------------------------------------------------------ stepping
    def step(self, inputs: VehicleInputs, dt: float) -> VehicleTruth:
        """Advance by one communication step ``dt`` [s] with ``inputs`` held; return the truth."""
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"step size dt={dt!r} must be finite and positive")
        inputs.check()
        self.inputs = inputs
        n_sub = max(1, math.ceil(dt / self.max_substep_s - 1e-9))
        h = dt / n_sub
        x = self.state
        for _ in range(n_sub):
            x = self._rk4(x, h)
        if not all(math.isfinite(value) for value in x):
            raise FloatingPointError(f"plant state became non-finite at t={self.time + dt:.4f} s")
        self.state = x
        self.time += dt
        self.truth = self._make_truth(x, *self._derivative(x))
        return self.truth

    def _rk4(self, x: list[float], h: float) -> list[float]:
        f = self._derivative
        # Coulomb friction is discontinuous at ω = 0: the brake's direction is frozen at the
        # sub-step's start, and a braked wheel that the first-stage slope would stop within the
        # sub-step is locked now (otherwise RK4's stages straddle zero and can hold ω on a spurious
        # "chattering" value).
        for i in range(4):
            w = x[OMEGA + i]
            self._brake_sign[i] = 1.0 if w > 0.0 else (-1.0 if w < 0.0 else 0.0)
        k1, corners = f(x)
        relock = False
        for i in range(4):
            w = x[OMEGA + i]
            stops = w * (w + h * k1[OMEGA + i]) <= 0.0
            if not self.locked[i] and self.inputs.brake_torque[i] > 0.0 and w != 0.0 and stops:
                x = list(x) if not relock else x
                x[OMEGA + i] = 0.0
                self.locked[i] = True
                self._brake_sign[i] = 0.0
                relock = True
        if relock:
            k1, corners = f(x)
        # The brake torque at the sub-step's start decides whether a locked wheel breaks free: the
        # later stages see a wheel already turning, whose tire force (stiff in slip near standstill)
        # can mask a drive torque far above what the brake holds (it kept driven wheels locked
        # while the car pulled away on them).
        start_brake = corners.brake_torque
        half = 0.5 * h  # a + 0.5 * h * b evaluates as a + (0.5 * h) * b: the same numbers
        k2, _ = f([a + half * b for a, b in zip(x, k1)])
        k3, _ = f([a + half * b for a, b in zip(x, k2)])
        k4, _ = f([a + h * b for a, b in zip(x, k3)])
        h6 = h / 6.0
        y = [a + h6 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]
        self._update_locks(x, y, start_brake)
        return y

    def _update_locks(self, before: list[float], after: list[float], start_brake: list[float]) -> None:
        """Lock a braked wheel whose speed crossed zero; release one the brake cannot hold (its
        friction torque at the sub-step's start, ``start_brake``, at the capacity)."""
        inp = self.inputs
        for i in range(4):
            w0, w1 = before[OMEGA + i], after[OMEGA + i]
            cap = inp.brake_torque[i]
            if self.locked[i]:
                if cap <= 0.0 or abs(start_brake[i]) >= cap and w1 != 0.0:
                    self.locked[i] = False
                else:
                    after[OMEGA + i] = 0.0
            elif cap > 0.0 and (w0 == 0.0 or w0 * w1 < 0.0 or w1 == 0.0):
                # The friction torque would reverse the wheel: it sticks instead.
                if w0 * w1 <= 0.0:
                    after[OMEGA + i] = 0.0
                    self.locked[i] = True

    # ------------------------------------------------------------------ outputs
    def _make_truth(self, x: list[float], dx: list[float], corners: CornerOutputs) -> VehicleTruth:
        u, v, r = x[U], x[V], x[R_YAW]
        phi, theta = x[PHI], x[THETA]
        s = x[DIST]
        bank, bank_slope = self.road.bank.value_and_slope(s)
        grade, grade_slope = self.road.grade.value_and_slope(s)
        gx, gy, gz = gravity_in_road_frame(bank, grade, self.g)
        ax = dx[U] - v * r
        ay = dx[V] + u * r
        # Specific force at the IMU (sprung COG) in the vehicle frame, then rotated into the
        # body frame: f_body = Rx(φ)ᵀ Ry(θ)ᵀ f_vehicle.
        fxv, fyv, fzv = ax - gx, ay - gy, dx[ZD] - gz
        cphi, sphi, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
        f1x = cth * fxv - sth * fzv
        f1z = sth * fxv + cth * fzv
        specific = (f1x, cphi * fyv + sphi * f1z, -sphi * fyv + cphi * f1z)
        # Body angular rate: the vehicle frame's rate plus the body's own roll and pitch rates, in
        # body axes. The frame is the road frame Rz(ψ) Ry(-grade) Rx(bank); its heading turns
        # about the world vertical (a real road's curve), so with the yaw rate r about the road
        # normal, ψ̇ = r / (cos bank cos grade), and the ZYX Euler-rate relation gives
        #   ωx = bank' + ψ̇ sin grade,  ωy = -grade' cos bank + ψ̇ sin bank cos grade,
        #   ωz = grade' sin bank + r.
        bank_rate = bank_slope * u
        grade_rate = grade_slope * u
        cb, sb = math.cos(bank), math.sin(bank)
        cg, sg = math.cos(grade), math.sin(grade)
        psi_rate = r / (cb * cg)
        wvx = bank_rate + psi_rate * sg
        wvy = -grade_rate * cb + psi_rate * sb * cg + x[THETAD]
        wvz = grade_rate * sb + r
        w1x = cth * wvx - sth * wvz
        w1z = sth * wvx + cth * wvz
        rates = (w1x + x[PHID], cphi * wvy + sphi * w1z, -sphi * wvy + cphi * w1z)
        forces = corners.tire_force
        fz = corners.fz
        mu = tuple(self.road.mu_under(s + self.corner_x[i], i % 2 == 1) for i in range(4))
        torque = tuple(self.inputs.drive_torque[i] + corners.brake_torque[i] for i in range(4))
        return VehicleTruth(
            vx=u, vy=v, yaw_rate=r, roll=phi, pitch=theta,
            fx=tuple(f[0] for f in forces), fy=tuple(f[1] for f in forces), fz=tuple(fz),
            mass=self.m_total, road_bank=bank, road_grade=grade, mu=mu,
            omega=tuple(x[OMEGA + i] for i in range(4)),
            wheel_angle=tuple(x[WHEEL_ANGLE + i] for i in range(4)),
            wheel_torque=torque, wheel_locked=tuple(self.locked),
            rolling_radius=tuple(corners.rolling_radius),
            long_slip=tuple(corners.force_slip[i][0] for i in range(4)),
            slip_angle=tuple(math.atan(corners.force_slip[i][1]) for i in range(4)),
            specific_force=specific, angular_rate=rates, ax=ax, ay=ay,
            distance=s, heading=x[PSI], position_x=x[POS_X], position_y=x[POS_Y],
        )


