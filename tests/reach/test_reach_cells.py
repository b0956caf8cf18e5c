"""A reach-map cell is the plan ``foilpath plan`` makes for that hand-off; the grid's
structure holds (glide-range sizing, far positions unreachable, marked terrain cells)."""

import json
import math

import numpy as np
import pytest

from foilpath.campaign.executors import SerialExecutor
from foilpath.cli import main as cli_main
from foilpath.guidance.planner import plan
from foilpath.reach import (
    OFF_GRID,
    UNDER_GROUND,
    ReachGrid,
    glide_disc,
    inputs_of,
    plan_cell,
    reach_map,
)
from foilpath.scenario import ScenarioError, build, load_scenario, parse_scenario


def _with_handoff(sc, cell):
    doc = sc.to_json()
    doc["handoff"] = {"north_m": cell.north_m, "east_m": cell.east_m,
                      "altitude_m": cell.altitude_m, "heading_deg": cell.heading_deg}
    return parse_scenario(doc)


def _cli_plan(setup):
    """What ``foilpath plan --raw`` computes as ``raw_plan`` for a built scenario (the planner
    alone; ``foilpath plan`` answers with the flight's first plan)."""
    return plan(setup.state, setup.target_ne, setup.wind_ne, setup.kinematics, setup.planner,
                setup.terrain)


def _pick(res, kinds=("bezier", "circle", "dubins"), per_kind=2):
    picked = []
    for kind in kinds:
        picked += [c for c in res.cells if c.kind == kind][:per_kind]
    return picked


def test_cells_agree_with_single_plan_calls(nominal_setup, nominal_map):
    cells = _pick(nominal_map)
    assert {c.kind for c in cells} == {"bezier", "circle", "dubins"}
    for c in cells:
        setup = build(_with_handoff(nominal_setup.scenario, c))
        p = _cli_plan(setup)
        assert (c.kind, c.n_curves, c.evaluations) == (p.kind, p.n_curves, p.evaluations)
        assert c.predicted_miss_m == p.predicted_miss_m  # bit for bit
        assert c.reason == p.reason and c.timed_out == p.timed_out
        if math.isfinite(p.altitude_margin_m):
            assert c.altitude_margin_m == p.altitude_margin_m
        q = plan_cell(inputs_of(nominal_setup), c.north_m, c.east_m, c.altitude_m,
                      c.heading_deg)
        np.testing.assert_array_equal(q.control_points, p.control_points)
        np.testing.assert_array_equal(q.path.north_m, p.path.north_m)


def test_cell_agrees_with_the_plan_command_output(nominal_setup, nominal_map, tmp_path):
    """Through the real CLI: scenario file with the cell's hand-off → ``foilpath plan``.
    A cell is planned from the true hand-off state in the nominal wind; ``foilpath plan``
    answers with the flight's first plan, which with the sample's simulated sensors and
    ``gnss-heading`` (issue 32) is made from the sensed state and the estimated wind, so the
    cell's file reads the true state and wind."""
    for c in _pick(nominal_map, per_kind=1):
        src = tmp_path / f"cell-{c.kind}.json"
        doc = _with_handoff(nominal_setup.scenario, c).to_json()
        doc["estimator"] = {"kind": "true"}
        doc["sensors"] = {"enabled": False}
        src.write_text(json.dumps(doc))
        out = tmp_path / f"cell-{c.kind}.plan.json"
        assert cli_main(["plan", str(src), "--out", str(out)]) == 0
        doc = json.loads(out.read_text())
        assert doc["kind"] == c.kind and doc["n_curves"] == c.n_curves
        assert doc["evaluations"] == c.evaluations
        assert doc["predicted_miss_m"] == round(c.predicted_miss_m, 4)


