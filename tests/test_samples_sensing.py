"""Issue 32 §2: the embedded samples fly simulated sensors and the heading-aided
``gnss-heading`` estimator; the ``paper-flat`` campaign preset keeps the paper's idealised
estimator (its study assumes it) and says so (docs/sensing.md, "Samples fly with sensors
on")."""

from __future__ import annotations

import json

import pytest

from foilpath.campaign.montecarlo import make_run_scenario
from foilpath.campaign.presets import preset_path
from foilpath.campaign.spec import load_campaign
from foilpath.environment.sensors import SensorConfig
from foilpath.scenario import SCENARIO_DIR, build, embedded_scenarios, load_scenario

EXEMPT: set = set()
"""Samples kept on perfect wind knowledge (none: ``paper-nominal-cargo`` was, at 146 m
with sensors, until the estimator's airspeed stopped counting a turn's brake twice;
docs/sensing.md "Samples fly with sensors on")."""


def _raw(name: str) -> dict:
    return json.loads((SCENARIO_DIR / f"{name}.json").read_text())


@pytest.mark.parametrize("name", embedded_scenarios())
def test_every_sample_flies_simulated_sensors_and_gnss_heading(name):
    raw = _raw(name)
    # spelled out in the file, and exactly the documented default sensors
    assert raw["estimator"] == {"kind": "gnss-heading"}, name
    assert raw["sensors"] == {"enabled": True}, name
    assert "gnss-heading" in raw["description"] and "sensors" in raw["description"]
    setup = build(load_scenario(name))
    assert setup.flight.sensors is not None and setup.flight.sensors == SensorConfig(
        enabled=True)
    assert setup.flight.sensors.heading.source == "magnetometer"  # a usable heading
    assert setup.flight.estimator["kind"] == "gnss-heading"


def test_the_sensed_samples_are_all_but_the_exempt_one():
    names = set(embedded_scenarios())
    assert EXEMPT <= names
    sensed = {n for n in names if _raw(n).get("sensors", {}).get("enabled")}
    assert names - EXEMPT == sensed
    assert {"waimea-canyon-drop", "paper-nominal", "waimea-canyon-release"} <= sensed


def test_paper_flat_keeps_the_idealised_estimator_and_says_so():
    c = load_campaign("paper-flat")
    d = c.dispersions
    assert d.estimator.kind == "moving-average"
    assert d.sensors is None
    raw = json.loads(preset_path("paper-flat").read_text())
    assert "sensors" not in raw["base"] and "estimator" not in raw["base"]
    assert "idealised" in c.description and "no simulated sensors" in c.description
    # every run flies it: the paper's estimator on the true state
    sc = make_run_scenario(c, 0)
    assert sc.estimator.kind == "moving-average" and not sc.sensors.enabled
    assert sc.estimator.window_s == 4.0 and sc.estimator.noise_fraction == 0.1
