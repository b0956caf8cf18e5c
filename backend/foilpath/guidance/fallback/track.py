"""The sampled path every fallback returns, and what all of them share: the arcs'
radius factor, the samples' ground contact, clearance and yaw rate, and the
:class:`~foilpath.guidance.plan.Plan` built from them.  Notation:
:mod:`foilpath.guidance.fallback`.

A sampled path is ``(t, n, e, z, psi)``: time from now (s), ground position (north,
east; m), altitude above the target's ground (m) and air heading (rad), one entry per
sample.  The air-frame paths (Dubins, turn-then-glide) reach the ground by

    t = s / V,  p(s) = p_a(s) + W t,  z(s) = z_0 - V_z t - k_yr s_turn(s) / rho (F6)

(s: air arc length; p_a(s): the air-frame position; s_turn: arc length flown on the
arcs, where |psi_dot| = V / rho): :func:`air_to_ground`.
"""

from __future__ import annotations

import time

import numpy as np

from ...environment.terrain import Heightfield
from ...geometry.angles import wrap_angle
from ...vehicle.parameters import KinematicParams
from ..plan import RATE_MARGIN, Plan, PlanPath

DUBINS_RADIUS_FACTOR = RATE_MARGIN
"""kappa: fallback arcs use radius kappa V / omega, i.e. yaw rate omega / kappa, leaving 5 %
of the yaw-rate authority to the tracking controller (the planner's margin too)."""

DEFAULT_STEP_M = 1.0
"""Arc-length spacing of the sampled fallback paths, m."""


def as_point(p, what: str) -> np.ndarray:
    a = np.asarray(p, dtype=float).reshape(2)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be finite, got {a}")
    return a


def terrain_heights(terrain: Heightfield | None, n, e) -> np.ndarray:
    """Ground height (m, target datum) under the points; flat 0 off the grid or without it."""
    n = np.asarray(n, dtype=float)
    if terrain is None:
        return np.zeros(n.shape)
    h = np.asarray(terrain.height(n, np.asarray(e, dtype=float)), dtype=float)
    return np.where(np.isfinite(h), h, 0.0)


def lowest_ground(terrain: Heightfield | None) -> float:
    """The lowest ground a path over ``terrain`` can meet, m (target datum): its lowest
    height, or the target's ground (0) if that is lower or there is no terrain."""
    return 0.0 if terrain is None else min(0.0, float(np.min(terrain.heights_m)))


def truncate_at_contact(t, n, e, z, psi, terrain) -> tuple:
    """Cut the sampled path at its first ground contact (clearance z - h crossing 0).

    The contact point is interpolated linearly between the bracketing samples (heading
    along the wrapped difference).  Returns (t, n, e, z, psi, contacted).
    """
    clr = z - terrain_heights(terrain, n, e)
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
    return float(np.min(z - terrain_heights(terrain, n, e)))


def air_to_ground(s, n_air, e_air, s_turn, rho: float, z0: float, wind,
                  params: KinematicParams) -> tuple:
    """Ground samples of an air-frame path, Eq. (F6).

    Parameters
    ----------
    s : ndarray
        Air arc length of the samples, m (broadcast against the others).
    n_air, e_air : ndarray
        Air-frame position p_a(s) (north, east), m.
    s_turn : ndarray
        Arc length flown on the turns up to s, m.
    rho : float
        Turn radius of the arcs, m (|psi_dot| = V / rho on them).
    z0 : float
        Altitude at s = 0 above the target's ground, m.
    wind : array_like (2,)
        Wind (w_n, w_e) as planned, m/s.
    params : KinematicParams
        V_ss, V_z (m/s) and k_yr (m/rad).

    Returns
    -------
    t, n, e, z : ndarray
        Time s / V (s), ground position p_a + W t (m) and altitude
        z0 - V_z t - k_yr s_turn / rho (m).
    """
    t = s / params.v_ss_mps
    n = n_air + wind[0] * t
    e = e_air + wind[1] * t
    z = z0 - params.v_z_mps * t - params.k_yr_m_per_rad * s_turn / rho
    return t, n, e, z


def fallback_plan(kind: str, target, sampled, miss: float, terrain, margin: float, wind,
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
