"""Road friction coefficient μ from force utilisation at saturation (the
thesis's "future work", section 6.2).

A tire cannot transmit more than μ F_z, so each wheel's utilisation

    u_i = √(F_x,i² + F_y,i²) / F_z,i                     (force estimates of the other blocks)

is a lower bound on μ at every instant, and equals μ when the tire is at its peak. The block
reports μ only when it sees a tire at (or beyond) its peak, which needs evidence that does not
come from the forces themselves:

- **Longitudinal**: wheel i's slip ratio κ_i = (V_x,COG,i − v̂_x) / v̂_x (the wheel speed at the
  COG, ``longitudinal_velocity_kf.wheel_speeds_at_cog``) beyond ``slip_saturation`` in the
  direction of its force (a driven wheel spinning up, a braked wheel locking). The rolling-radius
  spread of real tires (±1.5 %) and the data-sheet radius error (±2 %) stay well below it. Then
  μ_i = u_i of that wheel (the longitudinal force observer's F_x comes from the wheel's own spin
  dynamics, so it is the force the road gives, not the torque asked for). A driven wheel spinning
  beyond ``max_slip`` (on ice) transmits the road's sliding friction, which lies below the peak by
  the tire's fall to sliding: μ is taken as the middle of [u, u / (1 − ``spin_fall``)] with that
  interval's uniform spread in its σ (``brush_model_std``). A braked wheel locked says nothing: its
  F_x estimate is the brake torque.
- **Lateral** (per axle): the linear single-track relation of ``cornering_stiffness``,
  δ − L ψ̇ / v_x = F_y,f / C_f − F_y,r / C_r, fails when one axle saturates: its slip grows
  beyond F_y / C. The excess e = (δ − L ψ̇ / v_x) − (F_y,f / C_f − F_y,r / C_r), high-passed like
  the stiffness regression (a steering offset and a yaw-gyro bias are constants in it), above
  ``lateral_excess_rad`` with the sign of F_y,f says the front axle is past its linear range
  (understeer); with the opposite sign, the rear (oversteer). Once the stiffnesses are identified
  (relative 1σ s), an excess beyond (``lateral_excess_share`` + ``lateral_excess_sigmas`` s) of
  the axle's linear slip F / C counts as well (at least ``lateral_excess_min_rad``): on a low-μ
  road a tire at 85 % of its limit needs 0.005 rad more slip than its linear stiffness says, which
  only the identified stiffness can tell from a stiffness error. The axle's force utilisation at that
  moment, |ΣF_y| / ΣF_z, is a sample of μ, corrected for the part of the peak the axle has not yet
  reached at that excess by the brush model (Pacejka, *Tire and Vehicle Dynamics*, section 3.2.2):
  with z = C α the linear force, F = z − z²/(3 μ F_z) + z³/(27 μ² F_z²) for z < 3 μ F_z, so given
  F and α = F / C + e, μ F_z solves a quadratic in w = 1 / (μ F_z):

      (z³/27) w² − (z²/3) w + (z − F) = 0,   w = [z²/3 − √(z⁴/9 − 4 (z³/27)(z − F))] / (2 z³/27).

**Curvature** (``tire_curvature``, identified by ``cornering_stiffness`` beside the stiffness):
the slip the axles need beyond their linear stiffness as they bend towards the peak gives μ
before any tire reaches it, with a σ from that fit. It is the estimate while its σ is smaller
than that of what it replaces (the saturation evidence while valid, else the prior's
``prior_std``), at least the largest utilisation seen; it counts as evidence while an axle was last at
``curvature_informative_share`` of the curvature's μ within ``valid_hold_s``.

The estimate follows the saturation samples through a low-pass (``estimate_filter_s``); ``valid``
holds while the last saturation sample is younger than ``valid_hold_s`` (a road can change while
nothing tests it: an old estimate is reported, but not as valid). Before any saturation the
output is ``prior``, raised to the largest utilisation seen (a lower bound can only raise it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from vehicle_common.checks import check_ranges

from .filters import HighPass, LowPass, relaxation_lag

__all__ = ["RoadFrictionGains", "RoadFrictionEstimator", "TireEvidence", "brush_friction"]


@dataclass(frozen=True)
class TireEvidence:
    """What the cornering identification tells the friction block."""

    stiffness: tuple[float, float] | None = None  # (C_f, C_r) [N/rad] once identified (valid), else None
    stiffness_relative_std: float = math.inf  # their relative 1σ (the larger)
    curvature_mu: float = 1.0  # μ from the tires' curvature (``tire_curvature``)
    curvature_relative_std: float = math.inf  # its relative 1σ
    curvature_utilisation: float = 0.0  # the larger axle's |F_y| / F_z this step


NO_TIRE_EVIDENCE = TireEvidence()


@dataclass(frozen=True)
class RoadFrictionGains:
    enabled: bool = True
    prior: float = 1.0  # μ reported before any evidence (a dry road)
    utilisation_filter_s: float = 0.05  # low-pass of each wheel's utilisation (force-estimate noise)
    min_load_n: float = 300.0  # a wheel lighter than this (lifted) says nothing
    min_speed_m_s: float = 2.0
    slip_saturation: float = 0.12  # |κ| beyond it (in the force's direction) the tire is past its peak
    min_slip_speed_m_s: float = 0.5  # and |V_x,COG,i − v̂_x| beyond it (v̂_x lags at a launch)
    # Beyond it a braked wheel is locked: its F_x estimate is the brake torque, not the road's force,
    # and says nothing about μ (a driven wheel beyond it is spinning: ``spin_fall``).
    max_slip: float = 0.6
    # A driven wheel spinning beyond ``max_slip`` transmits the road's sliding friction (its F_x
    # estimate is the torque less the wheel's own angular acceleration): a sample of μ from below,
    # the peak within [u, u / (1 − spin_fall)] (the fall from the peak to sliding friction)
    spin_fall: float = 0.2
    lock_slip_rate: float = 2.0  # [1/s] a braked wheel's slip growing faster than this is locking
    lock_hold_s: float = 0.3  # and its F_x is not the road's for this long after
    persist_s: float = 0.05  # the saturation evidence must hold this long (a transient is not a peak)
    min_force_utilisation: float = 0.03  # |F_x| / F_z below it the slip is not the road's doing
    lateral_excess_rad: float = 0.02  # axle slip beyond the linear model's (module docstring)
    # or, with an identified stiffness of relative σ s, beyond (share + sigmas s) of the linear slip
    # F / C (the part of the slip a low-μ road's tire needs beyond the linear one, which the
    # absolute threshold would only see near the peak of a dry road)
    lateral_excess_share: float = 0.2
    lateral_excess_sigmas: float = 1.0
    lateral_excess_min_rad: float = 0.004  # and at least this (the slip difference's own noise)
    lateral_min_speed_m_s: float = 5.0
    lateral_highpass_s: float = 2.0
    # A lateral sample only near the axle's force peak: utilisation ≥ this share of its peak-hold
    # (which decays at ``lateral_peak_decay_per_s``): a force reversing in a slalom lags its slip.
    lateral_peak_share: float = 0.85
    lateral_peak_decay_per_s: float = 0.5
    relaxation_length_m: float = 0.5  # the forces lag the slip by σ / v_x (as in the stiffness block)
    # C / F_z of an axle while the cornering stiffness is not identified (a typical passenger tire)
    fallback_stiffness_per_load_per_rad: float = 15.0
    # μ falls with load (about 10 % per 100 % of load, typical of passenger tires): a sample at
    # load F_z is referred to the static load W by u / (1 − k (F_z / W − 1)).
    load_sensitivity: float = 0.1
    max_brush_correction: float = 1.25  # the brush model's μ F_z / F at most this (its shape is not the tire's)
    combined_share: float = 0.1  # axle |F_x| / F_z above it: the axle saturates in combined slip
    estimate_filter_s: float = 0.3
    # The samples' scatter assumed before they have shown theirs (``sample_spread`` starts here at
    # the first saturation and follows the samples' squared deviations): one sample is no proof.
    initial_sample_spread: float = 0.3
    valid_hold_s: float = 3.0
    upper_limit: float = 2.0
    # the curvature's μ counts as evidence while an axle's utilisation was last at this share of
    # its μ within ``valid_hold_s`` (below it the fit has nothing new to say of the road)
    curvature_informative_share: float = 0.5

    RANGES = (
        ("prior", 0.05, 2.0), ("utilisation_filter_s", 1e-3, 5.0), ("min_load_n", 0.0, 1e5),
        ("min_speed_m_s", 0.1, 50.0), ("slip_saturation", 0.01, 1.0), ("min_slip_speed_m_s", 0.0, 10.0),
        ("max_slip", 0.05, 1.0), ("spin_fall", 0.0, 0.9), ("lock_slip_rate", 0.0, 1e3),
        ("lock_hold_s", 0.0, 10.0), ("persist_s", 0.0, 5.0), ("min_force_utilisation", 0.0, 1.0),
        ("lateral_excess_rad", 1e-3, 0.5), ("lateral_excess_share", 0.0, 10.0), ("lateral_excess_sigmas", 0.0, 10.0),
        ("lateral_excess_min_rad", 0.0, 0.5), ("lateral_min_speed_m_s", 0.5, 70.0), ("lateral_highpass_s", 0.05, 100.0),
        ("lateral_peak_share", 0.0, 1.0), ("lateral_peak_decay_per_s", 0.0, 100.0),
        ("relaxation_length_m", 0.0, 5.0), ("fallback_stiffness_per_load_per_rad", 1.0, 100.0),
        ("load_sensitivity", 0.0, 0.5), ("max_brush_correction", 1.0, 3.0),
        ("combined_share", 0.0, 1.0), ("estimate_filter_s", 1e-3, 10.0), ("initial_sample_spread", 0.0, 2.0),
        ("valid_hold_s", 0.0, 1000.0),
        ("upper_limit", 0.1, 5.0), ("curvature_informative_share", 0.0, 1.0),
    )

    def __post_init__(self) -> None:
        check_ranges(self, self.RANGES, "road-friction gain")


def brush_friction(force: float, linear_force: float) -> float:
    """μ F_z [N] of a brush-model tire giving ``force`` where the linear tire gives ``linear_force``
    (z = C α), from the quadratic of the module docstring; ``force`` when the tire is linear
    (F ≥ z: no saturation seen) and 2/3… of z's sliding limit z / 3 when F is beyond the model."""
    z, f = abs(linear_force), abs(force)
    if z <= f or z <= 0.0:
        return f
    a, b, c = z**3 / 27.0, -(z**2) / 3.0, z - f
    disc = b * b - 4.0 * a * c
    if disc <= 0.0:  # F below the model's smallest value for this z: fully sliding, μ F_z = z / 3
        return z / 3.0
    w = (-b - math.sqrt(disc)) / (2.0 * a)  # the root with z < 3 μ F_z (the adhesion branch)
    return 1.0 / w if w > 0.0 else f


