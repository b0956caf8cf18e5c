"""Fallbacks of the terminal-guidance planner (Fowler & Rogers 2014, Sec. II.D-E, Eq. 12).

When no Bezier path is accepted the planner decides on the altitude margin z_mar of
Eq. (12): negative -> :func:`dubins_fallback` (fly a wind-aware Dubins path at the target
and stop planning), positive -> :func:`circle_fallback` (circle the target and keep
retrying).  Notation (docs/conventions.md): positions p = (north, east) in m, altitude z up
above the target's ground (target at z = 0), heading psi clockwise from north, wind
W = (w_n, w_e) the air's velocity, V = V_ss, omega = psi_dot_max, kappa = radius factor.

Equations (paper numbers in parentheses, local ones F1-F8):

Wind triangle (paper Fig. 4).  To hold ground course gamma at airspeed V, with crosswind
c (positive to the right of the course) and along-course wind a,

    c = -w_n sin gamma + w_e cos gamma,   a = w_n cos gamma + w_e sin gamma
    psi = gamma - asin(c / V),   V_g = a + sqrt(V^2 - c^2)                     (F1)

infeasible when |c| > V or V_g <= 0.

Constant-rate turn in steady wind: Eq. (6) with psi_dot = sigma omega (sigma = +1 right,
-1 left) integrates exactly to

    p(t) = p_0 + W t + 2 rho sin(omega t / 2) (cos(psi_0 + sigma omega t / 2),
                                               sin(psi_0 + sigma omega t / 2)),
    rho = V / omega,   z(t) = z_0 - (V_z + k_yr omega) t                       (F2)

Altitude margin, Eq. (12), with z_turn = (V_z + k_yr omega) t_a from Eq. (6):

    z_mar = z_0 - (V_z + k_yr omega) t_a - V_z |x_t - p(t_a)| / V_g(t_a)       (F3)

t_a is the first time the air heading equals the crab heading (F1) for the ground course
p(t) -> x_t, i.e. the ground velocity points at the target.  Near the target (within
``STRAIGHT_FIRST_RADII`` turn radii) (F3) is also evaluated after a straight leg of s
seconds, from p_0 + (W + V u(psi_0)) s and z_0 - V_z s, for s in ``STRAIGHT_FIRST_S``,
and the best margin kept: a target inside the turn circle is aimed at only after the
long way round or a revolution otherwise.

High wind (Sec. II.E): if |W| >= V the wind is planned as

    W_used = f V W / |W|,  f = PlannerConfig.high_wind_factor (0.95)          (F4)

Dubins fallback, air-mass frame: the air frame moves with W, so the target drifts at -W.
The time to go T (the end of the flight) solves

    min(L(T), s_c(T)) = V T,   L(T) = |Dubins((p_0, psi_0) -> (x_t - W T, psi_F), rho)|,
    rho = kappa V / omega                                                      (F5)

s_c(T): air arc length along that path at which the altitude (F6) reaches 0.  With
altitude to spare this is the L(T) = V T of the reference notes (the path arrives where
the target is at T); when the vehicle is too low the path is aimed at where the target
is, in the air frame, at ground contact, and the ground miss is then the air-frame
distance L(T) - V T still to go.  The ground path and altitude follow from the air
path p_a(s) (arc length s):

    t = s / V,  p(s) = p_a(s) + W t,  z(s) = z_0 - V_z t - k_yr s_turn(s) / rho (F6)

(s_turn: arc length flown on the arcs, where |psi_dot| = V / rho).

Ground-referenced circle of radius r: with course gamma(t) and (F1), gamma_dot = V_g / r
and d psi / d gamma = V_g / sqrt(V^2 - c^2), so

    psi_dot = sigma V_g^2 / (r sqrt(V^2 - c^2)) <= (V + |W|)^2 / (r V)         (F7)

with equality on the downwind side (c = 0, a = |W|).  The circle is flyable with
psi_dot <= omega / kappa iff r >= kappa (V + |W|)^2 / (V omega).  One revolution takes

    T_rev = int_0^{2 pi} r / V_g(gamma) d gamma,
    dz_rev = V_z T_rev + 2 pi k_yr                                             (F8)

(psi is monotone around the circle, so the k_yr term integrates to k_yr times 2 pi).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from foilpath.environment.terrain import Heightfield
from foilpath.geometry.angles import wrap_angle
from foilpath.geometry.dubins import DubinsPath, dubins_shortest, dubins_to_point, first_turn
from foilpath.guidance.kinematics import ground_course
from foilpath.guidance.plan import RATE_MARGIN, GuidanceState, Plan, PlannerConfig, PlanPath
from foilpath.vehicle.parameters import KinematicParams

DUBINS_RADIUS_FACTOR = RATE_MARGIN
"""kappa: fallback arcs use radius kappa V / omega, i.e. yaw rate omega / kappa, leaving 5 %
of the yaw-rate authority to the tracking controller (the planner's margin too)."""

DEFAULT_STEP_M = 1.0
"""Arc-length spacing of the sampled fallback paths, m."""

TURN_HYSTERESIS_RAD = math.pi
"""A Dubins path re-solved with a preferred first turn (``dubins_fallback(turn=...)``)
keeps that turn while it is at most this much more turning (times rho) than the other
way round (:func:`foilpath.geometry.dubins.prefer_turn`), rad.  Half a turn: each refresh
starts from the state predicted 1 s ahead on the yaw rate of the moment, which swings the
start heading by ±45° when the turn has just reversed, so a quarter-turn band still let
a light-wind draw (``paper-flat`` seed 78 run 122) flip at every refresh and fly away
from the target (151 m miss; 31 m with half a turn)."""

# With a preferred first turn, dubins_fallback keeps the final-heading candidate that
# starts with it while its predicted miss is within TURN_HYSTERESIS_MISS_M +
# TURN_HYSTERESIS_MISS_FRACTION times the best candidate's miss.
TURN_HYSTERESIS_MISS_M = 2.0
"""Absolute part of the candidates' miss tolerance under a preferred turn, m."""
TURN_HYSTERESIS_MISS_FRACTION = 0.1
"""Relative part of it, fraction of the best candidate's predicted miss."""

TERRAIN_STRIKE_HEIGHT_M = 5.0
"""Ground contact where the terrain is more than this above the target's ground is a
terrain strike, m: the closed loop's measure of the outcome
(``sim.closed_loop.TERRAIN_STRIKE_HEIGHT_M``), and the ground the Dubins fallback's
terrain-aware best effort avoids."""

TERRAIN_COURSES = 72
"""Final air headings tried by the Dubins fallback's terrain-aware best effort (5° apart,
from the start heading), each reached by a turn either way."""

TERRAIN_ZONE_HALF_LENGTH_M = 20.0
"""Half length of the landing zone the terrain-aware best effort asks to be low ground, m:
the ground along the final ground course this far before and after the predicted contact
(a gust moves the contact of a long glide by tens of metres from one second to the next,
and a contact predicted just below the strike height on a slope lands above it)."""

TERRAIN_KEEP_MISS_M = 15.0
"""A landing on safe ground being flown (a refresh) keeps its heading while it stays safe
and its predicted miss is within this plus :data:`TERRAIN_KEEP_MISS_FRACTION` of the best
trial's, m.  A long glide's predicted contact moves by 10-40 m from one second to the next in gusts
(the Waimea Canyon campaign), so a tighter band hops between headings."""
TERRAIN_KEEP_MISS_FRACTION = 0.25
"""Relative part of that tolerance, fraction of the best predicted miss."""

_TERRAIN_SEARCH_STEP_M = 4.0  # air arc-length spacing of the best effort's trial glides, m
_ZONE_STEP_M = 4.0  # spacing of the landing-zone height checks, m


def landing_zone_clear(terrain: Heightfield, track: tuple,
                       half_length_m: float = TERRAIN_ZONE_HALF_LENGTH_M) -> bool:
    """True when the ground within ``half_length_m`` of a sampled track's end, along its
    final ground course, is nowhere more than :data:`TERRAIN_STRIKE_HEIGHT_M` above the
    target's ground.  ``track`` is ``(t, n, e, z, psi)`` cut at its ground contact."""
    n, e = np.asarray(track[1], dtype=float), np.asarray(track[2], dtype=float)
    dn, de = (n[-1] - n[-2], e[-1] - e[-2]) if len(n) >= 2 else (0.0, 0.0)
    return bool(_zones_clear(terrain, n[-1:], e[-1:], np.atleast_1d(dn), np.atleast_1d(de),
                             half_length_m)[0])


_TURN_SEARCH_REVOLUTIONS = 2.0  # longest turn searched for the Eq. (12) alignment
_TURN_SEARCH_DPSI = 0.01  # heading step of the alignment scan, rad
_JOIN_GRID = 24


# --------------------------------------------------------------------------- wind


def planning_wind(wind_ne, params: KinematicParams,
                  high_wind_factor: float = 0.95) -> tuple:
    """Wind the planner uses, after the high-wind rule of Sec. II.E, Eq. (F4).

    Parameters
    ----------
    wind_ne : array_like (2,)
        Estimated wind (w_n, w_e), m/s (the air's velocity).
    params : KinematicParams
        Supplies V_ss, m/s.
    high_wind_factor : float
        f in (0, 1): a wind at or above V_ss is planned at f V_ss, same direction.

    Returns
    -------
    wind_used : ndarray (2,)
        Wind to plan with, m/s.
    high_wind : bool
        True when the rule was applied (|W| >= V_ss).
    """
    w = np.asarray(wind_ne, dtype=float).reshape(2)
    if not np.all(np.isfinite(w)):
        raise ValueError(f"wind must be finite, got {w}")
    if not (0.0 < high_wind_factor < 1.0):
        raise ValueError(f"high_wind_factor must be in (0, 1), got {high_wind_factor!r}")
    speed = math.hypot(w[0], w[1])
    if speed >= params.v_ss_mps:
        return w * (high_wind_factor * params.v_ss_mps / speed), True
    return w.copy(), False


def wind_triangle(course_rad, wind_ne, v_air_mps: float, *, near_heading=None,
                  cross_limit: float | None = None) -> tuple:
    """Crab heading and ground speed to hold a ground course, Eq. (F1).

    The air velocity is a = V_g g_hat - W with |a| = V, so along the course
    a_par = +-sqrt(V^2 - c^2) and V_g = a + a_par.  The ``+`` root (heading forward of the
    beam) is the one of Eq. (F1).  In a wind above the airspeed both roots can be flown on
    a downwind course: V_g- = a - sqrt(V^2 - c^2) > 0 with the heading

        psi- = gamma + pi + asin(c / V)                                        (F1')

    (facing into the wind and drifting backwards along the course).

    Parameters
    ----------
    course_rad : array_like
        Ground course(s) gamma, rad, clockwise from north.
    wind_ne : array_like (2,)
        Wind (w_n, w_e), m/s.
    v_air_mps : float
        Horizontal airspeed V, m/s.
    near_heading : array_like, optional
        Where both roots can be flown, return the one whose heading is nearer this yaw
        (rad; broadcast against ``course_rad``).  Without it the ``+`` root (F1).
    cross_limit : float, optional
        Clip the crosswind c to +- this fraction of V first (a crab that saturates
        instead of an infeasible course).

    Returns
    -------
    heading : ndarray
        Air heading psi, rad, in (-pi, pi]; NaN where the course cannot be held.
    ground_speed : ndarray
        V_g, m/s (> 0); NaN where the course cannot be held (|c| > V or V_g <= 0).
    """
    g = np.asarray(course_rad, dtype=float)
    wn, we = float(wind_ne[0]), float(wind_ne[1])
    cg, sg = np.cos(g), np.sin(g)
    cross = we * cg - wn * sg
    if cross_limit is not None:
        lim = cross_limit * v_air_mps
        cross = np.minimum(np.maximum(cross, -lim), lim)
    along = wn * cg + we * sg
    root2 = v_air_mps * v_air_mps - cross * cross
    ok = root2 >= 0.0
    root = np.sqrt(np.maximum(root2, 0.0))
    vg = along + root
    ok &= vg > 0.0
    # heading of the air velocity a = V_g g_hat - W (= gamma - asin(c / V), in (-pi, pi])
    psi = np.arctan2(vg * sg - we, vg * cg - wn)
    if near_heading is not None and wn * wn + we * we > v_air_mps * v_air_mps:
        # (below V_ss the second root has V_g <= 0 everywhere)
        vg_b = along - root
        psi_b = np.arctan2(vg_b * sg - we, vg_b * cg - wn)
        near = np.asarray(near_heading, dtype=float)
        ok_b = (root2 >= 0.0) & (vg_b > 0.0)
        use_b = ok_b & (~ok | (np.abs(wrap_angle(psi_b - near))
                               < np.abs(wrap_angle(psi - near))))
        psi = np.where(use_b, psi_b, psi)
        vg = np.where(use_b, vg_b, vg)
        ok = ok | use_b
    if np.all(ok):
        return psi, vg
    return (np.where(ok, psi, np.nan), np.where(ok, vg, np.nan))


def required_circle_radius(wind_speed_mps: float, params: KinematicParams,
                           radius_factor: float = DUBINS_RADIUS_FACTOR) -> float:
    """Smallest ground-circle radius flyable at yaw rate omega / kappa, from Eq. (F7).

    Parameters
    ----------
    wind_speed_mps : float
        |W|, m/s (< V_ss).
    params : KinematicParams
        V_ss (m/s) and psi_dot_max (rad/s).
    radius_factor : float
        kappa >= 1.

    Returns
    -------
    float
        kappa (V + |W|)^2 / (V omega), m.  In still air this is kappa V / omega.
    """
    v = params.v_ss_mps
    return radius_factor * (v + wind_speed_mps) ** 2 / (v * params.yaw_rate_max_rad_s)


# --------------------------------------------------------------------------- Eq. 12


def _turn_position(p0, psi0: float, sigma: int, t, wind, v: float, omega: float):
    """Ground position(s) after turning for time(s) ``t`` at psi_dot = sigma omega, Eq. (F2)."""
    t = np.asarray(t, dtype=float)
    rho = v / omega
    half = 0.5 * omega * t
    chord = 2.0 * rho * np.sin(half)
    mid = psi0 + sigma * half
    n = p0[0] + wind[0] * t + chord * np.cos(mid)
    e = p0[1] + wind[1] * t + chord * np.sin(mid)
    return n, e


def _aim_error(n, e, psi, target, wind, v: float):
    """wrap(psi_req - psi): psi_req is the crab heading (F1) for the course to the target."""
    course = np.arctan2(target[1] - e, target[0] - n)
    psi_req, _ = wind_triangle(course, wind, v)
    return wrap_angle(psi_req - psi)


def _alignment_time(p0, psi0: float, sigma: int, target, wind, params: KinematicParams):
    """First time (s) a sigma-turn from (p0, psi0) has its ground velocity on the target.

    Scans t in steps of ``_TURN_SEARCH_DPSI / omega`` over ``_TURN_SEARCH_REVOLUTIONS``
    turns for a continuous sign change of the aim error (a jump of pi is a wrap, not a
    root) and refines it with Brent's method.  A sign change within one scan step of the
    target is an overflight (the bearing swings through pi there): its time is that of the
    sample nearer the target.  Returns None if neither is found.
    """
    v, om = params.v_ss_mps, params.yaw_rate_max_rad_s

    rho = v / om
    wn, we = float(wind[0]), float(wind[1])

    def err(t):  # scalar _aim_error(_turn_position(t)) with math (Brent calls it ~10 times)
        half = 0.5 * om * t
        chord = 2.0 * rho * math.sin(half)
        mid = psi0 + sigma * half
        n = p0[0] + wn * t + chord * math.cos(mid)
        e = p0[1] + we * t + chord * math.sin(mid)
        g = math.atan2(target[1] - e, target[0] - n)
        cross = -wn * math.sin(g) + we * math.cos(g)
        if abs(cross) > v or wn * math.cos(g) + we * math.sin(g) + math.sqrt(
                max(v * v - cross * cross, 0.0)) <= 0.0:
            return math.nan
        psi_req = g - math.asin(max(-1.0, min(1.0, cross / v)))
        d = psi_req - (psi0 + sigma * om * t)
        return math.pi - (math.pi - d) % (2.0 * math.pi)  # wrap_angle, (−π, π]

    t_cap = _TURN_SEARCH_REVOLUTIONS * 2.0 * math.pi / om
    k = int(math.ceil(_TURN_SEARCH_REVOLUTIONS * 2.0 * math.pi / _TURN_SEARCH_DPSI)) + 1
    ts = np.linspace(0.0, t_cap, k)
    n, e = _turn_position(p0, psi0, sigma, ts, wind, v, om)
    es = _aim_error(n, e, psi0 + sigma * om * ts, target, wind, v)
    dist = np.hypot(target[0] - n, target[1] - e)
    step = (v + math.hypot(wind[0], wind[1])) * (ts[1] - ts[0])
    near = np.minimum(dist[:-1], dist[1:]) <= step
    a, b = es[:-1], es[1:]
    smooth = np.abs(b - a) < math.pi
    hit = np.flatnonzero((a * b <= 0.0) & (smooth | near) & np.isfinite(a) & np.isfinite(b))
    if hit.size == 0:
        return None
    i = int(hit[0])
    if not smooth[i]:
        return float(ts[i] if dist[i] <= dist[i + 1] else ts[i + 1])
    if es[i + 1] == 0.0:
        return float(ts[i + 1])
    return float(brentq(err, ts[i], ts[i + 1], xtol=1e-10))


STRAIGHT_FIRST_S = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0)
"""Straight legs (s) flown before the turn of Eq. (F3) when the target is near (within
:data:`STRAIGHT_FIRST_RADII` turn radii).  A target inside the turn circle cannot be
aimed at by turning at once: the ground track circles around it (seed 2014 run 6 of
``paper-flat``, ``paper`` profile: 5 m from the target at 81 m, the turn passes it at 3 m
and aims at it only after a revolution, 28 m away: z_mar -1.9 m), while a short straight
first takes the target out of the circle and the turn back reaches it (z_mar +34 m)."""

