"""Driver profiles and PI speed tracking; road profiles and gravity components."""

from __future__ import annotations

import math

import pytest

from vehicle_plant.driver import DriverParameters, ManeuverDriver
from vehicle_plant.road import Profile, Road, gravity_in_road_frame


def test_sine_and_double_lane_change_profiles():
    sine = ManeuverDriver(DriverParameters(steering_profile="sine", steer_amplitude_rad=2.0,
                                           steer_frequency_hz=0.5, steer_start_s=1.0, steer_cycles=2.0))
    assert sine.steering(0.5) == 0.0
    assert sine.steering(1.5) == pytest.approx(2.0)  # quarter period after the start
    assert sine.steering(2.5) == pytest.approx(-2.0)
    assert sine.steering(5.5) == 0.0  # after two cycles
    dlc = ManeuverDriver(DriverParameters(steering_profile="double_lane_change", steer_amplitude_rad=1.0,
                                          steer_frequency_hz=0.5, steer_start_s=0.0, steer_dwell_s=1.0))
    assert dlc.steering(0.5) == pytest.approx(1.0)
    assert dlc.steering(2.5) == 0.0  # dwell
    assert dlc.steering(3.5) == pytest.approx(-1.0)
    step = ManeuverDriver(DriverParameters(steering_profile="step", steer_amplitude_rad=0.5, steer_ramp_s=0.5))
    assert step.steering(0.25) == pytest.approx(0.25) and step.steering(3.0) == pytest.approx(0.5)


def test_pi_drives_below_target_brakes_above_and_splits_by_layout():
    rwd = ManeuverDriver(DriverParameters(speed_profile="0:10", drive_front_share=0.0, drive_lag_s=0.0,
                                          brake_lag_s=0.0))
    cmd = rwd.step(0.0, 0.005, speed=5.0)
    assert cmd.drive_torque[0] == 0.0 and cmd.drive_torque[2] > 0.0 and cmd.brake_torque == (0.0,) * 4
    rwd.reset()
    cmd = rwd.step(0.0, 0.005, speed=15.0)
    assert cmd.drive_torque == (0.0,) * 4 and cmd.brake_torque[0] > cmd.brake_torque[2] > 0.0


def test_brake_event_launch_and_hold():
    d = ManeuverDriver(DriverParameters(speed_profile="0:0, 1:0, 2:10", brake_events="5:6:1000:200",
                                        launch_profile="", drive_lag_s=0.0, brake_lag_s=0.0))
    assert d.step(0.0, 0.005, speed=0.0).brake_torque == (1500.0,) * 4  # parked hold
    assert d.step(5.5, 0.005, speed=8.0).brake_torque == (1000.0, 1000.0, 200.0, 200.0)
    launch = ManeuverDriver(DriverParameters(speed_profile="0:5", launch_profile="0:0, 1:800, 2:800",
                                             max_drive_torque_n_m=50.0, drive_lag_s=0.0))
    cmd = launch.step(1.5, 0.005, speed=0.0)
    assert sum(cmd.drive_torque) == pytest.approx(800.0)  # open loop, not capped by the PI limit


def test_actuator_lag_smooths_torque_steps():
    d = ManeuverDriver(DriverParameters(speed_profile="0:10", brake_lag_s=0.08))
    first = d.step(0.0, 0.005, speed=20.0).brake_torque[0]
    for k in range(1, 100):
        last = d.step(k * 0.005, 0.005, speed=20.0).brake_torque[0]
    assert 0.0 < first < 0.1 * last


@pytest.mark.parametrize("kwargs, name", [({"steering_profile": "zigzag"}, "steering_profile"),
                                          ({"brake_events": "5:4:100:0"}, "brake_events"),
                                          ({"drive_front_share": 2.0}, "drive_front_share")])
def test_invalid_driver_parameters_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        DriverParameters(**kwargs)


def test_profile_interpolates_and_holds_ends():
    p = Profile.parse("0:0, 10:1, 20:1")
    assert p(-5.0) == 0.0 and p(5.0) == pytest.approx(0.5) and p(100.0) == 1.0
    assert p.value_and_slope(5.0)[1] == pytest.approx(0.1)
    assert Profile.parse("0.4")(123.0) == 0.4
    with pytest.raises(ValueError, match="road_mu_profile"):
        Road.from_text(mu="0:1, 0:2")
    with pytest.raises(ValueError, match="mu"):
        Road.from_text(mu="5.0")


