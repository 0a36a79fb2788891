"""Linear single-track model run beside the estimator: the stand-in for a faulty yaw rate or a_y
(not in the thesis).

With the yaw-rate gyro or the lateral accelerometer faulty, the kinematic lateral velocity
v̇_y = a_y − ψ̇ v_x has lost one of its two terms, and the composition's algebraic substitutes
(ψ̇ ≈ a_y / v_x, a_y ≈ ψ̇ v_x) make v̇_y ≡ 0: v̂_y holds while the car swings through a slalom
(±0.7 m/s in M3). The single-track model predicts the motion from the steering instead:

    α_f = δ − (v_y + l_f ψ̇) / v_x,        α_r = −(v_y − l_r ψ̇) / v_x
    F_yf = C_f α_f,  F_yr = C_r α_r        (each clipped at μ̂ × the axle's load)
    v̇_y = (F_yf + F_yr) / m − ψ̇ v_x,      ψ̈ = (l_f F_yf − l_r F_yr) / I_z

with C_f, C_r the identified axle stiffnesses (``cornering_stiffness``) or, until they are,
``stiffness_per_load_per_rad`` × the axle's static load. While the sensors are sound the model is
pulled to them (a Luenberger correction: ψ̇ towards the gyro at ``yaw_gain_per_s``; v_y so that
its a_y matches the accelerometer at ``lateral_gain_per_s``), so its state is the car's when a
fault begins. The composition then uses the model's *change* since the fault began on top of the
last sound values (``delta_since_onset``), which cancels the model's own bias.
"""

from __future__ import annotations

from dataclasses import dataclass

from vehicle_common.checks import check_ranges

from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["SingleTrackGains", "SingleTrackReference"]


@dataclass(frozen=True)
class SingleTrackGains:
    stiffness_per_load_per_rad: float = 12.0  # C / (axle load) before the identification is valid
    yaw_gain_per_s: float = 20.0
    lateral_gain_per_s: float = 5.0
    min_speed_m_s: float = 3.0  # below it the model is reset to the measurements

    RANGES = (("stiffness_per_load_per_rad", 0.1, 200.0), ("yaw_gain_per_s", 0.0, 1e3),
              ("lateral_gain_per_s", 0.0, 1e3), ("min_speed_m_s", 0.1, 100.0))

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "single-track reference gain")


class SingleTrackReference:
    """``reset()``, then ``step(...)`` once per sample; ``vy``, ``yaw_rate`` the model's state."""

    def __init__(self, vehicle: VehicleModelParameters, gains: SingleTrackGains | None = None) -> None:
        self.vehicle = vehicle
        self.gains = gains or SingleTrackGains()
        v = vehicle
        weight = v.mass_kg * GRAVITY_M_S2
        self.load_front = weight * v.cog_to_rear_axle_m / v.wheelbase_m
        self.load_rear = weight * v.cog_to_front_axle_m / v.wheelbase_m
        self.reset()

    def reset(self) -> None:
        self.vy = 0.0
        self.yaw_rate = 0.0
        self.onset: tuple[float, float] | None = None  # (vy, yaw_rate) of the model when a fault began

    def step(self, delta: float, vx: float, yaw_rate: float, ay: float, sound: tuple[bool, bool], mass: float,
             tires: tuple[tuple[float, float] | None, float], dt: float) -> None:
        """Advance with the road-wheel angle [rad], v̂_x [m/s], the yaw rate [rad/s] and road-plane
        a_y [m/s²] with their soundness (yaw rate, a_y), the mass [kg], the tires as identified
        ((C_f, C_r) [N/rad] or None, the road friction estimate), and correct towards the sound
        measurements."""
        yaw_ok, ay_ok = sound
        stiffness, mu = tires
        g = self.gains
        v = self.vehicle
        if vx < g.min_speed_m_s:
            self.vy, self.yaw_rate = 0.0, yaw_rate if yaw_ok else 0.0
            return
        if stiffness is None:
            c_front = g.stiffness_per_load_per_rad * self.load_front
            c_rear = g.stiffness_per_load_per_rad * self.load_rear
        else:
            c_front, c_rear = stiffness
        lf, lr = v.cog_to_front_axle_m, v.cog_to_rear_axle_m
        vy, r = self.vy, self.yaw_rate
        force_front = c_front * (delta - (vy + lf * r) / vx)
        force_rear = -c_rear * (vy - lr * r) / vx
        limit_front, limit_rear = mu * self.load_front, mu * self.load_rear
        force_front = max(-limit_front, min(limit_front, force_front))
        force_rear = max(-limit_rear, min(limit_rear, force_rear))
        ay_model = (force_front + force_rear) / mass
        vy_dot = ay_model - r * vx
        r_dot = (lf * force_front - lr * force_rear) / v.yaw_inertia_kg_m2
        vy += dt * vy_dot
        r += dt * r_dot
        if yaw_ok:
            r += min(1.0, dt * g.yaw_gain_per_s) * (yaw_rate - r)
        if ay_ok:
            # ∂a_y/∂v_y = −(C_f + C_r) / (m v_x): move v_y so that the model's a_y approaches the measured.
            sensitivity = (c_front + c_rear) / (mass * vx)
            vy -= min(1.0, dt * g.lateral_gain_per_s) * (ay - ay_model) / sensitivity
        bound = vx  # |v_y| ≤ v_x: a 45° side slip is beyond any state this model describes
        self.vy = max(-bound, min(bound, vy))
        self.yaw_rate = max(-5.0, min(5.0, r))

    @property
    def fault_onset_known(self) -> bool:
        """A fault's onset has been marked (``mark_onset`` or the first faulty ``delta_since_onset``)."""
        return self.onset is not None

    def mark_onset(self, vy: float, yaw_rate: float) -> None:
        """The current fault began when the model's state was (``vy`` [m/s], ``yaw_rate`` [rad/s]):
        its change is counted from there (a fault found after it began)."""
        self.onset = (vy, yaw_rate)

    def delta_since_onset(self, faulty: bool) -> tuple[float, float]:
        """(Δv_y, Δψ̇) of the model since the current fault began (0, 0 while none is)."""
        if not faulty:
            self.onset = None
            return 0.0, 0.0
        if self.onset is None:
            self.onset = (self.vy, self.yaw_rate)
        return self.vy - self.onset[0], self.yaw_rate - self.onset[1]
