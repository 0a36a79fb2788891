"""The 14-DOF equations of motion as compiled kernels: derivative, RK4 sub-step, brake locks.

Degrees of freedom: the sprung mass in 6 DOF (longitudinal u, lateral v and yaw r of the whole car
in the road plane; heave z, roll φ and pitch θ of the body relative to the road plane), the
vertical motion of the four unsprung masses, and the spin of the four wheels. Added states: the
longitudinal and lateral tread deflections of each tire (relaxation length), travelled distance,
heading, position and wheel rotation angles (for the wheel-speed sensors).

Frames (ISO 8855, docs/conventions.md): the *vehicle frame* has x along the heading in the road plane,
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
    Iw ω̇_i       = T_drive,i + T_brake,i - R_i Fx_i + M_rr,i

with (gx, gy, -gn) gravity in the vehicle frame (road bank and grade), f = a - g the specific
force, Fs_i the suspension (spring, damper, anti-roll bar) force on the body at corner i, and
Fgeo_i the vertical link force of the roll-/pitch-centre geometry: the lateral force of an axle
acting at its roll centre transfers Fy_axle h_rc / track between its wheels without passing
through the springs, and the total longitudinal force transfers X h_pc / L between the axles.

Rolling radius and resistance: wheel i rolls on R_i = R (1 + offset_i) − c_R (F_z,i − F_z,static,i) / k_t
and resists with M_rr = −(f0 + f2 v_x²) F_z R_i tanh(ω R_i / v_s).

Integration: classic RK4 with fixed sub-steps. Brakes are Coulomb friction with stiction: a wheel
whose speed would cross zero under braking is locked (ω = 0 exactly) and stays locked while the
brake can hold the other torques on it.

Why kernels: the plant is the truth every rig run computes, so it must not be the campaign's
bottleneck. The functions here take flat float64 arrays (layouts below: state ``x``, parameters
``p`` from ``derived_parameters``, held ``inputs``, per-corner side outputs ``corners``) and are
compiled with numba when it is installed (``JIT``); the compiled code is cached on disk next to
the source (the FMU build ships that cache inside the FMU). Without numba, or with
``NUMBA_DISABLE_JIT=1``, the same functions run as plain Python — the reference the compiled
code is tested against. The Magic Formula (``tire.mf52``) and the road-frame gravity
(``road.gravity_in_road_frame``) are compiled from their one implementation.
"""

from __future__ import annotations

import math

import numpy as np

from .road import GRAVITY_M_S2, Road, gravity_in_road_frame
from .tire import mf52

try:  # numba is optional: the same code runs interpreted without it
    from numba import njit as _njit
    from numba.core.config import DISABLE_JIT as _DISABLE_JIT

    JIT = not _DISABLE_JIT

    def _compiled(function):
        return _njit(cache=True, nogil=True, error_model="numpy")(function)
except ImportError:  # pragma: no cover - exercised by the NUMBA_DISABLE_JIT reference test instead
    JIT = False

    def _compiled(function):
        return function


__all__ = [
    "JIT", "N_STATES", "N_CORNER_OUTPUTS", "N_INPUTS", "derived_parameters", "road_arrays", "pack_inputs",
    "derivative", "advance", "truth_signals", "step",
]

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

# Held inputs: steering-wheel angle [rad], drive torques [N m], brake torque capacities [N m].
I_STEER, I_DRIVE, I_BRAKE = 0, 1, 5
N_INPUTS = 9

# Per-corner side outputs of one derivative evaluation (rows of ``corners``, columns fl fr rl rr).
(C_FX_VEHICLE, C_FY_VEHICLE, C_FZ, C_FX_TIRE, C_FY_TIRE, C_KAPPA, C_TAN_ALPHA, C_BRAKE, C_RADIUS) = range(9)
N_CORNER_OUTPUTS = 9