STRAIGHT_FIRST_RADII = 2.5
"""Distance to the target, in still-air turn radii V_ss / psi_dot_max, below which the
straight-first turns of :data:`STRAIGHT_FIRST_S` are also tried by Eq. (F3)."""


def _margin(p0, z0: float, psi0: float, target, wind, params: KinematicParams) -> tuple:
    """Eq. (F3) for the better turn direction; returns (z_mar, t_a, sigma, p(t_a)).

    Near the target the turns after a straight leg of :data:`STRAIGHT_FIRST_S` are tried
    too and the best margin is kept (a straight-turn-straight path, flyable, so the
    margin stays a lower bound on that of the best path; t_a, sigma and p(t_a) then
    describe the turn after the straight leg)."""
    best = _margin_turn(p0, z0, psi0, target, wind, params)
    v, om = params.v_ss_mps, params.yaw_rate_max_rad_s
    d0 = math.hypot(target[0] - p0[0], target[1] - p0[1])
    if d0 >= STRAIGHT_FIRST_RADII * v / om or best[1] == 0.0:
        return best  # far from the target, or aimed at it already
    gn = v * math.cos(psi0) + float(wind[0])
    ge = v * math.sin(psi0) + float(wind[1])
    for s in STRAIGHT_FIRST_S:
        ps = (p0[0] + gn * s, p0[1] + ge * s)
        cand = _margin_turn(ps, z0 - params.v_z_mps * s, psi0, target, wind, params)
        if cand[0] > best[0]:
            best = cand
    return best


