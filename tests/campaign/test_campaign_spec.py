"""Campaign file contract: presets, validation errors that name the field."""

import json

import pytest

from foilpath.campaign.presets import preset_names, preset_path
from foilpath.campaign.spec import CampaignError, load_campaign, parse_campaign
from foilpath.io.terrains import suggested_target
from foilpath.scenario import reference_kinematics
from foilpath.units import FT

BASE = {"schema_version": 1, "handoff": {"north_m": -100.0, "east_m": 20.0, "altitude_m": 150.0,
                                         "heading_deg": 10.0}}


def _errs(doc) -> dict:
    with pytest.raises(CampaignError) as ei:
        parse_campaign(doc)
    return dict(ei.value.errors)


def test_presets_exist_and_validate():
    assert set(preset_names()) == {"paper-flat", "waimea-canyon", "mount-washington",
                                   "jacksboro", "waimea-canyon-release"}
    for name in preset_names():
        c = load_campaign(name)
        assert c.name == name and c.runs >= 100 and c.method == "bezier"


def test_paper_flat_is_the_papers_monte_carlo():
    """Fowler & Rogers (2014) Sec. IV.B: 200 runs, 800 x 800 ft square with z_mar > 0,
    500 ft up, heading at the target ±90°, wind U(0, 2π) at U(0, 0.9 V_ss), gusts 4 ft/s and
    30°, moving-average estimator 4 s / 10 %."""
    c = load_campaign("paper-flat")
    d = c.dispersions
    assert c.runs == 200 and c.base.terrain.builtin == "flat"
    assert d.handoff.region.shape == "square"
    assert d.handoff.region.half_side_m == pytest.approx(400 * FT)
    assert d.handoff.positive_margin_only
    assert d.handoff.altitude_m.fixed and d.handoff.altitude_m.min == pytest.approx(500 * FT)
    assert d.handoff.relative_to == "target" and d.handoff.heading_spread_deg == 90.0
    assert (d.wind.from_deg.min, d.wind.from_deg.max) == (0.0, 360.0)
    frac = d.wind.speed_fraction_of_airspeed
    assert (frac.min, frac.max) == (0.0, 0.9)
    # 0.9 V_ss is the paper's 22.3 ft/s with the reference vehicle's 24.8 ft/s
    assert frac.max * reference_kinematics().v_ss_mps / FT == pytest.approx(22.3, abs=0.15)
    g = d.wind.gusts
    assert g.model == "paper" and g.sigma_speed_mps == pytest.approx(4 * FT)
    assert g.sigma_direction_deg == 30.0
    e = d.estimator
    assert (e.kind, e.window_s, e.noise_fraction.min, e.noise_fraction.max) == (
        "moving-average", 4.0, 0.1, 0.1)


@pytest.mark.parametrize("name", ["waimea-canyon", "mount-washington", "jacksboro"])
def test_terrain_presets_use_the_suggested_targets(name):
    c = load_campaign(name)
    t = suggested_target(name)
    assert c.base.terrain.builtin == name
    assert (c.base.target.north_m, c.base.target.east_m) == (t["north_m"], t["east_m"])
    lo, hi = c.dispersions.wind.from_deg.min, c.dispersions.wind.from_deg.max
    assert lo <= t["wind_from_deg"] <= hi or lo <= t["wind_from_deg"] - 360 <= hi
    assert c.dispersions.handoff.min_terrain_clearance_m > 0


def test_unknown_fields_are_named():
    doc = {"base": BASE, "dispersions": {"handoff": {"region": {"shape": "square",
                                                                "half_side_m": 10, "side": 3}}},
           "colour": "red"}
    errs = _errs(doc)
    assert errs["colour"] == "unknown field"
    assert errs["dispersions.handoff.region.side"] == "unknown field"


def test_out_of_range_and_inconsistent_values_are_named():
    errs = _errs({"base": BASE, "runs": 0, "dispersions": {
        "handoff": {"region": {"shape": "disc", "radius_m": -5}, "altitude_m": {"min": 200,
                                                                               "max": 100}},
        "wind": {"speed_mps": 3, "speed_fraction_of_airspeed": 0.5}}})
    assert "greater than or equal to 1" in errs["runs"]
    assert "greater than 0" in errs["dispersions.handoff.region.radius_m"]
    assert "below min" in errs["dispersions.handoff.altitude_m"]
    assert "at most one" in errs["dispersions.wind"]
    assert "greater" in _errs({"base": BASE, "seed": -1})["seed"]
    assert "span" in _errs({"base": BASE, "dispersions": {"wind": {"from_deg": {
        "min": -10, "max": 400}}}})["dispersions.wind"]


def test_base_scenario_errors_carry_the_base_prefix():
    bad = json.loads(json.dumps(BASE))
    bad["handoff"]["altitude_m"] = -3
    bad["wind"] = {"gale": 1}
    errs = _errs({"base": bad})
    assert "base.handoff.altitude_m" in errs
    assert errs["base.wind.gale"] == "unknown field"
    errs = _errs({"base": "no-such-scenario"})
    assert "no embedded scenario" in errs["base"] and "paper-nominal" in errs["base"]
    assert "base" in _errs({})


def test_base_by_embedded_name_and_relative_file(tmp_path):
    c = parse_campaign({"base": "paper-nominal", "runs": 3})
    assert c.base.name == "paper-nominal" and c.base.handoff.altitude_m == pytest.approx(152.4)
    (tmp_path / "sc.json").write_text(json.dumps(BASE))
    (tmp_path / "c.json").write_text(json.dumps({"base": "sc.json", "runs": 2}))
    c2 = load_campaign(tmp_path / "c.json")
    assert c2.base.handoff.north_m == -100.0 and c2.runs == 2


def test_schema_version_newer_is_refused():
    assert "newer" in _errs({"schema_version": 2, "base": BASE})["schema_version"]


def test_overrides_validate_and_keep_the_rest():
    c = load_campaign("paper-flat")
    c2 = c.with_overrides(runs=5, seed=9, guidance="baseline")
    assert (c2.runs, c2.seed, c2.method) == (5, 9, "baseline")
    assert c2.dispersions == c.dispersions and c2.base == c.base
    with pytest.raises(CampaignError) as ei:
        c.with_overrides(runs=0)
    assert "runs" in dict(ei.value.errors)


def test_missing_file_lists_presets(tmp_path):
    with pytest.raises(CampaignError) as ei:
        load_campaign(tmp_path / "nope.json")
    assert "paper-flat" in str(ei.value)
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(CampaignError) as ei:
        load_campaign(tmp_path / "bad.json")
    assert "not valid JSON" in str(ei.value)
    assert preset_path("paper-flat").name == "paper-flat.json" and preset_path("x") is None
