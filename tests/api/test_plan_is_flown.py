"""``POST /v1/plan`` and ``POST /v1/scenarios/{id}/plan`` answer with the plan the flight
starts on (issue 28 §2): the first plan of ``POST /v1/simulate`` for the same document;
``?raw=true`` adds the planner's answer alone as ``raw_plan``."""

from __future__ import annotations

import pytest


@pytest.mark.parametrize("name", ["paper-nominal", "crosswind", "waimea-canyon-drop"])
def test_plan_route_is_the_flights_first_plan(client, name):
    doc = client.get(f"/v1/samples/{name}").json()
    p = client.post("/v1/plan", json=doc)
    assert p.status_code == 200, p.text
    p = p.json()
    s = client.post("/v1/simulate", json=doc, params={"histories": "false"})
    assert s.status_code == 201, s.text
    first = s.json()["plans"][0]
    assert first["reason"] == "initial"
    # evaluation caps end the planner here, not its wall-clock guard (3 s; a plan takes
    # 1-100 ms): with the guard fired the two would be different plans by design
    assert not (p.get("timed_out") or first["plan"].get("timed_out"))
    for k in ("kind", "n_curves", "control_points", "final_approach_point", "path"):
        assert p[k] == first["plan"][k], k
    assert "raw_plan" not in p


def test_raw_plan_is_labelled_and_stored_scenarios_agree(client):
    doc = client.get("/v1/samples/waimea-canyon-drop").json()
    p = client.post("/v1/plan", json=doc, params={"raw": "true"}).json()
    assert p["raw_plan"]["kind"] in ("bezier", "circle", "dubins")
    sid = client.post("/v1/scenarios", json=doc).json()["id"]
    q = client.post(f"/v1/scenarios/{sid}/plan").json()
    assert (q["kind"], q["n_curves"], q["control_points"]) == (
        p["kind"], p["n_curves"], p["control_points"])
    assert client.delete(f"/v1/scenarios/{sid}").status_code == 204