def _margin_turn(p0, z0: float, psi0: float, target, wind, params: KinematicParams) -> tuple:
    """Eq. (F3): a turn at once (the better direction), then the glide;
    (z_mar, t_a, sigma, p(t_a))."""
    v, vz, om = params.v_ss_mps, params.v_z_mps, params.yaw_rate_max_rad_s
    sink_turn = vz + params.k_yr_m_per_rad * om
    d0 = math.hypot(target[0] - p0[0], target[1] - p0[1])
    if d0 <= 1e-9:
        return z0, 0.0, 0, np.array(p0, dtype=float)
    e0 = float(_aim_error(p0[0], p0[1], psi0, target, wind, v))
    if not math.isfinite(e0):
        return -math.inf, math.nan, 0, np.array(p0, dtype=float)
    if abs(e0) <= 1e-12:
        _, vg = wind_triangle(math.atan2(target[1] - p0[1], target[0] - p0[0]), wind, v)
        return z0 - vz * d0 / float(vg), 0.0, 0, np.array(p0, dtype=float)
    best = (-math.inf, math.nan, 0, np.array(p0, dtype=float))
    first = 1 if e0 > 0.0 else -1
    for sigma in (first, -first):
        ta = _alignment_time(p0, psi0, sigma, target, wind, params)
        if ta is None:
            continue
        n, e = _turn_position(p0, psi0, sigma, ta, wind, v, om)
        d = math.hypot(target[0] - n, target[1] - e)
        _, vg = wind_triangle(math.atan2(target[1] - e, target[0] - n), wind, v)
        vg = float(vg)
        if not (vg > 0.0):
            continue
        z = z0 - sink_turn * ta - vz * d / vg
        if z > best[0]:
            best = (z, ta, sigma, np.array([float(n), float(e)]))
    return best


def altitude_margin(state: GuidanceState, target_ne, wind_ne, params: KinematicParams,
                    *, high_wind_factor: float = 0.95) -> float:
    """Altitude margin z_mar over the target, Fowler & Rogers Eq. (12), as Eq. (F3).

    The vehicle turns at the constant rate psi_dot_max (Eq. 6 with the extra sink k_yr
    psi_dot_max, integrated exactly in the wind, Eq. F2) until its *ground velocity*
    points at the target, then glides straight at the wind-triangle ground speed (F1).
    The distance of the glide is measured from the end of the turn (the paper writes
    the current position; the two agree when no turn is needed).  Both turn directions
    are tried and the larger margin is returned (normally the shorter turn; the other
    one matters when the target lies inside the turn circle).  Within
    ``STRAIGHT_FIRST_RADII`` turn radii of the target the same turns after a straight
    leg of ``STRAIGHT_FIRST_S`` seconds are tried too: a target inside the turn circle
    is otherwise aimed at only the long way round or after a revolution.

    Parameters
    ----------
    state : GuidanceState
        Position (m), altitude above the target's ground (m) and heading (rad).
    target_ne : array_like (2,)
        Target (north, east), m; the target is at altitude 0.
    wind_ne : array_like (2,)
        Wind (w_n, w_e), m/s.  Winds at or above V_ss are first reduced by the high-wind
        rule (F4), as the planner does, so the glide always has positive ground speed.
    params : KinematicParams
        V_ss, V_z (m/s), k_yr (m/rad), psi_dot_max (rad/s).
    high_wind_factor : float
        f of Eq. (F4).

    Returns
    -------
    float
        z_mar, m: positive = altitude to spare over the target, negative = shortfall.
        At the target z_mar = z; a turn that overflies the target first ends there.
        ``-inf`` if no turn of up to two revolutions brings the ground velocity onto the
        target (not observed for |W| < V_ss).
    """
    w, _ = planning_wind(wind_ne, params, high_wind_factor)
    target = _as_point(target_ne, "target_ne")
    return float(_margin(state.position, state.altitude_m, state.heading_rad, target, w,
                         params)[0])


# --------------------------------------------------------------------------- sampling


def _as_point(p, what: str) -> np.ndarray:
    a = np.asarray(p, dtype=float).reshape(2)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be finite, got {a}")
    return a


