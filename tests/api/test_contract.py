"""The published contract of the service (issues 29, 33, 35): the OpenAPI document that
client generators take whole, the vocabulary route, the limits declared once, the API
version, and ``/docs`` with local assets only."""

from __future__ import annotations

import importlib.metadata
import re
from pathlib import Path

import pytest
from api_helpers import with_

import foilpath
from foilpath.campaign.spec import Dispersions
from foilpath.guidance.plan import PLAN_KINDS
from foilpath.sim.results import FALLBACK_KINDS
from foilpath.sim.settings import PROFILES
from foilpath_api.limits import LIMITS
from foilpath_api.models import ServiceCampaign
from foilpath_api.openapi import LINKS
from foilpath_api.settings import Settings

API_MD = (Path(__file__).resolve().parents[2] / "docs" / "api.md").read_text()


def _ops(schema: dict):
    for path, item in schema["paths"].items():
        for method, op in item.items():
            yield method, path, op


def test_info_version_is_the_package_version(client):
    sch = client.get("/openapi.json").json()
    assert sch["info"]["version"] == foilpath.__version__ == importlib.metadata.version(
        "foilpath")
    assert client.get("/healthz").json()["version"] == sch["info"]["version"]


def test_every_body_is_a_named_component(client):
    sch = client.get("/openapi.json").json()
    comps = sch["components"]["schemas"]
    for method, path, op in _ops(sch):
        bodies = [c for c in op.get("requestBody", {}).get("content", {}).values()]
        for resp in op["responses"].values():
            bodies += [c for media, c in resp.get("content", {}).items()
                       if media == "application/json"]
        for c in bodies:
            ref = c.get("schema", {}).get("$ref", "")
            assert ref.startswith("#/components/schemas/"), (method, path, c)
            assert ref.rsplit("/", 1)[1] in comps


def test_no_object_default_on_a_model_or_union_property(client):
    comps = client.get("/openapi.json").json()["components"]["schemas"]
    for name, sch in comps.items():
        for pname, prop in (sch.get("properties") or {}).items():
            if any(k in prop for k in ("$ref", "oneOf", "anyOf", "allOf")):
                assert not isinstance(prop.get("default"), dict), (name, pname)
    terrain = comps["ServiceScenario"]["properties"]["terrain"]
    assert '{"builtin":"flat"}' in terrain["description"]


def test_links_name_real_operations(client):
    sch = client.get("/openapi.json").json()
    ids = {op["operationId"] for _, _, op in _ops(sch)}
    assert set(LINKS) <= ids
    for source, (*_, targets) in LINKS.items():
        assert set(targets) <= ids, source
    assert len(ids) == len(list(_ops(sch)))  # operation ids are unique


def test_vocabulary_comes_from_the_core(client):
    r = client.get("/v1/vocabulary")
    assert r.status_code == 200
    v = r.json()
    assert set(v) == {"plan_kinds", "fallback_kinds", "estimator_kinds", "gust_models",
                      "profiles", "campaign_dispersions", "suggested_campaign_dispersions"}
    assert v["plan_kinds"] == list(PLAN_KINDS) and "homing" in v["plan_kinds"]
    assert v["fallback_kinds"] == list(FALLBACK_KINDS)
    assert v["profiles"] == list(PROFILES)
    assert v["estimator_kinds"] == ["true", "moving-average", "gnss-ls", "gnss-heading"]
    assert v["gust_models"] == ["none", "dryden", "paper"]
    d = v["campaign_dispersions"]
    assert Dispersions.model_validate(d) == Dispersions()
    camp = ServiceCampaign.model_validate({"base": "paper-nominal", "runs": 1,
                                           "dispersions": d})  # a campaign's dispersions
    assert camp.dispersions == Dispersions()
    sch = client.get("/openapi.json").json()["components"]["schemas"]
    assert "Vocabulary" in sch
    assert "/v1/vocabulary" in API_MD


