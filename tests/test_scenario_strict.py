"""Strict scenario and campaign contracts (issue 14 §2, §3, §4): numbers are JSON numbers,
the file is size-capped before it is read whole, any text encoding JSON allows is read
and anything else is one clean error naming the file, the hand-off altitude agrees with
the time limit, and the planner's kinematics are named for what they change."""

import copy
import json

import jsonschema_rs
import pytest

from doc_helpers import with_
from foilpath.campaign.spec import Campaign, CampaignError, load_campaign, parse_campaign
from foilpath.scenario import (
    MAX_FILE_BYTES,
    Scenario,
    ScenarioError,
    build,
    kinematics_of,
    load_scenario,
    parse_scenario,
    reference_kinematics,
)
from foilpath.vehicle.reference import REFERENCE_VEHICLE

BASE = {"schema_version": 1, "handoff": {"north_m": -100.0, "east_m": 20.0, "altitude_m": 150.0,
                                         "heading_deg": 10.0}}


def _doc(**changes):
    d = BASE
    for path, value in changes.items():
        d = with_(d, path, value, sep="__")
    return copy.deepcopy(d)


def _errs(doc) -> dict:
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(doc, "my-drop.json")
    assert str(ei.value).startswith("my-drop.json: ")
    return dict(ei.value.errors)


@pytest.mark.parametrize("path,value,field", [
    ("handoff__altitude_m", True, "handoff.altitude_m"),
    ("handoff__heading_deg", True, "handoff.heading_deg"),
    ("handoff__heading_deg", "10", "handoff.heading_deg"),
    ("handoff__north_m", "-100", "handoff.north_m"),
    ("schema_version", True, "schema_version"),
    ("wind__speed_mps", True, "wind.speed_mps"),
    ("wind__from_deg", "180", "wind.from_deg"),
    ("simulation__seed", True, "simulation.seed"),
    ("simulation__dt_s", "0.02", "simulation.dt_s"),
    ("planner__max_evals", False, "planner.max_evals"),
    ("planner__kinematics__v_ss_mps", True, "planner.kinematics.v_ss_mps"),
    ("guidance__replan_lead_s", "1", "guidance.replan_lead_s"),
])
def test_booleans_and_strings_are_not_numbers(path, value, field):
    errs = _errs(_doc(**{path: value}))
    assert field in errs, errs
    kind = "boolean" if isinstance(value, bool) else "string"
    assert errs[field].startswith(f"must be a JSON number, not a {kind}")


def test_numbers_inside_rows_and_booleans_are_typed_too():
    errs = _errs(_doc(wind={"profile": {"kind": "layers",
                                        "layers": [[0, 1.0, 2.0], [10, True, 3.0]]}}))
    assert "must be a JSON number, not a boolean" in errs["wind.profile.layers"]
    assert "[1][1]" in errs["wind.profile.layers"]
    errs = _errs(_doc(guidance__crab_compensation="yes"))
    assert errs["guidance.crab_compensation"].startswith("must be true or false")
    errs = _errs(_doc(guidance__keep_bezier=1))
    assert errs["guidance.keep_bezier"].startswith("must be true or false")
    # integers written as JSON numbers with a zero fraction are still integers
    assert parse_scenario(_doc(simulation__seed=7.0)).simulation.seed == 7


def test_the_json_schema_refuses_the_same():
    v = jsonschema_rs.validator_for(Scenario.model_json_schema())
    assert v.is_valid(BASE)
    for path, value in (("handoff__altitude_m", True), ("handoff__heading_deg", "10"),
                        ("schema_version", True), ("wind__speed_mps", True)):
        assert not v.is_valid(_doc(**{path: value})), path
    c = jsonschema_rs.validator_for(Campaign.model_json_schema())
    assert c.is_valid({"base": BASE, "runs": 3})
    assert not c.is_valid({"base": BASE, "runs": True})


def test_campaign_numbers_are_numbers():
    with pytest.raises(CampaignError) as ei:
        parse_campaign({"base": BASE, "runs": True}, "study.json")
    assert dict(ei.value.errors)["runs"].startswith("must be a JSON number, not a boolean")
    with pytest.raises(CampaignError) as ei:
        parse_campaign({"base": BASE, "dispersions": {"handoff": {"altitude_m": True}}})
    assert "not a boolean" in dict(ei.value.errors)["dispersions.handoff.altitude_m"]
    with pytest.raises(CampaignError) as ei:
        parse_campaign({"base": _doc(handoff__altitude_m="150")})
    assert "base.handoff.altitude_m" in dict(ei.value.errors)


# ----------------------------------------------------------------------------- files