def _terrain_heights(terrain: Heightfield | None, n, e) -> np.ndarray:
    """Ground height (m, target datum) under the points; flat 0 off the grid or without it."""
    n = np.asarray(n, dtype=float)
    if terrain is None:
        return np.zeros(n.shape)
    h = np.asarray(terrain.height(n, np.asarray(e, dtype=float)), dtype=float)
    return np.where(np.isfinite(h), h, 0.0)


def _truncate_at_contact(t, n, e, z, psi, terrain) -> tuple:
    """Cut the sampled path at its first ground contact (clearance z - h crossing 0).

    The contact point is interpolated linearly between the bracketing samples (heading
    along the wrapped difference).  Returns (t, n, e, z, psi, contacted).
    """
    clr = z - _terrain_heights(terrain, n, e)
    below = np.flatnonzero(clr <= 0.0)
    if below.size == 0:
        return t, n, e, z, psi, False
    k = int(below[0])
    if k == 0:
        return t[:1], n[:1], e[:1], z[:1], psi[:1], True
    f = clr[k - 1] / (clr[k - 1] - clr[k])

    def cut(x):
        return np.append(x[:k], x[k - 1] + f * (x[k] - x[k - 1]))

    psi_c = wrap_angle(psi[k - 1] + f * wrap_angle(psi[k] - psi[k - 1]))
    return cut(t), cut(n), cut(e), cut(z), np.append(psi[:k], psi_c), True


def _max_yaw_rate(t, psi) -> float:
    """Largest |d psi / dt| (rad/s) by forward differences on the samples."""
    if len(t) < 2:
        return 0.0
    dt = np.diff(t)
    m = dt > 1e-9
    if not np.any(m):
        return 0.0
    return float(np.max(np.abs(wrap_angle(np.diff(psi))[m] / dt[m])))


def _min_clearance(n, e, z, terrain) -> float:
    """Smallest height of the samples above the ground (terrain, or flat 0), m."""
    return float(np.min(z - _terrain_heights(terrain, n, e)))


def _high_wind_note(wind_ne, used, high: bool) -> str:
    if not high:
        return ""
    return (f"; high wind {math.hypot(*np.asarray(wind_ne, dtype=float)):.2f} m/s >= V_ss, "
            f"planned at {math.hypot(*used):.2f} m/s")


# --------------------------------------------------------------------------- Dubins


def _flight_length(path: DubinsPath, z0: float, params: KinematicParams) -> float:
    """Air arc length flown before the altitude of Eq. (F6) reaches 0, capped at the path.

    Altitude falls by V_z / V per metre on straights and by V_z / V + k_yr / rho on arcs.
    Flat ground at the target's level is assumed (terrain enters only when sampling).
    """
    if z0 <= 0.0:
        return 0.0
    v, vz = params.v_ss_mps, params.v_z_mps
    z, s = z0, 0.0
    for sigma, ds in zip(path.segment_signs, path.segment_lengths_m):
        rate = vz / v + (params.k_yr_m_per_rad / path.rho_m if sigma else 0.0)
        if z - rate * ds <= 0.0:
            return s + z / rate
        z -= rate * ds
        s += ds
    return path.length_m


def _time_to_go(path_fn, v: float, flown_fn) -> tuple:
    """Solve Eq. (F5) for the end time T of the flight, by bracketing and bisection.

    ``path_fn(T)`` is the air-frame path to the target's air-frame position at T, and
    ``flown_fn(path)`` the arc length flown on it before ground contact (capped at its
    length).  T solves flown(T) = V T: the path is aimed at where the target is at the
    arrival (enough altitude: flown = L, the L(T) = V T of Eq. F5) or at the ground
    contact (too low), whichever ends the flight first.  f(T) = flown(T) - V T is
    positive at T = 0 and negative once V T exceeds the longest glide, so the upper
    bracket is doubled until f <= 0 and then bisected to 1e-6 s.  f can jump where the
    shortest word changes; T is then the smallest bracketed time with f(T) <= 0.
    Returns (T, path at T).
    """
    p0 = path_fn(0.0)
    f0 = flown_fn(p0)
    if f0 <= 0.0:
        return 0.0, p0
    lo, hi = 0.0, f0 / v
    p_hi = path_fn(hi)
    for _ in range(80):
        if flown_fn(p_hi) - v * hi <= 0.0:
            break
        lo, hi = hi, 2.0 * hi
        p_hi = path_fn(hi)
    for _ in range(200):
        if hi - lo <= 1e-6:
            break
        mid = 0.5 * (lo + hi)
        p_mid = path_fn(mid)
        if flown_fn(p_mid) - v * mid > 0.0:
            lo = mid
        else:
            hi, p_hi = mid, p_mid
    return hi, p_hi


def _dubins_track(path: DubinsPath, z0: float, wind, params: KinematicParams, step_m: float,
                  terrain) -> tuple:
    """Ground samples (t, n, e, z, psi) of an air-frame path, Eq. (F6), then straight on.

    After the path ends the vehicle keeps its final heading (planning has stopped) until
    it is below the lowest ground it could meet; the caller cuts at the contact.
    """
    v, vz = params.v_ss_mps, params.v_z_mps
    s = np.unique(np.concatenate([path.sample_s(step_m), path.breakpoints()]))
    ne_air, psi = path.poses(s)
    t = s / v
    n = ne_air[:, 0] + wind[0] * t
    e = ne_air[:, 1] + wind[1] * t
    z = z0 - vz * t - params.k_yr_m_per_rad * path.turning_length(s) / path.rho_m
    floor = 0.0 if terrain is None else min(0.0, float(np.min(terrain.heights_m)))
    if z[-1] > floor:
        tau_end = (z[-1] - floor) / vz + step_m / v
        tau = np.linspace(0.0, tau_end, int(math.ceil(v * tau_end / step_m)) + 1)[1:]
        psi_f = float(psi[-1])
        gn = wind[0] + v * math.cos(psi_f)
        ge = wind[1] + v * math.sin(psi_f)
        t = np.concatenate([t, t[-1] + tau])
        n = np.concatenate([n, n[-1] + gn * tau])
        e = np.concatenate([e, e[-1] + ge * tau])
        z = np.concatenate([z, z[-1] - vz * tau])
        psi = np.concatenate([psi, np.full(tau.shape, psi_f)])
    return t, n, e, z, psi


def _fallback_plan(kind: str, target, sampled, miss: float, terrain, margin: float, wind,
                   high: bool, reason: str, t_start: float, extras: dict) -> Plan:
    """A fallback :class:`Plan` from its sampled path ``(t, n, e, z, psi)``: yaw rate and
    terrain clearance re-computed on the samples, no curves, no optimiser evaluations."""
    t, n, e, z, psi = sampled
    return Plan(
        kind=kind, n_curves=0, control_points=np.zeros((0, 4, 2)),
        final_approach_point=target.copy(),
        path=PlanPath(t_s=t, north_m=n, east_m=e, altitude_m=z, heading_rad=psi),
        predicted_miss_m=float(miss), max_yaw_rate_rad_s=_max_yaw_rate(t, psi),
        min_terrain_clearance_m=_min_clearance(n, e, z, terrain),
        solve_time_s=time.perf_counter() - t_start, evaluations=0, attempts=(),
        altitude_margin_m=margin, wind_used_mps=(float(wind[0]), float(wind[1])),
        high_wind=high, timed_out=False, reason=reason, extras=extras)


def _turn_then_glide(p0, psi0: float, psi_f: float, sigma: int, rho: float) -> DubinsPath:
    """Air-frame path: a turn of sign ``sigma`` (+1 right, -1 left) from ``psi0`` onto
    the heading ``psi_f`` (none when they are equal), after which the track of
    :func:`_dubins_track` flies straight on until ground contact."""
    arc = float(_turn_arcs(np.float64(psi_f), psi0, np.int64(sigma)))
    return DubinsPath("RSR" if sigma > 0 else "LSL", (rho * arc, 0.0, 0.0), rho,
                      (float(p0[0]), float(p0[1])), float(psi0))


