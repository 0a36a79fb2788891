"""Maneuver driver: steering profiles, PI speed tracking, brake events and launch.

The driver is a robot: it reads the plant's true speed (and, for path keeping, the true heading
and lateral position) and produces the steering-wheel angle and per-wheel drive and brake torques.

Steering profiles (steering-wheel angle δ_sw, positive left), starting at ``steer_start_s``:

- ``straight``: δ_sw = 0 (plus path keeping, if enabled)
- ``step``: δ_sw ramps to A over ``steer_ramp_s`` and holds
- ``sine``: slalom, δ_sw = A sin(2π f (t - t0)) for ``steer_cycles`` periods
- ``double_lane_change``: one full sine period of A, a hold of ``steer_dwell_s`` straight, and one
  full period of -A: out to the next lane and back, as in an ISO 3888-1 test driven open loop
- ``table``: δ_sw piecewise linear in time from ``steer_table`` ("t:δ, ...", [s:rad]): a road's
  curves driven open loop (a continuous drive)

Path keeping (``path_gain_rad_per_m`` > 0) adds δ_sw += -ratio (k_y y + k_ψ ψ) so that a straight
run on a banked road stays in its lane.

Speed: the target speed is piecewise linear in time (``speed_profile`` "t:v, ..."). A PI controller
with feedforward of the target's slope produces a total wheel torque

    T = m R (dv_ref/dt) + kp (v_ref - v) + ki ∫ (v_ref - v) dt

which goes to the driven wheels (``drive_front_share``: 0 RWD, 1 FWD, between AWD) when positive
and to the brakes (``brake_front_share``) when negative. Brake events ("t0:t1:T_front:T_rear, ...",
torque per wheel) override the controller: drive torque zero, brakes at the given torques, the
integrator frozen. A launch profile ("t:T, ...", total drive torque) overrides the controller while
it lasts (not limited by ``max_drive_torque_n_m``). Traction control (``traction_control_slip`` > 0,
off in the catalogue; on in the drawn worlds, as on every car with ESC): a driven wheel's drive
torque — the controller's or a launch profile's — is cut as its slip passes the limit; it needs the
true wheel speeds. Below 0.3 m/s with a zero target the car is
held with the parking torque. Drive and brake torques follow their commands through first-order
lags (motor and brake-pressure dynamics), so no torque steps into the tires.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehicle_common.checks import check_ranges

from .road import Profile

__all__ = ["DriverParameters", "ManeuverDriver", "DriverCommand", "STEERING_PROFILES"]

STEERING_PROFILES = ("straight", "step", "sine", "double_lane_change", "table")


@dataclass(frozen=True)
class DriverParameters:
    """A maneuver as data (all torques at the wheel, N m)."""

    steering_profile: str = "straight"
    steer_amplitude_rad: float = 0.0  # steering-wheel angle amplitude
    steer_frequency_hz: float = 0.5
    steer_start_s: float = 0.0
    steer_cycles: float = 3.0
    steer_ramp_s: float = 0.3
    steer_dwell_s: float = 0.5
    steer_table: str = "0:0"  # "t:δ, ..." [s:rad], the ``table`` profile
    steering_ratio: float = 16.0
    path_gain_rad_per_m: float = 0.0  # road-wheel angle per metre of lateral offset
    heading_gain: float = 0.0  # road-wheel angle per rad of heading error
    speed_profile: str = "0:0"  # "t:v, ..." [s:m/s]
    kp_n_m_per_m_s: float = 3000.0
    ki_n_m_per_m: float = 800.0
    vehicle_mass_kg: float = 1900.0  # for the feedforward
    wheel_radius_m: float = 0.351
    drive_front_share: float = 0.5
    brake_front_share: float = 0.65
    max_drive_torque_n_m: float = 1200.0  # per wheel
    max_brake_torque_n_m: float = 3000.0  # per wheel
    brake_events: str = ""  # "t0:t1:front:rear, ..." torque per wheel
    launch_profile: str = ""  # "t:T, ..." total drive torque, open loop while it lasts
    hold_torque_n_m: float = 1500.0  # per wheel, parking hold
    drive_lag_s: float = 0.05  # first-order lag of the drive torque (motor/driveline)
    traction_control_slip: float = 0.0  # drive slip above which the drive torque is cut (0: off)
    brake_lag_s: float = 0.08  # first-order lag of the brake torque (pressure build-up)

    def __post_init__(self) -> None:
        if self.steering_profile not in STEERING_PROFILES:
            raise ValueError(f"steering_profile={self.steering_profile!r} must be one of {STEERING_PROFILES}")
        ranges = (
            ("steer_amplitude_rad", -12.0, 12.0), ("steer_frequency_hz", 0.01, 5.0),
            ("steer_start_s", 0.0, 1e5), ("steer_cycles", 0.0, 1000.0), ("steer_ramp_s", 0.0, 10.0),
            ("steer_dwell_s", 0.0, 100.0), ("steering_ratio", 1.0, 50.0),
            ("path_gain_rad_per_m", 0.0, 1.0), ("heading_gain", 0.0, 10.0),
            ("kp_n_m_per_m_s", 0.0, 1e5), ("ki_n_m_per_m", 0.0, 1e5), ("vehicle_mass_kg", 100.0, 20000.0),
            ("wheel_radius_m", 0.15, 1.0), ("drive_front_share", 0.0, 1.0), ("brake_front_share", 0.0, 1.0),
            ("max_drive_torque_n_m", 0.0, 2e4), ("max_brake_torque_n_m", 0.0, 2e4), ("hold_torque_n_m", 0.0, 2e4),
            ("drive_lag_s", 0.0, 2.0), ("brake_lag_s", 0.0, 2.0), ("traction_control_slip", 0.0, 1.0),
        )
        check_ranges(self, ranges, "driver parameter")
        self.speed()  # parse now: a malformed profile fails at initialisation
        self.steer_table_profile()
        self.events()
        self.launch()

    def speed(self) -> Profile:
        return Profile.parse(self.speed_profile, "speed_profile")

    def steer_table_profile(self) -> Profile:
        return Profile.parse(self.steer_table, "steer_table")

    def launch(self) -> Profile | None:
        return Profile.parse(self.launch_profile, "launch_profile") if self.launch_profile.strip() else None

    def events(self) -> tuple[tuple[float, float, float, float], ...]:
        out = []
        for item in self.brake_events.replace(";", ",").split(","):
            if not item.strip():
                continue
            parts = item.split(":")
            try:
                t0, t1, front, rear = (float(v) for v in parts)
            except ValueError:
                raise ValueError(f"brake_events: cannot parse {item.strip()!r}; expected t0:t1:front:rear") from None
            if not (t1 > t0 and front >= 0 and rear >= 0):
                raise ValueError(f"brake_events: {item.strip()!r} needs t1 > t0 and torques ≥ 0")
            out.append((t0, t1, front, rear))
        return tuple(out)


@dataclass
class DriverCommand:
    steering_wheel_angle: float = 0.0
    drive_torque: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    brake_torque: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)


class ManeuverDriver:
    """``reset()``, then ``step(t, dt, speed, heading, lateral_position)`` once per step."""

    def __init__(self, params: DriverParameters) -> None:
        self.params = params
        self._speed_profile = params.speed()
        self._steer_table = params.steer_table_profile()
        self._launch = params.launch()
        self._events = params.events()
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0
        self.command = DriverCommand()
        self._drive = [0.0] * 4
        self._brake = [0.0] * 4

    def steering(self, t: float, heading: float = 0.0, lateral_position: float = 0.0) -> float:
        """Steering-wheel angle [rad] at time ``t``."""
        p = self.params
        tau = t - p.steer_start_s
        amp = p.steer_amplitude_rad
        delta = 0.0
        if tau > 0.0:
            period = 1.0 / p.steer_frequency_hz
            if p.steering_profile == "step":
                delta = amp * min(1.0, tau / p.steer_ramp_s) if p.steer_ramp_s > 0 else amp
            elif p.steering_profile == "sine":
                if tau < p.steer_cycles * period:
                    delta = amp * math.sin(2.0 * math.pi * tau / period)
            elif p.steering_profile == "table":
                delta = self._steer_table(t)
            elif p.steering_profile == "double_lane_change":
                if tau < period:
                    delta = amp * math.sin(2.0 * math.pi * tau / period)
                elif period + p.steer_dwell_s <= tau < 2.0 * period + p.steer_dwell_s:
                    delta = -amp * math.sin(2.0 * math.pi * (tau - period - p.steer_dwell_s) / period)
        keep = p.path_gain_rad_per_m * lateral_position + p.heading_gain * heading
        return delta - p.steering_ratio * keep

    def step(
        self, t: float, dt: float, speed: float, heading: float = 0.0, lateral_position: float = 0.0,
        wheel_speeds: tuple[float, float, float, float] | None = None,
    ) -> DriverCommand:
        """Command for the step starting at ``t`` [s] given the true ``speed`` [m/s] (and, for the
        traction control, the true ``wheel_speeds`` [rad/s])."""
        p = self.params
        for name, value in (("t", t), ("dt", dt), ("vx", speed), ("yaw_angle", heading),
                            ("lateral_position", lateral_position)):
            if not math.isfinite(value):
                raise ValueError(f"non-finite driver input {name}={value!r}")
        steer = self.steering(t, heading, lateral_position)
        front = p.drive_front_share
        drive = [0.0] * 4
        brake = [0.0] * 4
        event = next((e for e in self._events if e[0] <= t < e[1]), None)
        v_ref, slope = self._speed_profile.value_and_slope(t)
        if event is not None:
            brake = [event[2], event[2], event[3], event[3]]
        elif self._launch is not None and t <= self._launch.distances_m[-1]:
            total = max(0.0, self._launch(t))
            drive = self._split_drive(total, front, cap=math.inf)  # open loop: the profile is the limit
            # Traction control cuts a launch as it cuts the controller's torque: M7's 860 N·m launch
            # on ice, meant for the SUV's four wheels, spun a 2WD car's driven wheels past 600 rad/s
            # (1680 rad/s on the compact car), beyond any wheel-speed sensor's range.
            if p.traction_control_slip > 0.0 and wheel_speeds is not None:
                drive = self._traction_control(drive, speed, wheel_speeds)
            self.integral = 0.0
        elif v_ref <= 0.0 and speed < 0.3:
            brake = [p.hold_torque_n_m] * 4
            self.integral = 0.0
        else:
            error = v_ref - speed
            feedforward = p.vehicle_mass_kg * p.wheel_radius_m * slope
            total = feedforward + p.kp_n_m_per_m_s * error + p.ki_n_m_per_m * self.integral
            saturated_drive = total > 4.0 * p.max_drive_torque_n_m and error > 0
            saturated_brake = total < -4.0 * p.max_brake_torque_n_m and error < 0
            if not (saturated_drive or saturated_brake):
                self.integral += error * dt  # anti-windup: no integration while saturated
            if total >= 0.0:
                drive = self._split_drive(total, front)
                if p.traction_control_slip > 0.0 and wheel_speeds is not None:
                    drive = self._traction_control(drive, speed, wheel_speeds)
            else:
                b = -total
                bf = min(p.max_brake_torque_n_m, b * p.brake_front_share / 2.0)
                br = min(p.max_brake_torque_n_m, b * (1.0 - p.brake_front_share) / 2.0)
                brake = [bf, bf, br, br]
        # Actuator lags: torques build up like motor current and brake pressure do.
        a_drive = dt / (p.drive_lag_s + dt)
        a_brake = dt / (p.brake_lag_s + dt)
        for i in range(4):
            self._drive[i] += a_drive * (drive[i] - self._drive[i])
            self._brake[i] += a_brake * (brake[i] - self._brake[i])
        self.command = DriverCommand(steer, tuple(self._drive), tuple(self._brake))
        return self.command

    def _traction_control(self, drive: list[float], speed: float, wheel_speeds) -> list[float]:
        """Cut a wheel's drive torque as its slip (R ω − v) / max(v, 1 m/s) passes
        ``traction_control_slip``: to nothing at twice that slip (the drive lag smooths the cut)."""
        limit = self.params.traction_control_slip
        radius = self.params.wheel_radius_m
        reference = max(abs(speed), 1.0)
        out = list(drive)
        for i in range(4):
            slip = (radius * wheel_speeds[i] - speed) / reference
            if out[i] > 0.0 and slip > limit:
                out[i] *= max(0.0, 1.0 - (slip - limit) / limit)
        return out

    def _split_drive(self, total: float, front: float, cap: float | None = None) -> list[float]:
        cap = self.params.max_drive_torque_n_m if cap is None else cap
        tf = min(cap, total * front / 2.0)
        tr = min(cap, total * (1.0 - front) / 2.0)
        return [tf, tf, tr, tr]
