"""Ray–heightfield picking, the height grid's wire format, the layers built from stored
service results, and the drop / campaign documents."""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path

import numpy as np
import pytest
from foilpath_viewer import colormaps, layers
from foilpath_viewer.drop import Dispersions, DropSettings, campaign_from_drop
from foilpath_viewer.heights import HeightGrid

DATA = Path(__file__).parent / "data"


def plane_grid(a=0.02, b=-0.01, c=100.0, shape=(41, 61), spacing=(25.0, 20.0),
               origin=(-500.0, -600.0)) -> HeightGrid:
    n = origin[0] + spacing[0] * np.arange(shape[0])
    e = origin[1] + spacing[1] * np.arange(shape[1])
    h = c + a * n[:, None] + b * e[None, :]
    return HeightGrid(origin[0], origin[1], spacing[0], spacing[1], h)


def test_bilinear_height_is_exact_on_a_plane_and_nan_off_the_grid():
    g = plane_grid()
    rng = np.random.default_rng(1)
    n = rng.uniform(-500, 500, 200)
    e = rng.uniform(-600, 600, 200)
    assert np.allclose(g.height(n, e), 100 + 0.02 * n - 0.01 * e, atol=1e-4)
    assert math.isnan(g.height(501.0, 0.0))
    assert not g.contains(0.0, -601.0)


def test_ray_hits_a_plane_where_geometry_says():
    g = plane_grid()
    rng = np.random.default_rng(2)
    for _ in range(100):
        o = np.array([rng.uniform(-400, 400), rng.uniform(-500, 500), rng.uniform(300, 2000)])
        d = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), -1.0])
        hit = g.intersect_ray(o, d)
        # Closed form for the plane h = c + a n + b e.
        t = (100 + 0.02 * o[0] - 0.01 * o[1] - o[2]) / (d[2] - 0.02 * d[0] + 0.01 * d[1])
        p = o + t * d
        if not g.contains(p[0], p[1]):
            assert hit is None
            continue
        assert hit is not None
        assert np.allclose(hit, p, atol=1e-6)


def test_ray_finds_the_first_ridge_not_a_later_one():
    # Flat ground at 0 with a one-cell-wide 300 m wall at north 0 (a ridge a coarse
    # marcher could step over); a shallow ray from the south must stop on its face.
    n = np.arange(-10, 11) * 10.0
    h = np.zeros((21, 5), dtype=float)
    h[10, :] = 300.0
    g = HeightGrid(-100.0, -20.0, 10.0, 10.0, h)
    hit = g.intersect_ray([-95.0, 0.0, 150.0], [1.0, 0.0, -0.01])
    assert hit is not None
    assert -10.0 < hit[0] < 0.0          # on the wall's south slope, before its crest
    assert hit[2] == pytest.approx(g.height(hit[0], hit[1]), abs=1e-6)
    assert np.all(n == g.north0_m + g.dn_m * np.arange(21))


def test_ray_misses_when_it_points_up_or_passes_beside_the_grid():
    g = plane_grid()
    assert g.intersect_ray([0, 0, 500], [0, 0, 1]) is None
    assert g.intersect_ray([0, 5000, 500], [0, 0, -1]) is None
    assert g.intersect_ray([-2000, 0, 900], [1, 0, 0.01]) is None
    with pytest.raises(ValueError):
        g.intersect_ray([0, 0, 500], [0, 0, 0])


def test_world_ray_uses_the_viewer_frame():
    g = plane_grid()
    # Straight down from (east 100, north 50): hit at the plane's height there.
    hit = g.intersect_world_ray([100.0, 50.0, 1000.0], [0.0, 0.0, -1.0])
    assert np.allclose(hit, [100.0, 50.0, 100 + 0.02 * 50 - 0.01 * 100])