# Truth signals beside the state (``truth_signals``): kinematic acceleration in the vehicle frame,
# specific force and angular rate in body axes at the sprung-mass COG, road angles, friction per wheel.
(S_AX, S_AY, S_FX, S_FY, S_FZ, S_P, S_Q, S_R, S_BANK, S_GRADE, S_MU) = range(11)
N_SIGNALS = 15

# Parameter vector: scalars, then four-corner blocks (fl, fr, rl, rr).
(P_STEERING_RATIO, P_ARB_FRONT, P_ARB_REAR, P_RADIUS_PER_LOAD, P_RR_F0, P_RR_F2, P_RR_SMOOTHING,
 P_SIGMA_X, P_SIGMA_Y, P_LOW_SPEED, P_SLIDE_X, P_SLIDE_Y, P_TIRE_STIFFNESS, P_TIRE_DAMPING, P_PDX1,
 P_FZ_NOMINAL, P_DAMPING_X, P_DAMPING_Y, P_WHEEL_INERTIA, P_RC_FRONT, P_RC_REAR, P_TRACK_FRONT,
 P_TRACK_REAR, P_PITCH_CENTRE, P_WHEELBASE, P_MASS, P_AIR_DENSITY, P_DRAG_AREA, P_YAW_INERTIA,
 P_SPRUNG_MASS, P_H_ROLL, P_H_PITCH, P_ROLL_INERTIA, P_PITCH_INERTIA, P_GRAVITY) = range(35)
P_CORNER_X, P_CORNER_Y, P_UNSPRUNG_MASS, P_SPRING, P_DAMPER, P_PRELOAD, P_TIRE_STATIC, P_ROLLING_RADIUS = (
    35, 39, 43, 47, 51, 55, 59, 63)
N_PARAMETERS = 67

_SLIP_SPEED_FLOOR = 0.5  # [m/s] speed below which kinematic slip is referred to this speed
_SLIDING_FRICTION_RATIO = 0.9  # full-slide friction / peak friction (the MF gives 0.92 at κ = -1)