def test_gravity_components_follow_spec_signs():
    g = 9.80665
    gx, gy, gz = gravity_in_road_frame(0.0, math.atan(0.1), g)
    assert -gx == pytest.approx(0.976, abs=1e-3)  # uphill pulls back: accelerometer reads +0.976
    gx, gy, gz = gravity_in_road_frame(math.radians(5.0), 0.0, g)
    assert -gy == pytest.approx(0.855, abs=1e-3)  # left edge higher: pulls right, reads +0.855
    assert math.isclose(gx * gx + gy * gy + gz * gz, g * g)


def test_table_steering_profile_interpolates_and_names_a_bad_table():
    from vehicle_plant.driver import DriverParameters, ManeuverDriver

    driver = ManeuverDriver(DriverParameters(steering_profile="table", steer_table="0:0, 2:0.5, 4:-0.5"))
    assert driver.steering(1.0) == pytest.approx(0.25)
    assert driver.steering(3.0) == pytest.approx(0.0)
    assert driver.steering(10.0) == pytest.approx(-0.5)
    with pytest.raises(ValueError, match="steer_table"):
        DriverParameters(steering_profile="table", steer_table="0:0, x:1")


def test_traction_control_cuts_the_drive_of_a_spinning_wheel():
    from vehicle_plant.driver import DriverParameters, ManeuverDriver

    params = DriverParameters(speed_profile="0:10", traction_control_slip=0.15, wheel_radius_m=0.3,
                              drive_front_share=1.0, drive_lag_s=0.0)
    v = 5.0
    grip, half, spin = v / 0.3, 1.2 * v / 0.3, 1.4 * v / 0.3  # slip 0, 0.2, 0.4
    cmd = ManeuverDriver(params).step(0.0, 0.005, v, wheel_speeds=(grip, half, grip, grip))
    assert cmd.drive_torque[0] > 0.0 and cmd.drive_torque[1] == pytest.approx(cmd.drive_torque[0] * (1 - 0.05 / 0.15))
    cmd = ManeuverDriver(params).step(0.0, 0.005, v, wheel_speeds=(spin, grip, grip, grip))
    assert cmd.drive_torque[0] == 0.0 and cmd.drive_torque[1] > 0.0
    off = ManeuverDriver(DriverParameters(speed_profile="0:10", drive_front_share=1.0, drive_lag_s=0.0))
    assert off.step(0.0, 0.005, v, wheel_speeds=(spin, grip, grip, grip)).drive_torque[0] > 0.0  # off by default


def test_traction_control_cuts_a_launch_profile_too():
    """M7's open-loop launch (860 N·m on ice) went past the traction control: on a 2WD car the
    driven wheels reached 1680 rad/s, beyond the wheel-speed sensors' range, and the estimator
    rightly flagged them out of range on every such validation world."""
    from vehicle_plant.driver import DriverParameters, ManeuverDriver

    params = DriverParameters(speed_profile="0:10", launch_profile="0:860, 5:860", traction_control_slip=0.15,
                              wheel_radius_m=0.3, drive_front_share=1.0, drive_lag_s=0.0)
    v = 2.0
    grip, spin = v / 0.3, 1.5 * v / 0.3
    cmd = ManeuverDriver(params).step(1.0, 0.005, v, wheel_speeds=(spin, grip, grip, grip))
    assert cmd.drive_torque[0] == 0.0 and cmd.drive_torque[1] == pytest.approx(430.0)
    open_loop = ManeuverDriver(DriverParameters(speed_profile="0:10", launch_profile="0:860, 5:860",
                                                drive_front_share=1.0, drive_lag_s=0.0))
    assert open_loop.step(1.0, 0.005, v, wheel_speeds=(spin, grip, grip, grip)).drive_torque[0] == pytest.approx(430.0)


def test_a_catalogue_maneuver_on_a_two_wheel_drive_car_does_not_spin_its_wheels():
    """The SUV's launch torque on the compact car's two driven wheels: its traction control keeps
    the wheels near the car's speed (without it they reached 1035 rad/s on M1)."""
    import numpy as np

    from vehicle_plant.maneuvers import MANEUVERS, TRACTION_CONTROL_SLIP
    from vehicle_plant.simulation import run_maneuver

    m = MANEUVERS["M1"].on_vehicle("compact_corsa")
    assert m.driver.traction_control_slip == TRACTION_CONTROL_SLIP
    assert MANEUVERS["M7"].on_vehicle("suv_equinox").driver.traction_control_slip == 0.0  # its own car: as defined
    r = run_maneuver(m)
    wheels = np.column_stack([r[f"meas_omega_{w}"] for w in ("fl", "fr", "rl", "rr")])
    assert np.abs(wheels).max() < 80.0  # 15 m/s is 50 rad/s
    assert r["vx"].max() > 14.0  # and it still drives the maneuver
