"""Homing approach: the brake and heading whose steady glide lands on the target.

A strong wind (about 0.7 V_ss and more) leaves a Bézier plan little room: every loop that
burns height drifts downwind, and a leg flown back into the wind at V_ss − |W| is the one
a strengthening gust leaves short (docs/benchmarks.md, bench-campaign: the misses beyond
25 m of the ``foilpath`` profile lie above 0.5 V_ss and end short).  Both brakes change
the vehicle's airspeed from V_h(0) = V_ss to V_h(1) (7.56 → 4.48 m/s for the reference
vehicle, ``sim.closed_loop.brake_polar``), so in such a wind the vehicle can advance,
hold or back over the ground while facing the wind.  The homing approach uses that: at
every step it asks which symmetric brake δ and heading ψ make the steady glide carry the
vehicle from where it is onto the target at touchdown, and flies them.  It is a law, not
a plan: a gust changes the answer at the next step.

Notation (docs/conventions.md): d = (north, east) offset from the vehicle to the target,
m; h its height above the target, m; W = (w_n, w_e) the wind estimate, m/s; V_h(δ),
V_z(δ) the straight-glide polar against symmetric brake δ ∈ [0, δ_max].  Touchdown comes
after t(δ) = h / V_z(δ); the ground velocity that reaches the target then is d / t(δ), so
the air velocity needed at brake δ is

    r(δ) = d V_z(δ) / h − W                                                      (K1)

and δ is flyable when its airspeed is that large:

    f(δ) = |r(δ)| − V_h(δ) = 0,     ψ = atan2(r_e(δ), r_n(δ))                     (K2)

f increases with δ on the reference polar (more brake: slower, and about as steep or
steeper, so |r| changes little while V_h falls).  Three cases:

* f(0) ≥ 0 — out of reach: no brake, heading along r(0) (the farthest glide toward the
  target; the vehicle lands short);
* f(δ_max) ≤ 0 — too much energy even at full brake: δ_max, and the heading turned off
  r(δ_max) by ±acos(|r| / V_h(δ_max)) so that the component along r is |r| (a zig-zag
  about the line of r, each leg flown until the target lies ``SWITCH_M`` beyond it);
* else the root δ* of (K2), interpolated on the polar.

Near the ground the heading is held within

    lim(z) = 30° + 60° clip((z_agl − 10 m) / 25 m, 0, 1)                         (K3)

of into-the-wind (the landing counts as into the wind within 45°).  Over terrain
(``landing_height``), a heading that (K3) turns onto a glide coming down on high ground
(a canyon's side slope: :func:`glide_landing_height`) is turned back towards the law's
heading, a quarter of the way at a time, until the glide lands on low ground; if none
does, the one landing lowest is flown.

When to hand over (:func:`homing_reachable`): the loop switches from its plan to the
homing approach once the wind estimate is at least ``GlideSettings.homing_wind_ratio``
V_ss and, from the state predicted after the turn onto ψ (an arc at ψ̇_max drifting with
W, (F2) of :mod:`.fallback`), the target is in reach with a margin (the offset scaled by
1 / (1 − m) is still reached at δ = 0) and the height can be spent with at most a little
zig-zag (f(δ_max) ≥ −b V_z(δ_max), b = ``homing_back``): a vehicle far upwind with height
to burn keeps its Bézier plan, whose loops burn it, until the cone of the brakes reaches it.
"""

from __future__ import annotations

import functools
import math
import time
from typing import NamedTuple

import numpy as np

from ..environment.terrain import Heightfield
from ..geometry.angles import wrap_angle
from ..vehicle.parameters import KinematicParams
from .fallback import (
    TERRAIN_STRIKE_HEIGHT_M,
    TERRAIN_ZONE_HALF_LENGTH_M,
    fallback_plan,
    terrain_heights,
    truncate_at_contact,
    turn_position,
    zone_heights,
)
from .plan import Plan, PlanKind