def derived_parameters(params, empty) -> np.ndarray:
    """The parameter vector of the kernels for the loaded car ``params`` (a ``VehicleParameters``
    with its payload) whose springs were set for the ``empty`` car.

    Corner positions are relative to the loaded COG. The spring preloads hold the *empty* car at
    its design position on a level road, so a payload makes the body sink and tilt as on a real car.
    """
    p = np.zeros(N_PARAMETERS)
    g = GRAVITY_M_S2
    lf, lr = params.cog_to_front_axle_m, params.cog_to_rear_axle_m
    wheelbase = lf + lr
    yc = params.cog_lateral_offset_m
    tt, tire = params.tire_transient, params.tire
    m_unsprung = (params.unsprung_mass_front_kg,) * 2 + (params.unsprung_mass_rear_kg,) * 2
    m_sprung = params.mass_kg - sum(m_unsprung)
    r0 = params.effective_radius_m
    h_sprung = (params.mass_kg * params.cog_height_m - sum(m_unsprung) * r0) / m_sprung
    h_rc = (params.roll_centre_height_front_m * lr + params.roll_centre_height_rear_m * lf) / wheelbase
    e_lf, e_lr = empty.cog_to_front_axle_m, empty.cog_to_rear_axle_m
    e_sprung = empty.mass_kg - sum(m_unsprung)
    front_share = e_lr / (e_lf + e_lr)
    preload = (e_sprung * g * front_share / 2,) * 2 + (e_sprung * g * (1 - front_share) / 2,) * 2
    scalars = {
        P_STEERING_RATIO: params.steering_ratio,
        P_ARB_FRONT: params.anti_roll_bar_front_n_per_m, P_ARB_REAR: params.anti_roll_bar_rear_n_per_m,
        P_RADIUS_PER_LOAD: params.rolling_radius_load_factor / params.tire_vertical_stiffness_n_per_m,
        P_RR_F0: params.rolling_resistance, P_RR_F2: params.rolling_resistance_v2_s2_per_m2,
        P_RR_SMOOTHING: params.rolling_resistance_smoothing_m_s,
        P_SIGMA_X: tt.relaxation_length_x_m, P_SIGMA_Y: tt.relaxation_length_y_m, P_LOW_SPEED: tt.low_speed_m_s,
        P_SLIDE_X: tt.sliding_slip, P_SLIDE_Y: tt.sliding_tan_slip_angle,
        P_TIRE_STIFFNESS: params.tire_vertical_stiffness_n_per_m,
        P_TIRE_DAMPING: params.tire_vertical_damping_n_s_per_m,
        P_PDX1: tire.pdx1, P_FZ_NOMINAL: tire.fz_nominal_n,
        P_DAMPING_X: tt.damping_x_n_s_per_m, P_DAMPING_Y: tt.damping_y_n_s_per_m,
        P_WHEEL_INERTIA: params.wheel_inertia_kg_m2,
        P_RC_FRONT: params.roll_centre_height_front_m, P_RC_REAR: params.roll_centre_height_rear_m,
        P_TRACK_FRONT: params.track_front_m, P_TRACK_REAR: params.track_rear_m,
        P_PITCH_CENTRE: params.pitch_centre_height_m, P_WHEELBASE: wheelbase,
        P_MASS: params.mass_kg, P_AIR_DENSITY: params.air_density_kg_m3, P_DRAG_AREA: params.drag_area_m2,
        P_YAW_INERTIA: params.yaw_inertia_kg_m2, P_SPRUNG_MASS: m_sprung,
        P_H_ROLL: h_sprung - h_rc,  # sprung COG above the roll axis
        P_H_PITCH: h_sprung - params.pitch_centre_height_m,  # sprung COG above the pitch centre
        P_ROLL_INERTIA: params.sprung_roll_inertia_kg_m2, P_PITCH_INERTIA: params.sprung_pitch_inertia_kg_m2,
        P_GRAVITY: g,
    }
    for index, value in scalars.items():
        p[index] = value
    offsets = (params.rolling_radius_offset_fl, params.rolling_radius_offset_fr,
               params.rolling_radius_offset_rl, params.rolling_radius_offset_rr)
    blocks = {
        P_CORNER_X: (lf, lf, -lr, -lr),
        P_CORNER_Y: (params.track_front_m / 2 - yc, -params.track_front_m / 2 - yc,
                     params.track_rear_m / 2 - yc, -params.track_rear_m / 2 - yc),
        P_UNSPRUNG_MASS: m_unsprung,
        P_SPRING: (params.spring_rate_front_n_per_m,) * 2 + (params.spring_rate_rear_n_per_m,) * 2,
        P_DAMPER: (params.damper_rate_front_n_s_per_m,) * 2 + (params.damper_rate_rear_n_s_per_m,) * 2,
        P_PRELOAD: preload,
        P_TIRE_STATIC: tuple(pl + mu * g for pl, mu in zip(preload, m_unsprung)),
        P_ROLLING_RADIUS: tuple(r0 * (1.0 + off) for off in offsets),  # at the empty car's static load
    }
    for start, values in blocks.items():
        p[start:start + 4] = values
    return p


def road_arrays(road: Road) -> tuple[np.ndarray, ...]:
    """The road's profiles as the kernels read them: (bank s, bank, grade s, grade, μ s, μ left,
    μ-right s, μ right); without a μ-split the right-hand side is the left's profile."""
    right = road.mu_right if road.mu_right is not None else road.mu
    profiles = (road.bank, road.grade, road.mu, right)
    return tuple(np.ascontiguousarray(values, dtype=np.float64)
                 for profile in profiles for values in (profile.distances_m, profile.values))


def pack_inputs(steering_wheel_angle: float, drive_torque, brake_torque, out: np.ndarray) -> None:
    """Write the held inputs into ``out`` (length ``N_INPUTS``)."""
    out[I_STEER] = steering_wheel_angle
    out[I_DRIVE:I_DRIVE + 4] = drive_torque
    out[I_BRAKE:I_BRAKE + 4] = brake_torque


