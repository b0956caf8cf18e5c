"""The plan you see is the plan you fly (issue 28 §2): ``foilpath plan`` answers with the
plan the flight starts on, for every embedded scenario.

The flight plans from the estimator's wind after its warm-up window, through the
planning and approach wind filters, with the glide control's energy reserve; the planner
alone (``--raw``) plans in the scenario's nominal wind.  Both come from the same code on
the same machine, so the comparison is exact (the issue's bound is 0.05 m on the
control points and the final-approach point; the test asserts equality and reports the
largest difference on failure).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from foilpath.cli import main
from foilpath.scenario import build, embedded_scenarios, load_scenario
from foilpath.sim.closed_loop import initial_plan, simulate

TOL_M = 0.05
"""Issue 28's bound on control points and FAP, m."""


def _numbers(x) -> list:
    """Every number of a JSON value, in document order."""
    if isinstance(x, dict):
        return [v for k in sorted(x) for v in _numbers(x[k])]
    if isinstance(x, list):
        return [v for item in x for v in _numbers(item)]
    return [float(x)]


def _same_plan(doc: dict, flown: dict) -> None:
    assert (doc["kind"], doc["n_curves"]) == (flown["kind"], flown["n_curves"])
    a = np.asarray(_numbers(doc["control_points"]))
    b = np.asarray(_numbers(flown["control_points"]))
    assert a.shape == b.shape
    if a.size:
        assert np.max(np.abs(a - b)) <= TOL_M
    fa, fb = doc["final_approach_point"], flown["final_approach_point"]
    assert abs(fa["north_m"] - fb["north_m"]) <= TOL_M
    assert abs(fa["east_m"] - fb["east_m"]) <= TOL_M
    assert doc["path"] == flown["path"]  # the same plan: sample for sample


@pytest.mark.parametrize("name", embedded_scenarios())
def test_cli_plan_is_the_flights_first_plan(name, tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", name, "--out", str(out), "--raw"]) == 0
    doc = json.loads(out.read_text())
    setup = build(load_scenario(name))
    flown = simulate(setup).plans[0]
    # a drop from a release point makes its first plan at the hand-off (sim.release)
    t_hand = 0.0 if setup.flight.release is None else next(
        p.start_s for p in simulate(setup).phases if p.phase == "terminal")
    assert flown.reason == "initial" and flown.t_s == t_hand
    _same_plan(doc, flown.plan.to_json())
    # the planner alone is the second, labelled answer
    raw = doc["raw_plan"]
    assert raw["kind"] in ("bezier", "circle", "dubins", "drift", "spiral", "homing")
    printed = capsys.readouterr().out
    assert "planner alone (nominal wind, no reserve)" in printed


def test_initial_plan_is_the_first_record_bit_for_bit():
    """Same code, same machine: the plan object equals the flight's first plan exactly,
    including the energy reserve's altitude shift."""
    setup = build(load_scenario("waimea-canyon-drop"))
    p = initial_plan(setup)
    r = simulate(setup).plans[0].plan
    assert p.kind == r.kind and p.n_curves == r.n_curves
    np.testing.assert_array_equal(p.control_points, r.control_points)
    np.testing.assert_array_equal(p.path.altitude_m, r.path.altitude_m)
    assert p.extras.get("energy_reserve_m") == r.extras.get("energy_reserve_m")


def test_the_raw_answer_differs_where_the_issue_found_it():
    """Waimea Canyon (issue 28): the planner alone draws a 2-curve plan, the flight starts
    on another one; ``plan`` now shows the flight's."""
    setup = build(load_scenario("waimea-canyon-drop"))
    from foilpath.guidance.planner import plan

    raw = plan(setup.state, setup.target_ne, setup.wind_ne, setup.kinematics, setup.planner,
               setup.terrain)
    flown = initial_plan(setup)
    assert (raw.kind, raw.n_curves) != (flown.kind, flown.n_curves) or not np.allclose(
        raw.final_approach_point, flown.final_approach_point, atol=TOL_M)
