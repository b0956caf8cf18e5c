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
    # the wind known exactly, the true state (the sample flies simulated sensors and the
    # gnss-heading estimator since issue 32)
    doc["estimator"] = {"kind": "true"}
    doc["sensors"] = {"enabled": False}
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


def test_no_hand_over_when_the_laws_own_prediction_misses(monkeypatch):
    """``make bench-highwind`` drop 5 (steady 9.6 m/s, 1.27 V_ss; 346 m from the target,
    130 m up; the wind known exactly): the reach test from the state after the turn
    passed, but the law flown in the kinematic model lands 170 m off, and flown it
    landed 123.2 m off.  The hand-over now also asks the law's own prediction to land
    within ``HOMING_MAX_PREDICTED_MISS_M``; the drift approach flies the drop (issue 13's
    target: every steady-wind miss ≤ 40 m)."""
    from foilpath.environment.terrain import Heightfield
    from foilpath.environment.wind import SteadyWind
    from foilpath.guidance.plan import GuidanceState
    from foilpath.sim import homing_handover
    from foilpath.sim.closed_loop import FlightSetup

    fs = FlightSetup(name="hw-5", seed=1005, terrain=Heightfield.flat(), target_ne=(0.0, 0.0),
                     state=GuidanceState(125.09562780965031, -322.6961622164371,
                                         129.69642171600736, -0.6114660847511031),
                     mean_wind=SteadyWind(-4.308957086425153, 8.58247419252462),
                     estimator={"kind": "true"})
    r = simulate(fs)
    assert r.miss_distance_m <= 40.0
    monkeypatch.setattr(homing_handover, "HOMING_MAX_PREDICTED_MISS_M", float("inf"))
    loose = simulate(fs)
    assert "homing" in [p.plan.kind for p in loose.plans]
    assert loose.miss_distance_m > 100.0
