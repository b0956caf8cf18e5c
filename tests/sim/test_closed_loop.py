"""Closed-loop flights on the 6DOF plant (Fowler & Rogers 2014, Sec. II.D, III, IV.A)."""

import dataclasses
import json

import numpy as np
import pytest

from foilpath.environment.terrain import Heightfield
from foilpath.scenario import build, load_scenario, parse_scenario
from foilpath.sim.closed_loop import simulate
from foilpath.units import FT


def _strip_times(doc):
    doc = json.loads(json.dumps(doc))
    doc.pop("wall_time_s")
    doc.pop("planner_solve_times_s")
    for p in doc["plans"]:
        p["plan"].pop("solve_time_s")
        for a in p["plan"]["attempts"]:
            a.pop("solve_time_s")
    return doc


def _idealised(doc: dict) -> dict:
    """The paper's wind knowledge: the guidance reads the true state and the true wind
    (the embedded samples fly simulated sensors and ``gnss-heading`` since issue 32)."""
    doc["estimator"] = {"kind": "true"}
    doc["sensors"] = {"enabled": False}
    return doc


def test_paper_nominal_lands_within_10_ft():
    """Sec. IV.A, Fig. 12: no gusts → impact ≈ on the target, both as the sample ships
    (simulated sensors and the ``gnss-heading`` estimator; measured 2.5 m) and with the
    paper's perfect wind knowledge (0.4 m)."""
    for doc in (load_scenario("paper-nominal").to_json(),
                _idealised(load_scenario("paper-nominal").to_json())):
        r = simulate(build(parse_scenario(doc)))
        assert r.miss_distance_m < 10 * FT
        assert r.landed_into_wind
        assert r.plans[0].reason == "initial" and r.plans[0].plan.kind == "bezier"
        assert r.plans[0].plan.n_curves == 1
        assert not r.terrain_strike
    # the 6DOF flight takes about as long as the kinematic plan predicted: flown without
    # the glide-slope brake, whose energy reserve (planned from 12.8 m lower here, the
    # height of 14 m of final approach into this wind) the plan's timeline leaves out;
    # with perfect wind knowledge (with the sensors' errors this flight lands 7.4 m off)
    doc = _idealised(load_scenario("paper-nominal").to_json())
    doc["guidance"]["glide_control"] = False
    r = simulate(build(parse_scenario(doc)))
    assert r.miss_distance_m < 10 * FT
    assert r.flight_time_s == pytest.approx(r.plans[0].plan.path.t_s[-1], rel=0.05)


def _gusty(seed=1, **guidance):
    doc = load_scenario("paper-nominal").to_json()
    doc["wind"]["gusts"] = {"model": "dryden", "intensity": "moderate"}
    doc["estimator"] = {"kind": "moving-average"}
    doc["simulation"]["seed"] = seed
    doc["guidance"].update(guidance)
    return build(parse_scenario(doc))


def test_gusty_case_replans_and_logs_why():
    r = simulate(_gusty(seed=1, replan_period_s=0.0))  # the paper's trigger only
    reasons = [p.reason for p in r.plans]
    assert reasons[0] == "initial"
    assert "tracking error" in reasons
    rec = next(p for p in r.plans if p.reason == "tracking error")
    # Eq. 14: the error that triggered it exceeded d_max at that height
    assert rec.d_err_m > 50 * FT
    logged = [e for e in r.events if e.kind == "plan"]
    assert len(logged) == len(r.plans)
    assert any(e.detail.startswith("tracking error") for e in logged)
    # the guidance saw an estimate, not the truth
    h = r.histories
    assert not np.allclose(h["wind_est_north_mps"], h["wind_true_north_mps"])


def test_same_scenario_and_seed_is_bit_identical():
    a = simulate(_gusty(seed=3))
    b = simulate(_gusty(seed=3))
    assert _strip_times(a.to_json()) == _strip_times(b.to_json())
    c = simulate(_gusty(seed=4))
    assert c.impact_north_m != a.impact_north_m


