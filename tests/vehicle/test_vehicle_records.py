"""Results record the vehicle flown (issue 31 item 4): a flight's JSON, its KML / GeoJSON
/ CSV exports, reach.json, release.json and the LAR exports carry ``"vehicle"``, the
preset name or the figures object as the scenario gave it."""

from __future__ import annotations

import copy
import csv
import io
import json
import xml.dom.minidom

import pytest

from foilpath.campaign.executors import SerialExecutor
from foilpath.lar import release_map
from foilpath.lar.export import export_lar
from foilpath.reach import reach_map
from foilpath.scenario import build, load_scenario, parse_scenario, vehicle_record
from foilpath.sim.closed_loop import simulate
from foilpath.vehicle.presets import record_text
from foilpath.vehicle.synthesis import REFERENCE_FIGURES
from foilpath_api.exports import export

GEOREF = {"ref_lat_deg": 22.07, "ref_lon_deg": -159.66}
# The reference vehicle given by its figures, under its own name: flies the reference
# plant (no synthesis), recorded as the figures object the file gave.
REF_FIGURES = {**REFERENCE_FIGURES.to_json(), "name": "ref-by-figures"}


def _short(doc: dict, vehicle=None, altitude_m: float = 60.0) -> dict:
    d = copy.deepcopy(doc)
    d["handoff"]["altitude_m"] = altitude_m
    d["schema_version"] = 2
    if vehicle is not None:
        d["vehicle"] = vehicle
    return d


@pytest.fixture(scope="module")
def nominal() -> dict:
    return load_scenario("paper-nominal").to_json()


def test_the_record_is_the_scenarios_vehicle(nominal):
    assert vehicle_record(parse_scenario(_short(nominal))) == "reference"
    assert vehicle_record(parse_scenario(_short(nominal, "heavy-1555kg"))) == "heavy-1555kg"
    rec = vehicle_record(parse_scenario(_short(nominal, REF_FIGURES)))
    assert rec == REF_FIGURES  # as given (no defaults filled in, nothing dropped)
    flown = {**REF_FIGURES, "flown": {"mass_kg": 2.6}}
    assert vehicle_record(parse_scenario(_short(nominal, flown)))["flown"] == {"mass_kg": 2.6}
    assert record_text("uav-2.2kg") == "uav-2.2kg" and record_text(None) is None
    assert record_text(REF_FIGURES).startswith("ref-by-figures (figures {")


@pytest.mark.parametrize("vehicle", ["uav-2.2kg", REF_FIGURES, None])
def test_a_flight_and_its_exports_carry_the_vehicle(nominal, vehicle):
    res = simulate(build(parse_scenario(_short(nominal, vehicle))).flight)
    doc = res.to_json()
    want = "reference" if vehicle is None else vehicle
    assert doc["vehicle"] == want and json.loads(json.dumps(doc))["vehicle"] == want
    text = record_text(want)
    body = export(doc, "csv", GEOREF)[0].decode()
    assert f"# vehicle: {text}\n" in body
    # the header line does not disturb the rows
    rows = list(csv.DictReader(line for line in io.StringIO(body) if not line.startswith("#")))
    assert rows and rows[0]["kind"] == "track"
    gj = json.loads(export(doc, "geojson", GEOREF)[0])
    assert gj["vehicle"] == want
    kml = export(doc, "kml", GEOREF)[0].decode()
    dom = xml.dom.minidom.parseString(kml)
    data = [d for d in dom.getElementsByTagName("Data") if d.getAttribute("name") == "vehicle"]
    value = data[0].getElementsByTagName("value")[0].firstChild.data
    assert (value if isinstance(want, str) else json.loads(value)) == want
    # a stored flight from before the field: no vehicle line, a null member
    old = {k: v for k, v in doc.items() if k != "vehicle"}
    assert "# vehicle" not in export(old, "csv", GEOREF)[0].decode()
    assert json.loads(export(old, "geojson", GEOREF)[0])["vehicle"] is None


def test_reach_json_records_the_vehicle(nominal):
    setup = build(parse_scenario(_short(nominal, REF_FIGURES, altitude_m=100.0)))
    m = reach_map(setup, grid=3, headings=2, executor=SerialExecutor())
    assert m.to_json()["vehicle"] == REF_FIGURES
    assert m.to_json(timings=False)["vehicle"] == REF_FIGURES
    named = build(parse_scenario(_short(nominal, altitude_m=100.0)))
    assert reach_map(named, grid=3, headings=2,
                     executor=SerialExecutor()).to_json()["vehicle"] == "reference"


def test_release_json_and_the_lar_exports_record_the_vehicle():
    doc = load_scenario("paper-flat-release").to_json()
    doc["release"]["altitude_m"] = 400.0
    doc["wind"] = {"speed_mps": 0.0, "from_deg": 0.0, "gusts": {"model": "none"}}
    doc["vehicle"] = REF_FIGURES
    m = release_map(build(parse_scenario(doc)), grid=3, executor=SerialExecutor())
    out = m.to_json()
    assert out["vehicle"] == REF_FIGURES
    gj = json.loads(export_lar(out, "geojson", {}, ref_lat=22.0, ref_lon=-159.6)[0])
    assert gj["vehicle"] == REF_FIGURES
    kml = export_lar(out, "kml", {}, ref_lat=22.0, ref_lon=-159.6)[0].decode()
    xml.dom.minidom.parseString(kml)
    assert "ref-by-figures (figures {" in kml