def test_height_grid_from_the_service_wire_format():
    h = (np.arange(12, dtype="<f4") * 1.5).reshape(3, 4)
    doc = {"id": "t", "shape": [3, 4], "stride": 1, "origin_m": {"north_m": -10.0, "east_m": 5.0},
           "spacing_m": {"north_m": 2.0, "east_m": 3.0}, "datum": "EGM96 geoid",
           "dtype": "float32", "byte_order": "little",
           "values_b64": base64.b64encode(h.tobytes()).decode()}
    g = HeightGrid.from_json(doc)
    assert g.shape == (3, 4) and g.datum == "EGM96 geoid"
    assert g.height(-10.0 + 2.0, 5.0 + 3.0) == pytest.approx(h[1, 1])
    with pytest.raises(ValueError, match="values for shape"):
        HeightGrid.from_json({**doc, "shape": [4, 4]})
    with pytest.raises(ValueError, match="spacing"):
        HeightGrid(0, 0, 0.0, 1.0, np.zeros((2, 2)))


def test_plan_layer_from_stored_plans():
    bez = json.loads((DATA / "waimea-canyon-drop.plan.json").read_text())
    lay = layers.plan_layer(bez)
    g = bez["target_ground_elevation_m"]
    assert lay.kind == "bezier" and lay.n_curves == bez["n_curves"]
    assert not lay.path.dashed
    # Path heights = altitude above the target's ground + the target's ground (datum).
    assert np.allclose(lay.path.points[:, 2], np.asarray(bez["path"]["altitude_m"]) + g)
    assert np.allclose(lay.path.points[:, 0], bez["path"]["east_m"])
    assert lay.control_points.shape == (4 * bez["n_curves"], 3)
    assert lay.fap[2] == pytest.approx(g)
    fb = json.loads((DATA / "too-low.plan.json").read_text())
    lay2 = layers.plan_layer(fb)
    assert lay2.kind == "dubins" and lay2.path.dashed
    assert lay2.path.color == colormaps.KIND_STYLES["dubins"].color
    assert lay2.control_points.shape == (0, 3)
    solid = lay.path.segments()
    dashed = lay2.path.segments(dash_m=10.0, gap_m=10.0)
    # Dashes cover about half the path's length.
    full = np.sum(np.linalg.norm(np.diff(lay2.path.points, axis=0), axis=1))
    on = np.sum(np.linalg.norm(dashed[:, 1] - dashed[:, 0], axis=1))
    assert 0.4 * full < on < 0.6 * full
    assert len(solid) == len(lay.path.points) - 1
    # The fallback kinds are the service's (GET /v1/vocabulary), passed in.
    fk = frozenset({"circle", "dubins"})
    assert "fallback" not in lay2.title
    lay2 = layers.plan_layer(fb, fallback_kinds=fk)
    assert "fallback" in lay2.title and lay2.fallback
    homing = layers.plan_layer({**fb, "kind": "homing"}, fallback_kinds=fk)
    assert homing.title == "homing approach" and homing.path.dashed and not homing.fallback
    assert (layers.plan_layer({**fb, "kind": "drift"}, fallback_kinds=fk).title
            == "high-wind drift approach")
    assert layers.plan_layer({**fb, "kind": "circle"}, fallback_kinds=fk).title == \
        "circle (fallback)"
    # The FAP is the plan's own (the service's), in the local frame too.
    assert lay.fap_local == (bez["final_approach_point"]["north_m"],
                             bez["final_approach_point"]["east_m"])
    assert layers.plan_layer({**bez, "final_approach_point": None}).fap_local is None


