"""Determinism across runs and executors, the decision-altitude map, the closed-loop
refinement, cancel, and the JSON document."""

import json
import math
import threading

import numpy as np
import pytest

from foilpath.campaign.executors import LocalExecutor, SerialExecutor
from foilpath.guidance.plan import FAP_MIN_M
from foilpath.reach import NOT_PLANNED, ReachGrid, fly_seed, reach_map, start_reach
from foilpath.reach.core import FLIGHTS_PER_TASK
from foilpath.scenario import build, load_scenario
from foilpath.sim.closed_loop import simulate


def _view(res):
    return json.dumps(res.to_json(timings=False), allow_nan=False)


def test_same_map_twice_and_on_every_local_worker_count(nominal_setup):
    """Bit for bit (wall times aside): serial twice, a 1-process and a 2-process pool."""
    kw = dict(grid=4, headings=3)
    a = reach_map(nominal_setup, executor=SerialExecutor(), **kw)
    b = reach_map(nominal_setup, executor=SerialExecutor(), **kw)
    one = reach_map(nominal_setup, executor=LocalExecutor(1), **kw)
    two = reach_map(nominal_setup, executor=LocalExecutor(2), **kw)
    assert _view(a) == _view(b) == _view(one) == _view(two)
    assert two.workers == 2 and "local" in two.executor
    assert len({c.kind for c in a.cells}) >= 2  # a map with something to disagree on


def test_json_document_structure(nominal_map):
    doc = json.loads(json.dumps(nominal_map.to_json(), allow_nan=False))
    g = nominal_map.grid
    assert doc["schema_version"] == 1 and doc["kind"] == "foilpath-reach-map"
    assert len(doc["cells"]) == g.size == 7 * 7 * 4
    assert len(doc["positions"]) == 49 and len(doc["decision_altitude"]) == 49
    keys = {"north_m", "east_m", "altitude_m", "heading_deg", "kind", "n_curves",
            "predicted_miss_m", "altitude_margin_m", "solve_time_s"}
    assert all(keys <= set(c) for c in doc["cells"])
    # nesting order: altitude, north row, east column, heading
    c = doc["cells"][(2 * 7 + 5) * 4 + 3]
    assert (c["north_m"], c["east_m"], c["heading_deg"]) == (g.north_m[2], g.east_m[5], 270.0)
    assert doc["wind"][0]["to_deg"] == pytest.approx(0.0)  # paper-nominal: wind to the north
    # the FAP of the scenario's planner, downwind (north): the foilpath profile's final
    # approach of fap_time_s at the into-wind ground speed V_ss − W, at most 30 m
    fs = build(load_scenario("paper-nominal"))
    w = doc["wind"][0]["speed_mps"]  # 10 ft/s
    want = min(fs.planner.fap_distance_m,
               max(FAP_MIN_M, fs.planner.fap_time_s * (fs.kinematics.v_ss_mps - w)))
    assert doc["final_approach_points"][0]["north_m"] == pytest.approx(want)
    assert doc["timing"]["plans"] == g.size and doc["timing"]["plans_per_s"] > 0
    assert sum(doc["counts"].values()) == g.size


def test_decision_altitude_map(decision_map):
    """What holds on the grid's altitudes (docs/reach.md, "Decision altitude"):

    * the Eq. 12 margin of a position and heading grows one for one with the hand-off
      altitude (same turn and glide, more height), so a cell that cannot glide to the
      target cannot at any lower altitude either;
    * no Bézier plan is accepted with a negative margin;
    * on this grid, a hand-off with a Bézier plan keeps one at every higher altitude
      (measured, not a theorem: the planner's tiers could miss a path with more height);
    * the decision altitudes are the lowest such altitudes.
    """
    g = decision_map.grid
    alts = np.asarray(g.altitudes_m)
    kinds = decision_map.kinds()
    margin = np.array([c.altitude_margin_m for c in decision_map.cells]).reshape(g.shape)
    dz = np.diff(alts)[:, None, None, None]
    np.testing.assert_allclose(np.diff(margin, axis=0), np.broadcast_to(dz, margin[1:].shape),
                               atol=1e-6)
    bz = kinds == "bezier"
    assert not (bz & (margin < 0)).any()
    assert bz[-1].sum() > bz[0].sum() > 0
    assert not (bz[:-1] & ~bz[1:]).any(), "a Bézier hand-off lost its plan higher up"
    dec = decision_map.decision_altitudes()
    for i in range(g.n):
        for j in range(g.n):
            for k in range(len(g.headings_deg)):
                hit = alts[bz[:, i, j, k]]
                want = hit.min() if hit.size else math.nan
                assert np.array_equal(dec["per_heading_m"][i, j, k], want, equal_nan=True)
            anyh = dec["any_heading_m"][i, j]
            allh = dec["all_headings_m"][i, j]
            assert np.array_equal(anyh, np.nanmin(dec["per_heading_m"][i, j])
                                  if np.isfinite(dec["per_heading_m"][i, j]).any()
                                  else math.nan, equal_nan=True)
            if np.isfinite(allh):
                assert anyh <= allh
                assert bz[list(alts).index(allh), i, j].all()
    assert np.isfinite(dec["all_headings_m"]).any() and np.isnan(dec["any_heading_m"]).any()


