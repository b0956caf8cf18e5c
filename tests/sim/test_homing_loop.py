"""The homing approach in closed loop (``GlideSettings.homing_wind_ratio``,
foilpath.guidance.homing): the 6DOF plant, the MPC and the brakes flying the law.

Steady wind 6.4 m/s (0.85 V_ss) from the south, no gusts, the wind known exactly (the
``paper-nominal`` scenario with the hand-off moved upwind of the target): the law's steady
glide is the plant's trimmed polar, so a vehicle that hands over lands on the target.
The figures were measured 2026-12-22 (docs/benchmarks.md, bench-campaign).
"""

from __future__ import annotations

import pytest

from foilpath.scenario import build, load_scenario, parse_scenario
from foilpath.sim.closed_loop import simulate


def _fly(north_m: float, east_m: float, heading_deg: float, ratio: float):
    doc = load_scenario("paper-nominal").to_json()
    doc["wind"]["speed_mps"] = 6.4
    doc["handoff"].update({"north_m": north_m, "east_m": east_m, "heading_deg": heading_deg})
    doc["guidance"]["glide_homing_wind_ratio"] = ratio
    return simulate(build(parse_scenario(doc)))


@pytest.mark.parametrize("north_m, east_m, heading_deg", [
    (-60.0, -40.0, 90.0),  # hands over at once (in reach of the brakes after the turn)
    (-250.0, 0.0, 0.0),  # 250 m upwind: the Bézier plan burns height first
])
def test_a_vehicle_that_hands_over_lands_on_the_target(north_m, east_m, heading_deg):
    """Measured: 0.0005 and 0.0007 m (hand-over at 0 s and 14 s); with the homing
    approach off the Bézier plans and the Dubins ending land 1.3 and 3.9 m off."""
    on = _fly(north_m, east_m, heading_deg, 0.35)
    kinds = [p.plan.kind for p in on.plans]
    assert "homing" in kinds
    k = kinds.index("homing")
    assert k == len(kinds) - 1  # no plan after the hand-over
    assert on.plans[k].reason == "homing"
    assert on.miss_distance_m < 0.2
    assert on.landed_into_wind
    off = _fly(north_m, east_m, heading_deg, 0.0)
    assert "homing" not in [p.plan.kind for p in off.plans]
    assert off.miss_distance_m > on.miss_distance_m + 0.5


def test_below_the_wind_ratio_there_is_no_hand_over():
    """In 6.4 m/s a ratio of 0.9 (6.8 m/s) is not reached: the flight is the one without
    the homing approach, bit for bit."""
    a = _fly(-60.0, -40.0, 90.0, 0.9)
    b = _fly(-60.0, -40.0, 90.0, 0.0)
    assert [p.plan.kind for p in a.plans] == [p.plan.kind for p in b.plans]
    assert a.miss_distance_m == b.miss_distance_m