def _turn_arcs(psi_f, psi0: float, sigma):
    """Turn angle(s), rad in [0, 2 pi), from ``psi0`` onto ``psi_f`` with turn sign(s)
    ``sigma`` (+1 right: psi increasing; -1 left); a full turn counts as none."""
    d = np.asarray(wrap_angle(psi_f - psi0), dtype=float)
    arc = np.where(sigma > 0, d, -d) % (2.0 * math.pi)
    return np.where(arc >= 2.0 * math.pi - 1e-12, 0.0, arc)


def _kept_within(best_miss: float) -> float:
    """Largest predicted miss, m, at which a landing being flown is kept over one whose
    predicted miss is ``best_miss``."""
    return best_miss + TERRAIN_KEEP_MISS_M + TERRAIN_KEEP_MISS_FRACTION * best_miss


def _trial_glides(p0, psi0: float, z0: float, wind, params: KinematicParams, rho: float,
                  psi_f: np.ndarray, sigma: np.ndarray, terrain: Heightfield,
                  step_m: float) -> tuple:
    """Ground contacts of turn-then-glide trials, all at once (Eqs. F2 and F6).

    Trial i turns with sign ``sigma[i]`` (radius ``rho``) from ``psi0`` onto ``psi_f[i]``
    and flies straight on; its air path at arc length s has heading
    psi = psi0 + sigma s / rho on the arc (s < a = rho |turn|) and the position
    p0 + sigma rho (sin psi - sin psi0, cos psi0 - cos psi), then the straight
    along psi_f; the ground point adds W s / V and the altitude is
    z0 - V_z s / V - k_yr min(s, a) / rho, as in :func:`_dubins_track`.  Samples every
    ``step_m`` of air path until the altitude would fall below the lowest ground.

    Returns
    -------
    n_c, e_c : ndarray
        Contact point of each trial (linear between the bracketing samples), m.
    dn, de : ndarray
        Ground displacement over the last sample interval before the contact (its
        direction: the final ground course), m.
    """
    v, vz, kyr = params.v_ss_mps, params.v_z_mps, params.k_yr_m_per_rad
    arc = _turn_arcs(psi_f, psi0, sigma) * rho  # arc length, m
    floor = min(0.0, float(np.min(terrain.heights_m)))
    s_max = float(np.max(arc)) + (z0 - floor) * v / vz + 2.0 * step_m
    s = np.arange(0.0, s_max + step_m, step_m)[None, :]
    sg = sigma[:, None].astype(float)
    a_ = arc[:, None]
    on_arc = s < a_
    s_arc = np.minimum(s, a_)
    psi_arc = psi0 + sg * s_arc / rho
    n_air = p0[0] + sg * rho * (np.sin(psi_arc) - math.sin(psi0))
    e_air = p0[1] + sg * rho * (math.cos(psi0) - np.cos(psi_arc))
    straight = np.where(on_arc, 0.0, s - a_)
    n_air = n_air + straight * np.cos(psi_f)[:, None]
    e_air = e_air + straight * np.sin(psi_f)[:, None]
    t = s / v
    n = n_air + wind[0] * t
    e = e_air + wind[1] * t
    z = z0 - vz * t - kyr * s_arc / rho
    clr = z - _terrain_heights(terrain, n, e)
    below = clr <= 0.0
    k = np.where(below.any(axis=1), np.argmax(below, axis=1), s.shape[1] - 1)
    rows = np.arange(len(psi_f))
    km = np.maximum(k - 1, 0)
    c0, c1 = clr[rows, km], clr[rows, k]
    den = c0 - c1
    f = np.where((k > 0) & (np.abs(den) > 0.0), c0 / np.where(den == 0.0, 1.0, den), 0.0)
    n_c = n[rows, km] + f * (n[rows, k] - n[rows, km])
    e_c = e[rows, km] + f * (e[rows, k] - e[rows, km])
    k2 = np.maximum(k, 1)
    return n_c, e_c, n[rows, k2] - n[rows, k2 - 1], e[rows, k2] - e[rows, k2 - 1]


def _zone_heights(terrain: Heightfield, n_c, e_c, dn, de, half_length_m: float) -> np.ndarray:
    """Highest ground (m, target datum) within ``half_length_m`` of each contact along its
    ground course (dn, de): the landing zone of :func:`landing_zone_clear`."""
    s = np.arange(-half_length_m, half_length_m + 0.5 * _ZONE_STEP_M, _ZONE_STEP_M)[None, :]
    d = np.hypot(dn, de)
    un = np.where(d > 1e-9, dn / np.where(d > 1e-9, d, 1.0), 0.0)[:, None]
    ue = np.where(d > 1e-9, de / np.where(d > 1e-9, d, 1.0), 0.0)[:, None]
    return np.max(_terrain_heights(terrain, n_c[:, None] + s * un, e_c[:, None] + s * ue),
                  axis=1)


def _zones_clear(terrain: Heightfield, n_c, e_c, dn, de, half_length_m: float) -> np.ndarray:
    """:func:`landing_zone_clear` for many contacts at once (ground course (dn, de))."""
    return _zone_heights(terrain, n_c, e_c, dn, de, half_length_m) <= TERRAIN_STRIKE_HEIGHT_M


def terrain_safe_glide(p0, psi0: float, z0: float, target, wind, params: KinematicParams,
                       rho: float, terrain: Heightfield, *, course_rad: float | None = None,
                       turn: int = 0, courses: int = TERRAIN_COURSES):
    """The landing nearest the target on ground that is not a terrain strike.

    The vehicle turns (either way, radius ``rho``) onto one of ``courses`` air headings
    spaced evenly from ``psi0``, then glides straight on in the wind until it meets the
    ground (:func:`_trial_glides`: Eqs. F2 and F6, all trials at once).  A trial is
    *safe* when the ground along its final course within
    :data:`TERRAIN_ZONE_HALF_LENGTH_M` of where it meets the ground is nowhere more than
    :data:`TERRAIN_STRIKE_HEIGHT_M` above the target's ground (a glide that meets a
    ridge or a slope on the way is not).  The safe trial whose contact is nearest the
    target is returned.  With altitude short of the target the nearest reachable point
    lies on the edge of the glide footprint, which these turn-then-glide trials trace;
    turning the long way round lands nearer the start.

    Parameters
    ----------
    p0 : array_like (2,)
        Start (north, east), m.
    psi0 : float
        Start heading, rad.
    z0 : float
        Start altitude above the target's ground, m.
    target, wind : array_like (2,)
        Target (north, east), m; wind (w_n, w_e), m/s (as planned, F4 applied).
    params : KinematicParams
    rho : float
        Turn radius, m.
    terrain : Heightfield
        Heights above the target's ground, m.
    course_rad : float, optional
        Final heading of the best effort being flown (a refresh): it is tried too (the
        short way round when within a quarter turn, else with the first turn ``turn``)
        and kept while its landing is safe and its miss within
        :data:`TERRAIN_KEEP_MISS_M` + :data:`TERRAIN_KEEP_MISS_FRACTION` of the best (a
        re-solve every second would otherwise hop between headings as the predicted
        contacts move with the gusts).
    turn : {-1, 0, 1}
        First turn of the path being flown, for ``course_rad``.
    courses : int
        Number of headings tried.

    Returns
    -------
    tuple or None
        ``(miss_m, psi_f, path)`` of the chosen trial (horizontal miss of its predicted
        contact from the target, m; its final heading, rad; the :class:`DubinsPath` of
        its turn), or None when no trial lands on safe ground.
    """
    target = np.asarray(target, dtype=float)
    p0 = np.asarray(p0, dtype=float)
    k = np.arange(courses)
    psi_f = np.concatenate([[psi0], psi0 + 2.0 * math.pi * np.repeat(k[1:], 2) / courses])
    sigma = np.concatenate([[1], np.tile([1, -1], courses - 1)])
    if course_rad is not None:
        # the course being flown: the short way when it is near (the refresh starts from
        # a predicted heading a little either side of it), else the turn being flown
        d = float(wrap_angle(course_rad - psi0))
        sg = (1 if d >= 0.0 else -1) if abs(d) < 0.5 * math.pi else (turn if turn else 1)
        psi_f = np.append(psi_f, float(course_rad))
        sigma = np.append(sigma, sg)
    n_c, e_c, dn, de = _trial_glides(p0, float(psi0), float(z0), wind, params, rho, psi_f,
                                     sigma, terrain, _TERRAIN_SEARCH_STEP_M)
    safe = _zones_clear(terrain, n_c, e_c, dn, de, TERRAIN_ZONE_HALF_LENGTH_M)
    if not np.any(safe):
        return None
    miss = np.where(safe, np.hypot(n_c - target[0], e_c - target[1]), np.inf)
    i = int(np.argmin(miss))
    if course_rad is not None and safe[-1] and miss[-1] <= _kept_within(miss[i]):
        i = len(psi_f) - 1
    return (float(miss[i]), float(psi_f[i]),
            _turn_then_glide(p0, float(psi0), float(psi_f[i]), int(sigma[i]), rho))


