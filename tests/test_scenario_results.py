"""What a flown scenario's result says (issue 14 §4 and §6, issue 9 §7): a flight that
never reached the ground does not pretend it did, the landing is judged against the wind
met near the ground, and the fields a viewer needs are there."""

import dataclasses
import json
import math

import numpy as np
import pytest

from foilpath.scenario import build, load_scenario, parse_scenario
from foilpath.sim.closed_loop import simulate
from foilpath.sim.results import (
    LANDING_WIND_WINDOW_S,
    landing_heading_rel_wind_deg,
    landing_wind,
)


@pytest.fixture(scope="module")
def nominal():
    setup = build(load_scenario("paper-nominal"))
    return setup, simulate(setup)


def test_a_flight_stopped_by_the_time_limit_reports_no_impact():
    setup = build(load_scenario("paper-nominal"))
    r = simulate(dataclasses.replace(setup.flight, max_time_s=5.0))
    assert r.timed_out
    assert math.isnan(r.miss_distance_m) and math.isnan(r.impact_north_m)
    assert not r.landed_into_wind and not r.terrain_strike
    kinds = [e.kind for e in r.events]
    assert kinds[-1] == "time limit" and "ground contact" not in kinds
    doc = r.to_json(with_histories=False)
    assert doc["timed_out"] is True
    assert doc["impact"] is None and doc["miss_distance_m"] is None
    assert doc["landing_heading_rel_wind_deg"] is None and doc["landed_into_wind"] is None
    assert doc["max_time_s"] == 5.0
    json.dumps(doc, allow_nan=False)
    assert "TIMED OUT" in r.summary() and "horizontal miss" not in r.summary()


def test_landing_judged_against_the_near_ground_wind_of_a_power_law_profile():
    doc = load_scenario("paper-nominal").to_json()
    doc["wind"] = {"speed_mps": 3.0, "from_deg": 180.0,
                   "profile": {"kind": "power-law", "reference_altitude_m": 10.0}}
    setup = build(parse_scenario(doc))
    r = simulate(setup)
    h = r.histories
    w_n, w_e = r.landing_wind_ne
    # the mean true wind over the last seconds: calm only at 0 m, so not calm here
    sel = h["t_s"] >= r.flight_time_s - LANDING_WIND_WINDOW_S
    assert w_n == pytest.approx(np.mean(h["wind_true_north_mps"][sel]))
    assert 0.5 < math.hypot(w_n, w_e) < 3.0
    assert math.degrees(math.atan2(w_e, w_n)) == pytest.approx(0.0, abs=1e-6)  # blows north
    # judged against it (the old rule took the vehicle's own heading in calm air: 0.0)
    assert r.landing_heading_rel_wind_deg != 0.0
    assert r.landing_heading_rel_wind_deg == pytest.approx(
        landing_heading_rel_wind_deg(float(h["yaw_rad"][-1]), (w_n, w_e)), abs=3.0)
    assert r.landed_into_wind == (abs(r.landing_heading_rel_wind_deg) <= 45.0)


def test_landing_heading_rules():
    # wind blowing south (from the north): into the wind is heading north
    assert landing_heading_rel_wind_deg(0.0, (-3.0, 0.0)) == pytest.approx(0.0)
    # wind blowing east: into the wind is west; heading north is 90 deg right of it
    assert landing_heading_rel_wind_deg(0.0, (0.0, 3.0)) == pytest.approx(90.0)
    assert math.isnan(landing_heading_rel_wind_deg(0.0, (0.01, 0.0)))  # calm: no "into"
    t = np.arange(0.0, 20.0, 0.1)
    assert landing_wind(t, t, -t, 20.0) == pytest.approx((np.mean(t[t >= 15.0]),
                                                          -np.mean(t[t >= 15.0])))


def test_viewer_fields(nominal):
    setup, r = nominal
    doc = r.to_json()
    h = doc["histories"]
    assert len(h["desired_yaw_rad"]) == len(h["t_s"])
    yaw, des = np.asarray(h["yaw_rad"]), np.asarray(h["desired_yaw_rad"])
    assert np.median(np.abs((des - yaw + np.pi) % (2 * np.pi) - np.pi)) < math.radians(5.0)
    lead = setup.flight.guidance.replanning.replan_lead_s
    plans = doc["plans"]
    assert plans[0]["active_from_s"] == 0.0
    for p in plans[1:]:
        # the hand-over to the homing approach acts at once, from where the vehicle is
        lag = 0.0 if p["reason"] == "homing" else lead
        assert p["active_from_s"] == pytest.approx(p["t_s"] + lag, abs=1e-3)
    assert doc["target"] == {"north_m": 0.0, "east_m": 0.0, "ground_elevation_m": 0.0,
                             "height_datum": "target ground"}
    assert doc["timed_out"] is False and doc["impact"] is not None
    assert doc["landing_wind"]["window_s"] == LANDING_WIND_WINDOW_S
    assert "-0.0," not in json.dumps(doc) and "-0.0]" not in json.dumps(doc)


def test_terrain_target_elevation_and_datum():
    setup = build(load_scenario("waimea-canyon-drop"))
    r = simulate(dataclasses.replace(setup.flight, max_time_s=1.0))
    t = r.to_json(with_histories=False)["target"]
    assert t["ground_elevation_m"] == pytest.approx(setup.target_ground_elevation_m, abs=1e-3)
    assert 200.0 < t["ground_elevation_m"] < 300.0  # the canyon floor (terrain/README.md)
    assert "EGM96 geoid" in t["height_datum"]


def test_summary_counts_plans_instead_of_listing_them(nominal):
    _, r = nominal
    text = r.summary()
    assert len(text.splitlines()) <= 4 and "@" not in text
    kinds, reasons = r.plan_counts()
    assert f"{len(r.plans)} plans: bezier1 x{kinds['bezier1']}" in text
    for reason, n in reasons.items():
        assert f"{reason} x{n}" in text
    assert "initial x1" in text
    assert "-0.0" not in text
