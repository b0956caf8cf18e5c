"""The scenario's settings blocks and the core's settings dataclasses agree (issue 13 §4):
same field names, and a block left empty builds the dataclass's defaults."""

from __future__ import annotations

import dataclasses

import pytest

from foilpath.guidance.plan import PlannerConfig
from foilpath.scenario import GuidanceSpec, PlannerSpec, build, parse_scenario
from foilpath.sim.closed_loop import GuidanceSettings
from foilpath.sim.settings import profile_defaults

DOC = {"schema_version": 1, "name": "defaults",
       "handoff": {"north_m": 30.0, "east_m": 100.0, "altitude_m": 150.0, "heading_deg": 0.0}}


def _names(dc) -> set:
    return {f.name for f in dataclasses.fields(dc)}


def test_guidance_spec_has_exactly_the_settings_fields():
    """The scenario's flat block names every setting of every group exactly once."""
    names = GuidanceSettings.flat_names()
    assert len(names) == len(set(names))
    assert set(GuidanceSpec.model_fields) == set(names)
    assert set(GuidanceSettings().flat()) == set(names)


def test_flat_round_trip_and_unknown_names():
    g = GuidanceSettings.from_flat(d_tol_m=20.0, mpc_preturn_s=1.1, flare_height_m=3.0,
                                   crab_filter_s=2.0)
    assert (g.replanning.d_tol_m, g.mpc.preturn_s, g.flare.height_m,
            g.tracking.crab_filter_s) == (20.0, 1.1, 3.0, 2.0)
    assert GuidanceSettings.from_flat(**g.flat()) == g
    with pytest.raises(TypeError, match="mpc_horizon"):
        GuidanceSettings.from_flat(mpc_horizon=2.0)


def test_guidance_spec_defaults_are_not_given_or_equal():
    """Every spec default is None (the dataclass's default applies) or, for the two the
    spec keeps, equal to the dataclass's; mpc_preturn_s was 1.0 in the spec vs 1.4."""
    base = GuidanceSettings().flat()
    for name, f in GuidanceSpec.model_fields.items():
        assert f.default is None or f.default == base[name], name
    assert build(parse_scenario(DOC)).flight.guidance == GuidanceSettings()
    assert base["mpc_preturn_s"] == 1.4


def test_guidance_spec_overrides_reach_the_flight():
    doc = {**DOC, "guidance": {"mpc_preturn_s": 1.0, "keep_bezier": True,
                               "baseline_period_s": 3.0}}
    g = build(parse_scenario(doc)).flight.guidance
    assert (g.mpc.preturn_s, g.replanning.keep_bezier, g.baseline_period_s) == (1.0, True, 3.0)


def test_planner_spec_has_every_planner_config_field():
    assert set(PlannerSpec.model_fields) - {"kinematics"} == _names(PlannerConfig)
    prof, planner = profile_defaults("foilpath")
    assert build(parse_scenario(DOC)).planner == PlannerConfig(**planner)
    doc = {**DOC, "planner": {"reach_rule": "eq12", "best_effort": "into_wind",
                              "high_wind_mode": "paper", "yaw_rate_margin": 1.1}}
    cfg = build(parse_scenario(doc)).planner
    assert (cfg.reach_rule, cfg.best_effort, cfg.high_wind_mode, cfg.yaw_rate_margin) == (
        "eq12", "into_wind", "paper", 1.1)


def test_paper_profile_sets_only_what_the_paper_describes_and_yields_to_overrides():
    """``guidance.profile: "paper"``: Eq. 14 replanning only, pure yaw tracking, the
    paper's tiers and Eq. 12 (sim.settings.profile_defaults); an explicit field wins."""
    doc = {**DOC, "guidance": {"profile": "paper"}}
    fs = build(parse_scenario(doc)).flight
    g, cfg = fs.guidance, fs.planner
    assert g.profile == "paper"
    assert g.replanning.replan_period_s == 0.0 and not g.replanning.dubins_refresh
    assert not g.tracking.crab_compensation and g.tracking.cross_track_lookahead_m == 0.0
    assert g.tracking.align_height_m == 0.0 and GuidanceSettings().tracking.align_height_m > 0
    assert g.tracking.align_dubins_height_m == 0.0
    assert GuidanceSettings().tracking.align_dubins_height_m > 0
    assert not g.replanning.periodic_fallback and GuidanceSettings().replanning.periodic_fallback
    assert (cfg.reach_rule, cfg.drop_zone_guesses, cfg.high_wind_mode) == (
        "eq12", False, "paper")
    # the paper's Dubins path is aimed at the target whatever it meets (Sec. II.D)
    assert not cfg.terrain_best_effort
    assert build(parse_scenario(DOC)).planner.terrain_best_effort
    # the foilpath profile's downwind bound is not the paper's
    assert cfg.downwind_excursion_gain == 0.0
    assert build(parse_scenario(DOC)).planner.downwind_excursion_gain > 0.0
    # the numerics and Table 1 stay those of the default
    assert g.mpc == GuidanceSettings().mpc
    assert g.replanning.d_tol_m == GuidanceSettings().replanning.d_tol_m
    doc = {**DOC, "guidance": {"profile": "paper", "crab_compensation": True},
           "planner": {"reach_rule": "fap"}}
    fs = build(parse_scenario(doc)).flight
    assert fs.guidance.tracking.crab_compensation and fs.planner.reach_rule == "fap"
    assert not fs.guidance.replanning.dubins_refresh