_gravity = _compiled(gravity_in_road_frame)
_mf52 = _compiled(mf52)


@_compiled
def profile_value_and_slope(distances: np.ndarray, values: np.ndarray, s: float) -> tuple[float, float]:
    """(value, d value / ds) of a piecewise-linear profile at ``s`` (``road.Profile.value_and_slope``)."""
    n = distances.shape[0]
    if s <= distances[0]:
        return values[0], 0.0
    if s >= distances[n - 1]:
        return values[n - 1], 0.0
    i = np.searchsorted(distances, s, side="right")  # bisect_right
    slope = (values[i] - values[i - 1]) / (distances[i] - distances[i - 1])
    return values[i - 1] + slope * (s - distances[i - 1]), slope


@_compiled
def _clip(value: float, limit: float) -> float:
    return limit if value > limit else (-limit if value < -limit else value)


@_compiled
def suspension_forces(x, p, sphi: float, cphi: float, sth: float, cth: float) -> tuple[float, float, float, float]:
    """Spring, damper and anti-roll-bar force at each corner [N] (positive pushes the body up),
    from the suspension extensions (body corner above its design position relative to the wheel)
    and their rates. (A tuple: no allocation in the innermost loop.)"""
    e0 = x[Z] + p[P_CORNER_Y] * sphi - p[P_CORNER_X] * sth - x[ZU]
    e1 = x[Z] + p[P_CORNER_Y + 1] * sphi - p[P_CORNER_X + 1] * sth - x[ZU + 1]
    e2 = x[Z] + p[P_CORNER_Y + 2] * sphi - p[P_CORNER_X + 2] * sth - x[ZU + 2]
    e3 = x[Z] + p[P_CORNER_Y + 3] * sphi - p[P_CORNER_X + 3] * sth - x[ZU + 3]
    arb_f = p[P_ARB_FRONT] * (e0 - e1)
    arb_r = p[P_ARB_REAR] * (e2 - e3)
    return (_spring_damper(x, p, 0, e0, cphi, cth) - arb_f, _spring_damper(x, p, 1, e1, cphi, cth) + arb_f,
            _spring_damper(x, p, 2, e2, cphi, cth) - arb_r, _spring_damper(x, p, 3, e3, cphi, cth) + arb_r)


@_compiled
def _spring_damper(x, p, i: int, extension: float, cphi: float, cth: float) -> float:
    rate = x[ZD] + p[P_CORNER_Y + i] * cphi * x[PHID] - p[P_CORNER_X + i] * cth * x[THETAD] - x[ZUD + i]
    return p[P_PRELOAD + i] - p[P_SPRING + i] * extension - p[P_DAMPER + i] * rate


