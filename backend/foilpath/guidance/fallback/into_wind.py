"""Land short but into the wind: the best effort when no approach via the FAP is left
(``PlannerConfig.best_effort = "into_wind"``), a search over aim points of the into-wind
Dubins fallback (:mod:`.dubins`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ...environment.terrain import Heightfield
from ...vehicle.parameters import KinematicParams
from ..plan import GuidanceState, Plan, PlannerConfig
from .dubins import dubins_fallback
from .track import DUBINS_RADIUS_FACTOR, as_point
from .wind import planning_wind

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
    target = as_point(target_ne, "target_ne")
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
