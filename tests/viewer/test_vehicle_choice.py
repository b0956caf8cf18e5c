"""The Drop tab's vehicle choice (issue 31 item 4): the presets come from ``GET
/v1/vehicles``, a loaded file's figures are offered as "custom (from the file)", the
choice is the drop's ``vehicle`` (what the service flies), and the figures shown are the
chosen vehicle's."""

from __future__ import annotations

import threading
from types import SimpleNamespace

import pytest
import viser
from fastapi.testclient import TestClient
from foilpath_viewer import tab_drop
from foilpath_viewer.drop import DropSettings
from foilpath_viewer.vehicles import CUSTOM, VehicleChoice

from foilpath.scenario import Scenario
from foilpath.vehicle.presets import PRESETS
from foilpath_api.app import create_app

FIGURES = {"polar": {"airspeed_mps": 10.0, "sink_rate_mps": 3.5, "max_yaw_rate_rad_s": 0.5},
           "mass_kg": 12.0, "canopy_area_m2": 3.5, "name": "my-foil"}


@pytest.fixture(scope="module")
def service():
    return TestClient(create_app())


@pytest.fixture(scope="module")
def listing(service):
    r = service.get("/v1/vehicles")
    assert r.status_code == 200, r.text
    return r.json()


@pytest.fixture(scope="module")
def nominal(service):
    return service.get("/v1/samples/paper-nominal").json()


def test_the_presets_and_their_figures_are_the_services(listing):
    c = VehicleChoice.from_json(listing)
    assert c.options == tuple(PRESETS) and c.default == "reference"
    for name, fig in PRESETS.items():
        text = c.describe(name)
        assert f"airspeed {fig.polar.airspeed_mps:.2f} m/s" in text
        assert f"sink {fig.polar.sink_rate_mps:.2f} m/s" in text
        assert f"L/D {fig.polar.airspeed_mps / fig.polar.sink_rate_mps:.2f}" in text
        assert f"max yaw rate {fig.polar.max_yaw_rate_rad_s:.3f} rad/s" in text
        assert f"wing loading {fig.mass_kg / fig.canopy_area_m2:.2f} kg/m²" in text
        assert f"mass {fig.mass_kg:g} kg" in text
        assert "figures sourced" in text  # every preset cites its source (GET /v1/vehicles)
    assert c.describe(None) == c.describe("reference")
    assert "not a preset the service lists" in c.describe("uav-10kg")  # a retired name
    assert CUSTOM not in c.options and c.with_file("heavy-1555kg").file_figures is None
    # version 1's planner kinematics are not a vehicle flown
    assert c.with_file({"v_ss_mps": 7.0}).file_figures is None


def test_a_files_vehicle_round_trips_and_is_what_the_service_flies(listing, nominal, service):
    # a file as the viewer writes it (wind, gusts and estimator spelled out)
    doc = {**DropSettings.from_scenario(nominal).to_scenario(), "schema_version": 2,
           "vehicle": FIGURES}
    d = DropSettings.from_scenario(doc)
    assert d.vehicle == FIGURES and "vehicle" not in d.extra
    assert d.to_scenario() == doc
    c = VehicleChoice.from_json(listing).with_file(d.vehicle)
    assert c.options[-1] == CUSTOM and c.label_of(d.vehicle) == CUSTOM
    assert "my-foil" in c.describe(d.vehicle) and "L/D 2.86" in c.describe(d.vehicle)
    # a preset, then back to the file's figures
    d2 = d.with_changes(vehicle=c.vehicle_of("uav-2.2kg", d.vehicle))
    out = d2.to_scenario()
    assert out["vehicle"] == "uav-2.2kg" and out["schema_version"] == 2
    assert Scenario.model_validate(out).vehicle == "uav-2.2kg"
    assert c.vehicle_of(CUSTOM, d2.vehicle) == FIGURES
    # a file without a vehicle stays without one (reference), byte for byte
    plain = DropSettings.from_scenario(nominal)
    assert plain.vehicle is None and c.vehicle_of("reference", None) is None
    assert plain.to_scenario() == DropSettings.from_scenario(plain.to_scenario()).to_scenario()
    assert "vehicle" not in plain.to_scenario()
    # the service stores both drops as valid scenarios
    for body in (out, d.to_scenario()):
        r = service.post("/v1/scenarios", json=body)
        assert r.status_code == 201, r.text


def test_a_version_1_file_keeps_its_planner_kinematics_when_a_vehicle_is_chosen(nominal):
    old = {"v_ss_mps": 7.2}
    d = DropSettings.from_scenario({**nominal, "schema_version": 1, "vehicle": old})
    assert d.vehicle is None and d.to_scenario()["vehicle"] == old  # kept as it was
    out = d.with_changes(vehicle="uav-2.2kg").to_scenario()
    assert out["vehicle"] == "uav-2.2kg" and out["planner"]["kinematics"] == old
    sc = Scenario.model_validate(out)
    assert sc.vehicle == "uav-2.2kg" and sc.planner.kinematics.v_ss_mps == 7.2


class _Layers:
    def redraw(self, *_):
        pass


def _session(gui, drop):
    s = SimpleNamespace(client=SimpleNamespace(gui=gui),
                        config=SimpleNamespace(max_upload_bytes=1 << 20), drop=drop,
                        drop_origin="", drop_edited=False, lock=threading.RLock(),
                        bounds={}, grid=None, layers=_Layers(),
                        fly=SimpleNamespace(set_problems=lambda p: None),
                        inputs_changed=lambda: None, update_winds=lambda: None)
    return s


def test_the_drop_tab_dropdown_sets_the_drops_vehicle(listing, nominal, monkeypatch):
    monkeypatch.setattr(tab_drop, "guard_upload_size", lambda *a, **k: None)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        doc = {**nominal, "schema_version": 2, "vehicle": FIGURES}
        s = _session(server.gui, DropSettings.from_scenario(doc))
        dt = tab_drop.DropTab(s)
        dt.vehicles = dt.vehicles.with_file(s.drop.vehicle)  # as apply_scenario does
        dt.fill_vehicles(listing)
        # loading shows the file's vehicle
        assert dt.vehicle_dd.options == (*PRESETS, CUSTOM)
        assert dt.vehicle_dd.value == CUSTOM and "my-foil" in dt.vehicle_md.content
        # the operator picks a preset: the drop flies it, its figures are shown
        dt.vehicle_dd.value = "heavy-1555kg"
        dt.fields_changed()
        assert s.drop.vehicle == "heavy-1555kg" and s.drop_edited
        assert s.drop.to_scenario()["vehicle"] == "heavy-1555kg"
        assert "airspeed 16.34 m/s" in dt.vehicle_md.content
        assert "vehicle heavy-1555kg" in s.drop.description
        # and back to the file's figures
        dt.vehicle_dd.value = CUSTOM
        dt.fields_changed()
        assert s.drop.vehicle == FIGURES and "my-foil" in dt.vehicle_md.content
        # a drop without a vehicle shows the reference's and stays without one
        s.drop = DropSettings.from_scenario(nominal)
        dt.vehicles = dt.vehicles.with_file(None)
        dt.sync_fields_from_drop()
        assert dt.vehicle_dd.value == "reference" and CUSTOM not in dt.vehicle_dd.options
        assert "airspeed 7.56 m/s" in dt.vehicle_md.content
        dt.fields_changed()
        assert s.drop.vehicle is None
    finally:
        server.stop()