@_compiled
def corner_forces(x, p, tire, road, inputs, locked, brake_sign, cd: float, sd: float, dx, corners) -> None:
    """Each corner: tire load, contact-patch velocity, Magic Formula force with the sliding and
    low-speed extensions, tread deflection rates and wheel spin with the Coulomb brake (road
    friction under each wheel from ``road``). Writes the corners' derivatives into ``dx`` and their
    side outputs into ``corners``."""
    u, v, r = x[U], x[V], x[R_YAW]
    s = x[DIST]
    sigma_x, sigma_y = p[P_SIGMA_X], p[P_SIGMA_Y]
    slip_max_x, slip_max_y = p[P_SLIDE_X], p[P_SLIDE_Y]
    v_low = p[P_LOW_SPEED]
    for i in range(4):
        xi, yi = p[P_CORNER_X + i], p[P_CORNER_Y + i]
        if i % 2 == 0:
            mu_road, _ = profile_value_and_slope(road[4], road[5], s + xi)
        else:
            mu_road, _ = profile_value_and_slope(road[6], road[7], s + xi)
        tire_static = p[P_TIRE_STATIC + i]
        fzi = tire_static - p[P_TIRE_STIFFNESS] * x[ZU + i] - p[P_TIRE_DAMPING] * x[ZUD + i]
        if fzi < 0.0:
            fzi = 0.0  # wheel lift-off: the tire cannot pull
        radius = p[P_ROLLING_RADIUS + i] - p[P_RADIUS_PER_LOAD] * (fzi - tire_static)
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
            fxw, fyw, _ = _mf52(kappa_force, math.atan(tan_alpha_force), fzi, tire, mu_road, True)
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
                sliding = _SLIDING_FRICTION_RATIO * mu_road * p[P_PDX1] * fzi / slip_speed
                fxw += weight * (sliding * slip_vx - fxw)
                fyw += weight * (-sliding * vcy - fyw)
        # Tread deflection dynamics (Pacejka ch. 7 in deflection form); the tread slides (stops
        # deflecting) beyond its bound.
        dux = slip_vx - abs_vcx * kappa
        if (kappa >= slip_max_x and dux > 0.0) or (kappa <= -slip_max_x and dux < 0.0):
            dux = 0.0
        duy = -vcy - abs_vcx * tan_alpha
        if (tan_alpha >= slip_max_y and duy > 0.0) or (tan_alpha <= -slip_max_y and duy < 0.0):
            duy = 0.0
        if abs_vcx < v_low and fzi > 0.0:
            # Low-speed tread damping c·(du/dt) (Kelvin-Voigt contact patch): it vanishes
            # while the tread slides and is clipped so the force never exceeds friction.
            fade = (1.0 - abs_vcx / v_low) * fzi / p[P_FZ_NOMINAL]
            limit = mu_road * fzi * p[P_PDX1]
            fxw = _clip(fxw + p[P_DAMPING_X] * fade * dux, limit)
            fyw = _clip(fyw + p[P_DAMPING_Y] * fade * duy, limit)
        dx[DEFL_X + i] = dux
        dx[DEFL_Y + i] = duy
        if i < 2:
            corners[C_FX_VEHICLE, i] = fxw * cd - fyw * sd
            corners[C_FY_VEHICLE, i] = fxw * sd + fyw * cd
        else:
            corners[C_FX_VEHICLE, i] = fxw
            corners[C_FY_VEHICLE, i] = fyw
        dx[OMEGA + i], t_brake = _wheel_spin_rate(p, inputs, locked[i], brake_sign[i], i, omega, radius, fxw, vcx, fzi)
        corners[C_FZ, i] = fzi
        corners[C_FX_TIRE, i] = fxw
        corners[C_FY_TIRE, i] = fyw
        corners[C_KAPPA, i] = kappa_force
        corners[C_TAN_ALPHA, i] = tan_alpha_force
        corners[C_BRAKE, i] = t_brake
        corners[C_RADIUS, i] = radius


@_compiled
def _wheel_spin_rate(p, inputs, locked: bool, brake_sign: float, i: int, omega: float, radius: float, fxw: float,
                     vcx: float, fzi: float) -> tuple:
    """(ω̇, brake torque) of wheel ``i``: drive torque, the tire's F_x at the rolling radius, rolling
    resistance and a Coulomb brake with stiction (a locked wheel stays locked while the brake
    holds the other torques)."""
    m_rr = -(p[P_RR_F0] + p[P_RR_F2] * vcx * vcx) * fzi * radius * math.tanh(omega * radius / p[P_RR_SMOOTHING])
    t_other = inputs[I_DRIVE + i] - radius * fxw + m_rr
    t_cap = inputs[I_BRAKE + i]
    if locked or brake_sign == 0.0:
        t_brake = -t_other if abs(t_other) <= t_cap else math.copysign(t_cap, -t_other)
    else:
        t_brake = -brake_sign * t_cap
    omega_dot = (t_other + t_brake) / p[P_WHEEL_INERTIA]
    if locked and abs(t_other) <= t_cap:
        omega_dot = 0.0
    return omega_dot, t_brake


