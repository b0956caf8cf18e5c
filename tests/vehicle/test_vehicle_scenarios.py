"""The scenario's ``vehicle`` (issue 31): presets and figures fly their own plant with
the parameters identified from it; version-1 files are migrated on read; the
identification is cached (in process and on disk), so a campaign identifies once; a
campaign can disperse the mass and the polar of the vehicle flown."""

import json

import pytest

from foilpath.campaign.dispersions import make_run_scenario
from foilpath.campaign.spec import CampaignError, parse_campaign
from foilpath.scenario import (
    SCHEMA_VERSION,
    ScenarioError,
    build,
    kinematics_of,
    load_scenario,
    parse_scenario,
)
from foilpath.sim.closed_loop import simulate
from foilpath.vehicle import catalog
from foilpath.vehicle.presets import PRESETS, RETIRED
from foilpath.vehicle.reference import REFERENCE_FIT, REFERENCE_VEHICLE

V1 = {"schema_version": 1, "name": "v1",
      "handoff": {"north_m": 30.48, "east_m": 106.68, "altitude_m": 152.4, "heading_deg": 0.0},
      "wind": {"speed_mps": 3.048, "from_deg": 180.0}}
UAV_FIGURES = {"polar": {"airspeed_mps": 9.0, "sink_rate_mps": 3.2, "max_yaw_rate_rad_s": 0.6},
               "mass_kg": 10.0, "canopy_area_m2": 3.0, "span_m": 2.6, "line_length_m": 1.8}
"""The retired ``uav-10kg`` preset's figures (estimated), a ~10 kg UAV-class foil."""
CARGO_FIGURES = RETIRED["cargo-900kg"].to_json()
UAV = RETIRED["uav-10kg"]  # the same figures as a VehicleFigures (catalog.vehicle_of)


def _errs(doc) -> dict:
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(doc)
    return dict(ei.value.errors)


# --- the contract ---------------------------------------------------------------------
def test_version_1_old_spelling_is_read_as_planner_kinematics_with_a_note():
    sc = parse_scenario(dict(V1, vehicle={"v_ss_mps": 8.0, "k_yr_m_per_rad": 2.0}))
    assert sc.schema_version == SCHEMA_VERSION == 2
    assert sc.vehicle == "reference"
    assert sc.planner.kinematics.v_ss_mps == 8.0 and sc.planner.kinematics.k_yr_m_per_rad == 2.0
    assert len(sc.notes) == 1 and sc.notes[0].startswith("deprecated:")
    assert "planner.kinematics" in sc.notes[0]
    setup = build(sc)
    assert setup.kinematics.v_ss_mps == 8.0 and setup.flight.vehicle is REFERENCE_VEHICLE
    # the same meaning as the new spelling, and the migrated document re-reads as itself
    new = parse_scenario(dict(V1, schema_version=2, planner={"kinematics": {
        "v_ss_mps": 8.0, "k_yr_m_per_rad": 2.0}}))
    assert kinematics_of(new) == kinematics_of(sc) and not new.notes
    again = parse_scenario(sc.to_json())
    assert again.to_json() == sc.to_json() and not again.notes


def test_a_version_1_file_without_the_old_spelling_is_unchanged():
    sc = parse_scenario(V1)
    assert sc.schema_version == 2 and sc.vehicle == "reference" and not sc.notes
    assert sc.planner.kinematics is None
    assert parse_scenario({k: v for k, v in V1.items() if k != "schema_version"}).to_json() \
        == sc.to_json()


def test_version_2_refuses_the_old_spelling_and_version_1_giving_it_twice():
    errs = _errs(dict(V1, schema_version=2, vehicle={"v_ss_mps": 8.0}))
    assert "planner.kinematics" in errs["vehicle"] and "schema_version 2" in errs["vehicle"]
    errs = _errs(dict(V1, vehicle={"v_ss_mps": 8.0}, planner={"kinematics": {"v_z_mps": 4.0}}))
    assert "once" in errs["vehicle"]
    assert "newer" in _errs(dict(V1, schema_version=3))["schema_version"]