def test_closed_loop_refinement_probability_and_seeds(nominal_setup):
    """--fly: seeded flights from the reachable positions; probability in [0, 1]; each
    flight is the scenario's own flight with that hand-off and seed."""
    tn, te = nominal_setup.target_ne
    g = ReachGrid(tn - 60.0, te, 60.0, 2, (0.0, 180.0), (152.4,))
    res = reach_map(nominal_setup, grid=g, fly=2, radius_m=10.0, executor=SerialExecutor())
    fr = res.fly
    share = res.bezier_share()[0]
    reachable = share > 0
    assert reachable.sum() >= 2
    assert np.isfinite(fr.probability[0]).tolist() == reachable.tolist()
    p = fr.probability[0][reachable]
    assert ((p >= 0.0) & (p <= 1.0)).all()
    assert len(fr.runs) == 2 * reachable.sum()
    seed = nominal_setup.scenario.simulation.seed
    for r in fr.runs:
        assert r["seed"] == fly_seed(seed, r["altitude_index"], r["i"], r["j"], r["run"])
        assert r["error"] is None
        assert res.cell(0, r["i"], r["j"], g.headings_deg.index(r["heading_deg"])).bezier
    assert len({r["seed"] for r in fr.runs}) == len(fr.runs)
    # a flight reproduces from the scenario with its hand-off and seed
    from dataclasses import replace

    from foilpath.guidance.plan import GuidanceState
    r = fr.runs[0]
    again = simulate(replace(nominal_setup.flight, seed=r["seed"], state=GuidanceState(
        g.north_m[r["i"]], g.east_m[r["j"]], 152.4, math.radians(r["heading_deg"]))))
    assert again.miss_distance_m == r["miss_m"]
    i, j = r["i"], r["j"]
    own = [q["miss_m"] for q in fr.runs if (q["i"], q["j"]) == (i, j)]
    assert fr.probability[0, i, j] == np.mean(np.asarray(own) <= 10.0)
    assert FLIGHTS_PER_TASK >= 1


def test_cancel_hook_stops_the_map(nominal_setup):
    seen = []

    def progress(done, total):
        seen.append((done, total))

    res = reach_map(nominal_setup, grid=5, headings=4, executor=SerialExecutor(),
                    progress=progress, cancel=lambda: len(seen) >= 2)
    assert res.cancelled
    kinds = [c.kind for c in res.cells]
    assert NOT_PLANNED in kinds and kinds.count(NOT_PLANNED) < len(kinds)
    assert seen[0][1] == 100 and seen[-1][0] < 100
    # the planned part agrees with the full map
    full = reach_map(nominal_setup, grid=5, headings=4, executor=SerialExecutor())
    for c, f in zip(res.cells, full.cells):
        if c.kind != NOT_PLANNED:
            assert c.to_json(timings=False) == f.to_json(timings=False)


def test_background_job_progress_and_cancel(nominal_setup):
    started = threading.Event()
    job = start_reach(nominal_setup, grid=9, headings=8, executor=SerialExecutor(),
                      progress=lambda d, t: started.set())
    assert started.wait(30)
    job.cancel()
    assert job.wait(30)
    assert job.status == "cancelled" and job.result.cancelled
    done, total = job.progress()
    assert 0 < done < total == 9 * 9 * 8


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"grid": 1}, "grid"), ({"grid": 2.5}, "grid"), ({"headings": 0}, "headings"),
    ({"headings": [0.0, 0.0]}, "headings"), ({"headings": [400.0]}, "headings"),
    ({"altitudes": []}, "altitudes"), ({"altitudes": [0.0]}, "altitudes"),
    ({"altitudes": [float("nan")]}, "altitudes"), ({"half_width_m": -1.0}, "half_width"),
    ({"fly": -1}, "fly"), ({"radius_m": 0.0}, "radius"),
])
def test_bad_parameters_name_the_field(nominal_setup, kwargs, field):
    from foilpath.reach import ReachError

    with pytest.raises(ReachError) as err:
        reach_map(nominal_setup, executor=SerialExecutor(), **kwargs)
    assert err.value.field == field and str(err.value).startswith(f"{field}: ")


def test_landing_map_png(nominal_setup, tmp_path):
    from foilpath.reach import plot_landing

    tn, te = nominal_setup.target_ne
    res = reach_map(nominal_setup, grid=ReachGrid(tn - 40.0, te, 40.0, 2, (0.0,), (152.4,)),
                    fly=1, executor=SerialExecutor())
    assert plot_landing(res, tmp_path / "landing.png").read_bytes()[:4] == b"\x89PNG"
    assert {"landing_probability", "median_miss_m"} <= set(res.to_json()["positions"][0])