@_compiled
def body_motion(x, p, fs, corners, gx: float, gy: float, gz: float,
                sphi: float, cphi: float, sth: float, cth: float, dx) -> None:
    """The body's derivatives into ``dx``: in-plane u, v, r of the car; heave, roll and pitch of
    the sprung mass on the suspension forces ``fs``; the unsprung masses on tire load, spring
    and the roll/pitch-centre link forces; travelled distance, heading and position."""
    gn = -gz
    u, v, r = x[U], x[V], x[R_YAW]
    fx_v = corners[C_FX_VEHICLE]
    fy_v = corners[C_FY_VEHICLE]
    total_fx = fx_v[0] + fx_v[1] + fx_v[2] + fx_v[3]
    # Roll- and pitch-centre geometry: link forces pressing the wheels down (Fgeo).
    geo_f = (fy_v[0] + fy_v[1]) * p[P_RC_FRONT] / p[P_TRACK_FRONT]
    geo_r = (fy_v[2] + fy_v[3]) * p[P_RC_REAR] / p[P_TRACK_REAR]
    geo_pitch = total_fx * p[P_PITCH_CENTRE] / p[P_WHEELBASE] / 2.0
    m = p[P_MASS]
    drag = 0.5 * p[P_AIR_DENSITY] * p[P_DRAG_AREA] * u * abs(u)
    sum_fy = fy_v[0] + fy_v[1] + fy_v[2] + fy_v[3]
    yaw_moment = 0.0
    for i in range(4):
        yaw_moment += p[P_CORNER_X + i] * fy_v[i] - p[P_CORNER_Y + i] * fx_v[i]
    du = (total_fx - drag) / m + gx + v * r
    dv = sum_fy / m + gy - u * r
    dx[U] = du
    dx[V] = dv
    dx[R_YAW] = yaw_moment / p[P_YAW_INERTIA]
    f_x = du - v * r - gx  # specific force in the vehicle frame
    f_y = dv + u * r - gy
    ms = p[P_SPRUNG_MASS]
    sum_fs = fs[0] + fs[1] + fs[2] + fs[3]
    roll_moment = 0.0
    pitch_moment = 0.0
    for i in range(4):
        roll_moment += p[P_CORNER_Y + i] * fs[i]
        pitch_moment -= p[P_CORNER_X + i] * fs[i]
    dx[Z] = x[ZD]
    dx[ZD] = sum_fs / ms - gn
    dx[PHI] = x[PHID]
    dx[PHID] = (roll_moment + ms * p[P_H_ROLL] * (f_y * cphi + gn * sphi)) / p[P_ROLL_INERTIA]
    dx[THETA] = x[THETAD]
    dx[THETAD] = (pitch_moment + ms * p[P_H_PITCH] * (-f_x * cth + gn * sth)) / p[P_PITCH_INERTIA]
    for i in range(4):
        geo_roll = geo_f if i < 2 else geo_r
        geo = (geo_roll if i % 2 == 1 else -geo_roll) + (geo_pitch if i >= 2 else -geo_pitch)
        dx[ZU + i] = x[ZUD + i]
        dx[ZUD + i] = (corners[C_FZ, i] - fs[i] - geo) / p[P_UNSPRUNG_MASS + i] - gn
        dx[WHEEL_ANGLE + i] = x[OMEGA + i]
    psi = x[PSI]
    cpsi, spsi = math.cos(psi), math.sin(psi)
    dx[DIST] = u
    dx[PSI] = r
    dx[POS_X] = u * cpsi - v * spsi
    dx[POS_Y] = u * spsi + v * cpsi


