"""The scenario file: Foilpath's shared contract (docs/contracts.md, "Scenario file").

A scenario is JSON with ``schema_version: 2`` (a version-1 file is migrated on read,
:func:`migrate_scenario_document`).  :func:`load_scenario` /
:func:`parse_scenario` validate it (unknown fields, NaN/inf, out-of-range values are
rejected with the field path and the reason) and :func:`build` turns it into the core's
objects (terrain relative to the target's ground, kinematic parameters, planner
configuration) after the terrain-aware checks (target or hand-off off the grid, hand-off
below the ground).

The ``planner``, ``guidance``, ``estimator`` and ``sensors`` blocks are built from the
settings declared on the core's dataclasses (:mod:`foilpath.declare`,
:func:`settings_model`; docs/settings.md lists them).

This module and ``foilpath.io`` are the only places that know about files; the numerical
packages never import them.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import types
import typing
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    ValidationError,
    create_model,
    model_validator,
)

from ..declare import Setting, settings_of
from ..environment.estimator import ESTIMATOR_KINDS
from ..environment.sensors import BaroConfig, GnssConfig, HeadingConfig, SensorConfig
from ..guidance.plan import PlannerConfig
from ..sim.release import ForecastError, ReleasePoint, ReleaseSettings
from ..sim.settings import flat_settings
from ..units import FT
from ..vehicle.parameters import KinematicParams
from ..vehicle.presets import PRESETS, RETIRED
from ..vehicle.reference import REFERENCE_FIT
from ..vehicle.synthesis import PolarFigures, VehicleFigures

SCHEMA_VERSION = 2
"""Version of the scenario contract.  2 (issue 31): the top-level ``vehicle`` is the
vehicle flown (a preset name or its figures); version 1's ``vehicle: {v_ss_mps, ...}``
(the planner's kinematics) is read as ``planner.kinematics``, with a deprecation note."""
SCENARIO_DIR = Path(__file__).resolve().parents[1] / "data" / "scenarios"
MAX_FILE_BYTES = 1_000_000
"""Largest scenario or campaign file read, bytes (checked before the file is read whole)."""


class ScenarioError(ValueError):
    """A scenario failed validation; ``errors`` lists ``(field path, reason)`` pairs."""

    def __init__(self, errors: list[tuple[str, str]], source: str = ""):
        self.errors = errors
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(where + "; ".join(f"{loc}: {msg}" for loc, msg in errors))


class FieldError(ValueError):
    """Raised by a model validator for a problem that belongs to another field: ``path`` is
    that field's dotted path relative to the model (``simulation.max_time_s``)."""

    def __init__(self, path: str, message: str):
        super().__init__(message)
        self.path = path


def _leaf_types(tp) -> set:
    """Leaf types of an annotation (Optional, unions, Annotated, Literal and sequences
    unwrapped; a sequence's leaves are tagged ``("seq", leaves)``)."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        return _leaf_types(typing.get_args(tp)[0])
    if origin in (Union, types.UnionType):
        return set().union(*(_leaf_types(a) for a in typing.get_args(tp)))
    if origin is Literal:
        return {type(a) for a in typing.get_args(tp)}
    if origin in (list, tuple):
        inner = frozenset().union(*(_leaf_types(a) for a in typing.get_args(tp)
                                    if a is not Ellipsis))
        return {("seq", inner)}
    return {tp}


def _json_kind(leaves: set) -> str | None:
    """"number", "boolean", "numbers" (nested sequences of numbers) or None (anything else)."""
    leaves = leaves - {type(None)}
    if leaves and leaves <= {float, int}:
        return "number"
    if leaves == {bool}:
        return "boolean"
    if len(leaves) == 1:
        (leaf,) = leaves
        if isinstance(leaf, tuple) and _json_kind(set(leaf[1])) in ("number", "numbers"):
            return "numbers"
    return None


def _check_json_type(v, kind: str, where: str = "") -> None:
    if v is None:
        return
    where = f"{where}: " if where else ""
    if kind == "number":
        if isinstance(v, bool):
            raise ValueError(f"{where}must be a JSON number, not a boolean ({str(v).lower()})")
        if isinstance(v, str):
            raise ValueError(f"{where}must be a JSON number, not a string ({v[:40]!r})")
    elif kind == "boolean":
        if not isinstance(v, bool):
            raise ValueError(f"{where}must be true or false, not {type(v).__name__} "
                             f"({str(v)[:40]})")
    elif kind == "numbers" and isinstance(v, (list, tuple)):
        for i, item in enumerate(v):
            sub = "numbers" if isinstance(item, (list, tuple)) else "number"
            _check_json_type(item, sub, f"{where.rstrip(': ')}[{i}]")


class _Model(BaseModel):
    """Base of the file contracts: unknown fields, NaN/inf refused; numbers are JSON
    numbers only and booleans JSON booleans only (``true`` is not 1, ``"10"`` is not 10)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _json_types(cls, data):
        if not isinstance(data, dict):
            return data
        kinds = cls.__dict__.get("_json_kinds_cache")
        if kinds is None:
            kinds = {name: k for name, f in cls.model_fields.items()
                     if (k := _json_kind(_leaf_types(f.annotation))) is not None}
            cls._json_kinds_cache = kinds
        for name, kind in kinds.items():
            if name in data:
                try:
                    _check_json_type(data[name], kind)
                except ValueError as exc:
                    raise FieldError(name, str(exc)) from None
        return data


Angle = Annotated[float, Field(ge=0.0, lt=360.0)]


class ReferencePoint(_Model):
    """WGS84 latitude/longitude (deg) that becomes the local origin (north 0, east 0)."""

    lat_deg: float = Field(ge=-90.0, le=90.0)
    lon_deg: float = Field(ge=-180.0, le=180.0)


class CropSpec(_Model):
    """Local rectangle (m about the reference point) of the DEM to read."""

    north_min_m: float = Field(ge=-1e6, le=1e6)
    north_max_m: float = Field(ge=-1e6, le=1e6)
    east_min_m: float = Field(ge=-1e6, le=1e6)
    east_max_m: float = Field(ge=-1e6, le=1e6)

    @model_validator(mode="after")
    def _ordered(self):
        if self.north_max_m <= self.north_min_m:
            raise FieldError("north_max_m", "must be above north_min_m")
        if self.east_max_m <= self.east_min_m:
            raise FieldError("east_max_m", "must be above east_min_m")
        return self


class TerrainSpec(_Model):
    """Terrain: a built-in name or a DEM file (GeoTIFF, DTED, SRTM .hgt[.zip], NPZ).

    A relative ``file`` is resolved from the folder of the scenario file that names it
    (:func:`load_scenario`).  ``reference`` (the lat/lon that becomes the local origin;
    default: the raster's centre; NPZ files are already local), ``crop`` (the local
    rectangle to read, m about the reference; default: the largest local rectangle inside
    the raster) and ``fill_voids`` apply to files only.
    """

    builtin: str | None = None
    file: str | None = Field(None, min_length=1, max_length=4096)
    reference: ReferencePoint | None = None
    crop: CropSpec | None = None
    fill_voids: Literal["interpolate", "refuse"] | None = None

    @model_validator(mode="after")
    def _one(self):
        if (self.builtin is None) == (self.file is None):
            raise ValueError("give exactly one of 'builtin' or 'file'")
        if self.builtin is not None:
            for name in ("reference", "crop", "fill_voids"):
                if getattr(self, name) is not None:
                    raise FieldError(name, "applies to a terrain file only, not a built-in")
        return self

    def load_options(self) -> dict:
        """The :func:`foilpath.io.terrains.load_terrain` spec of this block."""
        if self.builtin is not None:
            return {"builtin": self.builtin}
        spec: dict = {"file": self.file}
        if self.reference is not None:
            spec["ref_lat"] = self.reference.lat_deg
            spec["ref_lon"] = self.reference.lon_deg
        if self.crop is not None:
            c = self.crop
            spec["crop"] = (c.north_min_m, c.north_max_m, c.east_min_m, c.east_max_m)
        if self.fill_voids is not None:
            spec["fill_voids"] = self.fill_voids
        return spec


class Point(_Model):
    north_m: float = Field(0.0, ge=-1e6, le=1e6)
    east_m: float = Field(0.0, ge=-1e6, le=1e6)


class Handoff(_Model):
    """State at hand-off to terminal guidance; altitude above the target's ground."""

    north_m: float = Field(ge=-1e6, le=1e6)
    east_m: float = Field(ge=-1e6, le=1e6)
    altitude_m: float = Field(gt=0.0, le=20_000.0)
    heading_deg: Angle


class ReleaseSpec(_Model):
    """The release point (``sim.release.ReleasePoint``): where the load leaves the
    aircraft, altitude above the target's ground, the aircraft's track and true airspeed,
    and the canopy's opening time (docs/release.md)."""

    north_m: float = Field(ge=-1e6, le=1e6)
    east_m: float = Field(ge=-1e6, le=1e6)
    altitude_m: float = Field(gt=0.0, le=20_000.0)
    heading_deg: Angle
    aircraft_speed_mps: float = Field(65.0, gt=0.0, le=300.0)
    opening_time_s: float = Field(4.0, ge=0.0, le=60.0)

    def core(self) -> ReleasePoint:
        return ReleasePoint(self.north_m, self.east_m, self.altitude_m,
                            math.radians(self.heading_deg), self.aircraft_speed_mps,
                            self.opening_time_s)


class GustSpec(_Model):
    """Gusts: ``none``; ``dryden`` (MIL-F-8785C or MIL-HDBK-1797 low-altitude forms);
    ``paper`` (σ in magnitude and direction about the mean wind, Fowler & Rogers Sec. IV.B).

    Dryden's intensity is set by W20, the wind speed at 20 ft: ``w20_mps`` if given, else
    the named ``intensity`` (light / moderate / severe = the standard's 15 / 30 / 45 kt),
    else (``"from-wind"``, the default) the scenario's own mean wind at 20 ft (6.1 m)
    above the target's ground, so the turbulence belongs to the wind that is flown."""

    model: Literal["none", "dryden", "paper"] = "none"
    form: Literal["MIL-F-8785C", "MIL-HDBK-1797"] = "MIL-F-8785C"
    intensity: Literal["light", "moderate", "severe", "from-wind"] | None = None
    w20_mps: float | None = Field(None, ge=0.0, le=60.0)
    sigma_speed_mps: float = Field(4 * FT, ge=0.0, le=20.0)
    sigma_direction_deg: float = Field(30.0, ge=0.0, le=180.0)
    correlation_time_s: Annotated[float, Field(gt=0.0, le=600.0)] | Literal["dryden"] = Field(
        8.0, description="paper gusts' correlation time, s, or \"dryden\": the low-altitude "
        "Dryden times L_u(h)/V, L_v(h)/V at the height above the local ground")


class ProfileSpec(_Model):
    """Mean-wind altitude profile: power law about a reference height, layers, or winds
    aloft from a ``file`` (``format`` ``wyoming``, ``csv`` or ``grib2``; ``time`` picks a
    GRIB2 forecast time; a relative path is resolved from the scenario's folder;
    docs/release.md).  With a file, ``speed_mps``/``from_deg`` of the block are unused."""

    kind: Literal["uniform", "power-law", "layers", "file"] = "uniform"
    reference_altitude_m: float = Field(10.0, gt=0.0)
    exponent: float = Field(1.0 / 7.0, ge=0.0, le=1.0)
    layers: list[tuple[float, float, float]] | None = Field(
        None, description="(altitude_m, speed_mps, from_deg) rows, increasing altitude")
    file: str | None = Field(None, min_length=1, max_length=4096)
    format: Literal["wyoming", "csv", "grib2"] | None = None
    time: str | None = Field(None, max_length=64, description="ISO 8601 time of a GRIB2 "
                             "profile (the forecast time nearest it)")

    @model_validator(mode="after")
    def _file(self):
        if self.kind == "file":
            if self.file is None or self.format is None:
                raise FieldError("file", "a file profile needs 'file' and 'format'")
        elif self.file is not None or self.format is not None or self.time is not None:
            raise FieldError("file", "'file', 'format' and 'time' belong to kind 'file'")
        return self


class WindSpec(_Model):
    speed_mps: float = Field(0.0, ge=0.0, le=60.0)
    from_deg: Angle = 0.0
    gusts: GustSpec = GustSpec()
    profile: ProfileSpec = ProfileSpec()


class VehicleSpec(_Model):
    """Overrides of the **planner's kinematic model** (Eqs. 6-7) about the values
    identified from the vehicle flown (``planner.kinematics``).

    These change what the planner believes, not how the parafoil flies (a planner wrong
    about its vehicle).  Version-1 files spelled them as the top-level ``vehicle``
    object; such a file is read with them moved here (:func:`migrate_scenario_document`).
    """

    v_ss_mps: float | None = Field(None, gt=0.5, le=100.0)
    v_z_mps: float | None = Field(None, gt=0.1, le=50.0)
    k_yr_m_per_rad: float | None = Field(None, ge=0.0, le=100.0)
    yaw_rate_max_rad_s: float | None = Field(None, gt=0.01, le=5.0)
    turn_polar: tuple[float, float, float, float] | None = None


OLD_VEHICLE_KEYS = frozenset(VehicleSpec.model_fields)
"""Keys of version 1's top-level ``vehicle`` object (now ``planner.kinematics``)."""


def _annotation(st: Setting):
    """The pydantic annotation of a declared setting (choices become a Literal)."""
    tp = Literal[st.choices] if st.choices is not None else st.type
    return tp | None if st.nullable else tp


def settings_model(name: str, doc: str, settings, *, overrides: bool, base=None,
                   extra: dict | None = None):
    """A file-contract model of declared settings (:mod:`foilpath.declare`).

    Each setting becomes a field of the same name, type, bounds and description.  With
    ``overrides`` (the ``planner`` and ``guidance`` blocks) a field is optional and null
    (the guidance profile's or the dataclass's default applies), unless the declaration
    is ``explicit``; without, it takes the declared default.  ``extra``: further fields
    (``name: (annotation, FieldInfo)``) after the settings.
    """
    fields_ = {}
    for st in settings:
        ann, kw = _annotation(st), {**st.bounds(), "description": st.doc}
        if overrides and not st.explicit:
            fields_[st.name] = (ann | None, Field(None, **kw))
        else:
            fields_[st.name] = (ann, Field(st.default, **kw))
    fields_.update(extra or {})
    return create_model(name, __base__=base or _Model, __doc__=doc, __module__=__name__,
                        **fields_)


def _required(settings, names) -> list:
    """``settings`` with those in ``names`` made required (no default)."""
    return [dataclasses.replace(st, default=...) if st.name in names else st
            for st in settings]


PolarSpec = settings_model(
    "PolarSpec", "A canopy's published glide and turn "
    "(:class:`foilpath.vehicle.synthesis.PolarFigures`).",
    _required(settings_of(PolarFigures),
              {"airspeed_mps", "sink_rate_mps", "max_yaw_rate_rad_s"}), overrides=False)

FlownSpec = settings_model(
    "FlownSpec",
    """The vehicle actually flown, where it differs from its figures (what a campaign's
    ``dispersions.plant`` draws): another all-up mass (the same canopy with another
    payload weight, not re-tuned) or another polar (the canopy re-synthesised).  The
    planner and the MPC keep the parameters identified from the figures.""",
    [st for st in (*settings_of(VehicleFigures), *settings_of(PolarFigures)) if st.disperse],
    overrides=True)


class _FiguresModel(_Model):
    def figures(self) -> VehicleFigures:
        """The core :class:`~foilpath.vehicle.synthesis.VehicleFigures` of this block."""
        pol = PolarFigures(**self.polar.model_dump())
        own = {st.name: getattr(self, st.name) for st in settings_of(VehicleFigures)}
        return VehicleFigures(polar=pol, **own, name=self.name or "figures")

    @model_validator(mode="after")
    def _plausible(self):
        try:
            self.figures()
        except ValueError as exc:
            raise ValueError(str(exc)) from None
        return self


VehicleFiguresSpec = settings_model(
    "VehicleFiguresSpec",
    """A vehicle from its published figures (docs/vehicle.md §6): the 6DOF plant is
    synthesised and tuned to match its trim and full-brake turn, and the planner's and
    the MPC's parameters are identified from that plant.""",
    _required(settings_of(VehicleFigures), {"mass_kg", "canopy_area_m2"}), overrides=False,
    base=_FiguresModel,
    extra={"polar": (PolarSpec, Field(...)),
           "name": (str, Field("", max_length=200)),
           "flown": (FlownSpec | None, Field(None, description=FlownSpec.__doc__))})

VehiclePreset = Literal[tuple(PRESETS)]

VehicleField = Annotated[
    Annotated[VehiclePreset, Tag("preset")] | Annotated[VehicleFiguresSpec, Tag("figures")],
    Discriminator(lambda v: "preset" if isinstance(v, str) else "figures")]
"""The scenario's ``vehicle``: a preset name, or an object of figures."""


PlannerSpec = settings_model(
    "PlannerSpec", "Overrides of :class:`foilpath.guidance.plan.PlannerConfig` (same names).",
    settings_of(PlannerConfig), overrides=True,
    extra={"kinematics": (VehicleSpec | None, Field(
        None, description="overrides of the planner's kinematic model (the values "
                          "identified from the vehicle flown; the plant is not changed)"))})

GuidanceSpec = settings_model(
    "GuidanceSpec",
    """Overrides of :class:`foilpath.sim.closed_loop.GuidanceSettings` (same names;
    Fowler & Rogers Eqs. 13-14, Sec. III).  A field left out (None) takes the dataclass's
    default, so the two cannot drift apart.  ``method`` and ``mpc_horizon_s`` keep
    explicit defaults (the campaign code and the service read them from the spec); a
    test asserts they equal the dataclass's.""",
    [dataclasses.replace(st, name=flat) for flat, st in flat_settings()],
    overrides=True)


class _EstimatorModel(_Model):
    def core_spec(self) -> dict:
        """The ``environment.estimator.make_estimator`` dict of this block (the kind's
        own keys only)."""
        params = ESTIMATOR_KINDS[self.kind]
        own = () if params is None else dataclasses.fields(params)
        return {"kind": self.kind, **{f.name: getattr(self, f.name) for f in own}}


def estimator_settings() -> tuple:
    """The declared settings of every estimator kind (:data:`ESTIMATOR_KINDS`), in the
    kinds' order; a name two kinds share must be declared alike."""
    out: dict = {}
    for params in ESTIMATOR_KINDS.values():
        for st in settings_of(params) if params is not None else ():
            if out.setdefault(st.name, st) != st:
                raise TypeError(f"estimator setting {st.name!r} is declared twice, unalike")
    return tuple(out.values())


EstimatorSpec = settings_model(
    "EstimatorSpec",
    """Wind estimator: ``true`` (guidance sees the true wind), the paper's moving average
    (``window_s``, ``noise_fraction``) or ``gnss-ls``, the least-squares wind from the
    GNSS ground velocity over a window of headings (Cho et al. 2011; ``fit_window_s``,
    ``sample_period_s``, ``min_heading_spread_deg``, ``outlier_sigma``,
    ``airspeed_mps``: null = the planner's V_ss; docs/sensing.md).""",
    (Setting("kind", str, False, "true", choices=tuple(ESTIMATOR_KINDS)),
     *estimator_settings()), overrides=False, base=_EstimatorModel)

GnssSpec = settings_model(
    "GnssSpec", "GNSS receiver (``environment.sensors.GnssConfig``; defaults: docs/sensing.md).",
    settings_of(GnssConfig), overrides=False)
BaroSpec = settings_model(
    "BaroSpec", "Barometric altimeter (``environment.sensors.BaroConfig``).",
    settings_of(BaroConfig), overrides=False)
HeadingSpec = settings_model(
    "HeadingSpec", "Heading source (``environment.sensors.HeadingConfig``).",
    settings_of(HeadingConfig), overrides=False)
SensorsSpec = settings_model(
    "SensorsSpec",
    "Navigation sensors; ``enabled: false`` (default): the guidance reads the true state.",
    settings_of(SensorConfig), overrides=False,
    extra={"gnss": (GnssSpec, GnssSpec()), "baro": (BaroSpec, BaroSpec()),
           "heading": (HeadingSpec, HeadingSpec())})


ReleaseGuidanceSpec = settings_model(
    "ReleaseGuidanceSpec",
    "The release phases (``sim.release.ReleaseSettings``; docs/release.md): deployment "
    "model, decision and try altitudes, the energy-management pattern.",
    settings_of(ReleaseSettings), overrides=False)

ForecastErrorSpec = settings_model(
    "ForecastErrorSpec",
    "How the forecast differs from its base (``sim.release.ForecastError``): the base is "
    "``forecast`` if given, else ``wind``.",
    settings_of(ForecastError), overrides=False)


class SimulationSpec(_Model):
    seed: int = Field(1, ge=0, le=2**63 - 1)
    dt_s: float = Field(0.02, gt=0.0, le=0.2)
    max_time_s: float = Field(600.0, gt=0.0, le=7200.0)


class Scenario(_Model):
    """A Foilpath scenario, schema version 2 (version 1 is migrated on read).

    Besides the per-field checks: the hand-off must be reachable within the simulation's
    time limit (the vehicle's sink rate times ``simulation.max_time_s`` at least the
    hand-off altitude).
    """

    schema_version: Literal[1, 2] = Field(SCHEMA_VERSION, description=(
        "2; a version-1 file is read as version 2 (its top-level 'vehicle' object, the "
        "planner's kinematics then, moved to planner.kinematics)"))
    name: str = Field("unnamed", max_length=200)
    description: str = Field("", max_length=5000)
    terrain: TerrainSpec = TerrainSpec(builtin="flat")
    target: Point = Point()
    handoff: Handoff | None = None
    release: ReleaseSpec | None = None
    wind: WindSpec = WindSpec()
    forecast: WindSpec | None = Field(None, description=(
        "the wind the release guidance believes (same shape as wind; gusts ignored); "
        "default: the mean profile of wind"))
    forecast_error: ForecastErrorSpec = ForecastErrorSpec()
    release_guidance: ReleaseGuidanceSpec = ReleaseGuidanceSpec()
    vehicle: VehicleField = Field("reference", description=(
        "the vehicle flown: a preset name (" + ", ".join(PRESETS) + ") or its figures"))
    planner: PlannerSpec = PlannerSpec()
    guidance: GuidanceSpec = GuidanceSpec()
    estimator: EstimatorSpec = EstimatorSpec()
    sensors: SensorsSpec = SensorsSpec()
    simulation: SimulationSpec = SimulationSpec()

    _source: str = PrivateAttr("")
    _notes: tuple = PrivateAttr(())

    @model_validator(mode="wrap")
    @classmethod
    def _migrate(cls, data, handler):
        data, notes = migrate_scenario_document(data)
        sc = handler(data)
        if notes:
            sc._notes = tuple(notes)
        return sc

    @model_validator(mode="after")
    def _consistent(self):
        if (self.handoff is None) == (self.release is None):
            raise FieldError("handoff", "give exactly one of 'handoff' (terminal guidance "
                             "from there) or 'release' (the whole drop from the release "
                             "point)")
        v_z = nominal_sink_rate(self.vehicle)
        start, name = ((self.handoff, "handoff") if self.handoff is not None
                       else (self.release, "release"))
        need = start.altitude_m / v_z
        if need > self.simulation.max_time_s:
            raise FieldError("simulation.max_time_s", max_time_message(
                start.altitude_m, self.simulation.max_time_s, v_z, f"{name}.altitude_m"))
        return self

    @property
    def notes(self) -> tuple:
        """What reading the file changed (a version-1 spelling migrated), one line each."""
        return self._notes

    @property
    def start(self):
        """The block the flight starts from: ``handoff`` or ``release``."""
        return self.handoff if self.handoff is not None else self.release

    @property
    def source(self) -> str:
        """The file this scenario was read from ('' when parsed from data)."""
        return self._source

    def to_json(self) -> dict:
        return self.model_dump(mode="json")


def migrate_scenario_document(data: Any) -> tuple[Any, list[str]]:
    """A decoded scenario in the current contract (version 2), and notes on what changed.

    Version 1 (``schema_version: 1``, or no version with version 1's ``vehicle``
    spelling): the top-level ``vehicle: {v_ss_mps, v_z_mps, k_yr_m_per_rad,
    yaw_rate_max_rad_s, turn_polar}`` was the planner's kinematic model; it becomes
    ``planner.kinematics`` (and ``vehicle`` the reference vehicle), with a deprecation
    note.  Nothing else differs between the versions.  In either version a retired
    preset name (``uav-10kg``, ``cargo-900kg``: :data:`foilpath.vehicle.presets.RETIRED`)
    becomes that name's figures object, with a deprecation note.  Anything that is not a
    dict, or has a version this cannot read, is returned unchanged (the validation
    reports it).

    Raises
    ------
    FieldError
        Version 1 giving the planner's kinematics twice (``vehicle`` and
        ``planner.kinematics``), or version 2 using version 1's spelling.
    """
    if not isinstance(data, dict):
        return data, []
    data, retired = _retired_preset(data)
    out, notes = _migrate_version(data)
    return out, notes + retired


def _retired_preset(data: dict) -> tuple[dict, list[str]]:
    """A scenario naming a retired preset (:data:`foilpath.vehicle.presets.RETIRED`, the
    presets whose figures were estimated) with that name's figures object instead."""
    v = data.get("vehicle")
    if not isinstance(v, str) or v not in RETIRED:
        return data, []
    fig = RETIRED[v]
    return {**data, "vehicle": {**fig.to_json(), "name": fig.name}}, [
        f"deprecated: vehicle preset {v!r} is retired (its figures were estimated, no "
        "public source gives them); read as its figures object, which flies the same; "
        "write the figures or a sourced preset (GET /v1/vehicles)"]


def _migrate_version(data: dict) -> tuple[Any, list[str]]:
    version = data.get("schema_version")
    v = data.get("vehicle")
    old = isinstance(v, dict) and set(v) <= OLD_VEHICLE_KEYS
    if version == SCHEMA_VERSION and old and v:
        raise FieldError("vehicle", f"{', '.join(sorted(v))}: the planner's kinematics are "
                         "'planner.kinematics' in schema_version 2 (the top-level 'vehicle' "
                         "is the vehicle flown: a preset name or its figures)")
    if not (version == 1 and not isinstance(version, bool)) and not (version is None and old):
        return data, []
    out = {**data, "schema_version": SCHEMA_VERSION}
    if not old:
        return out, []
    planner = data.get("planner")
    planner = planner if isinstance(planner, dict) else {}
    if planner.get("kinematics") is not None:
        raise FieldError("vehicle", "give the planner's kinematics once: 'vehicle' is the "
                         "older spelling of 'planner.kinematics'")
    out["planner"] = {**planner, "kinematics": v}
    out["vehicle"] = "reference"
    return out, ["deprecated: 'vehicle': {...} with the planner's kinematics is schema_version "
                 "1's spelling of 'planner.kinematics' (read as that; the plant flies the "
                 "reference vehicle); write 'planner.kinematics' and schema_version 2"]


def nominal_sink_rate(vehicle) -> float:
    """The sink rate (m/s) a scenario's ``vehicle`` descends at, from its figures (no
    synthesis): the reference's identified V_z, a preset's or the figures' polar, or the
    flown vehicle's (a flown mass m' changes it by √(m'/m))."""
    if isinstance(vehicle, str):
        if vehicle == "reference":
            return reference_kinematics().v_z_mps
        return PRESETS[vehicle].polar.sink_rate_mps
    v_z = vehicle.polar.sink_rate_mps
    fl = vehicle.flown
    if fl is not None:
        if fl.sink_rate_mps is not None:
            v_z = fl.sink_rate_mps
        if fl.mass_kg is not None:
            v_z *= math.sqrt(fl.mass_kg / vehicle.mass_kg)
    return v_z


def max_time_message(altitude_m: float, max_time_s: float, v_z_mps: float, field: str) -> str:
    """Why a hand-off altitude cannot reach the ground within ``max_time_s``."""
    need = altitude_m / v_z_mps
    return (f"{max_time_s:g} s is too short for {field} {altitude_m:g} m: descending at the "
            f"vehicle's {v_z_mps:.2f} m/s takes at least {need:.0f} s; raise "
            f"simulation.max_time_s to {math.ceil(need * 1.2):.0f} s or more (limit 7200 s) "
            "or lower the hand-off")


LOC_TAGS = frozenset({"VehicleSpec", "literal['reference']", "preset", "figures"})
"""Names pydantic puts into an error's location for the vehicle union (model names and
tags), not fields of the file: left out of the field path an error names."""


def _loc(loc: tuple) -> str:
    parts = []
    for p in loc:
        if isinstance(p, int):
            parts.append(f"[{p}]")
        elif p in LOC_TAGS or str(p).startswith("function-"):
            continue
        else:
            parts.append(("." if parts else "") + str(p))
    return "".join(parts) or "(root)"


def validate_document(model, data: Any, error_cls: type, kind: str, source: str = "",
                      context: dict | None = None, field_path=None,
                      current: int = SCHEMA_VERSION):
    """Validate a decoded, versioned JSON document against a pydantic ``model``.

    The one place that turns the file contracts' problems into ``(field path, reason)``
    pairs: not an object, a ``schema_version`` newer than this Foilpath (refused) or below
    1, unknown fields, out-of-range or non-finite values.  Used by scenarios and campaigns
    (``current``: the newest version of ``model``'s contract).

    Raises
    ------
    error_cls
        A :class:`ScenarioError` (or subclass) listing every problem.
    """
    if not isinstance(data, dict):
        raise error_cls([("(root)", f"a {kind} must be a JSON object")], source)
    version = data.get("schema_version", current)
    if isinstance(version, int) and not isinstance(version, bool):
        if version > current:
            raise error_cls([("schema_version", f"version {version} is newer than this "
                              f"Foilpath understands ({current}); upgrade Foilpath")],
                            source)
        if version < 1:
            raise error_cls([("schema_version", "must be >= 1")], source)
    path_of = field_path or _loc
    try:
        return model.model_validate(data, context=context)
    except RecursionError:
        raise error_cls([("(root)", "nested too deeply")], source) from None
    except ValidationError as exc:
        errs = []
        for e in exc.errors():
            msg = e["msg"]
            loc = path_of(e["loc"])
            inner = (e.get("ctx") or {}).get("error")
            if e["type"] == "extra_forbidden":
                msg = "unknown field"
            elif msg.startswith("Value error, "):
                msg = msg[len("Value error, "):]
            if isinstance(inner, FieldError):
                loc = inner.path if loc == "(root)" else f"{loc}.{inner.path}"
            errs.append((loc, msg))
        raise error_cls(errs, source) from None


def read_json_file(path: str | Path, error_cls: type = None, kind: str = "scenario",
                   max_bytes: int = MAX_FILE_BYTES):
    """Decode a JSON contract file, refusing what cannot be one with a one-line reason.

    The size is checked before the file is read whole (at most ``max_bytes`` + 1 bytes are
    ever read); the text may be UTF-8 (with or without BOM), UTF-16 or UTF-32 (found from
    its BOM or its first bytes, RFC 8259 / ``json.detect_encoding``).

    Raises
    ------
    error_cls
        ``(file)``: unreadable, too large, not text, not JSON, nested too deeply.
    """
    error_cls = error_cls or ScenarioError
    p = Path(path)
    src = str(p)

    def fail(msg):
        return error_cls([("(file)", msg)], src)

    try:
        with open(p, "rb") as fh:
            size = os.fstat(fh.fileno()).st_size
            if size > max_bytes:
                raise fail(f"{size:,} bytes is over the {max_bytes:,}-byte limit of a {kind} "
                           "file")
            raw = fh.read(max_bytes + 1)
    except OSError as exc:
        raise fail(f"cannot read {p}: {exc.strerror or exc}") from None
    if len(raw) > max_bytes:
        raise fail(f"over the {max_bytes:,}-byte limit of a {kind} file")
    try:
        text = raw.decode(json.detect_encoding(raw))
    except UnicodeDecodeError as exc:
        raise fail(f"not UTF-8, UTF-16 or UTF-32 text ({exc.encoding}: {exc.reason} at byte "
                   f"{exc.start})") from None
    if text.startswith("\ufeff"):
        text = text[1:]
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise fail(f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") \
            from None
    except RecursionError:
        raise fail("not a usable JSON document: nested too deeply") from None
    except ValueError as exc:  # e.g. an integer literal beyond Python's digit limit
        raise fail(f"not a usable JSON document: {exc}") from None


def resolve_terrain_file(doc: Any, base_dir: str | Path | None) -> Any:
    """``doc`` (a decoded scenario) with a relative ``terrain.file`` (and a relative
    winds-aloft ``wind.profile.file`` / ``forecast.profile.file``) made relative to
    ``base_dir`` (the folder of the file that names it); anything else unchanged."""
    if base_dir is None or not isinstance(doc, dict):
        return doc
    for block in ("wind", "forecast"):
        w = doc.get(block)
        prof = w.get("profile") if isinstance(w, dict) else None
        f = prof.get("file") if isinstance(prof, dict) else None
        if isinstance(f, str) and f and not Path(f).is_absolute():
            doc = {**doc, block: {**w, "profile": {**prof, "file": str(Path(base_dir) / f)}}}
    terrain = doc.get("terrain")
    if not isinstance(terrain, dict) or not isinstance(terrain.get("file"), str):
        return doc
    f = terrain["file"]
    if not f or Path(f).is_absolute() or f.startswith("/vsi"):
        return doc
    return {**doc, "terrain": {**terrain, "file": str(Path(base_dir) / f)}}


def parse_scenario(data: Any, source: str = "", base_dir: str | Path | None = None
                   ) -> Scenario:
    """Validate a decoded scenario document.

    Parameters
    ----------
    data : dict
        The decoded JSON.
    source : str
        The file it came from (named in error messages and by :attr:`Scenario.source`).
    base_dir : path, optional
        Folder a relative ``terrain.file`` is resolved from (the scenario file's folder).

    Raises
    ------
    ScenarioError
        With one ``(field path, reason)`` per problem.
    """
    sc = validate_document(Scenario, resolve_terrain_file(data, base_dir), ScenarioError,
                           "scenario", source)
    sc._source = source
    return sc


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (or an embedded scenario by name).

    A relative ``terrain.file`` is resolved from the scenario file's folder, so a scenario
    and its DEM travel together.  Files over :data:`MAX_FILE_BYTES` are refused unread.
    """
    p = Path(path)
    if not p.exists() and (SCENARIO_DIR / f"{path}.json").exists():
        p = SCENARIO_DIR / f"{path}.json"
    return parse_scenario(read_json_file(p, ScenarioError, "scenario"), str(p),
                          base_dir=p.parent)


def embedded_scenarios() -> list[str]:
    """Names of the scenarios shipped with Foilpath."""
    return sorted(q.stem for q in SCENARIO_DIR.glob("*.json"))


def reference_kinematics() -> KinematicParams:
    """Kinematic parameters of the reference vehicle (identified from its 6DOF model)."""
    return REFERENCE_FIT.kinematic
