"""The 14-DOF plant: the ground truth the estimator is scored against.

``VehicleModel`` holds the state and steps it; the equations of motion, the tire, tread and
brake logic and the RK4 integrator are the compiled kernels of ``dynamics`` (its docstring gives
the equations). Deliberate simplifications (each is an error source the estimator must live with,
as on a real car): no camber or steering compliance; the inertial coupling of body roll/pitch
accelerations into the in-plane equations is dropped; the inertial (centripetal) terms of the road
frame's own rotation over a changing bank or grade are dropped (the gyro still sees that rotation).

Rolling radius and resistance: wheel i rolls on R_i = R (1 + offset_i) − c_R (F_z,i − F_z,static,i) / k_t
(``rolling_radius_*``) and resists with M_rr = (f0 + f2 v_x²) F_z R_i tanh(ω R_i / v_s).

Integration: classic RK4 with fixed sub-steps (at most ``max_substep_s``) inside each
communication step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import dynamics as dyn
from .dynamics import (
    C_BRAKE,
    C_FX_TIRE,
    C_FY_TIRE,
    C_FZ,
    C_KAPPA,
    C_RADIUS,
    C_TAN_ALPHA,
    DEFL_X,
    DEFL_Y,
    DIST,
    N_STATES,
    OMEGA,
    P_MASS,
    P_ROLLING_RADIUS,
    P_TIRE_STATIC,
    PHI,
    PHID,
    POS_X,
    POS_Y,
    PSI,
    R_YAW,
    S_AX,
    S_AY,
    S_BANK,
    S_FX,
    S_FZ,
    S_GRADE,
    S_MU,
    S_P,
    S_R,
    THETA,
    THETAD,
    WHEEL_ANGLE,
    ZD,
    ZU,
    ZUD,
    U,
    V,
    Z,
)
from .parameters import SUV_EQUINOX, WHEELS, Payload, VehicleParameters
from .road import Road
from .tire import cornering_stiffness, peak_friction


def solve_linear(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``x`` with ``a @ x = b`` for a small dense ``a``: Gaussian elimination with partial pivoting
    in scalar IEEE arithmetic.

    Not ``np.linalg.solve``: LAPACK's result depends on the BLAS kernel the process picked at start
    (OpenBLAS chooses one per CPU, overridable by ``OPENBLAS_CORETYPE``), so two processes on one
    machine (a Python host and a C host with another environment) started the plant from
    equilibria that differed in the last bits. Scalar arithmetic gives the same bits everywhere.
    Raises ``np.linalg.LinAlgError`` for a singular ``a``.
    """
    n = len(b)
    rows = [[float(v) for v in a[i]] + [float(b[i])] for i in range(n)]
    for col in range(n):
        pivot = max(range(col, n), key=lambda r: abs(rows[r][col]))
        if rows[pivot][col] == 0.0:
            raise np.linalg.LinAlgError("singular matrix")
        rows[col], rows[pivot] = rows[pivot], rows[col]
        head = rows[col]
        for r in range(col + 1, n):
            factor = rows[r][col] / head[col]
            if factor != 0.0:
                row = rows[r]
                for c in range(col, n + 1):
                    row[c] -= factor * head[c]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        row = rows[i]
        total = row[n]
        for c in range(i + 1, n):
            total -= row[c] * x[c]
        x[i] = total / row[i]
    return np.array(x)

__all__ = ["VehicleModel", "VehicleInputs", "VehicleTruth", "LoadChange", "STATE_NAMES", "warm_up"]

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


@dataclass
class VehicleTruth:
    """Ground truth after a step, plus what the sensors need."""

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
    cornering_stiffness: tuple = (0.0, 0.0)  # front, rear axle at the static load [N/rad]
    peak_friction: float = 1.0  # tire-road peak μ: the wheels' mean of road μ × the tire's peak at static load
    specific_force: tuple = (0.0, 0.0, 0.0)  # at the sprung-mass COG, body axes [m/s²]
    angular_rate: tuple = (0.0, 0.0, 0.0)  # body axes p, q, r [rad/s]
    ax: float = 0.0  # kinematic acceleration in the vehicle frame [m/s²]
    ay: float = 0.0
    distance: float = 0.0
    heading: float = 0.0
    position_x: float = 0.0
    position_y: float = 0.0




@dataclass(frozen=True)
class LoadChange:
    """People or luggage getting in or out: from ``time_s`` [s] on, the car carries ``payload``
    (meant for a stop; the plant applies it whatever the car is doing)."""

    time_s: float
    payload: Payload

    def __post_init__(self) -> None:
        if not (math.isfinite(self.time_s) and self.time_s >= 0.0):
            raise ValueError(f"load_change_time_s={self.time_s!r} must be finite and >= 0")