@_compiled
def derivative(x, p, tire, road, inputs, locked, brake_sign, dx, corners) -> None:
    """State derivative into ``dx`` and the corners' side outputs into ``corners``, for the held
    ``inputs`` and the sub-step's brake state (``locked``, ``brake_sign``: frozen by ``advance``).
    Pure apart from its two output arrays."""
    phi, theta = x[PHI], x[THETA]
    sphi, cphi, sth, cth = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    s = x[DIST]
    bank, _ = profile_value_and_slope(road[0], road[1], s)
    grade, _ = profile_value_and_slope(road[2], road[3], s)
    gx, gy, gz = _gravity(bank, grade, p[P_GRAVITY])
    delta = inputs[I_STEER] / p[P_STEERING_RATIO]
    fs = suspension_forces(x, p, sphi, cphi, sth, cth)
    corner_forces(x, p, tire, road, inputs, locked, brake_sign, math.cos(delta), math.sin(delta), dx, corners)
    body_motion(x, p, fs, corners, gx, gy, gz, sphi, cphi, sth, cth, dx)


@_compiled
def _update_locks(before, after, inputs, locked, start_brake) -> None:
    """Lock a braked wheel whose speed crossed zero; release one the brake cannot hold (its
    friction torque at the sub-step's start, ``start_brake``, at the capacity)."""
    for i in range(4):
        w0, w1 = before[OMEGA + i], after[OMEGA + i]
        cap = inputs[I_BRAKE + i]
        if locked[i]:
            if cap <= 0.0 or abs(start_brake[i]) >= cap and w1 != 0.0:
                locked[i] = False
            else:
                after[OMEGA + i] = 0.0
        elif cap > 0.0 and (w0 == 0.0 or w0 * w1 < 0.0 or w1 == 0.0):
            # The friction torque would reverse the wheel: it sticks instead.
            if w0 * w1 <= 0.0:
                after[OMEGA + i] = 0.0
                locked[i] = True


@_compiled
def _rk4_substep(x, h: float, p, tire, road, inputs, locked, brake_sign, y, slopes, corners, scratch) -> None:
    """One classic RK4 sub-step of length ``h`` from ``x`` (modified in place only by a new lock)
    into ``y``, with the brake logic around it; ``slopes`` (5 × N_STATES), ``corners`` and
    ``scratch`` are work space."""
    k1, k2, k3, k4, stage = slopes[0], slopes[1], slopes[2], slopes[3], slopes[4]
    # Coulomb friction is discontinuous at ω = 0: the brake's direction is frozen at the
    # sub-step's start, and a braked wheel that the first-stage slope would stop within the
    # sub-step is locked now (otherwise RK4's stages straddle zero and can hold ω on a spurious
    # "chattering" value).
    for i in range(4):
        w = x[OMEGA + i]
        brake_sign[i] = 1.0 if w > 0.0 else (-1.0 if w < 0.0 else 0.0)
    derivative(x, p, tire, road, inputs, locked, brake_sign, k1, corners)
    relock = False
    for i in range(4):
        w = x[OMEGA + i]
        stops = w * (w + h * k1[OMEGA + i]) <= 0.0
        if not locked[i] and inputs[I_BRAKE + i] > 0.0 and w != 0.0 and stops:
            x[OMEGA + i] = 0.0
            locked[i] = True
            brake_sign[i] = 0.0
            relock = True
    if relock:
        derivative(x, p, tire, road, inputs, locked, brake_sign, k1, corners)
    # The brake torque at the sub-step's start decides whether a locked wheel breaks free: the
    # later stages see a wheel already turning, whose tire force (stiff in slip near standstill)
    # can mask a drive torque far above what the brake holds.
    half = 0.5 * h
    for j in range(N_STATES):
        stage[j] = x[j] + half * k1[j]
    derivative(stage, p, tire, road, inputs, locked, brake_sign, k2, scratch)
    for j in range(N_STATES):
        stage[j] = x[j] + half * k2[j]
    derivative(stage, p, tire, road, inputs, locked, brake_sign, k3, scratch)
    for j in range(N_STATES):
        stage[j] = x[j] + h * k3[j]
    derivative(stage, p, tire, road, inputs, locked, brake_sign, k4, scratch)
    h6 = h / 6.0
    for j in range(N_STATES):
        y[j] = x[j] + h6 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    _update_locks(x, y, inputs, locked, corners[C_BRAKE])


