"""Fallbacks of the terminal-guidance planner (Fowler & Rogers 2014, Sec. II.D-E, Eq. 12).

When no Bezier path is accepted the planner decides on the altitude margin z_mar of
Eq. (12): negative -> :func:`dubins_fallback` (fly a wind-aware Dubins path at the target
and stop planning), positive -> :func:`circle_fallback` (circle the target and keep
retrying).  Notation (docs/conventions.md): positions p = (north, east) in m, altitude z up
above the target's ground (target at z = 0), heading psi clockwise from north, wind
W = (w_n, w_e) the air's velocity, V = V_ss, omega = psi_dot_max, kappa = radius factor.

One module a job, each with its equations (paper numbers in parentheses, local ones
F1-F8):

* :mod:`.wind` -- the wind triangle (F1, F1') and the high-wind rule (F4);
* :mod:`.margin` -- the altitude margin, Eq. (12): the turn in the wind (F2), z_mar (F3);
* :mod:`.track` -- the sampled path all fallbacks return: air path to ground (F6), ground
  contact, the :class:`~foilpath.guidance.plan.Plan` built from it;
* :mod:`.dubins` -- the Dubins fallback (F5, F6) and its refresh (turn and course kept);
* :mod:`.safe_glide` -- the terrain-safe glide, the Dubins fallback's best effort over
  high ground (turn-then-glide trials, F2 and F6);
* :mod:`.into_wind` -- the best effort that lands short, into the wind;
* :mod:`.circle` -- the circle about the target (F7, F8).

The package re-exports the public names of its modules (all those of the single module
it was), so ``from foilpath.guidance.fallback import X`` works for each of them.
"""

from .circle import circle_fallback, required_circle_radius
from .dubins import (
    TURN_HYSTERESIS_MISS_FRACTION,
    TURN_HYSTERESIS_MISS_M,
    TURN_HYSTERESIS_RAD,
    dubins_fallback,
    dubins_track,
)
from .into_wind import INTO_WIND_FINAL_LEG_S, into_wind_fallback
from .margin import (
    STRAIGHT_FIRST_RADII,
    STRAIGHT_FIRST_S,
    TurnAndGlide,
    altitude_margin,
    turn_and_glide,
    turn_position,
)
from .safe_glide import (
    TERRAIN_COURSES,
    TERRAIN_KEEP_MISS_FRACTION,
    TERRAIN_KEEP_MISS_M,
    TERRAIN_STRIKE_HEIGHT_M,
    TERRAIN_ZONE_HALF_LENGTH_M,
    landing_zone_clear,
    terrain_safe_glide,
    zone_heights,
)
from .track import (
    DEFAULT_STEP_M,
    DUBINS_RADIUS_FACTOR,
    air_to_ground,
    as_point,
    fallback_plan,
    lowest_ground,
    terrain_heights,
    truncate_at_contact,
)
from .wind import high_wind_note, planning_wind, wind_triangle

__all__ = [
    "DEFAULT_STEP_M", "DUBINS_RADIUS_FACTOR", "INTO_WIND_FINAL_LEG_S", "STRAIGHT_FIRST_RADII",
    "STRAIGHT_FIRST_S", "TERRAIN_COURSES", "TERRAIN_KEEP_MISS_FRACTION", "TERRAIN_KEEP_MISS_M",
    "TERRAIN_STRIKE_HEIGHT_M", "TERRAIN_ZONE_HALF_LENGTH_M", "TURN_HYSTERESIS_MISS_FRACTION",
    "TURN_HYSTERESIS_MISS_M", "TURN_HYSTERESIS_RAD", "TurnAndGlide", "air_to_ground",
    "altitude_margin", "as_point", "circle_fallback", "dubins_fallback", "dubins_track",
    "fallback_plan", "high_wind_note", "into_wind_fallback", "landing_zone_clear",
    "lowest_ground", "planning_wind", "required_circle_radius", "terrain_heights",
    "terrain_safe_glide", "truncate_at_contact", "turn_and_glide", "turn_position",
    "wind_triangle", "zone_heights",
]
