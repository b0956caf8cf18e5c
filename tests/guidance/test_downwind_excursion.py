"""The downwind-excursion constraint of the planner (``PlannerConfig.downwind_excursion_gain``,
the ``foilpath`` profile; issue 11 §3 "energy at the end").

In a strong wind a plan that burns its height downwind of the target is flown back at
V_ss − W; a wind that strengthens meanwhile leaves it short (measured on ``paper-flat``:
85 of the 113 misses over 25 m had more than 50 m of height to spare at hand-off;
docs/benchmarks.md).  With the gain set, every sample of the accepted curves lies at
most D = max(D_min, k (V_ss − W)²) downwind of the FAP — or of the start, when that is
farther downwind.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from foilpath.guidance.plan import GuidanceState, PlannerConfig
from foilpath.guidance.planner import plan
from foilpath.scenario import reference_kinematics

PARAMS = reference_kinematics()
WIND = (5.0, 0.0)  # blowing to the north: downwind is +north
BASE = PlannerConfig(fap_distance_m=30.0, fap_time_s=4.0, turn_dependent_speed=True)


def _excursion(p) -> float:
    """Farthest the plan's path runs downwind (+north) of its FAP, m."""
    return float(np.max(np.asarray(p.path.north_m) - p.final_approach_point[0]))


def test_constraint_bounds_the_run_downwind_of_the_fap():
    """A hand-off 100 m east of the target, heading west, 500 ft up: unconstrained, the
    accepted plan runs 47 m downwind of the FAP; with k = 4 m/(m/s)² it is held to
    D = 4 (7.56 − 5)² = 26.2 m, and still a Bézier plan with the altitude miss nulled."""
    st = GuidanceState(0.0, 100.0, 152.4, math.radians(-90.0))
    free = plan(st, (0.0, 0.0), WIND, PARAMS, BASE)
    cfg = dataclasses.replace(BASE, downwind_excursion_gain=4.0, downwind_excursion_min_m=4.0)
    held = plan(st, (0.0, 0.0), WIND, PARAMS, cfg)
    d = 4.0 * (PARAMS.v_ss_mps - 5.0) ** 2
    assert free.kind == "bezier" and _excursion(free) > d + 10.0
    assert held.kind == "bezier" and held.predicted_miss_m < cfg.z_r_m
    assert _excursion(held) <= d + 0.5  # samples vs the plan's drawn path


@pytest.mark.parametrize("north", [60.0, 90.0])
def test_a_start_downwind_of_the_bound_is_not_made_infeasible(north):
    """A start already farther downwind than D: the bound becomes the start's own
    along-wind distance, so a plan back upwind is still found."""
    st = GuidanceState(north, 20.0, 152.4, math.radians(180.0))
    cfg = dataclasses.replace(BASE, downwind_excursion_gain=4.0, downwind_excursion_min_m=4.0)
    p = plan(st, (0.0, 0.0), WIND, PARAMS, cfg)
    assert p.kind == "bezier"
    fap_n = p.final_approach_point[0]
    assert _excursion(p) <= (north - fap_n) + 1.0 + 0.5


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="downwind_excursion"):
        PlannerConfig(downwind_excursion_gain=-1.0)
    with pytest.raises(ValueError, match="downwind_excursion"):
        PlannerConfig(downwind_excursion_min_m=0.0)
