"""Each setting is declared once (issue 29): the file contract's models, the campaign
dispersions, the estimator's defaults and docs/settings.md all agree with the
declarations on the core's dataclasses (foilpath.declare)."""

from __future__ import annotations

import dataclasses
import math
import typing
from pathlib import Path

import numpy as np
import pytest

from foilpath.campaign.dispersions import make_run_scenario
from foilpath.campaign.spec import (
    FLARE_DISPERSION_HEIGHT_M,
    BaroDispersion,
    CampaignError,
    EstimatorDispersion,
    FlareDispersion,
    GnssDispersion,
    GuidanceDispersion,
    HeadingDispersion,
    PlannerDispersion,
    PlantDispersion,
    Uniform,
    dispersion_model,
    parse_campaign,
)
from foilpath.declare import Setting, setting, settings_of
from foilpath.environment.estimator import (
    ESTIMATOR_KINDS,
    GnssLsParams,
    MovingAverageParams,
    make_estimator,
)
from foilpath.environment.sensors import BaroConfig, GnssConfig, HeadingConfig, SensorConfig
from foilpath.guidance.plan import PlannerConfig
from foilpath.scenario import (
    BaroSpec,
    EstimatorSpec,
    GnssSpec,
    GuidanceSpec,
    HeadingSpec,
    PlannerSpec,
    Scenario,
    ScenarioError,
    SensorsSpec,
    parse_scenario,
    settings_model,
)
from foilpath.settings_catalog import blocks, page
from foilpath.sim.settings import FlareSettings, GuidanceSettings, flat_settings
from foilpath.vehicle.synthesis import PolarFigures, VehicleFigures

DOCS = Path(__file__).resolve().parents[1] / "docs"
BASE = "paper-nominal"

_SCHEMA_BOUND = {"ge": "minimum", "gt": "exclusiveMinimum", "le": "maximum",
                 "lt": "exclusiveMaximum"}


def _flat_guidance() -> list[Setting]:
    return [dataclasses.replace(st, name=n) for n, st in flat_settings()]


# (scenario model, its declarations, override block?)
SCENARIO_BLOCKS = [
    (PlannerSpec, list(settings_of(PlannerConfig)), True),
    (GuidanceSpec, _flat_guidance(), True),
    (GnssSpec, list(settings_of(GnssConfig)), False),
    (BaroSpec, list(settings_of(BaroConfig)), False),
    (HeadingSpec, list(settings_of(HeadingConfig)), False),
    (SensorsSpec, list(settings_of(SensorConfig)), False),
    (EstimatorSpec, [st for p in ESTIMATOR_KINDS.values() if p for st in settings_of(p)],
     False),
]

# (campaign dispersion path, model, declarations, a value for a non-dispersable setting?)
DISPERSION_BLOCKS = [
    ("planner", PlannerDispersion, list(settings_of(PlannerConfig)), False),
    ("guidance", GuidanceDispersion, _flat_guidance(), False),
    ("estimator", EstimatorDispersion,
     [st for p in ESTIMATOR_KINDS.values() if p for st in settings_of(p)], True),
    ("sensors.gnss", GnssDispersion, list(settings_of(GnssConfig)), True),
    ("sensors.baro", BaroDispersion, list(settings_of(BaroConfig)), True),
    ("sensors.heading", HeadingDispersion, list(settings_of(HeadingConfig)), True),
    ("flare", FlareDispersion, list(settings_of(FlareSettings)), True),
    ("plant", PlantDispersion, [*settings_of(VehicleFigures), *settings_of(PolarFigures)],
     False),
]


def _number_branch(prop: dict) -> dict:
    for alt in prop.get("anyOf", [prop]):
        if alt.get("type") in ("number", "integer"):
            return alt
        if "anyOf" in alt:
            return _number_branch(alt)
    return prop


def test_docs_settings_page_is_generated_from_the_declarations():
    """docs/settings.md is `python -m foilpath.settings_catalog docs/settings.md`."""
    assert (DOCS / "settings.md").read_text(encoding="utf-8") == page(), (
        "docs/settings.md is out of date: run python -m foilpath.settings_catalog "
        "docs/settings.md")


def test_every_settings_dataclass_field_is_declared():
    """No field of a settings dataclass escapes the declarations (nested groups aside)."""
    for dc in (PlannerConfig, GnssConfig, BaroConfig, HeadingConfig, MovingAverageParams,
               GnssLsParams):
        assert [f.name for f in dataclasses.fields(dc)] == [s.name for s in settings_of(dc)]
    assert set(GuidanceSettings.flat_names()) == {n for n, _ in flat_settings()}
    assert len({n for b in blocks() for n in (s.name for s in b.settings)
                if b.path == "guidance"}) == 53