def test_terrain_cells_agree_and_marked_cells_are_where_build_refuses():
    """Waimea Canyon (real SRTM terrain): a grid reaching off the DEM, low hand-offs under
    the canyon walls; planned cells agree with single plan calls on that terrain."""
    setup = build(load_scenario("waimea-canyon-drop"))
    tn, te = setup.target_ne
    # 7 x 7 positions 2 km apart, one column through the target: the north and south
    # rows and the three east columns lie off the DEM's 6 km crop
    g = ReachGrid(tn, te + 4000.0, 6000.0, 7, (45.0, 225.0), (150.0,))
    res = reach_map(setup, grid=g, executor=SerialExecutor())
    hf = setup.terrain
    kinds = res.kinds()[0]
    for i, n in enumerate(g.north_m):
        for j, e in enumerate(g.east_m):
            ground = hf.height(n, e)
            if not hf.contains(n, e):
                assert set(kinds[i, j]) == {OFF_GRID}
            elif 150.0 <= ground:
                assert set(kinds[i, j]) == {UNDER_GROUND}
            else:
                assert not set(kinds[i, j]) & {OFF_GRID, UNDER_GROUND}
    counts = res.counts()
    assert counts.get(OFF_GRID, 0) >= 20 and counts.get(UNDER_GROUND, 0) >= 20
    planned = [c for c in res.cells if c.planned]
    assert planned, "some positions above the terrain must be planned"
    for c in res.cells:
        if c.planned:
            continue
        assert c.evaluations == 0 and math.isnan(c.predicted_miss_m)
        with pytest.raises(ScenarioError) as err:  # the CLI refuses the same hand-off
            build(_with_handoff(setup.scenario, c))
        assert err.value.errors[0][0] == ("handoff" if c.kind == OFF_GRID
                                          else "handoff.altitude_m")
    for c in planned[:3]:
        p = _cli_plan(build(_with_handoff(setup.scenario, c)))
        assert (c.kind, c.n_curves, c.predicted_miss_m) == (p.kind, p.n_curves,
                                                            p.predicted_miss_m)
    doc = res.to_json()
    assert doc["terrain"] == {"flat": False, "name": "waimea-canyon"}
    assert {p["status"] for p in doc["positions"]} == {"planned", OFF_GRID, UNDER_GROUND}


def test_grid_is_sized_from_the_glide_range_in_this_wind(nominal_setup, nominal_map):
    k = nominal_setup.kinematics
    centre, radius = glide_disc(nominal_setup.target_ne, nominal_setup.wind_ne, 152.4,
                                k.v_ss_mps, k.v_z_mps)
    g = nominal_map.grid
    assert radius == pytest.approx(152.4 / k.v_z_mps * k.v_ss_mps)
    # the wind blows to the north: the disc lies upwind (south) of the target
    assert centre[0] == pytest.approx(-nominal_setup.wind_ne[0] * 152.4 / k.v_z_mps)
    assert (g.center_north_m, g.center_east_m) == pytest.approx(tuple(centre))
    assert g.half_width_m == pytest.approx(1.1 * radius)
    assert g.north_m[0] < nominal_setup.target_ne[0] < g.north_m[-1]


def test_far_positions_are_unreachable_and_near_ones_reach(nominal_map):
    """Corners of the grid lie 1.1 sqrt(2) glide ranges from the disc's centre: no plan
    gets there (the planner's answer is the Dubins fallback, negative Eq. 12 margin)."""
    k = nominal_map.kinds()[0]
    for i, j in ((0, 0), (0, -1), (-1, 0), (-1, -1)):
        assert set(k[i, j]) == {"dubins"}
        cell = nominal_map.cell(0, i % 7, j % 7, 0)
        assert cell.altitude_margin_m < 0
    assert nominal_map.bezier_share()[0].max() == 1.0


def test_no_wind_flat_ground_map_is_symmetric_about_the_target(nominal_setup):
    """No wind, flat ground, headings symmetric under every mirror of the axes: the
    reachable set is symmetric about the target.  Mirrored problems run COBYLA on mirrored
    numbers, not identical ones, so a heading's answer may differ at the rim: the share of
    headings may differ by one heading (0.25); on this grid it is exactly symmetric."""
    doc = nominal_setup.scenario.to_json()
    doc["wind"] = {"speed_mps": 0.0, "from_deg": 0.0}
    setup = build(parse_scenario(doc))
    res = reach_map(setup, grid=7, headings=4, executor=SerialExecutor())
    assert res.fap_ne == (None,)
    g = res.grid
    assert (g.center_north_m, g.center_east_m) == (0.0, 0.0)
    share = res.bezier_share()[0]
    reach = share > 0
    assert reach[3, 3] and not reach[0, 0]
    for mirrored in (reach[::-1, :], reach[:, ::-1], reach.T):
        assert (mirrored == reach).all()
    for mirrored in (share[::-1, :], share[:, ::-1], share.T):
        assert np.abs(mirrored - share).max() <= 0.25
    assert reach.sum() >= 9 and not reach[0].any() and not reach[:, 0].any()
