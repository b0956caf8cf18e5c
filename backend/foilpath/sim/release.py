"""A whole drop from the release point: deployment, homing, energy management, and the
hand-off to terminal guidance (issue 30; docs/release.md).

Phases (:data:`PHASES`, the integer codes of the ``phase`` history)::

    0 deployment         the canopy opens (:func:`deployment`, closed form, not flown)
    1 homing             fly toward the energy-management point (:func:`em_point`)
    2 energy-management  a wind-aligned racetrack, figure-eight or S-turns about it
    3 terminal           Fowler & Rogers terminal guidance (the existing closed loop)
    4 flare              both brakes down near the ground

State and inputs of the release guidance (:class:`ReleaseGuide`): it reads the sensed
position, height and the wind estimate once a step and returns a desired yaw (rad) for
the MPC and a symmetric brake; the phase logic (surplus height, the exit test) runs once
a second (``ReleaseSettings.check_period_s``), so a step costs a few float operations.

Parameters are frozen dataclasses whose fields are declared settings
(:mod:`foilpath.declare`): :class:`ReleaseSettings` is the scenario's ``release_guidance``
block.  Nothing here imports pydantic or files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..declare import setting
from ..environment.terrain import Heightfield

__all__ = ["MAX_RELEASE_STEP_S", "PHASES", "PHASE_CODES", "Deployment", "ForecastError",
           "ReleasePoint", "ReleaseSettings", "ReleaseGuide", "crab_heading", "deployment",
           "em_point", "mean_wind_below", "perturbed_profile", "racetrack_waypoints",
           "release_step_multiple"]

PHASES = ("deployment", "homing", "energy-management", "terminal", "flare")
"""The flight phases in flight order; a phase's integer code is its index."""

PHASE_CODES = {p: i for i, p in enumerate(PHASES)}
"""Phase name → the integer of the ``phase`` history."""

G0 = 9.80665
"""Standard gravity, m/s²."""

SETTLE_S = 10.0
"""After opening, the release guidance decides by the forecast for this long, then by
the slow wind estimate (``WIND_FILTER_S``), s."""

WIND_FILTER_S = 10.0
"""Time constant of the slow wind estimate the release guidance learns from, s."""


@dataclass(frozen=True)
class ReleasePoint:
    """Where and how the load leaves the aircraft.

    Attributes
    ----------
    north_m, east_m : float
        Release point, m about the scenario's origin.
    altitude_m : float
        Release height above the target's ground, m.
    heading_rad : float
        The aircraft's track over the ground at exit, rad (clockwise from north).
    aircraft_speed_mps : float
        The aircraft's true airspeed at exit, m/s.
    opening_time_s : float
        Time from exit to a fully inflated canopy, s.
    """

    north_m: float
    east_m: float
    altitude_m: float
    heading_rad: float
    aircraft_speed_mps: float = 65.0
    opening_time_s: float = 4.0


MAX_RELEASE_STEP_S = 0.1
"""Longest loop step of the release phases, s: ``step_multiple`` × ``dt_s`` is cut to the
largest multiple of ``dt_s`` within it.  At 0.1 s every release-phase check (once a
second) and every GNSS (5 Hz) and heading (10 Hz) sample falls on a step; longer steps
were not measured."""


def release_step_multiple(step_multiple: int, dt_s: float) -> int:
    """The base steps per loop step in the release phases: ``step_multiple``
    (``ReleaseSettings``), at most ``MAX_RELEASE_STEP_S`` / ``dt_s`` (``dt_s`` in s), and at
    least 1."""
    cap = int(math.floor(MAX_RELEASE_STEP_S / dt_s + 1e-9))
    return max(1, min(int(step_multiple), cap))