def test_flight_stops_at_ground_contact_with_terrain():
    """Target in a pit 30 m below a plateau; a hand-off far too low to reach it must meet
    the plateau (a terrain strike), not fly on down to the target's level."""
    ax = np.linspace(-2000, 2000, 161)
    rr = np.hypot(ax[:, None], ax[None, :])
    heights = np.where(rr < 80.0, 0.0, 30.0)
    hf = Heightfield(heights, -2000.0, -2000.0, 25.0, 25.0, name="pit")
    doc = load_scenario("paper-nominal").to_json()
    doc["handoff"] = {"north_m": -700.0, "east_m": 0.0, "altitude_m": 70.0, "heading_deg": 0.0}
    doc["wind"] = {"speed_mps": 0.0, "from_deg": 0.0}
    r = simulate(build(parse_scenario(doc), terrain=hf))
    assert r.events[-1].kind == "ground contact"
    assert r.terrain_strike
    assert float(hf.height(r.impact_north_m, r.impact_east_m)) == pytest.approx(30.0)
    assert r.histories["altitude_m"][-1] >= 30.0 - 1.0
    assert r.miss_distance_m > 80.0


def test_planning_wind_is_the_low_passed_estimate(monkeypatch):
    """``plan_wind_filter_s``: every planner call gets the wind estimate through the
    first-order low-pass x += (1 − e^(−Δt/T)) (ŵ − x), started at the hand-off estimate;
    off (0), the estimate itself.  Paper gusts and the moving-average estimator, so the
    estimate moves."""
    import foilpath.sim.closed_loop as cl

    doc = load_scenario("paper-nominal").to_json()
    doc["wind"]["gusts"] = {"model": "paper"}
    doc["estimator"] = {"kind": "moving-average"}
    seen = []
    real = cl.bezier_plan

    def spy(state, target, w, *a, **k):
        seen.append(tuple(float(v) for v in w))
        return real(state, target, w, *a, **k)

    monkeypatch.setattr(cl, "bezier_plan", spy)
    for tf in (0.0, 8.0):
        doc["guidance"]["plan_wind_filter_s"] = tf
        seen.clear()
        flight = cl.Flight(build(parse_scenario(doc)))
        x = np.array(seen[0])  # the initial plan: the hand-off estimate
        a = 1.0 - np.exp(-flight.dt / tf) if tf > 0 else 1.0
        expected = []  # what the planner may be given at each step
        n_calls = len(seen)
        while flight.step() and flight.s.t < 15.0:
            w = np.array(flight.est.estimate())
            x = x + a * (w - x) if tf > 0 else w
            expected.append(x.copy())
            for c in seen[n_calls:]:  # calls made during this step
                assert np.hypot(c[0] - x[0], c[1] - x[1]) < 1e-9
            n_calls = len(seen)
        assert n_calls >= 5
        if tf > 0:  # not the raw estimate: the filter lags the gusts
            assert abs(x[0] - w[0]) + abs(x[1] - w[1]) > 1e-3


def test_periodic_refreshes_of_a_bezier_plan_run_the_tiers_alone(monkeypatch):
    """The first plan and the event replans may use the searches after the planner's
    tiers (``PlannerConfig.dubins_seeds``, ``fap_adapt``); a periodic refresh of a Bézier
    plan, which keeps that plan when it finds none, runs without them (they added 71 % to
    bench-release's COBYLA evaluations; docs/benchmarks.md)."""
    import foilpath.sim.closed_loop as cl
    from foilpath.campaign.montecarlo import make_run_scenario
    from foilpath.campaign.spec import load_campaign, parse_campaign

    camp = parse_campaign(load_campaign("paper-flat").with_overrides(seed=2014).to_json(),
                          "refresh")
    setup = build(make_run_scenario(camp, 0, "bezier"))
    assert setup.planner.dubins_seeds and setup.planner.fap_adapt
    calls = []
    real = cl.bezier_plan

    def spy(state, target, w, params, config, *a, **k):
        keep = k.get("fallback_if")
        periodic = getattr(keep, "__name__", "") == "_periodic_fallback_if"
        p = real(state, target, w, params, config, *a, **k)
        calls.append((periodic, k.get("previous"), config))
        return p

    monkeypatch.setattr(cl, "bezier_plan", spy)
    flight = cl.Flight(setup)
    while flight.step():
        pass
    first = calls[0]
    assert not first[0] and first[2].dubins_seeds and first[2].fap_adapt
    refreshes = [c for c in calls if c[0] and c[1] is not None and c[1].kind == "bezier"]
    assert refreshes, "the draw makes periodic refreshes of its Bézier plan"
    assert all(not c[2].dubins_seeds and not c[2].fap_adapt for c in refreshes)
    # everything else about the planner is the flight's own
    assert dataclasses.replace(refreshes[0][2], dubins_seeds=True, fap_adapt=True) == \
        flight.planner_cfg
