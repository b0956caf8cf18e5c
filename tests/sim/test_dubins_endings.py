"""How a flight that ends on the Dubins fallback ends (issue 11 §2-3: the misses that set
CEP90 are Dubins endings in a strong wind).

Draws of the ``paper-flat`` campaign (gusts, the moving-average estimator), flown by the
``foilpath`` profile; the figures quoted were measured 2026-12-22 (docs/benchmarks.md).
"""

from __future__ import annotations

import pytest

from foilpath.guidance import fallback


def _fly(seed: int, index: int, **guidance):
    from foilpath.campaign.montecarlo import make_run_scenario
    from foilpath.campaign.spec import load_campaign, parse_campaign
    from foilpath.scenario import build
    from foilpath.sim.closed_loop import simulate

    doc = load_campaign("paper-flat").with_overrides(seed=seed).to_json()
    # the Dubins endings as they were flown before the homing approach (which now takes
    # most of these flights over first; docs/benchmarks.md)
    doc["base"].setdefault("guidance", {}).update({"glide_homing_wind_ratio": 0.0,
                                                   **guidance})
    return simulate(build(make_run_scenario(parse_campaign(doc, "dubins"), index, "bezier")))


def _first_turns(result) -> list:
    return [p.plan.extras["first_turn"] for p in result.plans
            if p.plan.kind == "dubins" and "first_turn" in p.plan.extras]


@pytest.mark.parametrize("seed, index", [(78, 105), (78, 122)])
def test_refreshes_keep_the_turn_around(monkeypatch, seed, index):
    """Two draws whose Dubins fallback starts facing away from the target, where the
    left and the right turn-around are within metres of each other.  Re-solved every
    second without a turn preference (the refresh given ``turn=0``) the path flips
    LSL / RSR at every refresh, the MPC's command flips with it and the vehicle never
    turns: seed 78 run 105 (0.93 V_ss) ran downwind for 25 s and missed by 330 m; run
    122 (0.07 V_ss; each refresh starts from a heading predicted ±45° off by the
    reversed turn, which a quarter-turn band did not hold) flew away from the target
    and missed by 151 m.  With the hysteresis the first refreshes keep one turn and the
    misses are a fraction of that."""
    from foilpath.sim import replan_stages  # where the Dubins refresh calls the fallbacks

    def no_preference(fn):
        def call(*args, turn=0, **kwargs):
            return fn(*args, turn=0, **kwargs)
        return call

    flips, miss = {}, {}
    for hysteresis in (False, True):
        if not hysteresis:
            monkeypatch.setattr(replan_stages, "dubins_fallback",
                                no_preference(fallback.dubins_fallback))
            monkeypatch.setattr(replan_stages, "into_wind_fallback",
                                no_preference(fallback.into_wind_fallback))
        else:
            monkeypatch.undo()
        r = _fly(seed, index)
        turns = _first_turns(r)[:6]
        flips[hysteresis] = sum(a != b for a, b in zip(turns, turns[1:]))
        miss[hysteresis] = r.miss_distance_m
    assert flips[False] >= 4
    assert flips[True] <= 1
    assert miss[False] > 100.0
    assert miss[True] < 0.4 * miss[False]


def test_periodic_replan_that_finds_the_target_out_of_reach_takes_the_fallback():
    """Seed 2014 run 91 (0.75 V_ss): one low wind estimate (2.6 m/s against a true
    4-5 m/s) at t = 8 s gave a Bézier plan that runs 50 m downwind of the target; from
    t = 10 s every periodic replan finds the Eq. 12 margin negative.  Keeping that plan
    (``periodic_fallback: false``) carried the vehicle 70 m downwind before the Eq. 14
    trigger fired at 14 m, and it landed 32 m short.  Switching at the first such
    replan, 96 m up, lands it within about half of that."""
    kept = _fly(2014, 91, periodic_fallback=False)
    switched = _fly(2014, 91)
    entry = [p for p in switched.plans if p.plan.kind == "dubins"][0]
    assert str(entry.reason) == "periodic"
    assert entry.t_s < 12.0
    assert all(str(p.reason) != "periodic" for p in kept.plans if p.plan.kind == "dubins")
    assert kept.miss_distance_m > 25.0
    assert switched.miss_distance_m < 0.6 * kept.miss_distance_m