@dataclass(frozen=True)
class ReleaseSettings:
    """The release phases (scenario block ``release_guidance``; docs/release.md).

    Attributes
    ----------
    opening_fall_speed_mps : float
        Terminal vertical speed of the load under the inflating canopy, v_t: during the
        opening the vertical speed grows from 0 as v_t tanh(g t / v_t) (a fall against
        quadratic drag), so the height lost in the opening time T is
        (v_t² / g) ln cosh(g T / v_t).
    opening_speed_time_fraction : float
        The horizontal airspeed decays from the aircraft's to the canopy's trim
        exponentially with time constant τ = this × the opening time (1/3: 95 % decayed
        when the canopy is open).
    decision_altitude_m : float
        Terminal guidance takes over at the latest at this height above the target's
        ground (the hand-off altitude of the embedded hand-off scenarios: 320 m on
        waimea-canyon-drop), m.
    try_altitude_m : float
        From this height down the exit test runs the terminal planner once every
        ``check_period_s``: the hand-off is the first state from which it returns a
        valid Bézier plan with a positive margin, m.
    check_period_s : float
        Period of the phase logic and of the exit test, s.
    em_radius_m : float
        The energy-management pattern stays inside this radius about its centre, m.
    em_pattern : str
        ``racetrack`` (legs along the wind), ``figure-eight`` (legs across the wind,
        crossing at the centre) or ``s-turns`` (±``s_turn_angle_deg`` about the bearing
        of the centre, alternating every ``s_turn_period_s``).
    s_turn_angle_deg : float
        Heading offset of the S-turns, deg.
    s_turn_period_s : float
        Time on each side of an S-turn, s.
    terrain_margin_m : float
        The pattern keeps this far above the terrain under it at the decision altitude, m.
    surplus_min_m : float
        Energy management is flown only with at least this much height over the glide
        to its centre plus the decision altitude; with less the flight goes straight to
        terminal guidance, m.
    high_wind_ratio : float
        With the wind (forecast or estimate) at or above this many V_ss the vehicle
        holds into the wind instead (1.05: ZhihaoZhang0618/parafoil_ws
        ``phase_manager.py``), and terminal guidance's high-wind approach takes over.
    step_multiple : int
        During homing and energy management the loop advances the plant, the wind, the
        sensors and the estimator by this many ``simulation.dt_s`` per step, but by no
        more than :data:`MAX_RELEASE_STEP_S` (0.1 s; :func:`release_step_multiple`).
        Measured on waimea-canyon-release in a steady wind, against the same drop
        stepped at dt_s all the way: at 5 × 0.02 s the energy-management entry moves
        0.06 m after 197 s of flight and the hand-off point 0.6 m after 265 s
        (docs/release.md, "Step size").  Terminal guidance always steps at ``dt_s``.
        Histories are sampled every ``history_every`` base steps that a step lands on
        (every 0.1 s at the defaults).
    """

    opening_fall_speed_mps: float = setting(25.0, unit="m/s", gt=1.0, le=80.0, disperse=True)
    opening_speed_time_fraction: float = setting(1.0 / 3.0, gt=0.01, le=2.0)
    decision_altitude_m: float = setting(320.0, unit="m", gt=20.0, le=5000.0, disperse=True)
    try_altitude_m: float = setting(360.0, unit="m", gt=20.0, le=5000.0, disperse=True)
    check_period_s: float = setting(1.0, unit="s", gt=0.0, le=10.0)
    em_radius_m: float = setting(250.0, unit="m", ge=50.0, le=5000.0, disperse=True)
    em_pattern: str = setting("racetrack", choices=("racetrack", "figure-eight", "s-turns"))
    s_turn_angle_deg: float = setting(60.0, unit="deg", gt=0.0, le=90.0)
    s_turn_period_s: float = setting(15.0, unit="s", gt=1.0, le=120.0)
    terrain_margin_m: float = setting(100.0, unit="m", ge=0.0, le=2000.0)
    surplus_min_m: float = setting(25.0, unit="m", ge=0.0, le=1000.0)
    high_wind_ratio: float = setting(1.05, gt=0.1, le=5.0)
    step_multiple: int = setting(5, ge=1, le=10)

    def __post_init__(self) -> None:
        if self.try_altitude_m < self.decision_altitude_m:
            raise ValueError("try_altitude_m must be at least decision_altitude_m")