@_compiled
def advance(x, n_sub: int, h: float, p, tire, road, inputs, locked, brake_sign):
    """The state after ``n_sub`` RK4 sub-steps of ``h`` [s] from ``x`` (not modified) with the
    ``inputs`` held; ``locked`` and ``brake_sign`` are updated in place."""
    current = x.copy()
    following = np.empty(N_STATES)
    slopes = np.empty((5, N_STATES))
    corners = np.empty((N_CORNER_OUTPUTS, 4))
    scratch = np.empty((N_CORNER_OUTPUTS, 4))
    for _ in range(n_sub):
        _rk4_substep(current, h, p, tire, road, inputs, locked, brake_sign, following, slopes, corners, scratch)
        current, following = following, current
    return current


@_compiled
def truth_signals(x, dx, p, road, signals) -> None:
    """What the sensors and the scoring need beside the state, into ``signals`` (``S_*``), from the
    state ``x`` and its derivative ``dx``.

    Specific force at the IMU (sprung COG): f = a − g in the vehicle frame, rotated into body axes,
    f_body = Rx(φ)ᵀ Ry(θ)ᵀ f_vehicle. Body angular rate: the vehicle frame's rate plus the body's own
    roll and pitch rates, in body axes. The frame is the road frame Rz(ψ) Ry(−grade) Rx(bank); its
    heading turns about the world vertical (a real road's curve), so with the yaw rate r about the
    road normal, ψ̇ = r / (cos bank cos grade), and the ZYX Euler-rate relation gives
        ωx = bank' + ψ̇ sin grade,  ωy = −grade' cos bank + ψ̇ sin bank cos grade,  ωz = grade' sin bank + r.
    """
    u, v, r = x[U], x[V], x[R_YAW]
    phi, theta = x[PHI], x[THETA]
    s = x[DIST]
    bank, bank_slope = profile_value_and_slope(road[0], road[1], s)
    grade, grade_slope = profile_value_and_slope(road[2], road[3], s)
    gx, gy, gz = _gravity(bank, grade, p[P_GRAVITY])
    ax = dx[U] - v * r
    ay = dx[V] + u * r
    fxv, fyv, fzv = ax - gx, ay - gy, dx[ZD] - gz
    cphi, sphi, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    f1x = cth * fxv - sth * fzv
    f1z = sth * fxv + cth * fzv
    signals[S_AX] = ax
    signals[S_AY] = ay
    signals[S_FX] = f1x
    signals[S_FY] = cphi * fyv + sphi * f1z
    signals[S_FZ] = -sphi * fyv + cphi * f1z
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
    signals[S_P] = w1x + x[PHID]
    signals[S_Q] = cphi * wvy + sphi * w1z
    signals[S_R] = -sphi * wvy + cphi * w1z
    signals[S_BANK] = bank
    signals[S_GRADE] = grade
    for i in range(4):
        if i % 2 == 0:
            mu, _ = profile_value_and_slope(road[4], road[5], s + p[P_CORNER_X + i])
        else:
            mu, _ = profile_value_and_slope(road[6], road[7], s + p[P_CORNER_X + i])
        signals[S_MU + i] = mu


@_compiled
def step(x, n_sub: int, h: float, p, tire, road, inputs, locked, brake_sign, dx, corners, signals):
    """One communication step in one call: ``advance``, then the derivative, corner outputs and
    truth signals at the new state (into ``dx``, ``corners``, ``signals``). Returns the new state."""
    y = advance(x, n_sub, h, p, tire, road, inputs, locked, brake_sign)
    derivative(y, p, tire, road, inputs, locked, brake_sign, dx, corners)
    truth_signals(y, dx, p, road, signals)
    return y
