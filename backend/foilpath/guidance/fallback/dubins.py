"""The wind-aware Dubins fallback (Sec. II.D) for a negative altitude margin, and its
refresh in the closed loop (the turn and the safe-ground heading being flown).
Notation: :mod:`foilpath.guidance.fallback`.

Dubins fallback, air-mass frame: the air frame moves with W, so the target drifts at -W.
The time to go T (the end of the flight) solves

    min(L(T), s_c(T)) = V T,   L(T) = |Dubins((p_0, psi_0) -> (x_t - W T, psi_F), rho)|,
    rho = kappa V / omega                                                      (F5)

s_c(T): air arc length along that path at which the altitude (F6) reaches 0.  With
altitude to spare this is the L(T) = V T of the reference notes (the path arrives where
the target is at T); when the vehicle is too low the path is aimed at where the target
is, in the air frame, at ground contact, and the ground miss is then the air-frame
distance L(T) - V T still to go.  The ground path and altitude follow from the air
path p_a(s) (arc length s) by Eq. (F6) (:func:`.track.air_to_ground`):

    t = s / V,  p(s) = p_a(s) + W t,  z(s) = z_0 - V_z t - k_yr s_turn(s) / rho (F6)

(s_turn: arc length flown on the arcs, where |psi_dot| = V / rho).
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np

from ...environment.terrain import Heightfield
from ...geometry.angles import wrap_angle
from ...geometry.dubins import DubinsPath, dubins_shortest, dubins_to_point, first_turn
from ...vehicle.parameters import KinematicParams
from ..plan import GuidanceState, Plan, PlannerConfig
from .margin import fallback_start
from .safe_glide import (
    TERRAIN_STRIKE_HEIGHT_M,
    TERRAIN_ZONE_HALF_LENGTH_M,
    landing_zone_clear,
    terrain_safe_glide,
)
from .track import (
    DEFAULT_STEP_M,
    DUBINS_RADIUS_FACTOR,
    air_to_ground,
    fallback_plan,
    lowest_ground,
    terrain_heights,
    truncate_at_contact,
)
from .wind import high_wind_note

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


def dubins_track(path: DubinsPath, z0: float, wind, params: KinematicParams, step_m: float,
                  terrain) -> tuple:
    """Ground samples (t, n, e, z, psi) of an air-frame path, Eq. (F6), then straight on.

    After the path ends the vehicle keeps its final heading (planning has stopped) until
    it is below the lowest ground it could meet; the caller cuts at the contact.
    """
    v, vz = params.v_ss_mps, params.v_z_mps
    s = np.unique(np.concatenate([path.sample_s(step_m), path.breakpoints()]))
    ne_air, psi = path.poses(s)
    t, n, e, z = air_to_ground(s, ne_air[:, 0], ne_air[:, 1], path.turning_length(s),
                               path.rho_m, z0, wind, params)
    floor = lowest_ground(terrain)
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
    if final_heading not in ("best", "into_wind"):
        raise ValueError(f"final_heading must be 'best' or 'into_wind', got {final_heading!r}")
    target, wind, high, p0, psi0, z0, margin = fallback_start(
        state, target_ne, wind_ne, params, config.high_wind_factor)
    v = params.v_ss_mps
    rho = radius_factor * v / params.yaw_rate_max_rad_s
    band = TURN_HYSTERESIS_RAD * rho if turn else 0.0

    def sampled(rule: str, time_to_go_s: float, path: DubinsPath) -> _Candidate:
        return _sampled(rule, time_to_go_s, path, z0, target, wind, params, step_m, terrain)

    def flown(path):
        return _flight_length(path, z0, params)

    solved = [sampled(rule, *_time_to_go(fn, v, flown)) for rule, fn in
              _final_headings(p0, psi0, target, wind, rho, turn, band, final_heading)]
    misses = {c.rule: c.miss_m for c in solved}
    best = _keep_turn(solved, turn)
    if terrain_best_effort is None:
        terrain_best_effort = config.terrain_best_effort
    terrain_note, course = "", None
    if terrain is not None and terrain_best_effort:
        best, terrain_note, course = _safe_ground(best, state, target, wind, params, rho,
                                                  terrain, course_rad, turn, sampled)
        if course is not None:
            misses[best.rule] = best.miss_m
    path, rule = best.path, best.rule
    n, e = best.track[1], best.track[2]
    reason = _reason(margin, path, rule) + terrain_note + high_wind_note(wind_ne, wind, high)
    extras_terrain = {"terrain_course_rad": course} if rule == "safe_ground" else {}
    return fallback_plan(
        "dubins", target, best.track, float(best.miss_m), terrain, margin, wind, high,
        reason, t_start,
        extras={"word": path.word, "segment_lengths_m": list(path.segment_lengths_m),
                "path_length_m": path.length_m, "rho_m": rho,
                "time_to_go_s": float(best.time_to_go_s),
                "arrival_time_s": path.length_m / v,
                "reaches_target": bool(rule != "safe_ground"
                                       and _flight_length(path, z0, params) >= path.length_m),
                "final_heading_rule": rule, "candidate_miss_m": misses,
                "first_turn": first_turn(path),
                "ground_contact": bool(best.contact),
                "contact_ground_height_m": float(terrain_heights(terrain, n[-1:], e[-1:])[0]),
                **extras_terrain},
    )


class _Candidate(NamedTuple):
    """One final heading of the Dubins fallback, solved and sampled (:func:`_sampled`)."""

    miss_m: float  # horizontal miss of the predicted ground contact, m
    rule: str  # the final-heading rule ("into_wind", "direct", "safe_ground", ...)
    time_to_go_s: float  # T of Eq. (F5), s (L / V for "safe_ground")
    path: DubinsPath  # the air-frame path
    track: tuple  # (t, n, e, z, psi), cut at the ground contact
    contact: bool  # the track meets the ground


def _final_headings(p0, psi0: float, target, wind, rho: float, turn: int, band: float,
                    final_heading: str) -> list:
    """The final-heading candidates of :func:`dubins_fallback`: ``(rule, path_fn)`` with
    ``path_fn(T)`` the air-frame path to the target's air-frame position at T (Eq. F5)."""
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
    if final_heading == "best" or cands[0][0] != "into_wind":
        cands.append(("direct", lambda T: dubins_to_point(p0, psi0, target - wind * T,
                                                          rho, turn=turn, band_m=band)))
    return cands