@dataclass(frozen=True)
class ForecastError:
    """How the forecast the guidance believes differs from the wind flown (campaign
    dispersion; scenario block ``forecast_error``).

    Attributes
    ----------
    speed_factor : float
        The forecast's speeds are the base profile's times this.
    direction_offset_deg : float
        The forecast's from-directions are the base's plus this, deg (clockwise).
    height_shift_m : float
        The forecast's layers sit this much higher than the base's, m.
    """

    speed_factor: float = setting(1.0, ge=0.0, le=5.0, disperse=True)
    direction_offset_deg: float = setting(0.0, unit="deg", ge=-180.0, le=180.0, disperse=True)
    height_shift_m: float = setting(0.0, unit="m", ge=-5000.0, le=5000.0, disperse=True)

    @property
    def identity(self) -> bool:
        return (self.speed_factor == 1.0 and self.direction_offset_deg == 0.0
                and self.height_shift_m == 0.0)


class _ShiftedProfile:
    """A mean-wind profile with a forecast error applied (:func:`perturbed_profile`)."""

    __slots__ = ("base", "err", "c", "s", "w_up_mps")

    def __init__(self, base, err: ForecastError):
        self.base, self.err = base, err
        a = math.radians(err.direction_offset_deg)
        self.c, self.s = err.speed_factor * math.cos(a), err.speed_factor * math.sin(a)
        self.w_up_mps = float(getattr(base, "w_up_mps", 0.0))

    def at(self, altitude_m: float) -> tuple[float, float]:
        w_n, w_e = self.base.at(altitude_m - self.err.height_shift_m)
        # turning the from-direction clockwise by a turns the vector clockwise by a
        return self.c * w_n - self.s * w_e, self.s * w_n + self.c * w_e

    def to_json(self) -> dict:
        return {"kind": "forecast-error", "base": self.base.to_json(),
                "speed_factor": self.err.speed_factor,
                "direction_offset_deg": self.err.direction_offset_deg,
                "height_shift_m": self.err.height_shift_m}


def perturbed_profile(profile, err: ForecastError | None):
    """``profile`` (any mean wind with ``at(h)``) seen through the forecast error: speed
    × ``speed_factor``, from-direction + ``direction_offset_deg``, layers raised by
    ``height_shift_m`` (W'(h) = R(Δψ) f W(h − Δh)).  ``err`` None or the identity:
    ``profile`` itself."""
    if err is None or err.identity:
        return profile
    return _ShiftedProfile(profile, err)


@dataclass(frozen=True)
class Deployment:
    """The state when the canopy is open (:func:`deployment`).

    Attributes
    ----------
    north_m, east_m, altitude_m : float
        Position at full inflation, m.
    heading_rad : float
        The canopy's heading (the aircraft's track), rad.
    time_s : float
        The opening time, s (the flight's clock starts at exit).
    forward_throw_m : float
        Distance along the track through the air, m.
    drift_n_m, drift_e_m : float
        Displacement by the wind during the opening, m.
    height_loss_m : float
        Height lost while the canopy inflates, m.
    """

    north_m: float
    east_m: float
    altitude_m: float
    heading_rad: float
    time_s: float
    forward_throw_m: float
    drift_n_m: float
    drift_e_m: float
    height_loss_m: float


