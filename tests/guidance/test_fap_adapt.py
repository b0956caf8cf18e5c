"""The adaptive final approach (``PlannerConfig.fap_adapt``, issue 32 §4).

Cases from the held-out wide corpus (``benchmarks/corpus.wide``, seed 2032) under the
``foilpath`` profile's planner (final approach 4 s into the wind, at most 30 m): with the
profile's approach every tier fails and the planner circles; the same state with the
paper's 60 ft approach pinned has a Bézier plan (the independent answer: a different
configuration, not the adaptation's code path).
"""

import dataclasses
import math

import pytest

from foilpath.guidance.plan import FAP_PAPER_M, GuidanceState, PlannerConfig
from foilpath.guidance.planner import fap_lengths, plan
from foilpath.scenario import reference_kinematics
from foilpath.sim.settings import profile_defaults

STATE = GuidanceState(north_m=-139.52886812245876, east_m=-11.554545493455965,
                      altitude_m=114.40840341773645, heading_rad=-0.9499535234966893)
WIND = (1.125003937360896, 1.0623253837003843)  # 1.55 m/s: the 4 s approach is 24.1 m


def profile_config(**over) -> PlannerConfig:
    """The ``foilpath`` profile's planner without the Dubins seeds (their own tests:
    test_dubins_seeds.py), so that what is measured here is the adaptation alone."""
    _, planner = profile_defaults("foilpath")
    return dataclasses.replace(PlannerConfig(**planner), **{"dubins_seeds": False, **over})


def test_shorter_final_approach_is_tried_before_the_circle():
    params = reference_kinematics()
    before = plan(STATE, (0.0, 0.0), WIND, params, profile_config(fap_adapt=False))
    assert before.kind == "circle" and math.isnan(before.fap_length_m)
    pinned = plan(STATE, (0.0, 0.0), WIND, params,
                  profile_config(fap_distance_m=FAP_PAPER_M, fap_time_s=0.0, fap_adapt=False))
    assert pinned.kind == "bezier"
    after = plan(STATE, (0.0, 0.0), WIND, params, profile_config(fap_adapt=True))
    assert after.kind == "bezier"
    assert after.extras["fap_adapted"] is True
    assert FAP_PAPER_M - 1e-9 <= after.fap_length_m < 24.0
    fap = after.final_approach_point
    assert math.hypot(*fap) == pytest.approx(after.fap_length_m, abs=1e-9)
    assert "final approach shortened to" in after.reason
    assert after.to_json()["fap_length_m"] == pytest.approx(after.fap_length_m, abs=1e-4)
    # the first pass's attempts are kept, then those with the shorter approach
    assert len(after.attempts) > len(before.attempts)
    assert [a.tier for a in after.attempts[:len(before.attempts)]] == [
        a.tier for a in before.attempts]


def test_no_effect_with_the_papers_final_approach():
    params = reference_kinematics()
    cfg = PlannerConfig(fap_adapt=True)  # 60 ft, no time rule: nothing shorter to try
    assert fap_lengths(cfg.fap_distance_m) == ()
    a = plan(STATE, (0.0, 0.0), WIND, params, cfg)
    b = plan(STATE, (0.0, 0.0), WIND, params, dataclasses.replace(cfg, fap_adapt=False))
    assert (a.kind, a.n_curves, a.evaluations, a.reason) == (
        b.kind, b.n_curves, b.evaluations, b.reason)
    if a.kind == "bezier":
        assert a.fap_length_m == pytest.approx(FAP_PAPER_M)
    assert not PlannerConfig().fap_adapt  # off in the dataclass: 60 ft, nothing to adapt
    assert profile_defaults("foilpath")[1]["fap_adapt"]  # on in the foilpath profile


def test_fap_lengths():
    assert fap_lengths(30.0) == pytest.approx((0.5 * (30.0 + FAP_PAPER_M), FAP_PAPER_M))
    assert fap_lengths(FAP_PAPER_M + 1.5) == (FAP_PAPER_M,)
    assert fap_lengths(FAP_PAPER_M + 0.5) == ()
    # shorter than 60 ft (the 4 s rule in a strong wind): the paper's 60 ft is tried
    assert fap_lengths(10.0) == (FAP_PAPER_M,)
    assert fap_lengths(FAP_PAPER_M - 0.5) == ()


STRONG = GuidanceState(north_m=42.183641481225365, east_m=-70.43220365480417,
                       altitude_m=141.86945920151783, heading_rad=2.7719245679426257)
STRONG_WIND = (-4.625129190708804, 3.832076555979177)  # 6.0 m/s: the 4 s approach is 6.2 m


def test_the_papers_final_approach_is_tried_when_the_profiles_is_shorter():
    """Wide corpus (seed 2032) in a 6.0 m/s wind: the profile's 4 s final approach is
    6.2 m, every tier fails with it and the planner circles; with ``fap_adapt`` it tries
    the paper's 60 ft and flies a Bézier path ending on it.  Independent answer: the
    same state planned with 60 ft pinned (another configuration, same FAP) has one."""
    params = reference_kinematics()
    before = plan(STRONG, (0.0, 0.0), STRONG_WIND, params, profile_config(fap_adapt=False))
    assert before.kind != "bezier"
    pinned = plan(STRONG, (0.0, 0.0), STRONG_WIND, params,
                  profile_config(fap_distance_m=FAP_PAPER_M, fap_time_s=0.0, fap_adapt=False))
    assert pinned.kind == "bezier"
    after = plan(STRONG, (0.0, 0.0), STRONG_WIND, params, profile_config(fap_adapt=True))
    assert after.kind == "bezier"
    assert after.fap_length_m == pytest.approx(FAP_PAPER_M)
    assert math.hypot(*after.final_approach_point) == pytest.approx(FAP_PAPER_M, abs=1e-9)
    assert "final approach lengthened to 18.3 m (none with 6.2 m)" in after.reason
    assert after.extras["fap_adapted"]