def dubins_fallback(state: GuidanceState, target_ne, wind_ne, params: KinematicParams,
                    config: PlannerConfig, terrain: Heightfield | None = None, *,
                    step_m: float = DEFAULT_STEP_M,
                    radius_factor: float = DUBINS_RADIUS_FACTOR,
                    final_heading: str = "best", turn: int = 0,
                    terrain_best_effort: bool | None = None,
                    course_rad: float | None = None) -> Plan:
    """Wind-aware Dubins path to the target for a negative altitude margin (Sec. II.D).

    Planned in the air-mass frame, where the target drifts at -W: the end time T of the
    flight solves Eq. (F5) (bracketing and bisection, :func:`_time_to_go`): the path is
    aimed at the target's air-frame position at arrival, or at ground contact if the
    altitude runs out first, which is what minimises the miss.  The arcs have radius
    rho = kappa V / omega and the ground path, time and altitude follow from Eq. (F6).
    Two final headings are tried and the one with the smaller predicted miss is kept
    (ties: the first):

    * ``"into_wind"`` -- psi_F = atan2(-w_e, -w_n), the paper's final approach; in still
      air psi_F is the direction from the start to the target (``"start_to_target"``);
    * ``"direct"`` -- the free final heading of the shortest turn-then-straight path to
      the drifted target (:func:`foilpath.geometry.dubins.dubins_to_point`), which is
      what reaches farthest towards the target when the altitude runs out first.

    The sampled path ends at the first ground contact (altitude 0, or the terrain if
    given; off-grid terrain counts as 0).  If the altitude outlasts the path, the vehicle
    is assumed to hold its final heading until contact (planning has stopped).

    Parameters
    ----------
    state : GuidanceState
        Hand-off state: position (m), altitude above the target's ground (m), heading.
    target_ne : array_like (2,)
        Target (north, east), m.
    wind_ne : array_like (2,)
        Wind (w_n, w_e), m/s; the high-wind rule (F4) is applied.
    params : KinematicParams
        Kinematic model of Eq. (6).
    config : PlannerConfig
        Uses ``high_wind_factor``.
    terrain : Heightfield, optional
        Terrain, heights above the target's ground, m.
    step_m : float
        Air-path arc-length spacing of the samples, m.
    radius_factor : float
        kappa >= 1 of Eq. (F5).
    final_heading : {"best", "into_wind"}
        ``"best"``: both candidates, the smaller predicted miss kept; ``"into_wind"``:
        only the into-wind final heading (lands short, but into the wind; in still air
        the same as ``"best"``).
    turn : {-1, 0, 1}
        The first turn of the Dubins path being flown (a refresh): each candidate keeps
        it while that is at most ``TURN_HYSTERESIS_RAD`` rho longer than the shortest,
        and a candidate that keeps it is taken while its miss is within
        ``TURN_HYSTERESIS_MISS_M`` + ``TURN_HYSTERESIS_MISS_FRACTION`` of the best (a
        turn-around re-solved every second would otherwise flip between left and right,
        and the vehicle, commanded one way and then the other, never turns); 0: the
        shortest.
    terrain_best_effort : bool, optional
        Default ``config.terrain_best_effort``.  On: when the path kept would meet the
        terrain more than :data:`TERRAIN_STRIKE_HEIGHT_M` above the target's ground (a
        canyon wall or slope short of the target), the landing nearest the target on low
        ground is flown instead (:func:`terrain_safe_glide`; final-heading rule
        ``"safe_ground"``), if one exists.  A refresh of it (``course_rad``) returns to
        the path to the target only when that lands within
        :data:`TERRAIN_ZONE_HALF_LENGTH_M` of the target or on low ground about its
        contact (:func:`landing_zone_clear`), and nearer by more than
        ``TURN_HYSTERESIS_MISS_M`` + ``TURN_HYSTERESIS_MISS_FRACTION`` of its miss.  Off:
        the paths aimed at the target only.
    course_rad : float, optional
        The ``"safe_ground"`` heading being flown (a refresh), passed to
        :func:`terrain_safe_glide` with ``turn``.

    Returns
    -------
    Plan
        ``kind="dubins"``, ``n_curves=0``, empty ``control_points`` (0, 4, 2),
        ``final_approach_point`` = target; ``predicted_miss_m`` = horizontal distance
        from the predicted ground contact to the target, m.  ``extras`` holds the word,
        segment lengths, path length L and rho (m), T and the arrival time L / V (s),
        ``reaches_target`` (L <= s_c), the final-heading rule and the misses of both
        candidates, ``ground_contact`` and ``contact_ground_height_m`` (terrain height
        at the end point).  ``min_terrain_clearance_m`` is 0 at the contact point by
        construction; a terrain strike shows as a contact height above 0.
    """
    t_start = time.perf_counter()
    if not radius_factor >= 1.0:
        raise ValueError(f"radius_factor must be >= 1, got {radius_factor!r}")
    target = _as_point(target_ne, "target_ne")
    wind, high = planning_wind(wind_ne, params, config.high_wind_factor)
    p0 = state.position
    psi0, z0 = float(state.heading_rad), float(state.altitude_m)
    margin = float(_margin(p0, z0, psi0, target, wind, params)[0])
    v = params.v_ss_mps
    rho = radius_factor * v / params.yaw_rate_max_rad_s
    band = TURN_HYSTERESIS_RAD * rho if turn else 0.0

    cands = []
    if math.hypot(wind[0], wind[1]) > 0.0:
        psi_fw = math.atan2(-wind[1], -wind[0])
        cands.append(("into_wind", lambda T: dubins_shortest(p0, psi0, target - wind * T,
                                                             psi_fw, rho, turn=turn,
                                                             band_m=band)))
    else:
        d = target - p0
        psi_fs = math.atan2(d[1], d[0]) if math.hypot(d[0], d[1]) > 0.0 else psi0
        cands.append(("start_to_target", lambda T: dubins_shortest(p0, psi0, target, psi_fs,
                                                                   rho, turn=turn,
                                                                   band_m=band)))
    if final_heading not in ("best", "into_wind"):
        raise ValueError(f"final_heading must be 'best' or 'into_wind', got {final_heading!r}")
    if final_heading == "best" or len(cands) == 0 or cands[0][0] != "into_wind":
        cands.append(("direct", lambda T: dubins_to_point(p0, psi0, target - wind * T,
                                                          rho, turn=turn, band_m=band)))

    def flown(path):
        return _flight_length(path, z0, params)

    misses = {}
    solved = []
    for rule, fn in cands:
        T, path = _time_to_go(fn, v, flown)
        t, n, e, z, psi = _dubins_track(path, z0, wind, params, step_m, terrain)
        t, n, e, z, psi, contact = _truncate_at_contact(t, n, e, z, psi, terrain)
        miss = math.hypot(n[-1] - target[0], e[-1] - target[1])
        misses[rule] = miss
        solved.append((miss, rule, T, path, (t, n, e, z, psi), contact))
    best = min(solved, key=lambda c: c[0])  # ties: the first
    if turn and first_turn(best[3]) != turn:
        # the candidates often tie (a turn-around either way ends on the same line): one
        # that keeps the turn being flown wins within TURN_HYSTERESIS_MISS_M
        keep = [c for c in solved if first_turn(c[3]) == turn
                and c[0] <= best[0] + TURN_HYSTERESIS_MISS_M + TURN_HYSTERESIS_MISS_FRACTION
                * best[0]]
        if keep:
            best = min(keep, key=lambda c: c[0])
    miss, rule, T, path, (t, n, e, z, psi), contact = best
    terrain_note, course = "", None
    h_end = float(_terrain_heights(terrain, n[-1:], e[-1:])[0])
    if terrain_best_effort is None:
        terrain_best_effort = config.terrain_best_effort
    if terrain is not None and terrain_best_effort:
        # the best effort is sought when the path to the target meets high ground; a
        # refresh of a landing on safe ground (course_rad) goes back to the path to the
        # target only when that lands on low ground about its contact too, and nearer
        strike = h_end > TERRAIN_STRIKE_HEIGHT_M
        robust = not strike and (miss <= TERRAIN_ZONE_HALF_LENGTH_M
                                 or landing_zone_clear(terrain, (t, n, e, z, psi)))
        alt = (terrain_safe_glide(p0, psi0, z0, target, wind, params, rho, terrain,
                                  course_rad=course_rad, turn=turn)
               if strike or course_rad is not None else None)
        if alt is not None and (not robust or alt[0] <= miss + TURN_HYSTERESIS_MISS_M
                                + TURN_HYSTERESIS_MISS_FRACTION * miss):
            why = (f"meets the terrain {h_end:.1f} m above the target's ground" if strike
                   else "lands no nearer on low ground")
            terrain_note = (f"; the path to the target {why} {miss:.0f} m from it: heading "
                            f"{math.degrees(alt[1]) % 360.0:.0f}° instead, to land on ground "
                            f"at most {TERRAIN_STRIKE_HEIGHT_M:.0f} m above it")
            rule, course, path = "safe_ground", float(wrap_angle(alt[1])), alt[2]
            T = path.length_m / v
            t, n, e, z, psi = _dubins_track(path, z0, wind, params, step_m, terrain)
            t, n, e, z, psi, contact = _truncate_at_contact(t, n, e, z, psi, terrain)
            miss = math.hypot(n[-1] - target[0], e[-1] - target[1])
            misses[rule] = miss
        elif strike and alt is None:
            terrain_note = (f"; the path meets the terrain {h_end:.1f} m above the target's "
                            "ground and no glide within reach lands on low ground")

    if margin < 0.0:
        reason = (f"altitude margin {margin:.1f} m < 0: wind-aware Dubins path {path.word} "
                  f"(final heading {rule}), planning stops")
    else:
        reason = (f"Dubins fallback requested with altitude margin {margin:.1f} m >= 0: "
                  f"path {path.word} (final heading {rule})")
    reason += terrain_note + _high_wind_note(wind_ne, wind, high)
    extras_terrain = {"terrain_course_rad": course} if rule == "safe_ground" else {}
    return _fallback_plan(
        "dubins", target, (t, n, e, z, psi), float(miss), terrain, margin, wind, high,
        reason, t_start,
        extras={"word": path.word, "segment_lengths_m": list(path.segment_lengths_m),
                "path_length_m": path.length_m, "rho_m": rho, "time_to_go_s": float(T),
                "arrival_time_s": path.length_m / v,
                "reaches_target": bool(rule != "safe_ground"
                                       and _flight_length(path, z0, params) >= path.length_m),
                "final_heading_rule": rule, "candidate_miss_m": misses,
                "first_turn": first_turn(path),
                "ground_contact": bool(contact),
                "contact_ground_height_m": float(_terrain_heights(terrain, n[-1:], e[-1:])[0]),
                **extras_terrain},
    )