@pytest.mark.parametrize("model,declared,overrides", SCENARIO_BLOCKS,
                         ids=[m.__name__ for m, _, _ in SCENARIO_BLOCKS])
def test_scenario_models_follow_the_declarations(model, declared, overrides):
    """Same names, types, defaults, bounds, choices and descriptions in the pydantic model
    and its JSON Schema as in the declarations."""
    fields_ = model.model_fields
    schema = model.model_json_schema()
    props = schema["properties"]
    for st in declared:
        assert st.name in fields_, st.name
        f = fields_[st.name]
        want = None if overrides and not st.explicit else st.default
        assert f.default == want, st.name
        assert f.description == st.doc, st.name
        prop = props[st.name]
        assert prop.get("default") == want, st.name
        branch = _number_branch(prop)
        for k, v in st.bounds().items():
            assert branch[_SCHEMA_BOUND[k]] == v, (st.name, k)
        for k in set(_SCHEMA_BOUND) - set(st.bounds()):
            assert _SCHEMA_BOUND[k] not in branch, (st.name, k)
        if st.choices is not None:
            enums = [a.get("enum") for a in prop.get("anyOf", [prop]) if "enum" in a]
            assert enums == [list(st.choices)], st.name
        if st.type in (float, int):
            assert branch["type"] == ("integer" if st.type is int else "number"), st.name
        if st.type is bool:
            assert any(a.get("type") == "boolean" for a in prop.get("anyOf", [prop]))
    extra = set(fields_) - {st.name for st in declared}
    assert extra <= {"kinematics", "kind", "gnss", "baro", "heading"}, extra


def test_scenario_refuses_what_the_declarations_refuse():
    """A value past a declared upper bound is refused with the field path and the reason."""
    doc = {"handoff": {"north_m": 30.0, "east_m": 100.0, "altitude_m": 150.0,
                       "heading_deg": 0.0}}
    for block, declared in (("planner", settings_of(PlannerConfig)),
                            ("guidance", _flat_guidance())):
        for st in declared:
            if st.type is float and st.le is not None:
                with pytest.raises(ScenarioError, match=rf"{block}\.{st.name}: Input should "
                                                        "be less than or equal to"):
                    parse_scenario({**doc, block: {st.name: st.le + 1.0}})
    assert Scenario.model_fields["planner"].annotation is PlannerSpec


def _inside(st: Setting) -> tuple[float, float]:
    """A range strictly inside the declared bounds."""
    lo = next((v for v in (st.ge, st.gt) if v is not None), st.default - 10.0)
    hi = next((v for v in (st.le, st.lt) if v is not None), st.default + 10.0)
    if math.isinf(hi - lo):
        hi = lo + 10.0
    return lo + 0.25 * (hi - lo), lo + 0.5 * (hi - lo)


def _nest(path: str, value) -> dict:
    out = value
    for p in reversed(path.split(".")):
        out = {p: out}
    return out


def _get(sc: Scenario, path: str, name: str):
    if path == "flare":
        return getattr(sc.guidance, f"flare_{name}")
    if path == "plant":  # drawn into the vehicle flown
        return getattr(sc.vehicle.flown, name)
    obj = sc
    for p in path.split("."):
        obj = getattr(obj, p)
    return getattr(obj, name)


@pytest.mark.parametrize("path,model,declared,fixed", DISPERSION_BLOCKS,
                         ids=[p for p, *_ in DISPERSION_BLOCKS])
def test_every_dispersable_setting_can_be_dispersed(path, model, declared, fixed):
    """A range for each dispersable setting is drawn into the run scenarios, within it;
    its JSON Schema is a number within the bounds or a {min, max} range."""
    assert [st.name for st in declared if st.disperse] == list(model._declared)
    props = model.model_json_schema()["properties"]
    for st in declared:
        if not st.disperse:
            continue
        lo, hi = _inside(st)
        c = parse_campaign({"base": BASE, "runs": 3, "seed": 5,
                            "dispersions": _nest(path, {st.name: {"min": lo, "max": hi}})})
        got = [_get(make_run_scenario(c, k), path, st.name) for k in range(3)]
        assert all(lo <= v <= hi for v in got) and len(set(got)) == 3, (st.name, got)
        branch = _number_branch(props[st.name])
        for k, v in st.bounds().items():
            assert branch[_SCHEMA_BOUND[k]] == v, (st.name, k)
        # each end is checked against the declared bounds
        edge = next((v for v in (st.gt, st.lt) if v is not None), None)
        if edge is not None:
            with pytest.raises(CampaignError, match=rf"dispersions\.{path}\.{st.name}: "):
                parse_campaign({"base": BASE, "dispersions": _nest(
                    path, {st.name: {"min": edge, "max": edge}})})


