"""The Dubins fallback's terrain-aware best effort (``fallback.terrain_safe_glide``).

With the target out of reach the Dubins path aimed at it lands short, wherever the glide
meets the ground: in a canyon that is often the wall.  The best effort flies the landing
nearest the target on low ground instead (at most ``TERRAIN_STRIKE_HEIGHT_M`` above the
target's ground, the closed loop's strike measure, along a +-20 m landing zone).
Checked against an independent search (a time-stepped glide of Eq. 6 over 720 headings,
not the closed forms the fallback uses), on real SRTM terrain (Waimea Canyon, a state
from the viewer's campaign), and flown in the closed loop.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from foilpath.environment.terrain import Heightfield
from foilpath.geometry.angles import wrap_angle
from foilpath.guidance.fallback import (
    DUBINS_RADIUS_FACTOR,
    TERRAIN_STRIKE_HEIGHT_M,
    TERRAIN_ZONE_HALF_LENGTH_M,
    dubins_fallback,
    landing_zone_clear,
)
from foilpath.guidance.plan import GuidanceState, PlannerConfig
from foilpath.scenario import build, load_scenario, parse_scenario
from foilpath.sim.closed_loop import simulate
from foilpath.vehicle.parameters import KinematicParams

P = KinematicParams()
ON = PlannerConfig()
OFF = dataclasses.replace(ON, terrain_best_effort=False)
TARGET = np.zeros(2)
WIND = (-3.0, 0.0)  # from the north, 3 m/s: the target lies upwind


def _valley() -> Heightfield:
    """A floor 120 m wide along north (|east| <= 60 m, at the target's level) between
    slopes of 0.6 rising to a plateau 40 m up."""
    ax = np.arange(-1500.0, 1501.0, 10.0)
    e = ax[None, :] * np.ones((ax.size, 1))
    h = np.minimum(40.0, np.maximum(0.0, 0.6 * (np.abs(e) - 60.0)))
    return Heightfield(h, -1500.0, -1500.0, 10.0, 10.0, name="valley", datum="target ground")


HANDOFF = GuidanceState(-400.0, 200.0, 120.0, 0.0)  # over the plateau, out of reach


def _contact(plan):
    p = plan.path
    return float(p.north_m[-1]), float(p.east_m[-1])


def _stepped_glides(state, wind, terrain, n_headings=720, dt=0.05):
    """Independent answer: every final heading reached by a turn at the fallback's yaw
    rate either way, then a straight glide, time-stepped on Eq. 6 (Euler, ``dt``) until
    the ground; returns the smallest miss of a contact whose landing zone is low ground."""
    v, vz, kyr = P.v_ss_mps, P.v_z_mps, P.k_yr_m_per_rad
    omega = P.yaw_rate_max_rad_s / DUBINS_RADIUS_FACTOR
    best = math.inf
    for k in range(n_headings):
        psi_f = state.heading_rad + 2.0 * math.pi * k / n_headings
        for sigma in (1, -1):
            turn_left = (sigma * wrap_angle(psi_f - state.heading_rad)) % (2.0 * math.pi)
            n, e, z, psi = state.north_m, state.east_m, state.altitude_m, state.heading_rad
            track = [(n, e)]
            while True:
                rate = 0.0
                if turn_left > 0.0:
                    step = min(omega * dt, turn_left)
                    rate, turn_left = sigma * step / dt, turn_left - step
                n += (wind[0] + v * math.cos(psi)) * dt
                e += (wind[1] + v * math.sin(psi)) * dt
                z -= (vz + kyr * abs(rate)) * dt
                psi += rate * dt
                track.append((n, e))
                if z <= float(terrain.height(n, e)):
                    break
            arr = np.array(track[-3:])
            if landing_zone_clear(terrain, (np.zeros(3), arr[:, 0], arr[:, 1])):
                best = min(best, math.hypot(n, e))
    return best


def test_valley_the_best_effort_lands_on_the_floor_not_the_plateau():
    hf = _valley()
    off = dubins_fallback(HANDOFF, TARGET, WIND, P, OFF, terrain=hf)
    assert off.altitude_margin_m < 0.0
    assert off.extras["contact_ground_height_m"] == pytest.approx(40.0)  # a strike
    on = dubins_fallback(HANDOFF, TARGET, WIND, P, ON, terrain=hf)
    assert on.extras["final_heading_rule"] == "safe_ground"
    assert on.extras["contact_ground_height_m"] <= TERRAIN_STRIKE_HEIGHT_M
    n_c, e_c = _contact(on)
    assert abs(e_c) <= 60.0  # on the floor
    p = on.path
    assert landing_zone_clear(hf, (p.t_s, p.north_m, p.east_m, p.altitude_m, p.heading_rad))
    assert on.predicted_miss_m == pytest.approx(math.hypot(n_c, e_c))
    assert "land on ground at most 5 m above it" in on.reason
    # the independent search: the fallback's 5 deg grid is within one grid step of it
    ref = _stepped_glides(HANDOFF, WIND, hf)
    assert ref - 2.0 <= on.predicted_miss_m <= ref + 15.0
    # the plan is a flyable Dubins path: yaw rate within the fallback's bound
    assert on.max_yaw_rate_rad_s <= P.yaw_rate_max_rad_s / DUBINS_RADIUS_FACTOR + 1e-6


def test_a_refresh_keeps_the_heading_being_flown():
    """One second on, in a wind 0.4 m/s stronger, the refresh keeps the same heading."""
    hf = _valley()
    first = dubins_fallback(HANDOFF, TARGET, WIND, P, ON, terrain=hf)
    course = first.extras["terrain_course_rad"]
    p = first.path
    i = int(np.searchsorted(p.t_s, 1.0))
    st = GuidanceState(float(p.north_m[i]), float(p.east_m[i]), float(p.altitude_m[i]),
                       float(p.heading_rad[i]))
    again = dubins_fallback(st, TARGET, (-3.4, 0.0), P, ON, terrain=hf,
                            turn=first.extras["first_turn"], course_rad=course)
    assert again.extras["final_heading_rule"] == "safe_ground"
    assert again.extras["terrain_course_rad"] == pytest.approx(course, abs=1e-12)
    fresh = dubins_fallback(st, TARGET, (-3.4, 0.0), P, ON, terrain=hf)
    assert fresh.extras["final_heading_rule"] == "safe_ground"


@pytest.mark.parametrize("seed", range(6))
def test_low_flat_ground_changes_nothing(seed):
    """On flat ground at the target's level every landing is safe: the plan is the one
    aimed at the target, sample for sample (paper-flat's campaigns are unchanged)."""
    rng = np.random.default_rng(seed)
    flat = Heightfield(np.zeros((201, 201)), -1000.0, -1000.0, 10.0, 10.0, name="flat")
    st = GuidanceState(*rng.uniform(-400, 400, 2), rng.uniform(5.0, 150.0),
                       rng.uniform(-math.pi, math.pi))
    w = tuple(rng.uniform(-5.0, 5.0, 2))
    a = dubins_fallback(st, TARGET, w, P, ON, terrain=flat)
    b = dubins_fallback(st, TARGET, w, P, OFF, terrain=flat)
    assert a.extras["final_heading_rule"] != "safe_ground"
    for f in ("t_s", "north_m", "east_m", "altitude_m", "heading_rad"):
        np.testing.assert_array_equal(getattr(a.path, f), getattr(b.path, f))


def test_no_low_ground_in_reach_keeps_the_path_to_the_target():
    """The target in a 30 m pit in a plateau, far out of reach: no glide lands low, so
    the path aimed at the target is kept and the reason says so."""
    ax = np.arange(-1500.0, 1501.0, 10.0)
    rr = np.hypot(ax[:, None], ax[None, :])
    hf = Heightfield(np.where(rr < 30.0, 0.0, 30.0), -1500.0, -1500.0, 10.0, 10.0)
    st = GuidanceState(-600.0, 0.0, 80.0, 0.0)
    plan = dubins_fallback(st, TARGET, (0.0, 0.0), P, ON, terrain=hf)
    ref = dubins_fallback(st, TARGET, (0.0, 0.0), P, OFF, terrain=hf)
    assert plan.extras["final_heading_rule"] == ref.extras["final_heading_rule"] != "safe_ground"
    assert plan.predicted_miss_m == ref.predicted_miss_m
    assert "no glide within reach lands on low ground" in plan.reason


def test_waimea_canyon_state_from_the_campaign():
    """Real SRTM terrain: the state of the viewer's Waimea Canyon campaign (run 13) at its
    first Dubins fallback, 221 m up into a 3.2 m/s wind.  The path to the target meets
    the canyon's slope 7.5 m above the target's ground 42 m short; the best effort lands
    on low ground, nearer."""
    terrain = build(load_scenario("waimea-canyon-drop")).terrain
    target = np.array([0.0, 1550.0])
    st = GuidanceState(-226.546, 1402.483, 221.304, 0.6868)
    wind = (-3.1028, -0.9363)
    off = dubins_fallback(st, target, wind, P, OFF, terrain=terrain)
    assert off.extras["contact_ground_height_m"] > TERRAIN_STRIKE_HEIGHT_M
    on = dubins_fallback(st, target, wind, P, ON, terrain=terrain)
    assert on.extras["final_heading_rule"] == "safe_ground"
    assert on.extras["contact_ground_height_m"] <= TERRAIN_STRIKE_HEIGHT_M
    p = on.path
    assert landing_zone_clear(terrain, (p.t_s, p.north_m, p.east_m, p.altitude_m,
                                        p.heading_rad))
    assert TERRAIN_ZONE_HALF_LENGTH_M < on.predicted_miss_m <= off.predicted_miss_m + 15.0


@pytest.mark.parametrize("on", [False, True])
def test_closed_loop_in_the_valley(on):
    """Flown on the 6DOF with the Dubins refresh every second: without the best effort
    the parafoil comes down on the plateau 40 m up, with it on the valley floor."""
    doc = load_scenario("paper-nominal").to_json()
    doc["handoff"] = {"north_m": -400.0, "east_m": 200.0, "altitude_m": 120.0,
                      "heading_deg": 0.0}
    doc["wind"] = {"speed_mps": 3.0, "from_deg": 0.0}
    doc = json.loads(json.dumps(doc))
    doc["planner"]["terrain_best_effort"] = on
    hf = _valley()
    r = simulate(build(parse_scenario(doc), terrain=hf))
    h = float(hf.height(r.impact_north_m, r.impact_east_m))
    assert r.terrain_strike is (not on)
    if on:
        assert h <= TERRAIN_STRIKE_HEIGHT_M and abs(r.impact_east_m) <= 60.0
        assert any(pr.plan.extras.get("final_heading_rule") == "safe_ground"
                   for pr in r.plans)
    else:
        assert h == pytest.approx(40.0)