def test_figures_are_validated_with_field_paths():
    errs = _errs(dict(V1, vehicle={"polar": {"airspeed_mps": 9.0}, "mass_kg": 10.0}))
    assert errs["vehicle.canopy_area_m2"] == "Field required"
    assert errs["vehicle.polar.sink_rate_mps"] == "Field required"
    errs = _errs(dict(V1, vehicle={**UAV_FIGURES, "mass_kg": True}))
    assert errs["vehicle.mass_kg"].startswith("must be a JSON number")
    errs = _errs(dict(V1, vehicle={**UAV_FIGURES, "polar": {**UAV_FIGURES["polar"],
                                                           "sink_rate_mps": 0.5}}))
    assert "glide ratio" in errs["vehicle"]
    assert "Input should be 'reference'" in _errs(dict(V1, vehicle="snowflake"))["vehicle"]
    assert "unknown field" in _errs(dict(V1, vehicle={**UAV_FIGURES, "colour": 1}))[
        "vehicle.colour"]


def test_the_time_limit_uses_the_vehicles_sink_rate():
    """600 m at the cargo figures' 4.6 m/s needs 130 s; at the UAV figures' 3.2 m/s 188 s."""
    doc = dict(V1, handoff={**V1["handoff"], "altitude_m": 600.0},
               simulation={"max_time_s": 150.0})
    parse_scenario(dict(doc, vehicle=CARGO_FIGURES))
    assert "3.20 m/s" in _errs(dict(doc, vehicle=UAV_FIGURES))["simulation.max_time_s"]


# --- the plant, its fit, the cache ----------------------------------------------------
def test_figures_and_preset_fly_the_same_synthesised_plant():
    """The figures written out equal to a preset's give that preset's plant and fit."""
    fig = PRESETS["uav-2.2kg"]
    a = build(parse_scenario(dict(V1, vehicle="uav-2.2kg")))
    b = build(parse_scenario(dict(V1, vehicle={**fig.to_json(), "name": fig.name})))
    assert a.flight.vehicle == b.flight.vehicle and a.flight.fit == b.flight.fit
    assert a.flight.vehicle.mass_kg == 2.2 and a.flight.vehicle.area_m2 == 1.5
    assert a.flight.fit == catalog.fit_of(a.flight.vehicle)
    assert a.kinematics == a.flight.kinematics == a.flight.fit.kinematic
    # planner.kinematics still overrides what the planner believes, about the identified
    c = build(parse_scenario(dict(V1, vehicle="uav-2.2kg",
                                  planner={"kinematics": {"v_ss_mps": 8.0}})))
    assert c.kinematics.v_ss_mps == 8.0
    assert c.kinematics.v_z_mps == a.kinematics.v_z_mps
    assert c.flight.vehicle == a.flight.vehicle


@pytest.mark.parametrize("version", [1, 2])
def test_a_retired_preset_name_is_read_as_its_figures_with_a_note(version):
    """``uav-10kg`` and ``cargo-900kg`` were presets with estimated figures; a file naming
    one still reads, as that name's figures object (the same plant and fit), with a
    deprecation note, and the name is no longer offered as a preset."""
    for name in RETIRED:
        assert name not in PRESETS
        sc = parse_scenario(dict(V1, schema_version=version, vehicle=name))
        assert sc.vehicle.figures() == RETIRED[name]
        assert len(sc.notes) == 1 and sc.notes[0].startswith("deprecated:")
        assert repr(name) in sc.notes[0] and "retired" in sc.notes[0]
        again = parse_scenario(sc.to_json())  # the migrated file re-reads as itself
        assert again.to_json() == sc.to_json() and not again.notes
    a = build(parse_scenario(dict(V1, schema_version=version, vehicle="uav-10kg")))
    assert a.flight.vehicle == catalog.vehicle_of(UAV)
    assert a.flight.fit == catalog.fit_of(a.flight.vehicle)
    # an unknown name's error offers the presets, not the retired names
    msg = _errs(dict(V1, vehicle="snowflake"))["vehicle"]
    assert "uav-2.2kg" in msg and "uav-10kg" not in msg and "cargo-900kg" not in msg