def deployment(rp: ReleasePoint, v_trim_mps: float, mean_wind,
               settings: ReleaseSettings = ReleaseSettings()) -> Deployment:
    """The opening, in closed form (docs/release.md, "Deployment").

    Horizontal airspeed along the track decays exponentially from the aircraft's V_a to
    the canopy's trim V_c (the CARP manuals' forward travel, AFI 11-231: exit speed times
    an exit time plus a deceleration constant DQ; here DQ is the integral of the decay):

        V(t) = V_c + (V_a − V_c) e^(−t/τ),   throw = V_c T + (V_a − V_c) τ (1 − e^(−T/τ)).

    Vertical: from level flight the load falls against quadratic drag with terminal
    speed v_t, v(t) = v_t tanh(g t / v_t), so the height lost (the CARP's VD) is

        VD = (v_t² / g) ln cosh(g T / v_t).

    The wind carries the load with the air: drift = W(h_mid) T, the mean wind at the
    middle of the height lost.

    Parameters
    ----------
    rp : ReleasePoint
    v_trim_mps : float
        The canopy's trim airspeed, m/s.
    mean_wind : object with ``at(h) -> (w_n, w_e)``
        The wind flown, m/s.
    settings : ReleaseSettings
    """
    T = rp.opening_time_s
    tau = settings.opening_speed_time_fraction * T if T > 0.0 else 1.0
    va, vc = rp.aircraft_speed_mps, v_trim_mps
    throw = vc * T + (va - vc) * tau * (1.0 - math.exp(-T / tau)) if T > 0.0 else 0.0
    vt = settings.opening_fall_speed_mps
    loss = (vt * vt / G0) * _log_cosh(G0 * T / vt)
    w_n, w_e = mean_wind.at(rp.altitude_m - 0.5 * loss)
    c, s = math.cos(rp.heading_rad), math.sin(rp.heading_rad)
    return Deployment(north_m=rp.north_m + throw * c + w_n * T,
                      east_m=rp.east_m + throw * s + w_e * T,
                      altitude_m=rp.altitude_m - loss, heading_rad=rp.heading_rad,
                      time_s=T, forward_throw_m=throw, drift_n_m=w_n * T,
                      drift_e_m=w_e * T, height_loss_m=loss)


def _log_cosh(x: float) -> float:
    """ln cosh x without overflow."""
    x = abs(x)
    return x + math.log1p(math.exp(-2.0 * x)) - math.log(2.0)


def mean_wind_below(profile, height_m: float, n: int = 17) -> tuple[float, float]:
    """Mean (w_n, w_e) of ``profile`` over heights 0..``height_m`` (uniform in height, so
    the mean over a descent at constant sink; trapezoid rule on ``n`` levels), m/s."""
    if not height_m > 0.0:
        w = profile.at(0.0)
        return float(w[0]), float(w[1])
    hs = np.linspace(0.0, height_m, n)
    w = np.array([profile.at(float(h)) for h in hs])
    return (float(np.trapezoid(w[:, 0], hs) / height_m),
            float(np.trapezoid(w[:, 1], hs) / height_m))


def crab_heading(course_rad: float, wind_ne, v_air: float) -> float:
    """Heading (rad) that makes the ground track ``course_rad`` in wind ``wind_ne`` at
    airspeed ``v_air``: ψ = χ − asin(W_⊥ / V) with W_⊥ the wind across the course
    (positive to the course's right); into the wind when |W_⊥| ≥ V."""
    w_n, w_e = wind_ne
    cross = -w_n * math.sin(course_rad) + w_e * math.cos(course_rad)
    if abs(cross) >= v_air:
        return math.atan2(-w_e, -w_n)
    return course_rad - math.asin(cross / v_air)