class RoadFrictionEstimator:
    """``reset()``, then ``step(...)`` each sample; ``mu``, ``valid`` and ``lower_bound``."""

    def __init__(self, wheelbase_m: float, static_loads_n: tuple[float, float, float, float],
                 gains: RoadFrictionGains | None = None, prior_std: float = 0.3) -> None:
        self.wheelbase_m = wheelbase_m
        self.prior_std = prior_std  # 1σ of ``prior`` (what the curvature's μ must beat without saturation)
        self.static_loads_n = static_loads_n  # fl, fr, rl, rr on a level road [N]
        self.gains = g = gains or RoadFrictionGains()
        self._utilisation = [LowPass(1.0 / (2.0 * math.pi * g.utilisation_filter_s)) for _ in range(4)]
        self._estimate = LowPass(1.0 / (2.0 * math.pi * g.estimate_filter_s))
        self._highpass = [HighPass(g.lateral_highpass_s) for _ in range(3)]
        self._spread = LowPass(1.0 / (2.0 * math.pi * g.estimate_filter_s))  # of (sample − μ̂)²
        self._width = LowPass(1.0 / (2.0 * math.pi * g.estimate_filter_s))  # of the samples' model widths
        self.reset()

    def reset(self) -> None:
        for f in self._utilisation:
            f.reset(0.0)
        for highpass in self._highpass:
            highpass.reset()
        self._estimate.reset(self.gains.prior)
        self._spread.reset(0.0)
        self._width.reset(0.0)
        self.identified = False
        self.since_evidence = math.inf
        self.lower_bound = 0.0
        self.lagged_slip = 0.0
        self.axle_peak = [0.0, 0.0]  # peak-hold of each axle's lateral utilisation
        self.wheel_persist = [0.0] * 4  # how long each wheel's slip has shown saturation
        self._last_kappa = [0.0] * 4
        self.lock_age = [math.inf] * 4  # since each wheel was last locking [s]
        self.axle_persist = [0.0, 0.0]  # how long each axle's slip excess has
        self.mu = self.gains.prior
        self.valid = False
        self.source = ""  # what the last sample came from: "longitudinal", "spinning", "front", "rear"
        self.sample: float | None = None  # this step's saturation sample of μ, if any
        self.curvature_age_s = math.inf  # since an axle was last at ``curvature_informative_share``
        self.from_curvature = False  # the estimate is the curvature's (module docstring)
        self.saturation_mu = self.gains.prior  # the saturation evidence's estimate (or the prior)
        self.curvature_std = 0.0  # 1σ of μ̂ while it is the curvature's (``from_curvature``)

    def step(self, forces: tuple[Sequence[float], Sequence[float], Sequence[float]], wheel_cog: Sequence[float],
             vx: float, delta: float, yaw_rate: float, tires: TireEvidence | None,
             usable: Sequence[bool], dt: float) -> float:
        """μ̂ from the force estimates (F_x, F_y, F_z, each fl, fr, rl, rr) [N], the wheels' COG
        speeds [m/s], v̂_x, the road-wheel angle, the yaw rate, what the cornering identification
        says (``TireEvidence``: the identified stiffnesses — while there are none,
        ``fallback_stiffness_per_load_per_rad`` × the axle load stands in — and the curvature's μ),
        and which wheels have valid inputs."""
        tires = tires or NO_TIRE_EVIDENCE
        self.mu = self._saturation_step(forces, wheel_cog, vx, delta, yaw_rate, tires, usable, dt)
        self._take_curvature(tires, dt)
        return self.mu

    def _take_curvature(self, tires: TireEvidence, dt: float) -> None:
        """The curvature's μ as the estimate while it says more than the saturation evidence."""
        g = self.gains
        # (the share of the curvature's own μ: on a slippery road an axle never reaches a share of the prior's)
        informative = tires.curvature_utilisation >= g.curvature_informative_share * max(tires.curvature_mu, 0.05)
        self.curvature_age_s = 0.0 if informative else self.curvature_age_s + dt
        std = tires.curvature_relative_std * tires.curvature_mu
        # what it would replace: the saturation evidence while it is valid, else the prior
        replaced_std = math.hypot(self.brush_model_std, self.sample_spread) if self.valid else self.prior_std
        self.from_curvature = (g.enabled and self.curvature_age_s <= g.valid_hold_s and std < replaced_std)
        if self.from_curvature:
            self.mu = min(max(tires.curvature_mu, self.lower_bound), g.upper_limit)
            self.curvature_std = std
            self.valid = True

    def _saturation_step(self, forces: tuple[Sequence[float], Sequence[float], Sequence[float]],
                         wheel_cog: Sequence[float], vx: float, delta: float, yaw_rate: float, tires: TireEvidence,
                         usable: Sequence[bool], dt: float) -> float:
        """μ̂ from the tires at their peak (module docstring)."""
        fx, fy, fz = forces
        g = self.gains
        if not g.enabled:
            return self.saturation_mu
        sample = None
        utilisation = [0.0] * 4
        k, min_load, static, filters = g.load_sensitivity, g.min_load_n, self.static_loads_n, self._utilisation
        for i in range(4):
            load = fz[i]
            u = math.hypot(fx[i], fy[i]) / load if load > min_load else 0.0
            # referred to the static load
            utilisation[i] = filters[i].step(u, dt) / max(0.5, 1.0 - k * (load / static[i] - 1.0))
        speed = abs(vx)
        moving = speed >= g.min_speed_m_s
        kappas = [(wheel_cog[i] - vx) / speed if moving else 0.0 for i in range(4)]
        # A braked wheel whose slip runs away (locking: its F_x estimate, the brake torque less a
        # lagging J ω̇ / R, is not the road's force) for ``lock_hold_s`` after: neither a sample nor
        # part of the lower bound.
        for i in range(4):
            rate = (kappas[i] - self._last_kappa[i]) / dt if dt > 0.0 else 0.0
            if moving and (kappas[i] <= -g.max_slip
                           or (kappas[i] < -g.slip_saturation and rate < -g.lock_slip_rate)):
                self.lock_age[i] = 0.0
            else:
                self.lock_age[i] += dt
        self._last_kappa = kappas
        locking = [age < g.lock_hold_s for age in self.lock_age]
        # The lower bound: the largest utilisation of this saturation-free stretch (kept).
        bound = max((u for u, lock in zip(utilisation, locking) if not lock), default=0.0)
        self.lower_bound = max(self.lower_bound, min(bound, g.upper_limit))
        if moving:
            for i in range(4):
                if not usable[i] or fz[i] <= g.min_load_n or locking[i]:
                    self.wheel_persist[i] = 0.0
                    continue
                kappa = kappas[i]
                force_share = fx[i] / fz[i]
                slipping = (abs(kappa) > g.slip_saturation and abs(kappa) * speed > g.min_slip_speed_m_s
                            and kappa * force_share > 0.0 and abs(force_share) > g.min_force_utilisation)
                spinning = slipping and kappa >= g.max_slip  # driven, beyond the peak: sliding friction
                saturated = slipping and (abs(kappa) < g.max_slip or spinning)
                self.wheel_persist[i] = self.wheel_persist[i] + dt if saturated else 0.0
                if saturated and self.wheel_persist[i] >= g.persist_s:
                    # a spinning wheel's sliding friction: the peak's midpoint of [u, u / (1 − fall)]
                    mu_i = utilisation[i] * (1.0 + 0.5 * g.spin_fall / (1.0 - g.spin_fall)) if spinning \
                        else utilisation[i]
                    if sample is None or mu_i > sample:
                        sample = mu_i
                        self.source = "spinning" if spinning else "longitudinal"
        lateral = self._lateral_sample(fx, fy, fz, vx, delta, yaw_rate, tires, dt)
        if lateral is not None and (sample is None or lateral > sample):
            sample = lateral
        self.sample = sample
        if sample is not None:
            sample = min(sample, g.upper_limit)
            width = self._model_width(self.source)
            if not self.identified:
                self._estimate.reset(sample)
                self._spread.reset(g.initial_sample_spread ** 2)
                self._width.reset(width)
                self.identified = True
            deviation = sample - self._estimate.y
            self._spread.step(deviation * deviation, dt)
            self._width.step(width, dt)
            self.saturation_mu = self._estimate.step(sample, dt)
            self.since_evidence = 0.0
            self.lower_bound = 0.0  # a new stretch: the bound restarts from the saturation's μ
        else:
            self.since_evidence += dt
            base = self.saturation_mu if self.identified else g.prior
            self.saturation_mu = max(base, self.lower_bound)
            if self.lower_bound > self._estimate.y:
                self._estimate.reset(self.lower_bound)
        self.valid = self.since_evidence <= g.valid_hold_s
        return self.saturation_mu

    def _lateral_sample(self, fx, fy, fz, vx: float, delta: float, yaw_rate: float,
                        tires: TireEvidence, dt: float) -> float | None:
        """μ from the axle that has left its linear range (module docstring), or None."""
        g = self.gains
        if vx < g.lateral_min_speed_m_s:
            self.lagged_slip = 0.0
            for f in self._highpass:
                f.reset()
            return None
        stiffness = tires.stiffness
        if stiffness is None:
            per_load = g.fallback_stiffness_per_load_per_rad
            floor = max(2.0 * g.min_load_n, 1.0)  # an axle whose estimated load is ~0 (both wheels lifted)
            c_front, c_rear = per_load * max(fz[0] + fz[1], floor), per_load * max(fz[2] + fz[3], floor)
        else:
            c_front, c_rear = stiffness
        stiffness_relative_std = tires.stiffness_relative_std
        slip = delta - self.wheelbase_m * yaw_rate / vx  # α_f − α_r
        self.lagged_slip = relaxation_lag(self.lagged_slip, slip, vx, g.relaxation_length_m, dt)
        f_front, f_rear = fy[0] + fy[1], fy[2] + fy[3]
        y = self._highpass[0].step(self.lagged_slip, dt)
        front_slip = self._highpass[1].step(f_front / c_front, dt)
        rear_slip = self._highpass[2].step(f_rear / c_rear, dt)
        excess = y - (front_slip - rear_slip)
        load_front, load_rear = fz[0] + fz[1], fz[2] + fz[3]
        decay = g.lateral_peak_decay_per_s * dt
        use = [0.0, 0.0]
        for k, (force, load) in enumerate(((f_front, load_front), (f_rear, load_rear))):
            use[k] = abs(force) / load if load > 2.0 * g.min_load_n else 0.0
            self.axle_peak[k] = max(use[k], self.axle_peak[k] - decay)
        # beyond the absolute threshold, or (the stiffness identified) beyond a share of the
        # linear slip that a stiffness error of its σ cannot explain
        share = g.lateral_excess_share + g.lateral_excess_sigmas * stiffness_relative_std
        front_limit, rear_limit = g.lateral_excess_rad, g.lateral_excess_rad
        if stiffness is not None:
            least = g.lateral_excess_min_rad
            front_limit = max(least, min(front_limit, share * abs(f_front) / c_front))
            rear_limit = max(least, min(rear_limit, share * abs(f_rear) / c_rear))
        front_out = abs(excess) >= front_limit and excess * f_front > 0.0  # front needs more slip
        rear_out = abs(excess) >= rear_limit and excess * f_rear < 0.0 and not front_out  # rear slides
        self.axle_persist[0] = self.axle_persist[0] + dt if front_out else 0.0
        self.axle_persist[1] = self.axle_persist[1] + dt if rear_out else 0.0
        if not (front_out or rear_out):
            return None
        if front_out:
            axle, force, load, stiff = 0, f_front, load_front, c_front
        else:
            axle, force, load, stiff = 1, f_rear, load_rear, c_rear
        if (self.axle_persist[axle] < g.persist_s or load <= 2.0 * g.min_load_n
                or use[axle] < g.lateral_peak_share * self.axle_peak[axle]):
            return None
        self.source = ("front", "rear")[axle]
        first = 2 * axle
        longitudinal = fx[first] + fx[first + 1]
        # The axle's two wheels at their loads F_z,i (static W_i), each of μ (1 − k (F_z,i / W_i − 1)):
        # the axle's force at its limit is Σ μ_i F_z,i, so its utilisation is μ times the
        # load-weighted mean of (1 − k (F_z,i / W_i − 1)) — below μ when the load moves across.
        shift = sum(fz[i] * (fz[i] / self.static_loads_n[i] - 1.0) for i in (first, first + 1)) / load
        referred = max(0.5, 1.0 - g.load_sensitivity * shift)
        if abs(longitudinal) > g.combined_share * load:  # at its combined limit: μ is the force's share
            return math.hypot(force, longitudinal) / load / referred
        linear = force + stiff * math.copysign(abs(excess), force)  # z = C α with α = F / C + e
        correction = min(brush_friction(force, linear) / abs(force), g.max_brush_correction) if force else 1.0
        return correction * use[axle] / referred

    @property
    def sample_spread(self) -> float:
        """The saturation samples' RMS scatter about the estimate (their low-passed squared
        deviation, from ``initial_sample_spread`` at the first), 0 before the first."""
        return math.sqrt(self._spread.y)

    def _model_width(self, source: str) -> float:
        """The relative width of the interval a sample of ``source`` places the peak μ in: 0 for
        a wheel at its peak, the brush model's correction range for an axle's lateral excess,
        the fall from the peak to sliding friction for a spinning wheel."""
        g = self.gains
        if source == "spinning":
            return g.spin_fall / (1.0 - g.spin_fall)
        if source in ("front", "rear"):
            return g.max_brush_correction - 1.0
        return 0.0

    @property
    def model_width(self) -> float:
        """The relative width of the estimate's samples' intervals (``_model_width``), low-passed
        like the estimate."""
        return self._width.y

    @property
    def brush_model_std(self) -> float:
        """1σ of μ̂ from the models behind its samples (the brush model's shape, not the tire's;
        a spinning tire's fall from its peak): the peak uniform over each sample's interval,
        σ = μ w / √12 for the relative width w (``model_width``)."""
        return self._width.y * self.saturation_mu / math.sqrt(12.0)