def test_suggested_campaign_dispersions_are_the_papers(client, nominal):
    """Issue 33: a campaign form starts from the paper's Monte Carlo (the paper-flat
    preset's dispersions about a drop), which a campaign file takes as they are; a file
    without dispersions still flies none (the contract stays additive)."""
    import math

    from api_helpers import wait_campaign

    from foilpath.campaign.presets import preset_path
    from foilpath.scenario import reference_kinematics

    v = client.get("/v1/vocabulary").json()
    s = v["suggested_campaign_dispersions"]
    paper = __import__("json").loads(preset_path("paper-flat").read_text())["dispersions"]
    h, w = s["handoff"], s["wind"]
    half = paper["handoff"]["region"]["half_side_m"]  # 400 ft
    assert h["region"]["shape"] == "disc"
    assert math.pi * h["region"]["radius_m"] ** 2 == pytest.approx((2 * half) ** 2, rel=1e-4)
    assert h["altitude_m"] is None  # the drop's altitude is kept
    assert h["heading_spread_deg"] == 90.0 and h["relative_to"] == "target"
    assert h["positive_margin_only"] is True
    assert w["from_deg"] == {"min": 0.0, "max": 360.0}
    v_ss = reference_kinematics().v_ss_mps
    assert w["speed_mps"]["min"] == 0.0
    assert w["speed_mps"]["max"] == pytest.approx(0.9 * v_ss, abs=1e-3)
    assert w["speed_fraction_of_airspeed"] is None
    assert w["gusts"]["model"] == "paper" and w["gusts"]["sigma_direction_deg"] == 30.0
    assert s["estimator"]["kind"] == "moving-average" and s["estimator"]["window_s"] == 4.0
    assert Dispersions.model_validate(s) != Dispersions()
    # a campaign of the nominal drop with them flies
    r = client.post("/v1/campaigns", json={"name": "suggested", "base": nominal, "runs": 2,
                                           "seed": 5, "dispersions": s})
    assert r.status_code == 202, r.text
    st = wait_campaign(client, r.json()["id"])
    assert st["status"] == "done", st
    runs = client.get(f"/v1/campaigns/{st['id']}/runs").json()["runs"]
    assert all(x["error"] is None for x in runs)
    assert len({(x["wind"]["speed_mps"], x["wind"]["from_deg"]) for x in runs}) == 2
    # and the service applies none unless a campaign file gives them
    assert Dispersions.model_validate(v["campaign_dispersions"]) == Dispersions()
    assert "suggested_campaign_dispersions" in API_MD


def test_each_limit_is_declared_once_and_published(client):
    lim = client.get("/v1/limits").json()
    for x in LIMITS:
        assert x.name in Settings.model_fields
        assert x.name in lim
        assert f"`{x.env}`" in API_MD, x.env
        row = re.search(rf"\| `{x.env}` \| `([^`]+)` \|", API_MD)
        assert row and float(row.group(1)) == float(x.default), x.env


def test_one_campaign_runs_limit_one_message(client):
    msgs = []
    for runs in (20_000, 200_000):
        r = client.post("/v1/campaigns", json={"base": "paper-nominal", "runs": runs})
        assert r.status_code == 422
        d = r.json()["detail"][0]
        assert d["loc"] == ["body", "runs"] and d["type"] == "service_limit"
        msgs.append(d["msg"])
    for m in msgs:
        assert "limit of 10000 runs (FOILPATH_MAX_CAMPAIGN_RUNS)" in m, m
        assert "100000" not in m.replace("more than 100000 runs", "")


def test_core_bound_beyond_a_service_limit_is_the_service_limit(client, nominal):
    r = client.post("/v1/plan", json=with_(nominal, "simulation.dt_s", 0.5))
    d = r.json()["detail"][0]
    assert d["type"] == "service_limit" and "0.1 s (FOILPATH_MAX_DT_S" in d["msg"]
    r = client.post("/v1/plan", json=with_(nominal, "planner.total_time_cap_s", 400.0))
    d = r.json()["detail"][0]
    assert d["type"] == "service_limit" and "FOILPATH_MAX_TOTAL_TIME_CAP_S" in d["msg"]


def test_schema_bounds_follow_the_core_where_it_is_tighter(tmp_path):
    from api_helpers import make_settings

    from foilpath_api.models import json_schemas

    s = make_settings(tmp_path, max_total_time_cap_s=100.0)
    pl = json_schemas(s)["scenario"]["$defs"]["PlannerSpec"]["properties"]
    num = [a for a in pl["attempt_time_cap_s"]["anyOf"] if a.get("type") == "number"][0]
    tot = [a for a in pl["total_time_cap_s"]["anyOf"] if a.get("type") == "number"][0]
    assert num["maximum"] == 60.0 and tot["maximum"] == 100.0  # core 60; limit 100 < 300


