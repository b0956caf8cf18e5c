"""The hand-over from planned paths to the homing approach in a strong wind
(``GlideSettings.homing_wind_ratio``; the law itself: :mod:`foilpath.guidance.homing`,
Eqs. K1-K3).

The closed loop checks once a second; this module decides: whether the wind and the
height ask for the check at all (:func:`handover_wanted`), and whether the law, started
from the state after its turn onto the law's heading, can be trusted to land on the target
(:func:`handover_plan`: the plan it will fly, or None).
"""

from __future__ import annotations

import dataclasses
import math
import time

from ..guidance.homing import homing_clear, homing_plan, homing_reachable, turn_onto
from ..guidance.plan import Plan

__all__ = ["HOMING_MAX_PREDICTED_MISS_M", "HOMING_MIN_HEIGHT_M", "HOMING_START_HEIGHT_M",
           "handover_plan", "handover_wanted"]

HOMING_START_HEIGHT_M = 20.0
"""The hand-over to the homing approach is checked only above this height above the
ground, m."""

HOMING_MAX_PREDICTED_MISS_M = 10.0
"""The hand-over also needs the law's own prediction (``guidance.homing.homing_plan``: the
law flown in the kinematic model in the current estimate, the turns included) to land
within this of the target, m: the reach test of Eq. K2 from the state after the turn
can pass where the law then fails (``make bench-highwind`` drop 5: 9.6 m/s, 346 m from
the target, predicted 170 m off, flown 123 m off)."""

HOMING_MIN_HEIGHT_M = 15.0
"""The homing approach is not taken over with less height than this left after the turn
onto its heading, m (the plan being flown ends the flight)."""


def handover_wanted(wind_ne, height_m: float, glide, v_ss_mps: float) -> bool:
    """A wind estimate of at least ``glide.homing_wind_ratio`` V_ss, and a height above the
    ground (m) between ``HOMING_START_HEIGHT_M`` and ``glide.homing_max_height_m`` (0: no
    upper bound)."""
    wm = math.hypot(wind_ne[0], wind_ne[1])
    return not (wm < glide.homing_wind_ratio * v_ss_mps
                or height_m < HOMING_START_HEIGHT_M
                or 0.0 < glide.homing_max_height_m < height_m)


def handover_plan(nav, heading_rad: float, target, wind_ne, polar: tuple, glide, kin,
                  terrain, clearance_buffer_m: float, flat_terrain: bool) -> Plan | None:
    """The homing plan to hand over to, or None when the law cannot be trusted from here.

    Parameters
    ----------
    nav : Nav
        The sensed state (``sim.loop_state.Nav``).
    heading_rad : float
        The law's heading now (``guidance.homing.homing_command``), rad.
    target : array_like (2,)
        Target (north, east), m.
    wind_ne : tuple
        The wind the law flies in, m/s.
    polar : tuple
        The plant's brake polar (``sim.glide_control.brake_polar``).
    glide : GlideSettings
    kin : KinematicParams
    terrain : Heightfield
    clearance_buffer_m : float
        The planner's terrain clearance buffer, m (``PlannerConfig``).
    flat_terrain : bool
        The DEM is all zeros: the rollout over the terrain is the flat one (not flown twice).

    Returns
    -------
    Plan or None
        None when, after the turn onto the law's heading, less than
        ``HOMING_MIN_HEIGHT_M`` is left, the target is out of the brakes' reach (Eq. K2),
        the law's own prediction misses by more than ``HOMING_MAX_PREDICTED_MISS_M``, or
        its glide would meet the terrain first.
    """
    end = turn_onto(nav.north_m, nav.east_m, nav.altitude_m, nav.yaw_rad, heading_rad,
                    wind_ne, kin.v_ss_mps, kin.v_z_mps, kin.k_yr_m_per_rad,
                    kin.yaw_rate_max_rad_s)
    if end.altitude_m - (nav.altitude_m - nav.height_m) < HOMING_MIN_HEIGHT_M:
        return None
    if not homing_reachable((target[0] - end.north_m, target[1] - end.east_m),
                            end.altitude_m, wind_ne, polar, glide.max_brake,
                            glide.homing_margin, glide.homing_back):
        return None
    t_call = time.perf_counter()
    args = ((nav.north_m, nav.east_m), nav.altitude_m, nav.yaw_rad, target,
            (wind_ne[0], wind_ne[1]), polar, glide.max_brake, kin)
    flat = homing_plan(*args)
    if flat.predicted_miss_m > HOMING_MAX_PREDICTED_MISS_M:
        return None  # the law, flown in the model in this wind, would not land on the target
    if not homing_clear(flat, terrain, clearance_buffer_m):
        return None  # the law's glide would meet the terrain first: the plans go on
    return (dataclasses.replace(flat, solve_time_s=time.perf_counter() - t_call)
            if flat_terrain else homing_plan(*args, terrain, t_start=t_call))