def test_flight_layers_from_a_stored_result():
    res = json.loads((DATA / "crosswind.result.json").read_text())
    fl = layers.flight_layers(res)
    hist = res["histories"]
    n = len(hist["t_s"])
    assert fl.track.shape == (n, 3) and fl.wxyz.shape == (n, 4)
    assert np.allclose(fl.track[:, 1], hist["north_m"])
    assert len(fl.plans) == len(res["plans"])
    # Each plan its own colour; activation time from the result's field.
    assert len({fp.layer.path.color for fp in fl.plans}) == len(fl.plans)
    for fp, rec in zip(fl.plans, res["plans"]):
        assert fp.active_t_s == pytest.approx(rec["active_from_s"])
        assert fp.marker[2] == pytest.approx(np.interp(fp.active_t_s, hist["t_s"],
                                                       hist["altitude_m"]), abs=1e-6)
    # Plan active at a time is the last one activated by then.
    t = fl.plans[3].active_t_s + 0.01
    assert fl.active_plan(t) == 3
    assert fl.active_plan(-1.0) == 0
    # Pose interpolation is exact at samples and between them stays unit length.
    p, q = fl.pose_at(hist["t_s"][10])
    assert np.allclose(p, fl.track[10]) and np.allclose(q, fl.wxyz[10])
    p, q = fl.pose_at(0.5 * (hist["t_s"][10] + hist["t_s"][11]))
    assert np.allclose(p, 0.5 * (fl.track[10] + fl.track[11]))
    assert np.linalg.norm(q) == pytest.approx(1.0)
    assert fl.pose_at(1e9)[0] == pytest.approx(fl.track[-1])
    # Plot series.
    assert np.allclose(fl.series["desired_heading_deg"][5],
                       math.degrees(hist["desired_yaw_rad"][5]), atol=1e-9)
    sp = np.hypot(hist["wind_true_north_mps"], hist["wind_true_east_mps"])
    assert np.allclose(fl.series["wind_true_speed_mps"], sp)
    rows = fl.replan_rows()
    assert rows[0]["reason"] == "initial" and len(rows) == len(res["plans"])
    assert f"{res['miss_distance_m']:.1f} m" in fl.landing_text()


def test_flight_without_the_activation_field_uses_the_lead():
    res = json.loads((DATA / "crosswind.result.json").read_text())
    for rec in res["plans"]:
        rec.pop("active_from_s")
    fl = layers.flight_layers(res, replan_lead_s=1.5)
    assert fl.plans[0].active_t_s == pytest.approx(res["plans"][0]["t_s"])  # initial
    assert fl.plans[1].active_t_s == pytest.approx(res["plans"][1]["t_s"] + 1.5)


def test_campaign_layers_and_cep():
    rng = np.random.default_rng(5)
    runs = []
    for i in range(200):
        n, e = rng.normal(10, 20), rng.normal(-5, 20)
        runs.append({"index": i, "impact": {"north_m": n, "east_m": e},
                     "miss_m": math.hypot(n - 10, e - 20), "error": None,
                     "planner_times_s": [0.001, 0.002]})
    runs.append({"index": 200, "impact": {"north_m": None, "east_m": None}, "miss_m": None,
                 "error": "DispersionError"})
    cl = layers.campaign_layers(runs, None, (10.0, 20.0), ground_fn=lambda n, e: 0 * n + 50.0)
    assert len(cl.impacts) == 200 and np.allclose(cl.impacts[:, 2], 51.0)
    miss = np.array([r["miss_m"] for r in runs[:200]])
    assert cl.cep50_m == pytest.approx(np.quantile(miss, 0.5))
    assert cl.cep90_m == pytest.approx(np.quantile(miss, 0.9))
    assert np.mean(miss <= cl.cep50_m) == pytest.approx(0.5, abs=0.01)
    c50 = cl.circles[0]
    r = np.hypot(c50.points[:, 1] - 10.0, c50.points[:, 0] - 20.0)
    assert np.allclose(r, cl.cep50_m)
    assert cl.solve_times_s.size == 400
    # The service's summary figures win when present.
    cl2 = layers.campaign_layers(runs, {"cep50_m": 1.0, "cep90_m": 2.0, "runs": 201,
                                        "ok_runs": 200}, (10.0, 20.0))
    assert (cl2.cep50_m, cl2.cep90_m) == (1.0, 2.0)
    assert dict(cl2.summary_rows())["runs"] == "200 ok of 201"