SWITCH_M = 2.0
"""Dead band of the zig-zag's side switch, m: a leg is flown until the target lies this
far on the other side of the line of r."""


class HomingCommand(NamedTuple):
    """What the homing law asks for (:func:`homing_command`).

    Attributes
    ----------
    heading_rad : float
        Yaw to hold, rad (clockwise from north; not wrapped).
    brake : float
        Symmetric brake δ, in [0, δ_max].
    case : str
        "reach" (the root of (K2)), "short" (out of reach) or "long" (zig-zag).
    side : int
        Side of the zig-zag leg (+1 right of r, −1 left); passed back in at the next call.
    """

    heading_rad: float
    brake: float
    case: str
    side: int


def _polar_to(polar: tuple, max_brake: float) -> tuple:
    """The polar (δ, V_h, V_z) cut at ``max_brake`` (its last sample interpolated)."""
    ds, vh, vz = (np.asarray(a, dtype=float) for a in polar)
    k = int(np.searchsorted(ds, max_brake, side="right"))
    if k >= ds.size:
        return ds, vh, vz
    k = max(k, 1)
    return (np.append(ds[:k], max_brake), np.append(vh[:k], np.interp(max_brake, ds, vh)),
            np.append(vz[:k], np.interp(max_brake, ds, vz)))


def needed_air_velocity(offset_ne, height_m: float, wind_ne, polar: tuple) -> tuple:
    """(K1): r(δ) = d V_z(δ) / h − W at each brake of ``polar``.

    Parameters
    ----------
    offset_ne : (float, float)
        Target minus vehicle position (north, east), m.
    height_m : float
        Height above the target, m (kept ≥ 0.1).
    wind_ne : (float, float)
        Wind estimate (w_n, w_e), m/s.
    polar : (ndarray, ndarray, ndarray)
        δ, V_h(δ) (m/s), V_z(δ) (m/s).

    Returns
    -------
    r_n, r_e, r : ndarray
        Components and size of r(δ), m/s.
    """
    _, _, vz = polar
    h = max(float(height_m), 0.1)
    rn = offset_ne[0] * vz / h - wind_ne[0]
    re = offset_ne[1] * vz / h - wind_ne[1]
    return rn, re, np.hypot(rn, re)


_GLIDE_STEP_M = 2.0  # ground spacing of glide_landing_height's samples, m
_RELAX = (0.25, 0.5, 0.75, 1.0)  # fractions of the way back from (K3)'s heading to the law's


def glide_landing_height(terrain: Heightfield, north_m: float, east_m: float,
                         altitude_m: float, heading_rad: float, brake: float, wind_ne,
                         polar: tuple) -> float:
    """Highest ground, m above the target's, within ``TERRAIN_ZONE_HALF_LENGTH_M`` along
    the ground course of where the straight glide at ``heading_rad`` and symmetric brake
    ``brake`` (the polar's V_h(δ), V_z(δ), in the wind ``wind_ne``) from the given point
    comes down (``fallback.landing_zone_clear``'s zone): at most
    ``TERRAIN_STRIKE_HEIGHT_M`` is low ground.  ``altitude_m`` is above the target's
    ground."""
    ds, vh, vz = polar
    v, sink = float(np.interp(brake, ds, vh)), float(np.interp(brake, ds, vz))
    gn = v * math.cos(heading_rad) + wind_ne[0]
    ge = v * math.sin(heading_rad) + wind_ne[1]
    g = math.hypot(gn, ge)
    floor = min(0.0, float(np.min(terrain.heights_m)))
    t_end = max(altitude_m - floor, 0.0) / max(sink, 1e-3)
    k = max(int(math.ceil(g * t_end / _GLIDE_STEP_M)), 1)
    t = np.linspace(0.0, t_end, k + 1)
    _, n, e, _, _, _ = truncate_at_contact(t, north_m + gn * t, east_m + ge * t,
                                            altitude_m - sink * t,
                                            np.full(t.shape, heading_rad), terrain)
    un, ue = (gn, ge) if g > 1e-6 else (math.cos(heading_rad), math.sin(heading_rad))
    return float(zone_heights(terrain, n[-1:], e[-1:], np.array([un]), np.array([ue]),
                               TERRAIN_ZONE_HALF_LENGTH_M)[0])