def test_a_flown_mass_changes_the_plant_not_the_guidance():
    nominal = build(parse_scenario(dict(V1, vehicle=UAV_FIGURES)))
    heavy = build(parse_scenario(dict(V1, vehicle={**UAV_FIGURES, "flown": {"mass_kg": 12.0}})))
    assert heavy.flight.vehicle.mass_kg == 12.0
    assert heavy.flight.vehicle.c_drag_0 == nominal.flight.vehicle.c_drag_0  # not re-tuned
    assert heavy.flight.fit is nominal.flight.fit and heavy.kinematics == nominal.kinematics


def test_the_identification_is_cached_on_disk(tmp_path, monkeypatch):
    """A fresh process (LRU cleared) reads the fit from the disk cache, identifying
    nothing; the values are the same bit for bit."""
    import foilpath.vehicle.identify as ident

    monkeypatch.setenv("FOILPATH_CACHE_DIR", str(tmp_path))
    catalog.fit_of.cache_clear()
    catalog._synthesised.cache_clear()
    calls = []
    real = ident.identify
    monkeypatch.setattr(ident, "identify", lambda *a, **k: calls.append(1) or real(*a, **k))
    p = catalog.vehicle_of(UAV)
    fit = catalog.fit_of(p)
    assert len(calls) == 1 and catalog.fit_of(p) is fit and len(calls) == 1
    assert sorted(q.name.split("-")[0] for q in tmp_path.glob("*.json")) == ["fit", "synthesis"]
    catalog.fit_of.cache_clear()
    catalog._synthesised.cache_clear()
    assert catalog.vehicle_of(UAV) == p
    assert catalog.fit_of(p) == fit and len(calls) == 1
    # an unreadable cache file is recomputed, not an error
    for q in tmp_path.glob("fit-*.json"):
        q.write_text("{not json")
    catalog.fit_of.cache_clear()
    assert catalog.fit_of(p) == fit and len(calls) == 2
    catalog.fit_of.cache_clear()
    catalog._synthesised.cache_clear()


# --- campaigns --------------------------------------------------------------------------
def _campaign(plant, vehicle=UAV_FIGURES, **kw):
    base = dict(V1, schema_version=2, vehicle=vehicle)
    disp = {"wind": {"speed_mps": {"min": 0.0, "max": 4.0}}}
    if plant is not None:
        disp["plant"] = plant
    return parse_campaign({"base": base, "runs": 10, "seed": 5, "dispersions": disp, **kw})


def test_a_campaign_disperses_the_mass_and_identifies_once(tmp_path, monkeypatch):
    import foilpath.vehicle.identify as ident

    monkeypatch.setenv("FOILPATH_CACHE_DIR", str(tmp_path))
    catalog.fit_of.cache_clear()
    calls = []
    real = ident.identify
    monkeypatch.setattr(ident, "identify", lambda *a, **k: calls.append(1) or real(*a, **k))
    c = _campaign({"mass_kg": {"min": 8.0, "max": 14.0}})
    plain = _campaign(None)
    masses, fits = [], set()
    for k in range(4):
        sc = make_run_scenario(c, k)
        assert sc.wind == make_run_scenario(plain, k).wind  # its own stream
        setup = build(sc)
        masses.append(setup.flight.vehicle.mass_kg)
        fits.add(id(setup.flight.fit))
        assert setup.kinematics == catalog.fit_of(catalog.vehicle_of(UAV)).kinematic
    assert all(8.0 <= m <= 14.0 for m in masses) and len(set(masses)) == 4
    assert len(fits) == 1 and len(calls) <= 1
    catalog.fit_of.cache_clear()


def test_plant_dispersion_is_declared_and_bounded():
    with pytest.raises(CampaignError) as ei:
        _campaign({"mass_kg": {"min": 0.0, "max": 14.0}})
    assert "greater than 0.2" in dict(ei.value.errors)["dispersions.plant.mass_kg"]
    with pytest.raises(CampaignError) as ei:
        _campaign({"canopy_area_m2": {"min": 2.0, "max": 3.0}})
    assert "dispersions.plant.canopy_area_m2" in dict(ei.value.errors)
    # a lighter flown vehicle sinks slower: the time limit is checked at the lightest
    with pytest.raises(CampaignError) as ei:
        parse_campaign({"base": dict(V1, schema_version=2, vehicle=CARGO_FIGURES,
                                     simulation={"max_time_s": 36.0}),
                        "dispersions": {"plant": {"mass_kg": {"min": 500.0, "max": 900.0}}}})
    assert "base.simulation.max_time_s" in dict(ei.value.errors)