def em_point(target_ne, forecast, settings: ReleaseSettings, v_z_mps: float,
             terrain: Heightfield | None = None) -> tuple[tuple[float, float], float, str]:
    """The energy-management centre, its pattern radius and the rule's text.

    Rule (docs/release.md): upwind of the target by the forecast drift of the terminal
    phase, c = target − W̄ t_d with t_d = h_d / V_z and W̄ the forecast's mean wind from the
    ground to the decision altitude h_d.  From c, a vehicle that only floated with the
    air would come down on the target, so the terminal planner hands off with the target
    under it in the air frame and the whole glide of h_d to shape (the regime of the
    paper's hand-offs).  Over terrain the pattern must stay ``terrain_margin_m`` below
    h_d: the radius shrinks (to 100 m), then the centre moves toward the target, until
    the highest ground sampled under the pattern clears.
    """
    hd = settings.decision_altitude_m
    w = mean_wind_below(forecast, hd)
    t_d = hd / v_z_mps
    tn, te = float(target_ne[0]), float(target_ne[1])
    c0 = (tn - w[0] * t_d, te - w[1] * t_d)
    r0 = settings.em_radius_m
    text = (f"{math.hypot(w[0] * t_d, w[1] * t_d):.0f} m upwind of the target (forecast "
            f"drift {math.hypot(*w):.1f} m/s over {t_d:.0f} s below {hd:.0f} m)")
    if terrain is None or not np.any(terrain.heights_m):
        return c0, r0, text
    ceiling = hd - settings.terrain_margin_m
    ang = np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
    for f in np.linspace(1.0, 0.0, 11):
        c = (tn + f * (c0[0] - tn), te + f * (c0[1] - te))
        for r in (r0, 0.5 * (r0 + 100.0), 100.0):
            if r > r0:
                continue
            ok = True
            for rr in (0.0, 0.5 * r, r):
                hs = terrain.height(c[0] + rr * np.cos(ang), c[1] + rr * np.sin(ang))
                hs = np.where(np.isnan(hs), 0.0, hs)
                if float(np.max(hs)) > ceiling:
                    ok = False
                    break
            if ok:
                if f < 1.0 or r < r0:
                    text += (f"; moved to {f:.0%} of that and radius {r:.0f} m to clear the "
                             f"terrain by {settings.terrain_margin_m:.0f} m")
                return c, r, text
    return (tn, te), 100.0, text + "; no clear pattern found: over the target"


def racetrack_waypoints(centre, wind_ne, radius_m: float, pattern: str) -> tuple:
    """The two turn points of the pattern (each ((n, e), axis unit vector)).

    ``racetrack``: on the wind axis, ±(R − r_turn) from the centre (legs up and down the
    wind); ``figure-eight``: on the cross-wind axis (legs across the wind, each crossing
    the centre).  Calm air: north-south."""
    w = math.hypot(*wind_ne)
    u = (-wind_ne[0] / w, -wind_ne[1] / w) if w > 0.1 else (1.0, 0.0)  # upwind
    if pattern == "figure-eight":
        u = (-u[1], u[0])
    d = max(radius_m - 40.0, 0.5 * radius_m)
    c = centre
    return ((c[0] + d * u[0], c[1] + d * u[1]), u), ((c[0] - d * u[0], c[1] - d * u[1]),
                                                       (-u[0], -u[1]))