class VehicleModel:
    """The 14-DOF plant: ``reset()``, then ``step(inputs, dt)`` once per communication step.

    ``state`` is the state vector (``STATE_NAMES``), ``locked`` the brake's stiction per wheel."""

    def __init__(
        self,
        params: VehicleParameters,
        road: Road | None = None,
        payload: Payload | None = None,
        max_substep_s: float = 2.5e-3,
        initial_speed_m_s: float = 0.0,
        load_change: LoadChange | None = None,
    ) -> None:
        if not (1e-4 <= max_substep_s <= 0.01):
            raise ValueError(f"max_substep_s={max_substep_s!r} outside allowed range [0.0001, 0.01]")
        if not (math.isfinite(initial_speed_m_s) and 0.0 <= initial_speed_m_s <= 70.0):
            raise ValueError(f"initial_speed_m_s={initial_speed_m_s!r} outside allowed range [0, 70]")
        self.empty = params
        self.initial_payload = payload or Payload()
        self.payload = self.initial_payload
        self.load_change = load_change
        self.params = params.with_payload(self.payload)
        self.road = road or Road()
        self.max_substep_s = max_substep_s
        self.initial_speed_m_s = initial_speed_m_s
        self._p = dyn.derived_parameters(self.params, self.empty)
        self._tire = self.params.tire.packed
        self._road = dyn.road_arrays(self.road)
        self._inputs = np.zeros(dyn.N_INPUTS)
        self._dx = np.zeros(N_STATES)
        self._corners = np.zeros((dyn.N_CORNER_OUTPUTS, 4))
        self._signals = np.zeros(dyn.N_SIGNALS)
        self._brake_sign = np.zeros(4)  # direction of the brake torque, frozen per sub-step
        self.locked = np.zeros(4, dtype=np.bool_)
        self.reset()

    def set_payload(self, payload: Payload) -> None:
        """Change the load now (people getting in at a stop): mass, COG and inertias of the loaded
        car change; the state is kept, so the body settles on its springs to the new load."""
        self.payload = payload
        self.params = self.empty.with_payload(payload)
        self._p = dyn.derived_parameters(self.params, self.empty)
        # The truth's static-load tire values follow the new load (a car at rest with it).
        at_rest = VehicleModel(self.empty, self.road, payload, self.max_substep_s)
        self._set_static_tire_truth(at_rest._corners[C_FZ].tolist())

    @property
    def m_total(self) -> float:
        """Mass of the loaded car [kg]."""
        return float(self._p[P_MASS])

    @property
    def tire_static(self) -> tuple[float, ...]:
        """Static tire loads of the empty car on a level road [N] (fl, fr, rl, rr)."""
        return tuple(self._p[P_TIRE_STATIC:P_TIRE_STATIC + 4].tolist())

    def reset(self) -> None:
        """Put the car at rest (or rolling at ``initial_speed_m_s``) in static equilibrium."""
        if self.payload is not self.initial_payload:
            self.payload = self.initial_payload
            self.params = self.empty.with_payload(self.payload)
            self._p = dyn.derived_parameters(self.params, self.empty)
        self._load_changed = False
        x = np.zeros(N_STATES)
        x[U] = self.initial_speed_m_s
        x[OMEGA:OMEGA + 4] = self.initial_speed_m_s / self._p[P_ROLLING_RADIUS:P_ROLLING_RADIUS + 4]
        self.time = 0.0
        # Solve the rest position with the wheels held; the first step's inputs decide whether
        # the car then stays (brakes on) or starts to roll.
        self.inputs = VehicleInputs(brake_torque=(1e6,) * 4)
        self.state = self._static_equilibrium(x)
        self.inputs = VehicleInputs()
        self._set_inputs(self.inputs)
        self._evaluate(self.state)
        dyn.truth_signals(self.state, self._dx, self._p, self._road, self._signals)
        self._set_static_tire_truth(self._corners[C_FZ].tolist())  # at rest (or rolling steadily)
        self.truth = self._make_truth()

    def _set_static_tire_truth(self, static: list[float]) -> None:
        """Axle cornering stiffness and peak friction at the static wheel loads ``static`` [N]."""
        tire = self.params.tire
        self._cornering_stiffness = (cornering_stiffness(static[0], tire) + cornering_stiffness(static[1], tire),
                                     cornering_stiffness(static[2], tire) + cornering_stiffness(static[3], tire))
        self._tire_peak = [0.25 * peak_friction(fz, tire) for fz in static]  # per wheel, weighted for the mean

    def _set_inputs(self, inputs: VehicleInputs) -> None:
        dyn.pack_inputs(inputs.steering_wheel_angle, inputs.drive_torque, inputs.brake_torque, self._inputs)

    def _evaluate(self, x: np.ndarray) -> np.ndarray:
        """The derivative at ``x`` (into ``self._dx``, side outputs into ``self._corners``)."""
        dyn.derivative(x, self._p, self._tire, self._road, self._inputs, self.locked, self._brake_sign,
                       self._dx, self._corners)
        return self._dx

    def _static_equilibrium(self, x: np.ndarray) -> np.ndarray:
        """Solve for heave, roll, pitch, unsprung positions and tread deflections at rest.

        Newton iteration on the accelerations with a finite-difference Jacobian; the tread
        deflections are common to the four tires (a parked car's tires share the load in
        proportion to their stiffness, which is nearly equal).
        """
        moving = x[U] != 0.0
        vertical = [Z, PHI, THETA, ZU, ZU + 1, ZU + 2, ZU + 3]
        residual_index = [ZD, PHID, THETAD, ZUD, ZUD + 1, ZUD + 2, ZUD + 3]
        if not moving:
            residual_index += [U, V]
        unknowns = len(residual_index)
        self.locked[:] = not moving
        self._brake_sign[:] = 0.0
        self._set_inputs(self.inputs)

        def apply(q: np.ndarray) -> np.ndarray:
            y = x.copy()
            y[vertical] = q[:7]
            if not moving:
                y[DEFL_X:DEFL_X + 4] = q[7]
                y[DEFL_Y:DEFL_Y + 4] = q[8]
            return y

        def residual(q: np.ndarray) -> np.ndarray:
            return self._evaluate(apply(q))[residual_index]

        q = np.zeros(unknowns)
        step = 1e-6
        for _ in range(20):
            f0 = residual(q)
            if np.max(np.abs(f0)) < 1e-9:
                break
            jacobian = np.empty((unknowns, unknowns))
            for j in range(unknowns):
                qj = q.copy()
                qj[j] += step
                jacobian[:, j] = (residual(qj) - f0) / step
            q = q + solve_linear(jacobian, -f0)
        return apply(q)

    def step(self, inputs: VehicleInputs, dt: float) -> VehicleTruth:
        """Advance by one communication step ``dt`` [s] with ``inputs`` held; return the truth."""
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"step size dt={dt!r} must be finite and positive")
        inputs.check()
        self.inputs = inputs
        self._set_inputs(inputs)
        n_sub = max(1, math.ceil(dt / self.max_substep_s - 1e-9))
        locked, brake_sign = self.locked.copy(), self._brake_sign.copy()
        x = dyn.step(self.state, n_sub, dt / n_sub, self._p, self._tire, self._road, self._inputs,
                     locked, brake_sign, self._dx, self._corners, self._signals)
        if not np.isfinite(x).all():
            raise FloatingPointError(f"plant state became non-finite at t={self.time + dt:.4f} s")
        self.state, self.locked, self._brake_sign = x, locked, brake_sign
        self.time += dt
        change = self.load_change
        if change is not None and not self._load_changed and self.time >= change.time_s - 1e-9:
            self._load_changed = True
            self.set_payload(change.payload)
        self.truth = self._make_truth()
        return self.truth

    def _make_truth(self) -> VehicleTruth:
        """The truth at ``state``, from the derivative, corner outputs and signals the kernels left."""
        x = self.state.tolist()
        corners = self._corners.tolist()
        sig = self._signals.tolist()
        brake = corners[C_BRAKE]
        drive = self.inputs.drive_torque
        return VehicleTruth(
            vx=x[U], vy=x[V], yaw_rate=x[R_YAW], roll=x[PHI], pitch=x[THETA],
            fx=tuple(corners[C_FX_TIRE]), fy=tuple(corners[C_FY_TIRE]), fz=tuple(corners[C_FZ]),
            mass=self.m_total, road_bank=sig[S_BANK], road_grade=sig[S_GRADE], mu=tuple(sig[S_MU:S_MU + 4]),
            omega=tuple(x[OMEGA:OMEGA + 4]), wheel_angle=tuple(x[WHEEL_ANGLE:WHEEL_ANGLE + 4]),
            wheel_torque=(drive[0] + brake[0], drive[1] + brake[1], drive[2] + brake[2], drive[3] + brake[3]),
            wheel_locked=tuple(self.locked.tolist()),
            rolling_radius=tuple(corners[C_RADIUS]), long_slip=tuple(corners[C_KAPPA]),
            slip_angle=tuple(math.atan(t) for t in corners[C_TAN_ALPHA]),
            specific_force=tuple(sig[S_FX:S_FZ + 1]), angular_rate=tuple(sig[S_P:S_R + 1]),
            cornering_stiffness=self._cornering_stiffness,
            peak_friction=sum(p * mu for p, mu in zip(self._tire_peak, sig[S_MU:S_MU + 4])),
            ax=sig[S_AX], ay=sig[S_AY],
            distance=x[DIST], heading=x[PSI], position_x=x[POS_X], position_y=x[POS_Y],
        )


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel of ``dynamics`` with the argument types
    the plant uses: by building a plant and stepping it once, so the types are the model's own."""
    VehicleModel(SUV_EQUINOX, initial_speed_m_s=1.0).step(VehicleInputs(), 1e-3)