def test_wind_arrow_points_where_the_air_goes():
    arrow = layers.wind_arrow(np.array([100.0, 200.0, 10.0]), 180.0, 50.0)  # from the south
    start, tip = arrow[0]
    assert np.allclose(tip, [100.0, 200.0, 10.0])
    assert np.allclose(tip - start, [0.0, 50.0, 0.0])   # blowing north (+y)


def test_drop_round_trips_a_scenario_file_and_keeps_the_rest():
    doc = {"schema_version": 1, "name": "x", "terrain": {"builtin": "waimea-canyon"},
           "target": {"north_m": 0, "east_m": 1550},
           "handoff": {"north_m": -300, "east_m": 1300, "altitude_m": 320, "heading_deg": 45},
           "wind": {"speed_mps": 3, "from_deg": 336,
                    "gusts": {"model": "dryden", "intensity": "light"}},
           "estimator": {"kind": "moving-average", "window_s": 6},
           "planner": {"fap_distance_m": 30.0}, "guidance": {"replan_lead_s": 1.5},
           "simulation": {"seed": 7, "max_time_s": 400}}
    d = DropSettings.from_scenario(doc)
    assert d.to_scenario() == doc
    d2 = d.with_changes(altitude_m=250.5, gust_model="none")
    out = d2.to_scenario()
    assert out["handoff"]["altitude_m"] == 250.5 and out["wind"]["gusts"] == {"model": "none"}
    assert out["planner"] == {"fap_distance_m": 30.0}
    with pytest.raises(ValueError, match="handoff.altitude_m"):
        DropSettings.from_scenario({**doc, "handoff": {**doc["handoff"], "altitude_m": True}})
    with pytest.raises(ValueError, match="missing"):
        DropSettings.from_scenario({"name": "no hand-off"})
    # Once edited, the name and the description follow the drop (not the sample's).
    d6 = d.with_changes(wind_speed_mps=6.0).retitled(d.name)
    out6 = d6.to_scenario()
    assert out6["name"] != "x" and "6.0" in out6["name"]
    assert "6.0 m/s" in out6["description"] and "3.0 m/s" not in out6["description"]
    assert "Edited from 'x'" in out6["description"]
    assert DropSettings.from_scenario(out6).to_scenario() == out6


def test_campaign_document_from_the_drop():
    d = DropSettings(altitude_m=200.0, wind_speed_mps=0.5, wind_from_deg=10.0)
    doc = campaign_from_drop(d, 25, 9, Dispersions(handoff_radius_m=150.0,
                                                   altitude_spread_m=20.0,
                                                   heading_spread_deg=60.0,
                                                   wind_from_spread_deg=15.0,
                                                   wind_speed_spread_mps=1.0))
    assert doc["runs"] == 25 and doc["seed"] == 9 and doc["base"] == d.to_scenario()
    h = doc["dispersions"]["handoff"]
    assert h["region"] == {"shape": "disc", "radius_m": 150} and h["relative_to"] == "target"
    assert h["altitude_m"] == {"min": 180, "max": 220} and h["heading_spread_deg"] == 60
    w = doc["dispersions"]["wind"]
    assert w["from_deg"] == {"min": -5, "max": 25}
    assert w["speed_mps"] == {"min": 0, "max": 1.5}   # clipped at zero
    none = campaign_from_drop(d, 3, 1, Dispersions(0, 0, 0, 0, 0))
    assert none["dispersions"] == {}
    # The form's starting values come from the service's default dispersions object.
    svc = {"handoff": {"region": {"shape": "disc", "radius_m": 50.0},
                       "altitude_m": {"min": 100.0, "max": 130.0}, "heading_spread_deg": 30},
           "wind": {"from_deg": {"min": 10.0, "max": 50.0}, "speed_mps": None}}
    assert Dispersions.from_service(svc) == Dispersions(50.0, 15.0, 30.0, 20.0, 0.0)
    assert Dispersions.from_service({"handoff": {"region": None}, "wind": {}}) == Dispersions()