def _sampled(rule: str, time_to_go_s: float, path: DubinsPath, z0: float, target, wind,
             params: KinematicParams, step_m: float, terrain) -> _Candidate:
    """A candidate's track (Eq. F6, then straight on), cut at its ground contact, and
    its horizontal miss."""
    t, n, e, z, psi = dubins_track(path, z0, wind, params, step_m, terrain)
    t, n, e, z, psi, contact = truncate_at_contact(t, n, e, z, psi, terrain)
    miss = math.hypot(n[-1] - target[0], e[-1] - target[1])
    return _Candidate(miss, rule, time_to_go_s, path, (t, n, e, z, psi), contact)


def _within_turn_tolerance(miss_m: float, best_miss_m: float) -> bool:
    """A candidate that keeps the turn being flown is preferred while its miss is within
    ``TURN_HYSTERESIS_MISS_M`` + ``TURN_HYSTERESIS_MISS_FRACTION`` of the best one's."""
    return (miss_m <= best_miss_m + TURN_HYSTERESIS_MISS_M
            + TURN_HYSTERESIS_MISS_FRACTION * best_miss_m)


def _keep_turn(solved: list, turn: int) -> _Candidate:
    """The candidate with the smallest miss (ties: the first), or, under a preferred
    first turn ``turn``, the best one that keeps it within the turn tolerance."""
    best = min(solved, key=lambda c: c.miss_m)  # ties: the first
    if turn and first_turn(best.path) != turn:
        # the candidates often tie (a turn-around either way ends on the same line): one
        # that keeps the turn being flown wins within TURN_HYSTERESIS_MISS_M
        keep = [c for c in solved if first_turn(c.path) == turn
                and _within_turn_tolerance(c.miss_m, best.miss_m)]
        if keep:
            best = min(keep, key=lambda c: c.miss_m)
    return best


def _safe_ground(best: _Candidate, state: GuidanceState, target, wind,
                 params: KinematicParams, rho: float, terrain: Heightfield,
                 course_rad: float | None, turn: int, sampled) -> tuple:
    """The terrain-aware best effort of :func:`dubins_fallback` over ``best``.

    Sought when the path to the target meets high ground; a refresh of a landing on safe
    ground (``course_rad``) goes back to the path to the target only when that lands on
    low ground about its contact too, and nearer.  Returns ``(candidate, note, course)``:
    the :func:`terrain_safe_glide` landing (rule ``"safe_ground"``, ``course`` its final
    heading in (-pi, pi]) or ``best`` itself (``course`` None), and the reason's note.
    """
    n, e = best.track[1], best.track[2]
    miss = best.miss_m
    h_end = float(terrain_heights(terrain, n[-1:], e[-1:])[0])
    strike = h_end > TERRAIN_STRIKE_HEIGHT_M
    robust = not strike and (miss <= TERRAIN_ZONE_HALF_LENGTH_M
                             or landing_zone_clear(terrain, best.track))
    alt = (terrain_safe_glide(state.position, float(state.heading_rad),
                              float(state.altitude_m), target, wind, params, rho, terrain,
                              course_rad=course_rad, turn=turn)
           if strike or course_rad is not None else None)
    if alt is not None and (not robust or _within_turn_tolerance(alt[0], miss)):
        why = (f"meets the terrain {h_end:.1f} m above the target's ground" if strike
               else "lands no nearer on low ground")
        note = (f"; the path to the target {why} {miss:.0f} m from it: heading "
                f"{math.degrees(alt[1]) % 360.0:.0f}° instead, to land on ground "
                f"at most {TERRAIN_STRIKE_HEIGHT_M:.0f} m above it")
        path = alt[2]
        return (sampled("safe_ground", path.length_m / params.v_ss_mps, path), note,
                float(wrap_angle(alt[1])))
    if strike and alt is None:
        return best, (f"; the path meets the terrain {h_end:.1f} m above the target's "
                      "ground and no glide within reach lands on low ground"), None
    return best, "", None


def _reason(margin: float, path: DubinsPath, rule: str) -> str:
    """The Dubins fallback's reason, before the terrain and high-wind notes."""
    if margin < 0.0:
        return (f"altitude margin {margin:.1f} m < 0: wind-aware Dubins path {path.word} "
                f"(final heading {rule}), planning stops")
    return (f"Dubins fallback requested with altitude margin {margin:.1f} m >= 0: "
            f"path {path.word} (final heading {rule})")