def test_a_reference_campaign_dispersing_mass_needs_no_identification(monkeypatch):
    import foilpath.vehicle.identify as ident

    monkeypatch.setattr(ident, "identify", lambda *a, **k: pytest.fail("identified"))
    c = _campaign({"mass_kg": {"min": 2.0, "max": 3.0}}, vehicle="reference")
    setup = build(make_run_scenario(c, 0))
    assert setup.flight.fit is REFERENCE_FIT
    assert 2.0 <= setup.flight.vehicle.mass_kg <= 3.0
    assert setup.flight.vehicle.c_drag_0 == REFERENCE_VEHICLE.c_drag_0


# --- flights ----------------------------------------------------------------------------
@pytest.mark.parametrize("name, vehicle, miss_m", [
    ("paper-nominal-uav", RETIRED["uav-10kg"], 6.0),
    ("paper-nominal-cargo", RETIRED["cargo-900kg"], 9.0),
    ("paper-nominal-uav-2.2kg", "uav-2.2kg", 6.0),
    ("paper-nominal-heavy-1555kg", "heavy-1555kg", 6.0),
])
def test_each_preset_lands_on_the_target(name, vehicle, miss_m):
    """The embedded sample of each preset (and the two samples that give a vehicle by its
    figures), flown closed loop on its synthesised plant with its identified kinematics,
    lands near the target (measured: 3.36 m, 6.33 m, 2.47 m and 3.61 m).  They fly
    simulated sensors and the ``gnss-heading`` estimator (issue 32 §2; 0.55, 0.56, 0.59
    and 0.02 m with the true state and wind): the bound allows the GNSS fix's error (2 m
    bias + 0.5 m noise per axis, docs/sensing.md) and the estimated wind."""
    sc = load_scenario(name)
    if isinstance(vehicle, str):
        assert sc.vehicle == vehicle
    else:
        assert sc.vehicle.figures().to_json() == vehicle.to_json() and not sc.notes
    setup = build(sc)
    assert setup.flight.vehicle == catalog.vehicle_of(vehicle)
    assert setup.flight.kinematics == catalog.fit_of(setup.flight.vehicle).kinematic
    r = simulate(setup)
    assert not r.timed_out and r.events[-1].kind == "ground contact"
    assert r.miss_distance_m < miss_m
    json.dumps(r.to_json(with_histories=False), allow_nan=True)


def test_a_campaign_disperses_the_polar_by_re_synthesising_the_canopy():
    """A drawn airspeed re-tunes the flown canopy to it (its trim within 0.2 %); the
    guidance keeps the nominal fit."""
    from foilpath.vehicle.reference import trim

    c = _campaign({"airspeed_mps": {"min": 8.5, "max": 9.5}})
    sc = make_run_scenario(c, 0)
    drawn = sc.vehicle.flown.airspeed_mps
    assert 8.5 <= drawn <= 9.5 and sc.vehicle.flown.mass_kg is None
    setup = build(sc)
    assert trim(setup.flight.vehicle).horizontal_speed_mps == pytest.approx(drawn, rel=2e-3)
    assert setup.flight.fit == catalog.fit_of(catalog.vehicle_of(UAV))


def test_cli_identifies_any_vehicle(tmp_path, capsys):
    from foilpath.cli import main

    figs = tmp_path / "uav.json"
    figs.write_text(json.dumps(UAV_FIGURES))
    out = tmp_path / "fit.json"
    assert main(["identify", "--vehicle", str(figs), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "V_ss = 9.000 m/s, V_z = 3.200 m/s" in text and "identification:" in text
    assert json.loads(out.read_text())["yaw_rate_max_rad_s"] == pytest.approx(0.6, rel=5e-3)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**UAV_FIGURES, "mass_kg": -1}))
    assert main(["identify", "--vehicle", str(bad)]) == 2
    assert "mass_kg: Input should be greater than 0.2" in capsys.readouterr().err