def terrain_is_low(terrain: Heightfield | None) -> bool:
    """True when no ground of ``terrain`` is more than ``TERRAIN_STRIKE_HEIGHT_M`` above
    the target's (flat ground: no landing can strike, so the law needs no terrain check)."""
    return terrain is None or float(np.max(terrain.heights_m)) <= TERRAIN_STRIKE_HEIGHT_M


def homing_command(offset_ne, height_m: float, height_agl_m: float, wind_ne, polar: tuple,
                   max_brake: float, side: int = 1, landing_height=None) -> HomingCommand:
    """The homing law, Eqs. (K1)-(K3) of the module docstring.

    Parameters
    ----------
    offset_ne : (float, float)
        Target minus vehicle position (north, east), m.
    height_m : float
        Height above the target, m.
    height_agl_m : float
        Height above the ground under the vehicle, m (the landing heading, (K3)).
    wind_ne : (float, float)
        Wind estimate (w_n, w_e), m/s.
    polar : (ndarray, ndarray, ndarray)
        Straight-glide polar δ, V_h(δ), V_z(δ) (``sim.closed_loop.brake_polar``).
    max_brake : float
        Largest symmetric brake, in (0, 1].
    side : int
        Side of the zig-zag leg at the previous call (+1 or −1).
    landing_height : callable, optional
        ``landing_height(heading_rad, brake) -> float``: the highest ground about where
        the straight glide from the vehicle on that heading at that brake comes down, m
        (:func:`glide_landing_height`); given over terrain, (K3) is relaxed towards the
        law's heading when its own heading's glide comes down on high ground (module
        docstring).

    Returns
    -------
    HomingCommand
    """
    return _command(offset_ne, height_m, height_agl_m, wind_ne, _polar_to(polar, max_brake),
                    side, landing_height)


def _command(offset_ne, height_m: float, height_agl_m: float, wind_ne, p: tuple,
             side: int, landing_height=None) -> HomingCommand:
    """:func:`homing_command` on a polar ``p`` already cut at the largest brake."""
    ds, vh, vz = p
    rn, re, rm = needed_air_velocity(offset_ne, height_m, wind_ne, p)
    f = rm - vh  # (K2): > 0 short at that brake, < 0 long
    psi_w = math.atan2(-wind_ne[1], -wind_ne[0])
    lim = math.radians(30.0 + 60.0 * min(max((height_agl_m - 10.0) / 25.0, 0.0), 1.0))

    def held(psi: float, brake: float) -> float:  # (K3), relaxed over high ground
        off = float(wrap_angle(psi - psi_w))
        kept = psi_w + float(np.clip(off, -lim, lim))
        if landing_height is None or abs(off) <= lim:
            return kept
        best, h_best = kept, landing_height(kept, brake)
        back = float(wrap_angle(psi - kept))
        for frac in _RELAX:
            if h_best <= TERRAIN_STRIKE_HEIGHT_M:
                break
            cand = kept + frac * back
            h = landing_height(cand, brake)
            if h < h_best:
                best, h_best = cand, h
        return best

    if f[0] >= 0.0:
        return HomingCommand(held(math.atan2(re[0], rn[0]), 0.0), 0.0, "short", side)
    if f[-1] > 0.0:
        k = int(np.argmax(f > 0.0))  # f[k - 1] ≤ 0 < f[k] (k ≥ 1): interpolate the root
        x = f[k - 1] / (f[k - 1] - f[k])
        d = float(ds[k - 1] + x * (ds[k] - ds[k - 1]))
        psi = math.atan2(re[k - 1] + x * (re[k] - re[k - 1]),
                         rn[k - 1] + x * (rn[k] - rn[k - 1]))
        return HomingCommand(held(psi, d), d, "reach", side)
    # too much energy at full brake: legs at ±off from r, whose component along r is |r|
    off = math.acos(min(float(rm[-1] / vh[-1]), 1.0))
    ang = math.atan2(re[-1], rn[-1])
    # the target's offset to the right of the line of r; a leg to the right (side +1)
    # is flown until the target lies SWITCH_M to its left, and back
    lat = -offset_ne[0] * math.sin(ang) + offset_ne[1] * math.cos(ang)
    if side > 0 and lat < -SWITCH_M:
        side = -1
    elif side < 0 and lat > SWITCH_M:
        side = 1
    return HomingCommand(held(ang + side * off, float(ds[-1])), float(ds[-1]), "long", side)


