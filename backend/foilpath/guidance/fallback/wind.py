"""The wind as the fallbacks plan it: the wind triangle (paper Fig. 4) and the high-wind
rule (Sec. II.E).  Notation: :mod:`foilpath.guidance.fallback`.

Wind triangle.  To hold ground course gamma at airspeed V, with crosswind c (positive to
the right of the course) and along-course wind a,

    c = -w_n sin gamma + w_e cos gamma,   a = w_n cos gamma + w_e sin gamma
    psi = gamma - asin(c / V),   V_g = a + sqrt(V^2 - c^2)                     (F1)

infeasible when |c| > V or V_g <= 0.  (The ground course of a heading, the inverse, is
:func:`foilpath.guidance.kinematics.ground_course`.)

High wind (Sec. II.E): if |W| >= V the wind is planned as

    W_used = f V W / |W|,  f = PlannerConfig.high_wind_factor (0.95)          (F4)
"""

from __future__ import annotations

import math

import numpy as np

from ...geometry.angles import wrap_angle
from ...vehicle.parameters import KinematicParams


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


def high_wind_note(wind_ne, used, high: bool) -> str:
    if not high:
        return ""
    return (f"; high wind {math.hypot(*np.asarray(wind_ne, dtype=float)):.2f} m/s >= V_ss, "
            f"planned at {math.hypot(*used):.2f} m/s")