@pytest.mark.parametrize("path,model,declared,fixed", DISPERSION_BLOCKS,
                         ids=[p for p, *_ in DISPERSION_BLOCKS])
def test_a_setting_not_declared_dispersable_is_refused_a_range(path, model, declared, fixed):
    for st in declared:
        if st.disperse:
            continue
        with pytest.raises(CampaignError, match=rf"dispersions\.{path}\.{st.name}: not "
                                                "dispersable"):
            parse_campaign({"base": BASE, "dispersions": _nest(
                path, {st.name: {"min": 1, "max": 2}})})
        value = st.default if st.default is not None else 1.0
        if fixed:  # one value for every run is taken
            c = parse_campaign({"base": BASE, "runs": 1,
                                "dispersions": _nest(path, {st.name: value})})
            assert _get(make_run_scenario(c, 0), path, st.name) == value
        else:  # set in the base scenario instead
            with pytest.raises(CampaignError, match=rf"dispersions\.{path}\.{st.name}: not "
                                                    "dispersable: set it in the base"):
                parse_campaign({"base": BASE, "dispersions": _nest(path, {st.name: value})})


def test_flare_block_defaults_and_given_once():
    c = parse_campaign({"base": BASE, "runs": 1, "dispersions": {"flare": {}}})
    g = make_run_scenario(c, 0).guidance
    assert (g.flare_height_m, g.flare_brake) == (FLARE_DISPERSION_HEIGHT_M,
                                                 FlareSettings().brake)
    with pytest.raises(CampaignError, match=r"dispersions\.guidance\.flare_height_m: give "
                                            "the flare once"):
        parse_campaign({"base": BASE, "dispersions": {"flare": {},
                                                      "guidance": {"flare_height_m": 3}}})


def test_estimator_defaults_are_the_declarations():
    """make_estimator's missing keys, the scenario's and the campaign's estimator blocks
    take the parameter dataclasses' defaults."""
    ma = make_estimator({"kind": "moving-average"}, np.random.default_rng(0))
    assert (ma.window_s, ma.noise_fraction) == dataclasses.astuple(MovingAverageParams())
    ls = make_estimator({"kind": "gnss-ls"}, airspeed_mps=9.0)
    p = GnssLsParams()
    assert ls.sample_period_s == p.sample_period_s and ls.outlier_sigma == p.outlier_sigma
    spec = EstimatorSpec()
    d = EstimatorDispersion()
    for st in (*settings_of(MovingAverageParams), *settings_of(GnssLsParams)):
        assert getattr(spec, st.name) == st.default
        v = getattr(d, st.name)
        assert (v == Uniform(min=st.default, max=st.default)) if st.disperse else \
            v == st.default
    assert EstimatorSpec(kind="gnss-ls").core_spec() == {
        "kind": "gnss-ls", **dataclasses.asdict(GnssLsParams())}
    with pytest.raises(ValueError, match="unexpected keys for estimator 'moving-average'"):
        make_estimator({"kind": "moving-average", "fit_window_s": 3})


def test_sensor_specs_build_the_sensor_configs_defaults():
    assert SensorConfig.from_spec(SensorsSpec().model_dump()) == SensorConfig()


def test_a_new_setting_is_one_declaration():
    """What the next release phase or vehicle will do: one declared field gives the file
    field (bounds, description, JSON Schema) and its campaign range."""

    @dataclasses.dataclass(frozen=True)
    class ReleaseParams:
        """Toy release phase.

        Attributes
        ----------
        delay_s : float
            Delay before the canopy opens, s.
        mode : str
            Release mode.
        """

        delay_s: float = setting(2.0, unit="s", gt=0.0, le=10.0, disperse=True)
        mode: str = setting("static", choices=("static", "drogue"))

    spec = settings_model("ReleaseSpec", "toy", settings_of(ReleaseParams), overrides=False)
    assert spec().delay_s == 2.0 and spec.model_fields["delay_s"].description == (
        "Delay before the canopy opens, s.")
    sch = spec.model_json_schema()["properties"]
    assert (sch["delay_s"]["exclusiveMinimum"], sch["delay_s"]["maximum"]) == (0.0, 10.0)
    assert sch["mode"]["enum"] == ["static", "drogue"]
    disp = dispersion_model("ReleaseDispersion", "toy", settings_of(ReleaseParams),
                            values=False, fixed=False)
    assert disp(delay_s={"min": 1, "max": 3}).delay_s == Uniform(min=1, max=3)
    assert typing.get_origin(disp.model_fields["delay_s"].annotation) is not None
    with pytest.raises(Exception, match="not dispersable"):
        disp(mode="drogue")