# --------------------------------------------------------------------------- circle


def _circle_pose(target, r: float, beta, sigma: int):
    """Point at bearing ``beta`` from the target on the circle and its ground course."""
    beta = np.asarray(beta, dtype=float)
    return (target[0] + r * np.cos(beta), target[1] + r * np.sin(beta),
            beta + sigma * 0.5 * math.pi)


def _best_entry(p0, gamma0: float, target, r: float, rho_e: float) -> tuple:
    """Shortest ground-frame Dubins entry onto the circle, over both directions.

    The join bearing is searched on a grid of ``_JOIN_GRID`` points and refined with a
    bounded Brent search around the best one.  Returns (path, sigma, beta_join).
    """
    def entry(beta: float, sigma: int) -> DubinsPath:
        n, e, g = _circle_pose(target, r, beta, sigma)
        return dubins_shortest(p0, gamma0, (float(n), float(e)), float(g), rho_e)

    best = None
    grid = np.linspace(-math.pi, math.pi, _JOIN_GRID, endpoint=False)
    width = 2.0 * math.pi / _JOIN_GRID
    for sigma in (1, -1):
        lengths = [entry(b, sigma).length_m for b in grid]
        b0 = float(grid[int(np.argmin(lengths))])
        res = minimize_scalar(lambda b, s=sigma: entry(b, s).length_m,
                              bounds=(b0 - width, b0 + width), method="bounded",
                              options={"xatol": 1e-3})
        for b in (b0, float(res.x)):
            path = entry(b, sigma)
            if best is None or path.length_m < best[0].length_m - 1e-9:
                best = (path, sigma, b)
    return best


