"""Vertical tire forces from the measured accelerations (thesis section 3.2.2, Eqs. 3-21…3-27).

The IMU's specific force (a_x, a_y, a_z in body axes, a_z ≈ +g at rest) is turned into
the road-plane frame with the estimated pitch θ (positive nose down) and roll φ (positive right
side down):

    f_x = a_x cos θ + a_z sin θ,        f_zθ = a_z cos θ − a_x sin θ               (pitch plane)
    f_y = a_y cos φ − f_zθ sin φ,       f_z = a_y sin φ + f_zθ cos φ               (roll plane)

Axle loads from the pitch plane (Eqs. 3-21, 3-22; with a_z of the conventions' sign):

    F_zf = m (L_r f_zθ − H f_x) / L,     F_zr = m (L_f f_zθ + H f_x) / L

and wheel loads from the roll plane of each axle, moments about the opposite contact point
(Eqs. 3-24…3-27; ISO y to the left, so a positive f_y loads the right wheels, and a positive roll
moves the COG to the right by H_RC sin φ):

    F_z,right = m_axle [ H f_y + f_z (e/2 + H_RC sin φ) ] / e
    F_z,left  = m_axle [−H f_y + f_z (e/2 − H_RC sin φ) ] / e

Deviation: the thesis's axle mass is m_v = F_z,axle / g (Eq. 3-23), which multiplies the axle
load by f_z/g a second time; m_axle = F_z,axle / f_z makes the four loads sum exactly to the
axle loads (ΣF_z = m f_z), as they must. Loads are bounded to [0, m f_z] (a lifted wheel has 0).

Deviation: a load changed at a stop moves the COG, which Eqs. 3-21…3-27 keep at the data sheet's
L_f, L_r. Its static moments, M_θ = K_θ θ₀ and M_φ = K_φ φ₀ from the body's static trim
(``roll_pitch_observer``, deviation 8: a payload W at x_p ahead of the COG pitches the body by
W x_p / K_θ), move load between the axles and across them, scaled with the gravity they come
from (f_zθ / g):

    ΔF_zf = −ΔF_zr = M_θ / L,     ΔF_z,right = −ΔF_z,left = s_axle M_φ / e_axle

with s_axle the axle's share of the static load (the roll stiffness's distribution is not on the
data sheet). Three passengers and their luggage in an SUV: the rear axle gains 2.3 kN of which
the data sheet's split gives 1.5 kN; with the moment 2.2–2.4 kN.
"""

from __future__ import annotations

import math

from .vehicle_data_sheet import GRAVITY_M_S2, VehicleModelParameters

__all__ = ["VerticalForceEstimator", "road_plane_specific_force"]


def road_plane_specific_force(ax: float, ay: float, az: float, roll: float, pitch: float
                              ) -> tuple[float, float, float, float]:
    """(f_x, f_y, f_z, f_zθ): body-axis specific force turned into the road plane."""
    cth, sth = math.cos(pitch), math.sin(pitch)
    cph, sph = math.cos(roll), math.sin(roll)
    fx = ax * cth + az * sth
    fz_pitch = az * cth - ax * sth
    fy = ay * cph - fz_pitch * sph
    fz = ay * sph + fz_pitch * cph
    return fx, fy, fz, fz_pitch


class VerticalForceEstimator:
    """Pure function of the step's inputs (no state): ``step`` returns F_z fl, fr, rl, rr [N]."""

    def __init__(self, vehicle: VehicleModelParameters) -> None:
        self.vehicle = vehicle
        self._axle_shares = vehicle.static_axle_shares  # s_axle of the trim's roll moment
        self.force = [0.0] * 4

    def reset(self) -> None:
        self.force = [0.0] * 4

    def step(self, ax: float, ay: float, az: float, roll: float, pitch: float, mass: float,
             trim_moments: tuple[float, float] = (0.0, 0.0)) -> list[float]:
        """F_z per wheel from the body-axis specific force [m/s²], the body angles [rad], the mass
        [kg] and the static trim's roll and pitch moments [N m] (deviation above)."""
        v = self.vehicle
        wheelbase = v.wheelbase_m
        h = v.cog_height_m
        h_rc = v.roll_arm_m
        fx, fy, fz, fz_pitch = road_plane_specific_force(ax, ay, az, roll, pitch)
        front = mass * (v.cog_to_rear_axle_m * fz_pitch - h * fx) / wheelbase  # Eq. 3-21
        rear = mass * (v.cog_to_front_axle_m * fz_pitch + h * fx) / wheelbase  # Eq. 3-22
        roll_moment, pitch_moment = trim_moments
        gravity_share = fz_pitch / GRAVITY_M_S2
        if pitch_moment:
            front += pitch_moment * gravity_share / wheelbase
            rear -= pitch_moment * gravity_share / wheelbase
        total = mass * fz
        # The roll-plane split scales the axle loads from f_zθ to f_z (the body's roll tilts it).
        scale = fz / fz_pitch if abs(fz_pitch) > 1e-6 else 0.0
        shift = h_rc * math.sin(roll)
        out = self.force
        for k, (axle, track) in enumerate(((front * scale, v.track_front_m), (rear * scale, v.track_rear_m))):
            m_axle = axle / fz if abs(fz) > 1e-6 else 0.0  # effective axle mass (Eq. 3-23, deviation)
            right = m_axle * (h * fy + fz * (0.5 * track + shift)) / track  # Eqs. 3-24, 3-26
            left = m_axle * (-h * fy + fz * (0.5 * track - shift)) / track  # Eqs. 3-25, 3-27
            if roll_moment:
                across = self._axle_shares[k] * roll_moment * gravity_share / track
                right, left = right + across, left - across
            upper = max(total, 0.0)
            out[2 * k] = min(max(left, 0.0), upper)
            out[2 * k + 1] = min(max(right, 0.0), upper)
        return list(out)
