"""The terrain-safe glide: the Dubins fallback's best effort over high ground, the
landing nearest the target on ground that is not a terrain strike.  Notation:
:mod:`foilpath.guidance.fallback`; the glides follow Eqs. (F2) (the turn) and (F6) (air
path to ground, :func:`.track.air_to_ground`).
"""

from __future__ import annotations

import math

import numpy as np

from ...environment.terrain import Heightfield
from ...geometry.angles import wrap_angle
from ...geometry.dubins import DubinsPath
from ...vehicle.parameters import KinematicParams
from .track import air_to_ground, lowest_ground, terrain_heights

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


def _turn_then_glide(p0, psi0: float, psi_f: float, sigma: int, rho: float) -> DubinsPath:
    """Air-frame path: a turn of sign ``sigma`` (+1 right, -1 left) from ``psi0`` onto
    the heading ``psi_f`` (none when they are equal), after which the track of
    :func:`dubins_track` flies straight on until ground contact."""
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
    z0 - V_z s / V - k_yr min(s, a) / rho: Eq. (F6), :func:`.track.air_to_ground`, as for
    the Dubins fallback's paths.  Samples every
    ``step_m`` of air path until the altitude would fall below the lowest ground.

    Returns
    -------
    n_c, e_c : ndarray
        Contact point of each trial (linear between the bracketing samples), m.
    dn, de : ndarray
        Ground displacement over the last sample interval before the contact (its
        direction: the final ground course), m.
    """
    v, vz = params.v_ss_mps, params.v_z_mps
    arc = _turn_arcs(psi_f, psi0, sigma) * rho  # arc length, m
    s_max = float(np.max(arc)) + (z0 - lowest_ground(terrain)) * v / vz + 2.0 * step_m
    s = np.arange(0.0, s_max + step_m, step_m)[None, :]
    n_air, e_air, s_arc = _turn_then_straight(p0, psi0, psi_f, sigma, arc, rho, s)
    _, n, e, z = air_to_ground(s, n_air, e_air, s_arc, rho, z0, wind, params)
    return _first_contacts(z - terrain_heights(terrain, n, e), n, e)


def _turn_then_straight(p0, psi0: float, psi_f: np.ndarray, sigma: np.ndarray,
                        arc: np.ndarray, rho: float, s: np.ndarray) -> tuple:
    """Air-frame positions (north, east; m) and arc length turned (m) of the trials of
    :func:`_trial_glides` at the air arc lengths ``s`` (shape (1, k)): the turn of
    length ``arc[i]`` (Eq. F2 in the air frame), then straight along ``psi_f[i]``;
    arrays of shape (trials, k)."""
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
    return n_air, e_air, s_arc


def _first_contacts(clr: np.ndarray, n: np.ndarray, e: np.ndarray) -> tuple:
    """Each row's first ground contact (clearance ``clr`` crossing 0, linear between the
    bracketing samples; the last sample when none) and the ground displacement over the
    sample interval before it: ``(n_c, e_c, dn, de)`` of :func:`_trial_glides`."""
    below = clr <= 0.0
    k = np.where(below.any(axis=1), np.argmax(below, axis=1), clr.shape[1] - 1)
    rows = np.arange(clr.shape[0])
    km = np.maximum(k - 1, 0)
    c0, c1 = clr[rows, km], clr[rows, k]
    den = c0 - c1
    f = np.where((k > 0) & (np.abs(den) > 0.0), c0 / np.where(den == 0.0, 1.0, den), 0.0)
    n_c = n[rows, km] + f * (n[rows, k] - n[rows, km])
    e_c = e[rows, km] + f * (e[rows, k] - e[rows, km])
    k2 = np.maximum(k, 1)
    return n_c, e_c, n[rows, k2] - n[rows, k2 - 1], e[rows, k2] - e[rows, k2 - 1]


def zone_heights(terrain: Heightfield, n_c, e_c, dn, de, half_length_m: float) -> np.ndarray:
    """Highest ground (m, target datum) within ``half_length_m`` of each contact along its
    ground course (dn, de): the landing zone of :func:`landing_zone_clear`."""
    s = np.arange(-half_length_m, half_length_m + 0.5 * _ZONE_STEP_M, _ZONE_STEP_M)[None, :]
    d = np.hypot(dn, de)
    un = np.where(d > 1e-9, dn / np.where(d > 1e-9, d, 1.0), 0.0)[:, None]
    ue = np.where(d > 1e-9, de / np.where(d > 1e-9, d, 1.0), 0.0)[:, None]
    return np.max(terrain_heights(terrain, n_c[:, None] + s * un, e_c[:, None] + s * ue),
                  axis=1)


def _zones_clear(terrain: Heightfield, n_c, e_c, dn, de, half_length_m: float) -> np.ndarray:
    """:func:`landing_zone_clear` for many contacts at once (ground course (dn, de))."""
    return zone_heights(terrain, n_c, e_c, dn, de, half_length_m) <= TERRAIN_STRIKE_HEIGHT_M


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
