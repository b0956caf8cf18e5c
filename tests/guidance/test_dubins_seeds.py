"""Chains seeded from the shortest Dubins path to the FAP (``PlannerConfig.dubins_seeds``,
issue 32 §4).

States from the held-out wide corpus (``benchmarks/corpus.wide``, seed 2032) under the
``foilpath`` profile's planner.  Every tier of the paper (and the drop-zone guesses) fails
for them and the planner circles, although the FAP-aware bound (an independent search:
the shortest air-frame Dubins path to the drifting FAP) says a path via the FAP exists
with a few metres of height to spare.  The seeds are checked against that Dubins path
itself (Dubins 1957; ``geometry.dubins``): they start on it, end at the FAP on the
final-approach heading and, before COBYLA lengthens them, are about as long as it.
"""

import dataclasses
import math

import numpy as np
import pytest

from foilpath.geometry import bezier
from foilpath.geometry.dubins import dubins_shortest
from foilpath.guidance import cost as K
from foilpath.guidance.fap_reach import fap_reach
from foilpath.guidance.guesses import DUBINS_SEED_RADII, dubins_seeds
from foilpath.guidance.plan import GuidanceState, PlannerConfig
from foilpath.guidance.planner import REACH_SLACK_M, dense_max_yaw_rate, make_problem, plan
from foilpath.scenario import reference_kinematics
from foilpath.sim.settings import profile_defaults

# wide corpus 2032, state 224: 143 m from the target, 143 m up, heading 104° off it
STATE = GuidanceState(north_m=35.35122611274445, east_m=-138.2909779447391,
                      altitude_m=142.94592897209185, heading_rad=-0.12108613759434217)
WIND = (0.2676161148715864, -2.797885346092008)  # 2.8 m/s
# state 43: 217 m out in 0.4 m/s; a plan only with the paper's 60 ft final as well
STATE_43 = GuidanceState(north_m=-195.7174063523415, east_m=94.60194637158253,
                         altitude_m=167.87228589965974, heading_rad=-2.4426139925099526)
WIND_43 = (0.3783297907187277, 0.06600197020935665)


def profile_config(**over) -> PlannerConfig:
    _, planner = profile_defaults("foilpath")
    return dataclasses.replace(PlannerConfig(**planner), **over)


def test_seeds_give_a_bezier_plan_where_the_tiers_circle():
    params = reference_kinematics()
    before = plan(STATE, (0.0, 0.0), WIND, params,
                  profile_config(fap_adapt=False, dubins_seeds=False))
    assert before.kind == "circle"
    after = plan(STATE, (0.0, 0.0), WIND, params,
                 profile_config(fap_adapt=False, dubins_seeds=True))
    assert after.kind == "bezier"
    assert "dubins" in after.reason
    assert abs(after.predicted_miss_m) < PlannerConfig().z_r_m
    cps = np.asarray(after.control_points, dtype=float).reshape(-1, 4, 2)
    assert dense_max_yaw_rate(cps, WIND, params.v_ss_mps) <= params.yaw_rate_max_rad_s
    # the tiers' attempts come first, unchanged; the seeds' attempts after them
    n = len(before.attempts)
    assert [a.tier for a in after.attempts[:n]] == [a.tier for a in before.attempts]
    assert all(a.tier.startswith("dubins") for a in after.attempts[n:])
    seeds = sum(a.evaluations for a in after.attempts[n:])
    assert 0 < seeds <= PlannerConfig().dubins_seed_evals


def test_seeds_with_the_adaptive_final_approach():
    params = reference_kinematics()
    assert plan(STATE_43, (0.0, 0.0), WIND_43, params,
                profile_config(fap_adapt=True, dubins_seeds=False)).kind == "circle"
    p = plan(STATE_43, (0.0, 0.0), WIND_43, params,
             profile_config(fap_adapt=True, dubins_seeds=True))
    assert p.kind == "bezier" and p.extras["fap_adapted"] is True
    assert "dubins" in p.reason


def test_seeds_lie_on_the_dubins_path():
    params = reference_kinematics()
    cfg = profile_config()
    assert cfg.dubins_seeds and cfg.fap_adapt  # the foilpath profile's defaults
    prob = make_problem(STATE, (0.0, 0.0), WIND, params, cfg, None)
    reach = fap_reach(STATE, prob.fap, prob.final_heading_rad, prob.fap_distance_m,
                      prob.final_speed_mps, prob.wind, params,
                      slack_m=cfg.z_r_m + REACH_SLACK_M)
    assert reach.reachable
    seeds = dubins_seeds(prob, reach.arrival_time_s)
    assert [s[1] for s in seeds] == [3, 2] * len(DUBINS_SEED_RADII)
    v, w = params.v_ss_mps, np.asarray(prob.wind)
    for (name, nc, x0), scale in zip(seeds[::2], DUBINS_SEED_RADII, strict=True):
        cps = K.control_points(x0, nc, prob.start, prob.course_unit, prob.fap,
                               prob.downwind_unit)
        assert np.allclose(cps[0, 0], prob.start) and np.allclose(cps[-1, 3], prob.fap)
        # the chain length (ground frame) against the Dubins path's, drifted by the wind:
        # within 10 % before the optimiser lengthens it to spend the spare height
        tau = np.linspace(0.0, 1.0, 2001)
        length = sum(float(np.sum(np.hypot(*np.diff(bezier.evaluate(cp, tau), axis=0).T)))
                     for cp in cps)
        t = reach.arrival_time_s
        while True:
            d = dubins_shortest(tuple(prob.start), prob.heading_rad,
                                tuple(prob.fap - w * t), prob.final_heading_rad,
                                scale * v / params.yaw_rate_max_rad_s)
            if d.length_m <= v * t:
                break
            t += 0.5
        s = np.linspace(0.0, d.length_m, 2001)
        ne, _ = d.poses(s)
        ground = ne + np.outer(s / v, w)
        ground_len = float(np.sum(np.hypot(*np.diff(ground, axis=0).T)))
        assert length == pytest.approx(ground_len, rel=0.10), name
        # the N_C = 3 junctions are the Dubins segment ends, moved by the wind
        s1, s2 = d.segment_lengths_m[0], d.segment_lengths_m[0] + d.segment_lengths_m[1]
        for j, sj in enumerate((s1, s2)):
            pj, _ = d.pose_at(sj)
            assert np.allclose(cps[j, 3], pj + w * sj / v, atol=1e-9)
    assert not math.isnan(reach.excess_m)