class TurnOnto(NamedTuple):
    """The state after a turn at the largest yaw rate onto a heading (Eq. F2 of
    :mod:`.fallback`): position (north, east), m, altitude, m, the turn, rad, and its
    duration, s."""

    north_m: float
    east_m: float
    altitude_m: float
    turn_rad: float
    duration_s: float


def turn_onto(north_m: float, east_m: float, altitude_m: float, yaw_rad: float,
              heading_rad: float, wind_ne, v_ss_mps: float, v_z_mps: float,
              k_yr_m_per_rad: float, yaw_rate_max_rad_s: float) -> TurnOnto:
    """Where a turn from ``yaw_rad`` onto ``heading_rad`` (the shorter way, at ψ̇_max, in
    the wind ``wind_ne``) ends: (F2) of :mod:`.fallback` with the extra sink of Eq. (6)."""
    dpsi = float(wrap_angle(heading_rad - yaw_rad))
    w = yaw_rate_max_rad_s
    tt = abs(dpsi) / w
    n, e = turn_position((north_m, east_m), yaw_rad, 1 if dpsi >= 0.0 else -1, tt, wind_ne,
                          v_ss_mps, w)
    return TurnOnto(float(n), float(e), altitude_m - tt * (v_z_mps + k_yr_m_per_rad * w),
                    dpsi, tt)


def homing_reachable(offset_ne, height_m: float, wind_ne, polar: tuple, max_brake: float,
                     margin: float, back: float) -> bool:
    """The hand-over test of the module docstring: the target is reached at δ = 0 with
    the offset scaled by 1 / (1 − ``margin``), and f(δ_max) ≥ −``back`` V_z(δ_max) (the
    height is spent with at most a little zig-zag)."""
    p = _polar_to(polar, max_brake)
    _, vh, vz = p
    s = 1.0 / (1.0 - margin)
    _, _, rm = needed_air_velocity((offset_ne[0] * s, offset_ne[1] * s), height_m,
                                   wind_ne, p)
    if rm[0] > vh[0]:
        return False
    _, _, rm = needed_air_velocity(offset_ne, height_m, wind_ne, p)
    return bool(rm[-1] >= vh[-1] - back * vz[-1])


