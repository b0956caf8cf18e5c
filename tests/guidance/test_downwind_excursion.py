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


# Hand-offs of the default `paper-nominal` reach map (152.4 m up) whose tiers find no plan
# within the bound: the planner runs a second pass without it (planner.plan, Notes).
SECOND_PASS = [(-267.2005839416058, -77.08992700729927, 0.0),   # circle
               (-267.2005839416058, -46.25395620437953, 180.0),  # circle
               (-421.38043795620445, -308.3597080291971, 0.0)]   # dubins, margin < 0


@pytest.mark.parametrize("north, east, heading_deg", SECOND_PASS)
def test_second_pass_reuses_first_pass_attempts_with_the_same_answer(north, east,
                                                                     heading_deg):
    """The second pass reuses the rejections of the first that the bound never touched
    instead of running them again (``cost.ST_DOWN_HIT``).  Its answer must be the one
    the second pass gives running every attempt: the planner called without the bound.
    The same plan, and attempt for attempt the same tiers, evaluations and outcomes;
    at least one reused (solve time 0)."""
    from foilpath.scenario import build, load_scenario
    setup = build(load_scenario("paper-nominal"))
    cfg = setup.planner
    assert cfg.downwind_excursion_gain > 0.0
    wind = setup.flight.mean_wind.at(152.4)
    st = GuidanceState(north, east, 152.4, math.radians(heading_deg))
    got = plan(st, setup.target_ne, wind, setup.kinematics, cfg, setup.terrain)
    ref = plan(st, setup.target_ne, wind, setup.kinematics,
               dataclasses.replace(cfg, downwind_excursion_gain=0.0), setup.terrain)
    assert "none within the downwind bound" in got.reason
    assert got.kind == ref.kind and got.predicted_miss_m == ref.predicted_miss_m
    for field in ("t_s", "north_m", "east_m", "altitude_m", "heading_rad"):
        np.testing.assert_array_equal(getattr(got.path, field), getattr(ref.path, field))
    second = got.attempts[len(got.attempts) - len(ref.attempts):]

    def key(a):
        return (a.tier, a.n_curves, a.evaluations, a.z_miss_m, a.converged, a.accepted)
    assert [key(a) for a in second] == [key(a) for a in ref.attempts]
    assert any(a.solve_time_s == 0.0 for a in second)
    assert got.evaluations == sum(a.evaluations for a in got.attempts)