def test_docs_load_local_assets_only(client):
    r = client.get("/docs")
    assert r.status_code == 200 and "swagger" in r.text.lower()
    refs = re.findall(r'(?:src|href)="([^"]+)"', r.text)
    refs += re.findall(r"url: '([^']+)'", r.text)
    assert refs
    for ref in refs:
        assert not re.match(r"^(https?:)?//", ref), ref
    assets = [u for u in refs if u.startswith("/docs/static/")]
    assert len(assets) >= 3
    for u in assets:
        a = client.get(u)
        assert a.status_code == 200 and len(a.content) > 500, u
    assert "https://" not in r.text.split("<script>")[-1].split("</script>")[0]


def test_reach_defaults_are_brought_within_the_plan_limit(tmp_path, nominal):
    import json

    from api_helpers import make_settings

    from foilpath_api.models import ApiValidationError, parse_reach_body, reach_schema

    s = make_settings(tmp_path, max_reach_plans=16)
    r = parse_reach_body(json.dumps({"scenario": nominal}), s)
    assert (r.grid, r.headings) == (2, 4) and r.cells == 16  # defaults 41, 8: too many
    props = reach_schema(s, "#/x")["properties"]
    assert props["grid"]["default"] == 2 and props["grid"]["maximum"] == 4
    assert props["headings"]["default"] == 4 and props["headings"]["maximum"] == 4
    r = parse_reach_body(json.dumps({"scenario": nominal, "grid": 3}), s)
    assert (r.grid, r.headings) == (3, 1)  # the default headings shrink, the grid stays
    try:  # given values are never changed: refused
        parse_reach_body(json.dumps({"scenario": nominal, "grid": 3, "headings": 2}), s)
        raise AssertionError("3² x 2 headings passed a limit of 16 plans")
    except ApiValidationError as exc:
        assert exc.errors[0]["loc"] == ["body", "grid"]
    full = reach_schema(make_settings(tmp_path), "#/x")["properties"]
    assert (full["grid"]["default"], full["headings"]["default"]) == (41, 8)


def test_campaign_runs_left_to_default_are_brought_within_the_limit(tmp_path):
    from api_helpers import make_settings

    from foilpath_api.models import parse_campaign_body

    s = make_settings(tmp_path, max_campaign_runs=3)
    assert parse_campaign_body('{"base": "paper-nominal"}', s, 1).runs == 3  # default 100
    assert parse_campaign_body('{"base": "paper-nominal"}', s, 2).runs == 1


def test_handoff_altitude_bound_follows_the_time_limit(tmp_path, nominal):
    from api_helpers import make_settings

    from foilpath.scenario import reference_kinematics
    from foilpath_api.models import json_schemas

    s = make_settings(tmp_path, max_sim_time_s=60.0)
    alt = json_schemas(s)["scenario"]["$defs"]["Handoff"]["properties"]["altitude_m"]
    assert alt["maximum"] <= 60.0 * reference_kinematics().v_z_mps < alt["maximum"] + 0.01
    # and it is checked where a scenario enters, also where it is stored but not built
    # (schemathesis' coverage phase: POST /v1/scenarios took the maximum + 1 m)
    from fastapi.testclient import TestClient

    from foilpath_api.app import create_app

    c = TestClient(create_app(make_settings(tmp_path, max_sim_time_s=60.0,
                                            warm_workers=False)))  # no pool needed
    over = with_(nominal, "handoff", {**nominal["handoff"], "altitude_m": alt["maximum"] + 1})
    at = with_(nominal, "handoff", {**nominal["handoff"], "altitude_m": alt["maximum"]})
    assert c.post("/v1/scenarios", json=at).status_code == 201
    for path, body, loc in (("/v1/scenarios", over, ["body"]),
                            ("/v1/plan", over, ["body"]),
                            ("/v1/campaigns", {"base": over, "runs": 1}, ["body", "base"]),
                            ("/v1/reach", {"scenario": over}, ["body", "scenario"])):
        r = c.post(path, json=body)
        assert r.status_code == 422, (path, r.text)
        d = r.json()["detail"][0]
        assert d["loc"] == [*loc, "handoff", "altitude_m"] and d["type"] == "service_limit"
        assert "FOILPATH_MAX_SIM_TIME_S" in d["msg"], d