class ReleaseGuide:
    """The release phases' guidance of one flight (module docstring).

    Parameters
    ----------
    settings : ReleaseSettings
    target_ne : tuple
    forecast : object with ``at(h)``
        The profile the guidance believes (the forecast, else the wind's mean profile).
    v_ss_mps, v_z_mps : float
        The planner's airspeed and sink, m/s.
    terrain : Heightfield
        Relative to the target's ground.
    """

    def __init__(self, settings: ReleaseSettings, target_ne, forecast, v_ss_mps: float,
                 v_z_mps: float, terrain: Heightfield | None = None):
        self.cfg = settings
        self.target = (float(target_ne[0]), float(target_ne[1]))
        self.forecast = forecast
        self.v, self.vz = float(v_ss_mps), float(v_z_mps)
        self.centre, self.radius, self.rule = em_point(self.target, forecast, settings,
                                                       self.vz, terrain)
        self.phase = "homing"
        self.aim = self.centre
        self.heading = 0.0
        self.t_check = -math.inf
        self.leg = 0
        self.wps = None
        self.s_side = 1
        self.t_side = 0.0
        self.high_wind = False
        self.no_surplus = False
        self.t_open = 0.0
        self._below_hd = None  # mean_wind_below(forecast, decision altitude), once

    def band_wind(self, h: float) -> tuple[float, float]:
        """The forecast's mean wind between the decision altitude and ``h``, m/s (the
        wind of the descent to the pattern)."""
        hd = self.cfg.decision_altitude_m
        if h <= hd + 1.0:
            return self.forecast.at(h)
        a = mean_wind_below(self.forecast, h)
        b = self._below_hd
        if b is None:  # the same forecast and height every time: computed once
            b = self._below_hd = mean_wind_below(self.forecast, hd)
        return ((h * a[0] - hd * b[0]) / (h - hd), (h * a[1] - hd * b[1]) / (h - hd))

    def surplus_m(self, n: float, e: float, h: float, wind_ne) -> float:
        """Height over the glide to the centre (at the ground speed toward it in
        ``wind_ne``) plus the decision altitude, m."""
        dn, de = self.centre[0] - n, self.centre[1] - e
        d = math.hypot(dn, de)
        if d < 1e-6:
            return h - self.cfg.decision_altitude_m
        u = (dn / d, de / d)
        w_along = wind_ne[0] * u[0] + wind_ne[1] * u[1]
        w_cross = -wind_ne[0] * u[1] + wind_ne[1] * u[0]
        v_al = math.sqrt(max(self.v * self.v - w_cross * w_cross, 0.0))
        gs = v_al + w_along
        if gs <= 0.1:
            return -math.inf
        return h - self.cfg.decision_altitude_m - d / gs * self.vz

    def start(self, n: float, e: float, h: float, wind_ne, t: float = 0.0
              ) -> tuple[str, str]:
        """The phase after deployment and its reason: terminal with no surplus height,
        homing otherwise (into the wind in a high wind)."""
        self.t_open = t
        # the forecast decides (the estimate has seen one sample of a gusty wind yet)
        wmax = math.hypot(*self.forecast.at(h))
        if wmax >= self.cfg.high_wind_ratio * self.v:
            self.high_wind = True
            self.phase = "homing"
            return "homing", (f"forecast wind {wmax:.1f} m/s at or above "
                              f"{self.cfg.high_wind_ratio:g} V_ss: holding into the wind "
                              "until the terminal planner takes over")
        if h <= self.cfg.try_altitude_m:
            self.phase = "terminal"
            return "terminal", (f"opened at {h:.0f} m, at or below the try altitude "
                                f"{self.cfg.try_altitude_m:.0f} m")
        sur = self.surplus_m(n, e, h, self.band_wind(h))
        if sur < self.cfg.surplus_min_m:
            # no height to burn: no energy management; the direct glide to the target,
            # terminal guidance from the try altitude (cheaper than replanning from high)
            self.aim = self.target
            self.no_surplus = True
            return "homing", (f"no surplus height ({sur:.0f} m over the glide to the "
                              f"energy-management point {self.rule}): straight toward the "
                              "target, no energy management")
        return "homing", (f"surplus height {sur:.0f} m: toward the energy-management point "
                          f"{self.rule}")

    def check_due(self, t: float) -> bool:
        if t - self.t_check < self.cfg.check_period_s - 1e-9:
            return False
        self.t_check = t
        return True

    def learned_band_wind(self, h: float, wind_slow) -> tuple[float, float]:
        """The forecast's wind of the descent to the pattern corrected by what the
        estimator has measured here: band wind + (slow estimate − forecast at h), m/s."""
        b, f = self.band_wind(h), self.forecast.at(h)
        return (b[0] + wind_slow[0] - f[0], b[1] + wind_slow[1] - f[1])

    def update_mode(self, t: float, n: float, e: float, h: float, wind_slow) -> str | None:
        """While homing, once the estimator has settled (``settle_s`` after opening): the
        high-wind hold follows the slow estimate (in at ``high_wind_ratio`` V_ss, out
        below 0.95 of that), and the surplus is recomputed with the learned wind (no
        surplus left: straight toward the target).  Returns the new homing reason."""
        if self.phase != "homing" or t - self.t_open < SETTLE_S:
            return None
        w = math.hypot(*wind_slow)
        lim = self.cfg.high_wind_ratio * self.v
        if self.high_wind:
            if w >= 0.95 * lim:
                return None
            self.high_wind = False
            sur = self.surplus_m(n, e, h, self.learned_band_wind(h, wind_slow))
            if sur < self.cfg.surplus_min_m:
                self.aim, self.no_surplus = self.target, True
                return (f"estimated wind {w:.1f} m/s below the high-wind hold, no surplus "
                        f"height ({sur:.0f} m): straight toward the target")
            self.aim, self.no_surplus = self.centre, False
            return (f"estimated wind {w:.1f} m/s below the high-wind hold, surplus height "
                    f"{sur:.0f} m: toward the energy-management point {self.rule}")
        if w >= lim:
            self.high_wind = True
            return (f"estimated wind {w:.1f} m/s at or above {self.cfg.high_wind_ratio:g} "
                    "V_ss: holding into the wind until the terminal planner takes over")
        if not self.no_surplus:
            sur = self.surplus_m(n, e, h, self.learned_band_wind(h, wind_slow))
            if sur < 0.0:
                self.aim, self.no_surplus = self.target, True
                return (f"no surplus height left in the learned wind ({sur:.0f} m): "
                        "straight toward the target, no energy management")
        return None

    def update_phase(self, n: float, e: float, h: float, wind_ne) -> str | None:
        """Homing → energy management on reaching the pattern (once a check period);
        returns the reason of a change, else None."""
        if self.phase != "homing" or self.high_wind or self.no_surplus:
            return None
        d = math.hypot(self.centre[0] - n, self.centre[1] - e)
        if d <= self.radius:
            sur = h - self.cfg.decision_altitude_m
            self.phase = "energy-management"
            self.wps = racetrack_waypoints(self.centre, self.forecast.at(
                self.cfg.decision_altitude_m), self.radius, self.cfg.em_pattern)
            self.leg = 0
            return (f"surplus height {sur:.0f} m over the decision altitude "
                    f"{self.cfg.decision_altitude_m:.0f} m: {self.cfg.em_pattern} of radius "
                    f"{self.radius:.0f} m")
        return None

    def command(self, t: float, n: float, e: float, h: float, wind_ne) -> float:
        """Desired yaw now (rad) for the phase being flown."""
        v = self.v
        if self.high_wind:
            self.heading = math.atan2(-wind_ne[1], -wind_ne[0])
            return self.heading
        if self.phase == "homing":
            course = math.atan2(self.aim[1] - e, self.aim[0] - n)
            self.heading = crab_heading(course, wind_ne, v)
            return self.heading
        # energy management
        cfg = self.cfg
        if cfg.em_pattern == "s-turns":
            if t - self.t_side >= cfg.s_turn_period_s:
                self.t_side, self.s_side = t, -self.s_side
            d = math.hypot(self.centre[0] - n, self.centre[1] - e)
            course = (math.atan2(self.centre[1] - e, self.centre[0] - n) if d > 20.0
                      else self.heading)
            if d > self.radius:
                self.heading = crab_heading(course, wind_ne, v)
            else:
                self.heading = crab_heading(course + self.s_side * math.radians(
                    cfg.s_turn_angle_deg), wind_ne, v)
            return self.heading
        (p, u) = self.wps[self.leg]
        # the turn point is passed once the vehicle is beyond it along the pattern's axis
        if (n - p[0]) * u[0] + (e - p[1]) * u[1] >= 0.0:
            self.leg = 1 - self.leg
            (p, u) = self.wps[self.leg]
        course = math.atan2(p[1] - e, p[0] - n)
        self.heading = crab_heading(course, wind_ne, v)
        return self.heading


class HeadingHold:
    """A desired-yaw reference for the MPC: the same yaw over its whole horizon."""

    __slots__ = ("yaw",)

    def __init__(self, yaw: float = 0.0):
        self.yaw = yaw

    def __call__(self, ts):
        out = np.empty(np.shape(ts))  # np.full's values, without its dtype inference
        out.fill(self.yaw)
        return out