def circle_fallback(state: GuidanceState, target_ne, wind_ne, params: KinematicParams,
                    config: PlannerConfig, terrain: Heightfield | None = None, *,
                    step_m: float = DEFAULT_STEP_M, revolutions: float = 3.0,
                    radius_factor: float = DUBINS_RADIUS_FACTOR) -> Plan:
    """Circle the target when the margin is positive but no Bezier path was found.

    The circle is ground-referenced, radius r = max(r_t, kappa (V + |W|)^2 / (V omega))
    about the target (Eq. F7): the vehicle crabs into the wind (F1) so its ground track
    is the circle, and the radius is enlarged from ``config.circle_radius_m`` when the
    wind would otherwise need more than omega / kappa on the downwind side.

    Entry: a Dubins path **in the ground frame** from the current ground course to a
    tangent join on the circle, with ground turn radius rho_e = kappa (V + |W|)^2 /
    (V omega); the join bearing and the direction (clockwise or counter-clockwise) are
    chosen for the shortest entry.  By (F7) a ground arc of radius rho_e never needs more
    than omega / kappa, so the entry track is flown exactly in steady wind (no
    approximation, only conservatism: upwind arcs could be tighter).  Along the whole
    track the heading comes from (F1), time from dt = ds / V_g (trapezoid rule) and
    altitude from Eq. (6), z_dot = -V_z - k_yr |psi_dot|, integrated per sample interval
    as V_z dt + k_yr |d psi| (psi is monotone on each interval).

    The path is sampled until ground contact or ``revolutions`` turns of the circle.

    Parameters
    ----------
    state : GuidanceState
        Current state (m, m, rad).
    target_ne : array_like (2,)
        Target (north, east), m.
    wind_ne : array_like (2,)
        Wind (w_n, w_e), m/s; the high-wind rule (F4) is applied.
    params : KinematicParams
        Kinematic model of Eq. (6).
    config : PlannerConfig
        Uses ``circle_radius_m`` (r_t) and ``high_wind_factor``.
    terrain : Heightfield, optional
        Terrain, heights above the target's ground, m (off-grid counts as 0).
    step_m : float
        Ground arc-length spacing of the samples, m.
    revolutions : float
        Horizon in turns of the circle after the join (> 0).
    radius_factor : float
        kappa >= 1.

    Returns
    -------
    Plan
        ``kind="circle"``.  ``predicted_miss_m`` is |z_mar| (Eq. 12 at this state): the
        Eq. (10) altitude miss of the direct turn-and-glide, i.e. the altitude the circle
        still has to bleed off (a circle never reaches the target, so no horizontal miss
        exists).  ``extras`` holds the radius used, whether it was enlarged, the
        direction, the entry word and length, ``join_index`` (first sample on the
        circle; past the end of the path if the ground comes first), ``ground_contact``,
        and T_rev (s) and dz_rev (m) of Eq. (F8).
    """
    t_start = time.perf_counter()
    if not radius_factor >= 1.0:
        raise ValueError(f"radius_factor must be >= 1, got {radius_factor!r}")
    if not (revolutions > 0.0 and math.isfinite(revolutions)):
        raise ValueError(f"revolutions must be positive and finite, got {revolutions!r}")
    target = _as_point(target_ne, "target_ne")
    wind, high = planning_wind(wind_ne, params, config.high_wind_factor)
    p0 = state.position
    psi0, z0 = float(state.heading_rad), float(state.altitude_m)
    v, vz, kyr = params.v_ss_mps, params.v_z_mps, params.k_yr_m_per_rad
    margin = float(_margin(p0, z0, psi0, target, wind, params)[0])

    wspeed = math.hypot(wind[0], wind[1])
    rho_e = required_circle_radius(wspeed, params, radius_factor)
    r = max(float(config.circle_radius_m), rho_e)
    enlarged = r > float(config.circle_radius_m)

    gamma0, _ = ground_course(psi0, wind, params)
    entry, sigma, beta_j = _best_entry(p0, gamma0, target, r, rho_e)

    s_e = np.unique(np.concatenate([entry.sample_s(step_m), entry.breakpoints()]))
    ne_e, g_e = entry.poses(s_e)
    arc = revolutions * 2.0 * math.pi * r
    s_c = np.linspace(0.0, arc, int(math.ceil(arc / step_m)) + 1)
    n_c, e_c, g_c = _circle_pose(target, r, beta_j + sigma * s_c / r, sigma)
    join_index = len(s_e) - 1  # the join is the entry's last sample, on the circle
    n = np.concatenate([ne_e[:, 0], n_c[1:]])
    e = np.concatenate([ne_e[:, 1], e_c[1:]])
    gam = np.concatenate([g_e, g_c[1:]])
    s = np.concatenate([s_e, entry.length_m + s_c[1:]])

    psi, vg = wind_triangle(gam, wind, v)
    dt = np.diff(s) * 0.5 * (1.0 / vg[:-1] + 1.0 / vg[1:])
    t = np.concatenate([[0.0], np.cumsum(dt)])
    dz = vz * dt + kyr * np.abs(wrap_angle(np.diff(psi)))
    z = z0 - np.concatenate([[0.0], np.cumsum(dz)])
    t, n, e, z, psi, contact = _truncate_at_contact(t, n, e, z, psi, terrain)

    g_rev = np.linspace(0.0, 2.0 * math.pi, 721)
    _, vg_rev = wind_triangle(g_rev, wind, v)
    t_rev = float(np.trapezoid(r / vg_rev, g_rev))
    dz_rev = vz * t_rev + 2.0 * math.pi * kyr

    direction = "clockwise" if sigma > 0 else "counter-clockwise"
    reason = (f"no valid Bezier path, altitude margin {margin:.1f} m: circling "
              f"r = {r:.1f} m {direction} about the target")
    if enlarged:
        reason += (f" (enlarged from r_t = {config.circle_radius_m:.1f} m: the wind needs "
                   f">= {rho_e:.1f} m)")
    reason += _high_wind_note(wind_ne, wind, high)
    return _fallback_plan(
        "circle", target, (t, n, e, z, psi), abs(margin), terrain, margin, wind, high,
        reason, t_start,
        extras={"radius_m": r, "radius_enlarged": enlarged, "required_radius_m": rho_e,
                "direction": direction, "entry_word": entry.word,
                "entry_length_m": entry.length_m, "join_index": int(join_index),
                "revolution_time_s": t_rev, "altitude_per_revolution_m": dz_rev,
                "ground_contact": bool(contact)},
    )


# --------------------------------------------------------------------------- best effort

INTO_WIND_FINAL_LEG_S = 5.0
"""Straight flight into the wind (s) that :func:`into_wind_fallback` keeps after its
Dubins path ends, so the vehicle has finished turning and settled before touchdown."""


_INTO_WIND_SCAN = 12  # aim points scanned on each side of the target


def into_wind_fallback(state: GuidanceState, target_ne, wind_ne, params: KinematicParams,
                       config: PlannerConfig, terrain: Heightfield | None = None, *,
                       final_leg_s: float = INTO_WIND_FINAL_LEG_S, turn: int = 0) -> Plan:
    """Land short but into the wind: the best effort when no approach via the FAP is left.

    The into-wind Dubins path (:func:`dubins_fallback`, ``final_heading="into_wind"``) is
    aimed at a point on the line through the target along the wind, a signed distance s
    from it (negative: upwind, short of the target; positive: downwind), with the
    smallest |s| (a scan of 12 points per side, then 8 bisection steps towards the
    target) for which it arrives there with at least
    ``final_leg_s`` V_z of altitude left: after it the vehicle flies straight into the
    wind.  s = 0 when the target itself is reachable that way; if no |s| up to the
    current distance + 4 ρ works, the same search without the final leg, and failing
    that the into-wind Dubins path aimed at the target.  ``predicted_miss_m`` is to the
    real target; ``extras["aim_point_ne"]`` is the point aimed at and
    ``extras["short_by_m"]`` = s.  ``turn`` is passed on to every Dubins path it tries
    (:func:`dubins_fallback`).
    """
    target = _as_point(target_ne, "target_ne")
    wind, _ = planning_wind(wind_ne, params, config.high_wind_factor)
    w = math.hypot(wind[0], wind[1])
    if w <= 1e-9:
        return dubins_fallback(state, target, wind_ne, params, config, terrain, turn=turn)
    down = np.array([wind[0], wind[1]]) / w
    z_need = params.v_z_mps * final_leg_s

    def attempt(s: float):
        p = dubins_fallback(state, target + s * down, wind_ne, params, config, terrain,
                            final_heading="into_wind", turn=turn, terrain_best_effort=False)
        t_arr = float(p.extras["arrival_time_s"])
        ok = bool(p.extras["reaches_target"]) and float(
            np.interp(t_arr, p.path.t_s, p.path.altitude_m)) >= z_need
        return ok, p

    ok, best = attempt(0.0)
    s_best = 0.0
    if not ok:
        rho = DUBINS_RADIUS_FACTOR * params.v_ss_mps / params.yaw_rate_max_rad_s
        hi = math.hypot(*(state.position - target)) + 4.0 * rho
        # feasible aim points form intervals (too far upwind is as unreachable as the
        # target): scan, then bisect from the feasible point nearest the target towards it
        grid = np.linspace(-hi, hi, 2 * _INTO_WIND_SCAN + 1)
        found = []
        for sv in sorted(grid, key=abs):
            if sv == 0.0:
                continue
            ok_s, p_s = attempt(float(sv))
            if ok_s:
                found.append((float(sv), p_s))
                break
        if not found:  # no room for the final leg: finish the turn at least, else the
            # into-wind path aimed at the target (still into the wind, not the closest)
            if final_leg_s > 0.0:
                return into_wind_fallback(state, target, wind_ne, params, config, terrain,
                                          final_leg_s=0.0, turn=turn)
            return dubins_fallback(state, target, wind_ne, params, config, terrain,
                                   final_heading="into_wind", turn=turn)
        s_best, best = found[0]
        lo = s_best - math.copysign(hi / _INTO_WIND_SCAN, s_best)  # infeasible, nearer 0
        for _ in range(8):
            mid = 0.5 * (lo + s_best)
            ok_mid, p_mid = attempt(mid)
            if ok_mid:
                best, s_best = p_mid, mid
            else:
                lo = mid
    n_end, e_end = float(best.path.north_m[-1]), float(best.path.east_m[-1])
    miss = math.hypot(n_end - target[0], e_end - target[1])
    return dataclasses.replace(
        best, predicted_miss_m=miss, final_approach_point=target.copy(),
        reason=best.reason + f"; aimed {s_best:.1f} m short of the target, into the wind",
        extras={**best.extras, "aim_point_ne": (target + s_best * down).tolist(),
                "short_by_m": s_best})
