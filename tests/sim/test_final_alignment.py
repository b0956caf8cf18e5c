"""Facing into the wind at the end of a light-wind final approach
(``TrackingSettings.align_height_m``, issue 11 §2: landings into the wind).

In a wind under ~2 m/s a gust turns the wind by tens of degrees in the seconds between
the last plan (which laid the final approach into the wind then) and touchdown, and a
landing into the wind is judged against the wind at touchdown (within 45°,
``results.INTO_WIND_TOLERANCE_DEG``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from foilpath.guidance.plan import Plan, PlanPath
from foilpath.sim.reference import ActivePlan


def _straight_plan(t_end: float = 20.0) -> Plan:
    t = np.linspace(0.0, t_end, 201)
    path = PlanPath(t, 7.56 * t, np.zeros_like(t), 100.0 - 4.11 * t,
                    np.full_like(t, 2.0 * math.pi))  # unwrapped: one turn already flown
    return Plan(kind="drift", n_curves=0, control_points=np.zeros((0, 4, 2)),
                final_approach_point=np.array([7.56 * t_end, 0.0]), path=path,
                predicted_miss_m=0.0, max_yaw_rate_rad_s=0.0,
                min_terrain_clearance_m=np.inf, solve_time_s=0.0, evaluations=0)


@pytest.mark.parametrize("align_deg", [-100.0, -30.0, 0.0, 45.0, 170.0])
def test_alignment_overrides_the_track_and_stays_on_the_plans_unwrapped_branch(align_deg):
    """With ``align_yaw`` set the desired yaw is that yaw over the whole horizon, on the
    branch nearest the plan's (unwrapped) yaw: no extra turn; unset, the plan's yaw."""
    a = ActivePlan(_straight_plan(), 0.0, 0.02)
    ts = np.linspace(3.0, 5.5, 11)
    assert np.allclose(a(ts), 2.0 * math.pi)
    a.align_yaw = math.radians(align_deg)
    got = np.asarray(a(ts))
    assert np.allclose(got, 2.0 * math.pi + math.radians(align_deg))


def test_alignment_lands_light_wind_draws_into_the_wind():
    """Four ``paper-flat`` draws (seed 2014; gusts, moving-average estimator) in winds of
    0.07-0.25 V_ss that, flown by the ``foilpath`` profile without the alignment, landed
    more than 45° off the wind at touchdown (measured 2026-12-22; docs/benchmarks.md).
    Facing into the estimate below 10 m (the default) lands all four within 45° and brings
    the mean heading error down (a test that fails if the alignment stops acting); the
    misses stay within 8 m."""
    from foilpath.campaign.montecarlo import make_run_scenario
    from foilpath.campaign.spec import load_campaign, parse_campaign
    from foilpath.scenario import build
    from foilpath.sim.closed_loop import simulate

    doc = load_campaign("paper-flat").with_overrides(seed=2014).to_json()
    rel, miss = {}, {}
    for h in (0.0, 10.0):
        doc["base"].setdefault("guidance", {}).update({"align_height_m": h})
        camp = parse_campaign(doc, "align")
        rel[h], miss[h] = [], []
        for i in (4, 93, 165, 166):
            r = simulate(build(make_run_scenario(camp, i, "bezier")))
            rel[h].append(abs(r.landing_heading_rel_wind_deg))
            miss[h].append(r.miss_distance_m)
    assert all(x <= 45.0 for x in rel[10.0])
    assert np.mean(rel[10.0]) < np.mean(rel[0.0]) - 15.0
    assert max(miss[10.0]) < 8.0


@pytest.mark.parametrize("off_deg, expect_deg", [(-100.0, -30.0), (-20.0, -20.0),
                                                 (0.0, 0.0), (25.0, 25.0), (170.0, 30.0)])
def test_capped_alignment_turns_only_as_far_as_the_cap(off_deg, expect_deg):
    """``align_off`` > 0 (the Dubins alignment, ``align_dubins_max_off_deg``): a tracked
    yaw already within the cap of the wind is left alone, one beyond it is turned to the
    cap on its own side, on the plan's unwrapped branch."""
    a = ActivePlan(_straight_plan(), 0.0, 0.02)
    ts = np.linspace(3.0, 5.5, 11)
    a.align_yaw = 2.0 * math.pi - math.radians(off_deg)  # the plan's yaw is off_deg off it
    a.align_off = math.radians(30.0)
    got = np.asarray(a(ts))
    assert np.allclose(got, a.align_yaw + math.radians(expect_deg))
