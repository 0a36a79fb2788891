"""Body roll and pitch: a bank transition left to the road, and the pitch model's scale learnt from
the gyro (analytic 1-DOF bodies)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vehicle_estimator.roll_pitch_observer import (
    ROLL_GAINS,
    AxisInputs,
    BodyAngleGains,
    BodyAngleInputs,
    BodyAngleObserver,
    RollPitchObserver,
)
from vehicle_estimator.vehicle_data_sheet import GRAVITY_M_S2 as G
from vehicle_estimator.vehicle_data_sheet import VehicleModelParameters

VEHICLE = VehicleModelParameters()
DT = 0.005


class OneDofBody:
    """The body the observer's model describes (Eq. 3-3 with its gravity term), with its own
    stiffness: (I + m H²) θ̈ = −C θ̇ − (K − m g H) θ + sign m H a."""

    def __init__(self, stiffness: float, damping: float, inertia: float, arm: float, sign: float) -> None:
        self.stiffness, self.damping, self.inertia, self.arm, self.sign = stiffness, damping, inertia, arm, sign
        self.angle = self.rate = 0.0

    def step(self, accel: float, mass: float, dt: float) -> float:
        k_eff = self.stiffness - mass * G * self.arm
        moment = self.sign * mass * self.arm * accel
        accel_angle = (moment - self.damping * self.rate - k_eff * self.angle) / (self.inertia + mass * self.arm**2)
        self.rate += dt * accel_angle
        self.angle += dt * self.rate
        return self.rate


def _bank_transition(separate: bool) -> tuple[float, float]:
    """Driving straight from a 1.5° onto a 15° bank in 4 s: the roll gyro sees the road's 3.4°/s
    beside the body's rate, the lateral specific force grows by g sin(bank) and the body rolls by
    its model's response to it (1.2° on 15°). Returns the worst and the RMS roll error [deg]."""
    gains = replace(ROLL_GAINS, separate_road_rate=separate)
    observer = RollPitchObserver(VEHICLE, roll_gains=gains)
    v = VEHICLE
    body = OneDofBody(v.roll_stiffness_n_m_per_rad, v.roll_damping_n_m_s_per_rad, v.roll_inertia_kg_m2,
                      v.roll_arm_m, +1.0)
    start, end, seconds = math.radians(1.5), math.radians(15.0), 4.0
    bank_rate = (end - start) / seconds
    worst, squares, count = 0.0, 0.0, 0
    for k in range(int(12.0 / DT)):
        t = k * DT
        bank = start + bank_rate * min(max(t - 2.0, 0.0), seconds)
        frame_rate = bank_rate if 2.0 <= t < 2.0 + seconds else 0.0
        ay = G * math.sin(bank)
        body_rate = body.step(ay, v.mass_kg, DT)
        roll, _ = observer.step(BodyAngleInputs(frame_rate + body_rate, 0.0, 0.0, 0.0, ay, v.mass_kg,
                                                adapt_roll_bias=False), DT)
        error = math.degrees(roll - body.angle)
        worst = max(worst, abs(error))
        squares += error * error
        count += 1
    return worst, math.sqrt(squares / count)


def test_a_bank_transition_is_left_to_the_road():
    """With the road-rate separation over 1 s only the transition's first second reaches the body
    estimate (2.1° at worst, then the model takes it back); the thesis's observer integrates the
    whole transition into the body (3.4°) and needs seconds after it to let go."""
    separated_worst, separated_rms = _bank_transition(True)
    integrated_worst, integrated_rms = _bank_transition(False)
    assert separated_worst < 2.3 and integrated_worst > 3.0
    assert separated_rms < 0.7 * integrated_rms


def _accelerate_and_brake(sheet_stiffness_ratio: float, prior_std: float) -> tuple[float, tuple[float, float]]:
    """The body's pitch with a data sheet whose pitch stiffness is ``sheet_stiffness_ratio`` × the
    body's, through accelerations (+4 m/s²) and brakings (−6 m/s²) of 3 s each for 60 s. Returns
    the RMS pitch error over the last 20 s and the fitted scales (s⁺, s⁻)."""
    v = VEHICLE
    body = OneDofBody(v.pitch_stiffness_n_m_per_rad, v.pitch_damping_n_m_s_per_rad, v.pitch_inertia_kg_m2,
                      v.pitch_arm_m, -1.0)
    sheet = replace(v, pitch_stiffness_n_m_per_rad=v.pitch_stiffness_n_m_per_rad * sheet_stiffness_ratio)
    observer = RollPitchObserver(sheet, pitch_gains=BodyAngleGains(scale_prior_std=prior_std))
    squares, count = 0.0, 0
    for k in range(int(60.0 / DT)):
        t = k * DT
        phase = t % 12.0
        ax = 4.0 if 1.0 <= phase < 4.0 else (-6.0 if 7.0 <= phase < 10.0 else 0.0)
        rate = body.step(ax, v.mass_kg, DT)
        _, pitch = observer.step(BodyAngleInputs(0.0, rate, 0.0, ax, 0.0, v.mass_kg), DT)
        if t > 40.0:
            squares += (pitch - body.angle) ** 2
            count += 1
    return math.sqrt(squares / count), tuple(observer.pitch.scale_fit.theta)