def test_oversized_file_is_refused_before_it_is_read(tmp_path, monkeypatch):
    big = tmp_path / "big.json"
    with open(big, "wb") as fh:  # sparse: 200 MB on paper, nothing on disk
        fh.truncate(200_000_000)
    reads = []
    real_open = open

    class Spy:
        def __init__(self, fh):
            self.fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *a):
            self.fh.close()

        def fileno(self):
            return self.fh.fileno()

        def read(self, n=-1):
            reads.append(n)
            return self.fh.read(n)

    monkeypatch.setattr("builtins.open", lambda p, m="r", *a, **k: Spy(real_open(p, m, *a, **k))
                        if str(p) == str(big) else real_open(p, m, *a, **k))
    with pytest.raises(ScenarioError) as ei:
        load_scenario(big)
    assert reads == []  # refused from its size, not read
    (loc, msg), = ei.value.errors
    assert loc == "(file)" and "200,000,000 bytes is over the 1,000,000-byte limit" in msg
    assert str(ei.value).startswith(str(big))
    monkeypatch.undo()
    ok = tmp_path / "padded.json"
    ok.write_text(json.dumps(BASE) + " " * (MAX_FILE_BYTES - 200))
    assert load_scenario(ok).handoff.altitude_m == 150.0


@pytest.mark.parametrize("encoding", ["utf-8-sig", "utf-16", "utf-16-le", "utf-16-be",
                                      "utf-32"])
def test_any_json_encoding_is_read(tmp_path, encoding):
    p = tmp_path / "drop.json"
    p.write_bytes(json.dumps(dict(BASE, name="Ökovärme drop")).encode(encoding))
    sc = load_scenario(p)
    assert sc.name == "Ökovärme drop" and sc.source == str(p)


@pytest.mark.parametrize("content,expect", [
    (b'{"name": "\xff\xfe\xfa"}' + b" " * 10, "not UTF-8, UTF-16 or UTF-32 text"),
    (b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),
    (b'{"schema_version": 1,,}', "not valid JSON: "),
    (b"1" * 5000, "not a usable JSON document"),
])
def test_unreadable_files_are_one_clean_error(tmp_path, content, expect):
    p = tmp_path / "bad.json"
    p.write_bytes(content)
    with pytest.raises(ScenarioError) as ei:
        load_scenario(p)
    assert str(ei.value).startswith(f"{p}: (file): ")
    assert expect in str(ei.value)
    c = tmp_path / "bad-campaign.json"
    c.write_bytes(content)
    with pytest.raises(CampaignError, match="^" + str(c)):
        load_campaign(c)


def test_deep_nesting_inside_a_valid_document_is_refused(tmp_path):
    p = tmp_path / "deep.json"
    deep = "[" * 5000 + "]" * 5000
    p.write_text(json.dumps(BASE)[:-1] + f', "description": {deep}}}')
    with pytest.raises(ScenarioError) as ei:
        load_scenario(p)
    assert str(ei.value).startswith(str(p))


def test_build_errors_name_the_file(tmp_path):
    p = tmp_path / "far-away.json"
    p.write_text(json.dumps(_doc(terrain={"builtin": "waimea-canyon"},
                                 handoff__north_m=90_000.0)))
    with pytest.raises(ScenarioError) as ei:
        build(load_scenario(p))
    assert str(ei.value).startswith(f"{p}: handoff: ")


# ----------------------------------------------------------------------------- §4

def test_handoff_altitude_and_time_limit_agree():
    v_z = reference_kinematics().v_z_mps
    errs = _errs(_doc(handoff__altitude_m=19_500.0))
    msg = errs["simulation.max_time_s"]
    need = 19_500.0 / v_z
    assert f"at least {need:.0f} s" in msg and "raise simulation.max_time_s" in msg
    # the limit the message asks for is accepted
    sc = parse_scenario(_doc(handoff__altitude_m=19_500.0, simulation__max_time_s=5000.0))
    assert sc.simulation.max_time_s * v_z >= sc.handoff.altitude_m
    # the schema's largest altitude fits the largest time limit
    parse_scenario(_doc(handoff__altitude_m=20_000.0, simulation__max_time_s=7200.0))
    with pytest.raises(CampaignError) as ei:
        parse_campaign({"base": BASE, "dispersions": {"handoff": {
            "altitude_m": {"min": 100.0, "max": 3000.0}}}})
    assert "dispersions.handoff.altitude_m (max) 3000 m" in \
        dict(ei.value.errors)["base.simulation.max_time_s"]


def test_planner_kinematics_change_the_planner_only():
    sc = parse_scenario(_doc(planner__kinematics={"v_ss_mps": 9.0}))
    setup = build(sc)
    assert setup.kinematics.v_ss_mps == 9.0 == kinematics_of(sc).v_ss_mps
    assert setup.flight.kinematics.v_ss_mps == 9.0
    assert setup.flight.vehicle is REFERENCE_VEHICLE  # the plant is not changed
    old = build(parse_scenario(_doc(vehicle={"v_ss_mps": 9.0})))
    assert old.kinematics == setup.kinematics  # the older spelling, same meaning
    errs = _errs(_doc(vehicle={"v_ss_mps": 9.0}, planner__kinematics={"v_z_mps": 4.0}))
    assert "planner.kinematics" in errs["vehicle"]