def homing_plan(position_ne, altitude_m: float, yaw_rad: float, target_ne, wind_ne,
                polar: tuple, max_brake: float, params: KinematicParams,
                terrain: Heightfield | None = None, *, dt_s: float = 0.25,
                max_time_s: float = 600.0, t_start: float | None = None) -> Plan:
    """The homing approach as a :class:`~foilpath.guidance.plan.Plan` (kind "homing"):
    the law of :func:`homing_command` flown in the kinematic model (Eq. 6 with the brake
    polar's V_h(δ), V_z(δ) and the yaw turning at most ψ̇_max, with the extra sink
    k_yr |ψ̇|) in the steady wind ``wind_ne`` from the state to ground contact.  What the
    loop flies is the law itself, re-solved every step in the newest estimate; this is
    its prediction (drawn, and its ``predicted_miss_m`` the horizontal miss at contact).

    Parameters
    ----------
    position_ne : (float, float)
        Vehicle (north, east), m.
    altitude_m, yaw_rad : float
        Altitude above the target's ground (m) and yaw (rad).
    target_ne, wind_ne : (float, float)
        Target (north, east), m; wind estimate (w_n, w_e), m/s.
    polar : (ndarray, ndarray, ndarray)
        Straight-glide polar δ, V_h(δ), V_z(δ).
    max_brake : float
        Largest symmetric brake.
    params : KinematicParams
        ψ̇_max and k_yr.
    terrain : Heightfield or None
        Ground heights (None: flat, 0).
    dt_s, max_time_s : float
        Step and time limit of the prediction, s.
    t_start : float or None
        ``time.perf_counter()`` at the start of the call (solve time); None: now.
    """
    t0 = time.perf_counter() if t_start is None else t_start
    ds, vh, vz = polar
    cut = _polar_to(polar, max_brake)  # once, not at every step
    tn, te = float(target_ne[0]), float(target_ne[1])
    n, e, z, psi = float(position_ne[0]), float(position_ne[1]), float(altitude_m), float(yaw_rad)
    step = params.yaw_rate_max_rad_s * dt_s
    side, t = 1, 0.0
    low = terrain_is_low(terrain)
    out = [(t, n, e, z, psi)]
    first = None
    while t < max_time_s:
        g = (0.0 if terrain is None
             else terrain_heights(terrain, np.array([n]), np.array([e]))[0])
        if z - g <= 0.0:
            break
        ok = (None if low else functools.partial(glide_landing_height, terrain, n, e, z,
                                                 wind_ne=wind_ne, polar=polar))
        cmd = _command((tn - n, te - e), z, z - g, wind_ne, cut, side, ok)
        first = first or cmd.case
        side = cmd.side
        dpsi = min(max(float(wrap_angle(cmd.heading_rad - psi)), -step), step)
        psi += dpsi
        v = float(np.interp(cmd.brake, ds, vh))
        n += (v * math.cos(psi) + wind_ne[0]) * dt_s
        e += (v * math.sin(psi) + wind_ne[1]) * dt_s
        z -= (float(np.interp(cmd.brake, ds, vz)) + params.k_yr_m_per_rad * abs(dpsi) / dt_s) * dt_s
        t += dt_s
        out.append((t, n, e, z, psi))
    tt, nn, ee, zz, pp = (np.array(c) for c in zip(*out))
    tt, nn, ee, zz, pp, _ = truncate_at_contact(tt, nn, ee, zz, pp, terrain)
    miss = math.hypot(nn[-1] - tn, ee[-1] - te)
    w = (float(wind_ne[0]), float(wind_ne[1]))
    return fallback_plan(PlanKind.HOMING, np.array([tn, te]), (tt, nn, ee, zz, pp), miss,
                          terrain, math.nan, w, False,
                          f"homing approach in a {math.hypot(*w):.2f} m/s wind "
                          f"(the law starts '{first or 'short'}')", t0, {})


def homing_clear(plan: Plan, terrain: Heightfield | None, buffer_m: float) -> bool:
    """True when the law's predicted glide over flat ground (:func:`homing_plan` with
    ``terrain=None``: down to the target's ground) keeps clear of ``terrain``: every
    sample but the last is at least min(``buffer_m``, z / 2) above the ground under it
    (z its height above the target's ground: the glide comes down to the target, so near
    the end less clearance is asked).  Flat terrain: always."""
    p = plan.path
    if terrain is None or len(p.t_s) < 2:
        return True
    n, e, z = p.north_m[:-1], p.east_m[:-1], p.altitude_m[:-1]
    clr = z - terrain_heights(terrain, n, e)
    return bool(np.all(clr >= np.minimum(buffer_m, 0.5 * np.maximum(z, 0.0))))