def test_the_pitch_model_scale_is_learnt_from_the_gyro():
    """A data sheet 15 % too stiff: the model pitches 13 % too little; fitted on the gyro's
    integral, both scales come out near K_sheet / K = 1.15 and the pitch error falls to a fraction."""
    fixed_error, fixed_scales = _accelerate_and_brake(1.15, 0.0)
    learnt_error, learnt_scales = _accelerate_and_brake(1.15, 0.15)
    assert fixed_scales == (1.0, 1.0)
    assert learnt_scales == (pytest.approx(1.15, abs=0.05), pytest.approx(1.15, abs=0.05))
    assert learnt_error < 0.4 * fixed_error


def test_a_right_data_sheet_keeps_its_scale():
    error, scales = _accelerate_and_brake(1.0, 0.15)
    assert scales == (pytest.approx(1.0, abs=0.03), pytest.approx(1.0, abs=0.03))
    assert error < math.radians(0.02)





def test_roll_observer_rejects_gyro_bias_for_120_s():
    """Constant a_y, a 0.005 rad/s roll-rate bias: the error stays below 0.5° for 120 s."""
    obs = RollPitchObserver(VEHICLE)
    m, ay = VEHICLE.mass_kg, 3.0
    v = VEHICLE
    k_eff = v.roll_stiffness_n_m_per_rad - m * G * v.roll_arm_m
    true_roll = m * v.roll_arm_m * ay / k_eff  # the body's steady roll under this a_y
    rng = np.random.default_rng(1)
    worst = 0.0
    for k in range(int(120.0 / DT)):
        roll, _ = obs.step(BodyAngleInputs(0.005 + rng.normal(0, 0.002), rng.normal(0, 0.002), 0.0, 0.0,
                                           ay + rng.normal(0, 0.05), m), DT)
        if k * DT > 2.0:  # after the start-up transient of the filters
            worst = max(worst, abs(roll - true_roll))
    assert worst < math.radians(0.5)
    assert obs.roll.bias == pytest.approx(0.005, abs=0.001)  # the bias state found the gyro bias


@pytest.mark.parametrize("separate, worst_deg", [(True, 1.6), (False, None)])
def test_pitch_observer_leaves_a_road_ramp_to_the_road(separate, worst_deg):
    """Driving onto a 9° ramp in 2 s at constant speed: the pitch gyro sees the road's 0.079 rad/s,
    the specific force along the road grows by g sin(grade) (the body squats a little: the model
    rate, about 0.3°). With the road-rate separation (deviation 5) the estimate stays within that
    plus its dead band's error (0.02 rad/s / K1 ≈ 1.1°); the thesis's observer integrates the ramp
    into 3.7° of body pitch."""
    gains = BodyAngleGains(separate_road_rate=separate)
    obs = RollPitchObserver(VEHICLE, pitch_gains=gains)
    ramp_rate = math.radians(9.0) / 2.0
    worst = 0.0
    for k in range(int(4.0 / DT)):
        t = k * DT
        grade = ramp_rate * min(t, 2.0)
        q = -ramp_rate if t < 2.0 else 0.0  # nose up: negative pitch rate
        _, pitch = obs.step(BodyAngleInputs(0.0, q, 0.0, G * math.sin(grade), 0.0, VEHICLE.mass_kg), DT)
        worst = max(worst, abs(math.degrees(pitch)))
    if worst_deg is not None:
        assert worst < worst_deg
    else:
        assert worst > 3.0


def test_pitch_follows_acceleration_with_spec_sign():
    obs = RollPitchObserver(VEHICLE)
    for _ in range(int(5.0 / DT)):
        _, pitch = obs.step(BodyAngleInputs(0.0, 0.0, 0.0, 3.0, 0.0, VEHICLE.mass_kg), DT)
    assert pitch < 0.0  # accelerating pitches the nose up: negative


@pytest.mark.parametrize("fit", [True, False])
def test_the_roll_substitute_learns_the_body_it_stands_in_for(fit):
    """A body that rolls 0.8 × the data sheet's model (a stiffer car) in a 0.5 Hz slalom: with the
    gyro sound for 20 s the substitute's scale is fitted to the observer's angle, so that through a
    1 s gyro outage the angle follows the body, not the model (0.2 × the roll amplitude off)."""
    gains = replace(ROLL_GAINS, substitute_fit_forgetting=0.999 if fit else 1.0)
    v = VEHICLE
    args = (v.roll_stiffness_n_m_per_rad, v.roll_damping_n_m_s_per_rad, v.roll_inertia_kg_m2, v.roll_arm_m, 1.0)
    observer, body = BodyAngleObserver(gains, *args), BodyAngleObserver(gains, *args)
    m = v.mass_kg
    previous = 0.0
    errors = []
    for k in range(int(21.0 / DT)):
        ay = 5.0 * math.sin(2.0 * math.pi * 0.5 * k * DT)
        body.reference_angle(ay, m, DT)
        true_angle = 0.8 * body.model_angle
        rate = (true_angle - previous) / DT
        previous = true_angle
        outage = k * DT >= 20.0
        angle = observer.step(AxisInputs(0.0 if outage else rate, ay, m, rate_substituted=outage), DT)
        if outage:
            errors.append(abs(angle - true_angle))
    amplitude = 0.8 * m * v.roll_arm_m * 5.0 / (v.roll_stiffness_n_m_per_rad - m * G * v.roll_arm_m)
    if fit:
        assert observer.substitute_fit.theta[0] == pytest.approx(0.8, abs=0.05)
        assert max(errors) < 0.08 * amplitude
    else:
        assert max(errors) > 0.15 * amplitude