def test_a_campaign_the_job_would_refuse_is_a_422(tmp_path):
    """The base's default max_time_s is brought within the limit (here 60 s): a 600 m
    dispersed hand-off can then not reach the ground in time; refused now, not a failed
    job."""
    from api_helpers import make_settings
    from fastapi.testclient import TestClient

    from foilpath_api.app import create_app

    app = create_app(make_settings(tmp_path, max_sim_time_s=60.0, warm_workers=False))
    c = TestClient(app)  # no lifespan: nothing here reaches the pool or a job
    r = c.post("/v1/campaigns", json={
        "base": {"handoff": {"north_m": 0, "east_m": 0, "altitude_m": 100,
                             "heading_deg": 0}}, "runs": 1,
        "dispersions": {"handoff": {"altitude_m": {"min": 500, "max": 600}}}})
    assert r.status_code == 422, r.text
    d = r.json()["detail"][0]
    assert d["type"] == "campaign" and d["loc"][:2] == ["body", "base"]
    assert "max_time_s" in d["msg"]


def test_a_core_arithmetic_failure_on_odd_input_is_a_422_not_a_500(tmp_path, nominal):
    """A subnormal estimator.window_s passes the scenario checks (> 0) and divides by zero
    in the moving-average estimator (a core gap, reported): the worker answers 422."""
    import json

    from api_helpers import make_settings

    from foilpath_api.models import ApiValidationError, core_scenario_doc, parse_scenario_body
    from foilpath_api.worker import handle

    s = make_settings(tmp_path)
    odd = with_(nominal, "estimator", {"kind": "moving-average", "window_s": 2.2e-311})
    try:
        sc = parse_scenario_body(json.dumps(odd), s)
    except ApiValidationError:
        return  # the core now refuses it itself
    doc = core_scenario_doc(sc, {"builtin": "flat"}, s)
    reply = handle(json.dumps({"task": "simulate", "scenario": doc, "histories": False}))
    assert reply[:1] in (b"E", b"R"), reply[:300]
    if reply[:1] == b"E":
        assert json.loads(reply[1:])["type"] == "core_value_error"


def test_vehicles_lists_every_preset_with_its_figures(client, nominal):
    """Issue 31 item 4: ``GET /v1/vehicles`` lists the presets (figures, class, source),
    each one's figures a scenario's ``vehicle`` object that means that preset."""
    from foilpath.scenario import Scenario
    from foilpath.vehicle.presets import PRESETS, RETIRED, SOURCES

    r = client.get("/v1/vehicles")
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["default"] == "reference"
    got = {v["name"]: v for v in doc["vehicles"]}
    assert list(got) == list(PRESETS)
    assert len(PRESETS) >= 3
    for name, fig in PRESETS.items():
        v = got[name]
        f = v["figures"]
        pol = f["polar"]
        assert pol["airspeed_mps"] == fig.polar.airspeed_mps
        assert pol["sink_rate_mps"] == fig.polar.sink_rate_mps
        assert pol["max_yaw_rate_rad_s"] == fig.polar.max_yaw_rate_rad_s
        assert pol["full_brake_airspeed_mps"] == fig.polar.full_brake_airspeed_mps
        assert f["mass_kg"] == fig.mass_kg and f["canopy_area_m2"] == fig.canopy_area_m2
        assert f["span_m"] == fig.span_m and f["line_length_m"] == fig.line_length_m
        d = v["derived"]
        # independent arithmetic: m / S and V_h / V_z
        assert d["wing_loading_kgm2"] == pytest.approx(f["mass_kg"] / f["canopy_area_m2"])
        assert d["glide_ratio"] == pytest.approx(pol["airspeed_mps"] / pol["sink_rate_mps"])
        assert v["source"] == SOURCES[name] and v["label"] == fig.name
        assert v["figures_status"] == "sourced"  # every preset cites its source
        assert v["vehicle_class"] in ("small", "uav", "cargo")
        # the listed figures are a scenario's vehicle object: the same vehicle
        sc = Scenario.model_validate({**nominal, "vehicle": f})
        back = sc.vehicle.figures()
        assert (back.polar, back.mass_kg, back.canopy_area_m2, back.span_m,
                back.line_length_m) == (fig.polar, fig.mass_kg, fig.canopy_area_m2,
                                        fig.span_m, fig.line_length_m)
        assert Scenario.model_validate({**nominal, "vehicle": name}).vehicle == name
    classes = {v["vehicle_class"] for v in doc["vehicles"]}
    assert {"uav", "cargo"} <= classes
    assert not set(RETIRED) & set(got)  # the estimated class presets are retired
    sch = client.get("/openapi.json").json()
    assert "VehicleList" in sch["components"]["schemas"]
    op = sch["paths"]["/v1/vehicles"]["get"]
    assert op["operationId"] == "get_vehicles"
    assert "/v1/vehicles" in API_MD
