"""The campaign file: a base scenario, its dispersions, a run count and a master seed.

JSON with ``schema_version: 1`` (docs/campaigns.md).  :func:`parse_campaign` /
:func:`load_campaign` validate it the way :mod:`foilpath.scenario` validates a scenario:
unknown fields, NaN/inf and out-of-range values are rejected with the field path and the
reason, e.g. ``dispersions.handoff.region.half_side_m: Input should be greater than 0``.

``base`` is an inline scenario object or the name of an embedded scenario
(``foilpath.scenario.embedded_scenarios()``) or a scenario file path (relative to the
campaign file).  It must be a valid scenario on its own: every dispersion that is left
out keeps the base's value.  Sampling lives in :mod:`foilpath.campaign.dispersions`.
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    Field,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)

from ..declare import Setting, settings_of
from ..environment.estimator import ESTIMATOR_KINDS
from ..environment.sensors import BaroConfig, GnssConfig, HeadingConfig
from ..guidance.plan import PlannerConfig
from ..scenario import (
    SCENARIO_DIR,
    FieldError,
    GustSpec,
    Scenario,
    ScenarioError,
    _loc,
    _Model,
    estimator_settings,
    max_time_message,
    nominal_sink_rate,
    read_json_file,
    resolve_terrain_file,
    validate_document,
)
from ..sim.release import ForecastError, ReleaseSettings
from ..sim.settings import FlareSettings, flat_settings
from ..vehicle.synthesis import PolarFigures, VehicleFigures

SCHEMA_VERSION = 1
MAX_RUNS = 100_000


class CampaignError(ScenarioError):
    """A campaign failed validation; ``errors`` lists ``(field path, reason)`` pairs (the
    same shape as :class:`foilpath.scenario.ScenarioError`)."""


class Uniform(_Model):
    """A uniform range ``{"min": a, "max": b}``; a bare number means a fixed value."""

    min: float
    max: float

    @model_validator(mode="before")
    @classmethod
    def _number(cls, data):
        if isinstance(data, bool) or isinstance(data, str):
            raise ValueError(f"must be a JSON number or {{\"min\": .., \"max\": ..}}, not a "
                             f"{'boolean' if isinstance(data, bool) else 'string'}")
        if isinstance(data, (int, float)):
            return {"min": data, "max": data}
        return data

    @model_validator(mode="after")
    def _ordered(self):
        if self.max < self.min:
            raise ValueError(f"max ({self.max}) is below min ({self.min})")
        return self

    @property
    def fixed(self) -> bool:
        return self.min == self.max

    def draw(self, rng) -> float:
        """One value from U(min, max) (no draw when fixed)."""
        return self.min if self.fixed else float(rng.uniform(self.min, self.max))


class SquareRegion(_Model):
    """Square of side 2·``half_side_m`` centred on the target, sides north/east."""

    shape: Literal["square"]
    half_side_m: float = Field(gt=0.0, le=100_000.0)


class RectangleRegion(_Model):
    """Rectangle centred on the target: ``half_length_m`` along ``orientation_deg``
    (clockwise from north), ``half_width_m`` across it."""

    shape: Literal["rectangle"]
    half_length_m: float = Field(gt=0.0, le=100_000.0)
    half_width_m: float = Field(gt=0.0, le=100_000.0)
    orientation_deg: float = Field(0.0, ge=-360.0, le=360.0)


class DiscRegion(_Model):
    """Disc (or annulus) about the target, uniform in area."""

    shape: Literal["disc"]
    radius_m: float = Field(gt=0.0, le=100_000.0)
    min_radius_m: float = Field(0.0, ge=0.0)

    @model_validator(mode="after")
    def _radii(self):
        if self.min_radius_m >= self.radius_m:
            raise ValueError("min_radius_m must be below radius_m")
        return self


Region = Annotated[SquareRegion | RectangleRegion | DiscRegion, Field(discriminator="shape")]


def _altitude_range(cls, v):
    """A dispersed start altitude lies in (0, 20000] m."""
    if v is not None and not (0.0 < v.min and v.max <= 20_000.0):
        raise ValueError("altitudes must be in (0, 20000] m")
    return v


class HandoffDispersion(_Model):
    """Hand-off state: position in a region about the target, altitude, heading.

    ``heading_spread_deg``: heading = reference ± U(spread) + ``heading_offset_deg``, the
    reference being the bearing to the target (``relative_to: "target"``, the paper's
    "heading at the target ± 90°"), the downwind direction or north.
    ``positive_margin_only`` redraws position and heading until the altitude margin of
    Fowler & Rogers Eq. 12 is positive; ``min_terrain_clearance_m`` redraws until the
    hand-off is that high above the terrain under it (and on the grid).
    """

    region: Region | None = None
    altitude_m: Uniform | None = None
    relative_to: Literal["target", "downwind", "north"] = "target"
    heading_offset_deg: float = Field(0.0, ge=-360.0, le=360.0)
    heading_spread_deg: float | None = Field(None, ge=0.0, le=180.0)
    positive_margin_only: bool = False
    min_terrain_clearance_m: float | None = Field(None, ge=0.0, le=5000.0)
    max_tries: int = Field(1000, ge=1, le=1_000_000)

    _altitude = field_validator("altitude_m")(classmethod(_altitude_range))


class ReleaseDispersion(_Model):
    """Release point of a base scenario that starts from ``release`` (docs/release.md):
    position in a region about the base release point, altitude, and the exit heading
    (the base's ± U(``heading_spread_deg``))."""

    region: Region | None = None
    altitude_m: Uniform | None = None
    heading_spread_deg: float | None = Field(None, ge=0.0, le=180.0)

    _altitude = field_validator("altitude_m")(classmethod(_altitude_range))


class WindDispersion(_Model):
    """Mean wind: direction it blows from (deg, may span 0°, e.g. min -20 max 20) and speed,
    absolute (m/s) or as a fraction of the planner model's nominal airspeed V_ss."""

    from_deg: Uniform | None = None
    speed_mps: Uniform | None = None
    speed_fraction_of_airspeed: Uniform | None = None
    gusts: GustSpec | None = None

    @model_validator(mode="after")
    def _checks(self):
        if self.speed_mps is not None and self.speed_fraction_of_airspeed is not None:
            raise ValueError("give at most one of 'speed_mps' or 'speed_fraction_of_airspeed'")
        for name in ("speed_mps", "speed_fraction_of_airspeed"):
            u = getattr(self, name)
            if u is not None and u.min < 0.0:
                raise ValueError(f"{name}: speeds must be >= 0")
        if self.speed_mps is not None and self.speed_mps.max > 60.0:
            raise ValueError("speed_mps: at most 60 m/s")
        if self.speed_fraction_of_airspeed is not None and \
                self.speed_fraction_of_airspeed.max > 5.0:
            raise ValueError("speed_fraction_of_airspeed: at most 5")
        d = self.from_deg
        if d is not None and not (-360.0 <= d.min and d.max <= 720.0 and d.max - d.min <= 360.0):
            raise ValueError("from_deg: the range must lie in [-360, 720] and span <= 360 deg")
        return self


class RangeSchema:
    """JSON Schema of a dispersable setting's field: a number within the declared bounds
    or a :class:`Uniform` range (``Annotated[Uniform, RangeSchema(setting)]``)."""

    _KEYS = {"ge": "minimum", "gt": "exclusiveMinimum", "le": "maximum",
             "lt": "exclusiveMaximum"}

    def __init__(self, st: Setting):
        self.setting = st

    def __get_pydantic_json_schema__(self, core_schema, handler):
        number = {"type": "number", **{self._KEYS[k]: v
                                       for k, v in self.setting.bounds().items()}}
        return {"anyOf": [number, handler(core_schema)]}


@functools.cache
def _scalar(st: Setting) -> TypeAdapter:
    return TypeAdapter(Annotated[float, Field(**st.bounds())])


def _is_range(v) -> bool:
    return isinstance(v, dict) and ("min" in v or "max" in v)


class _SettingsDispersion(_Model):
    """Base of the dispersion blocks derived from declared settings
    (:func:`dispersion_model`): a range is refused for a setting not declared
    dispersable, and each end of a range must be a value the setting may take."""

    _declared: typing.ClassVar[dict] = {}
    _fixed_only: typing.ClassVar[frozenset] = frozenset()
    _refused: typing.ClassVar[frozenset] = frozenset()

    @model_validator(mode="before")
    @classmethod
    def _dispersable(cls, data):
        if isinstance(data, dict):
            for name, v in data.items():
                if name in cls._refused:
                    raise FieldError(name, "not dispersable: set it in the base scenario "
                                     "(docs/settings.md)")
                if name in cls._fixed_only and _is_range(v):
                    raise FieldError(name, "not dispersable: give one value, not a range "
                                     "(docs/settings.md)")
        return data

    @model_validator(mode="after")
    def _ends(self):
        for name, st in self._declared.items():
            u = getattr(self, name, None)
            if not isinstance(u, Uniform):
                continue
            for end in (u.min, u.max):
                try:
                    _scalar(st).validate_python(end)
                except ValidationError as exc:
                    raise FieldError(name, f"{end:g}: {exc.errors()[0]['msg']}") from None
        return self


def dispersion_model(name: str, doc: str, settings, *, values: bool, fixed: bool = True,
                     defaults: dict | None = None, extra: dict | None = None):
    """A campaign dispersion block of declared settings (:mod:`foilpath.declare`).

    Every dispersable setting is a number or a range ``{min, max}`` (a :class:`Uniform`,
    drawn per run).  The others are, with ``fixed``, a single value of their own type
    (a range for them is refused as not dispersable), and without ``fixed`` refused
    altogether (set in the base scenario).  With ``values`` every field takes the
    declared default (or ``defaults[name]``), else None (the base's value).
    """
    defaults = defaults or {}
    fields_, declared, fixed_only, refused = {}, {}, set(), set()
    for st in settings:
        default = defaults.get(st.name, st.default) if values else None
        kw = {**st.bounds(), "description": st.doc}
        if st.disperse:
            declared[st.name] = st
            ann = Annotated[Uniform, RangeSchema(st)]
            if default is not None:
                default = Uniform(min=default, max=default)
            fields_[st.name] = (ann if values else ann | None, Field(default,
                                                                     description=st.doc))
        elif fixed:
            fixed_only.add(st.name)
            ann = Literal[st.choices] if st.choices is not None else st.type
            if st.nullable or not values:
                ann = ann | None
            fields_[st.name] = (ann, Field(default, **kw))
        else:
            refused.add(st.name)
    fields_.update(extra or {})
    model = create_model(name, __base__=_SettingsDispersion, __doc__=doc,
                         __module__=__name__, **fields_)
    model._declared, model._fixed_only, model._refused = (declared, frozenset(fixed_only),
                                                          frozenset(refused))
    return model


EstimatorDispersion = dispersion_model(
    "EstimatorDispersion",
    """Wind estimator of every run; ``noise_fraction`` may be a range (drawn per run).

    ``gnss-ls`` (the least-squares wind from GNSS, docs/sensing.md) takes
    ``fit_window_s``, ``sample_period_s``, ``min_heading_spread_deg``, ``outlier_sigma``,
    ``triangle_window_s`` and ``airspeed_mps`` as in the scenario's ``estimator`` block.""",
    estimator_settings(), values=True,
    extra={"kind": (Literal[tuple(ESTIMATOR_KINDS)], "moving-average")})


def _sensor_dispersion(dc, block: str):
    return dispersion_model(
        f"{block.capitalize()}Dispersion",
        f"Per-run values of the scenario's ``sensors.{block}`` fields: a number, a range "
        "{min, max} (drawn per run) or absent (the base's).", settings_of(dc), values=False)


GnssDispersion = _sensor_dispersion(GnssConfig, "gnss")
BaroDispersion = _sensor_dispersion(BaroConfig, "baro")
HeadingDispersion = _sensor_dispersion(HeadingConfig, "heading")


class SensorsDispersion(_Model):
    """Navigation sensors of every run (docs/sensing.md): ``enabled`` and any sensor
    setting as a number or a range drawn per run (stream ``sensing``).  Each run's
    sensor biases and noise are drawn in the simulator from its own seed."""

    enabled: bool = True
    gnss: GnssDispersion = GnssDispersion()
    baro: BaroDispersion = BaroDispersion()
    heading: HeadingDispersion = HeadingDispersion()


FLARE_DISPERSION_HEIGHT_M = 6.0
"""Flare height of a ``dispersions.flare`` block that gives none, m."""

FlareDispersion = dispersion_model(
    "FlareDispersion",
    "The flare of every run: height (m above the ground) and brake, numbers or ranges.",
    settings_of(FlareSettings), values=True,
    defaults={"height_m": FLARE_DISPERSION_HEIGHT_M})

GuidanceDispersion = dispersion_model(
    "GuidanceDispersion",
    "Per-run values of the base scenario's ``guidance`` settings declared dispersable "
    "(docs/settings.md): a number, a range {min, max} drawn per run (stream "
    "``settings``), or absent (the base's).",
    [dataclasses.replace(st, name=flat) for flat, st in flat_settings()], values=False,
    fixed=False)

PlannerDispersion = dispersion_model(
    "PlannerDispersion",
    "Per-run values of the base scenario's ``planner`` settings declared dispersable "
    "(docs/settings.md): a number, a range {min, max} drawn per run (stream "
    "``settings``), or absent (the base's).",
    settings_of(PlannerConfig), values=False, fixed=False)


ForecastErrorDispersion = dispersion_model(
    "ForecastErrorDispersion",
    "The forecast error of every run (``sim.release.ForecastError``: speed factor, "
    "direction offset, height shift of the layers): numbers or ranges drawn per run.",
    settings_of(ForecastError), values=False)

ReleaseGuidanceDispersion = dispersion_model(
    "ReleaseGuidanceDispersion",
    "Per-run values of the base scenario's ``release_guidance`` settings declared "
    "dispersable (docs/settings.md).", settings_of(ReleaseSettings), values=False,
    fixed=False)


class VehicleDispersion(_Model):
    """Scatter of the **planner's kinematic model** about the base vehicle (relative σ).

    The 6DOF plant stays the base's vehicle, so this models the planner's error about
    the real glide polar: value = nominal × (1 + σ z), z ~ N(0, 1) clipped to
    ±``truncate_sigma``.  (To fly another plant, see ``plant``.)
    """

    v_ss_rel_sigma: float = Field(0.0, ge=0.0, le=0.5)
    v_z_rel_sigma: float = Field(0.0, ge=0.0, le=0.5)
    k_yr_rel_sigma: float = Field(0.0, ge=0.0, le=2.0)
    truncate_sigma: float = Field(3.0, gt=0.0, le=10.0)


PlantDispersion = dispersion_model(
    "PlantDispersion",
    "The vehicle actually flown, per run, where it differs from the base vehicle's "
    "figures: the all-up mass (the same canopy with another payload weight, not "
    "re-tuned) and the polar (the canopy re-synthesised to it), each a number or a range "
    "{min, max} drawn per run (stream ``plant``).  The planner and the MPC keep the "
    "parameters identified from the base's figures (identified once per campaign).",
    [*settings_of(VehicleFigures), *settings_of(PolarFigures)], values=False, fixed=False)


class Dispersions(_Model):
    handoff: HandoffDispersion = HandoffDispersion()
    wind: WindDispersion = WindDispersion()
    estimator: EstimatorDispersion | None = None
    vehicle: VehicleDispersion | None = None
    sensors: SensorsDispersion | None = None
    flare: FlareDispersion | None = None
    guidance: GuidanceDispersion | None = None
    planner: PlannerDispersion | None = None
    plant: PlantDispersion | None = None
    release: ReleaseDispersion | None = None
    forecast_error: ForecastErrorDispersion | None = None
    release_guidance: ReleaseGuidanceDispersion | None = None

    @model_validator(mode="after")
    def _flare_once(self):
        if self.flare is not None and self.guidance is not None:
            for name in ("flare_height_m", "flare_brake"):
                if getattr(self.guidance, name) is not None:
                    raise FieldError(f"guidance.{name}", "give the flare once: in "
                                     "'dispersions.flare' or in 'dispersions.guidance'")
        return self


class Campaign(_Model):
    """A Foilpath Monte Carlo campaign, schema version 1.

    Run k of the campaign draws from ``SeedSequence(seed, spawn_key=(k,))``, i.e.
    ``SeedSequence(seed).spawn(runs)[k]``: it can be re-flown alone from its index
    (:func:`foilpath.campaign.dispersions.make_run_scenario`).
    """

    schema_version: Literal[1] = 1
    name: str = Field("campaign", max_length=200)
    description: str = Field("", max_length=5000)
    base: Scenario
    runs: int = Field(100, ge=1, le=MAX_RUNS)
    seed: int = Field(1, ge=0, le=2**63 - 1)
    guidance: Literal["bezier", "baseline"] | None = None
    profile: Literal["foilpath", "paper"] | None = Field(None, description=(
        "guidance profile of every run (overrides base.guidance.profile; "
        "docs/guidance-profiles.md)"))
    dispersions: Dispersions = Dispersions()

    @field_validator("base", mode="before")
    @classmethod
    def _resolve_base(cls, v, info: ValidationInfo):
        base_dir = (info.context or {}).get("base_dir")
        if isinstance(v, str):
            return _scenario_document(v, base_dir)
        # an inline base: its relative terrain.file is relative to the campaign file
        return resolve_terrain_file(v, base_dir)

    @model_validator(mode="after")
    def _reachable(self):
        """Every drawn hand-off must be able to reach the ground within the time limit;
        the start dispersions fit the base (``handoff`` or ``release``)."""
        d = self.dispersions
        if self.base.release is not None:
            if d.handoff != HandoffDispersion():
                raise FieldError("dispersions.handoff", "the base starts from 'release': "
                                 "disperse it with 'dispersions.release'")
            block, start = "release", self.base.release
            alt = d.release.altitude_m if d.release is not None else None
        else:
            if d.release is not None:
                raise FieldError("dispersions.release", "the base starts from 'handoff', "
                                 "not from a release point")
            block, start, alt = "handoff", self.base.handoff, d.handoff.altitude_m
        top = alt.max if alt is not None else start.altitude_m
        v_z = _slowest_sink_rate(self.base, d.plant)
        limit = self.base.simulation.max_time_s
        if top / v_z > limit:
            where = (f"dispersions.{block}.altitude_m" if alt is not None
                     else f"base.{block}.altitude_m")
            raise FieldError("base.simulation.max_time_s",
                             max_time_message(top, limit, v_z, where + " (max)"))
        return self

    @property
    def method(self) -> str:
        """Guidance method of the runs: ``guidance`` or else the base scenario's."""
        return self.guidance or self.base.guidance.method

    @property
    def guidance_profile(self) -> str:
        """Guidance profile of the runs: ``profile`` or else the base scenario's."""
        return self.profile or self.base.guidance.profile

    def with_overrides(self, runs: int | None = None, seed: int | None = None,
                       guidance: str | None = None, profile: str | None = None) -> Campaign:
        """Copy with another run count, master seed, guidance method or guidance profile
        (validated)."""
        doc = self.to_json()
        if profile is not None:
            doc["profile"] = profile
        if runs is not None:
            doc["runs"] = runs
        if seed is not None:
            doc["seed"] = seed
        if guidance is not None:
            doc["guidance"] = guidance
        return parse_campaign(doc, self.name)

    def to_json(self) -> dict:
        return self.model_dump(mode="json")


def _slowest_sink_rate(base: Scenario, plant) -> float:
    """The lowest sink rate (m/s) a run can descend at: the base vehicle's, scaled to the
    lowest flown mass and polar sink rate a ``dispersions.plant`` block draws."""
    v_z = nominal_sink_rate(base.vehicle)
    if plant is None:
        return v_z
    from ..scenario import PRESETS
    v = base.vehicle
    fig = PRESETS[v] if isinstance(v, str) else v.figures()
    lo = {}
    for name in ("mass_kg", "sink_rate_mps"):
        d = getattr(plant, name)
        if d is not None:
            lo[name] = d.min if isinstance(d, Uniform) else float(d)
    if "sink_rate_mps" in lo:
        v_z = lo["sink_rate_mps"]
    if "mass_kg" in lo:
        v_z *= (lo["mass_kg"] / fig.mass_kg) ** 0.5
    return v_z


def _scenario_document(ref: str, base_dir: str | None) -> dict:
    """Decoded scenario JSON for an embedded name or a file path."""
    candidates = []
    p = Path(ref)
    if base_dir is not None and not p.is_absolute():
        candidates.append(Path(base_dir) / p)
    candidates += [p, SCENARIO_DIR / f"{ref}.json"]
    for c in candidates:
        if c.is_file():
            try:
                doc = read_json_file(c, ScenarioError, "scenario")
            except ScenarioError as exc:
                raise ValueError(f"cannot read scenario {c}: {exc.errors[0][1]}") from None
            # the scenario's relative terrain.file is relative to the scenario's own folder
            return resolve_terrain_file(doc, c.parent)
    names = ", ".join(sorted(q.stem for q in SCENARIO_DIR.glob("*.json")))
    raise ValueError(f"no embedded scenario or file named {ref!r}; embedded: {names}")


def _field_path(loc: tuple) -> str:
    tags = {"square", "rectangle", "disc"}
    return _loc(tuple(p for p in loc if p not in tags))


def parse_campaign(data: Any, source: str = "", base_dir: str | Path | None = None
                   ) -> Campaign:
    """Validate a decoded campaign document.

    Parameters
    ----------
    data : dict
        The decoded JSON.
    source : str
        Name used in error messages (file name).
    base_dir : path, optional
        Directory that a ``base`` scenario path is relative to.

    Raises
    ------
    CampaignError
        With one ``(field path, reason)`` per problem.
    """
    return validate_document(Campaign, data, CampaignError, "campaign", source,
                             context={"base_dir": None if base_dir is None else str(base_dir)},
                             field_path=_field_path, current=SCHEMA_VERSION)


def load_campaign(ref: str | Path) -> Campaign:
    """Read and validate a campaign file, or a preset by name
    (:func:`foilpath.campaign.presets.preset_names`)."""
    from .presets import preset_path

    p = Path(ref)
    if not p.is_file():
        q = preset_path(str(ref))
        if q is not None:
            p = q
    if not p.exists():
        from .presets import preset_names
        raise CampaignError([("(file)", f"no campaign file or preset named {str(ref)!r}; "
                              f"presets: {', '.join(preset_names())}")], str(p))
    data = read_json_file(p, CampaignError, "campaign")
    return parse_campaign(data, str(p), base_dir=p.parent)
