"""The viewer's default drop senses like a real one (issue 32 §2): it is the embedded
sample, whose simulated sensors and ``gnss-heading`` estimator travel into every file the
viewer sends; the Drop tab says what the guidance reads; a new terrain's drop keeps them."""

from __future__ import annotations

import json
from types import SimpleNamespace

from foilpath_viewer.app import SAMPLE_ENV, config_from_env
from foilpath_viewer.drop import DropSettings
from foilpath_viewer.session import ViewerConfig
from foilpath_viewer.tab_drop import DropTab

from foilpath.scenario import SCENARIO_DIR


def _default_sample() -> dict:
    """The sample every new viewer tab opens (``ViewerConfig``, ``foilpath viewer`` /
    ``make run`` without FOILPATH_VIEWER_SAMPLE)."""
    name = ViewerConfig(api_url="http://x").initial_sample
    assert name == "waimea-canyon-drop"
    return json.loads((SCENARIO_DIR / f"{name}.json").read_text())


def test_the_default_drop_flies_the_samples_sensors_and_estimator(monkeypatch):
    monkeypatch.delenv(SAMPLE_ENV, raising=False)
    assert config_from_env("http://x").initial_sample == "waimea-canyon-drop"
    doc = _default_sample()
    d = DropSettings.from_scenario(doc)
    assert d.estimator == "gnss-heading" and d.sensors_on
    assert d.to_scenario() == doc  # nothing lost on the way to the service
    assert d.sensing_label == ("gnss-heading wind estimator, simulated sensors (GNSS, "
                               "barometer, heading)")
    # an edited drop's description says what the guidance reads, and still flies it
    e = d.with_changes(wind_speed_mps=5.0).retitled(d.name)
    out = e.to_scenario()
    assert "gnss-heading wind estimator, simulated sensors" in out["description"]
    assert out["sensors"] == {"enabled": True} and out["estimator"] == {"kind": "gnss-heading"}
    # the operator may pick another estimator; the sensors stay as the file gives them
    t = d.with_changes(estimator="true").to_scenario()
    assert t["estimator"] == {"kind": "true"} and t["sensors"] == {"enabled": True}
    # a drop without a sensors block says the guidance reads the true state
    bare = {k: v for k, v in doc.items() if k != "sensors"}
    assert not DropSettings.from_scenario(bare).sensors_on
    assert "the true state" in DropSettings.from_scenario(bare).sensing_label


class _Grid:
    def height(self, n, e):
        return 0.0

    def contains(self, n, e):
        return True


def test_a_new_terrains_drop_keeps_the_sensing():
    """``DropTab._default_drop`` (a terrain loaded anew) keeps the wind and, since issue
    32, the estimator's section and the sensors of the drop before it."""
    d = DropSettings.from_scenario(_default_sample())
    d = d.with_changes(extra={**d.extra, "sensors": {"enabled": True,
                                                     "gnss": {"position_noise_m": 0.8}}})
    tab = SimpleNamespace(s=SimpleNamespace(drop=d))
    info = SimpleNamespace(suggested_target={"north_m": 10.0, "east_m": 20.0},
                           name="somewhere", scenario_terrain={"builtin": "flat"})
    new = DropTab._default_drop(tab, info, _Grid())
    out = new.to_scenario()
    assert out["terrain"] == {"builtin": "flat"} and out["target"]["east_m"] == 20.0
    assert out["sensors"] == {"enabled": True, "gnss": {"position_noise_m": 0.8}}
    assert out["estimator"] == {"kind": "gnss-heading"}
    assert "planner" not in out and "guidance" not in out  # only the sensing is kept
    assert "simulated sensors" in out["description"]
