"""The scenario file: Foilpath's shared contract (docs/contracts.md, "Scenario file").

A scenario is JSON with ``schema_version: 1``.  :func:`load_scenario` /
:func:`parse_scenario` validate it (unknown fields, NaN/inf, out-of-range values are
rejected with the field path and the reason) and :func:`build` turns it into the core's
objects (terrain relative to the target's ground, kinematic parameters, planner
configuration) after the terrain-aware checks (target or hand-off off the grid, hand-off
below the ground).

This module and ``foilpath.io`` are the only places that know about files; the numerical
packages never import them.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .environment.terrain import Heightfield
from .environment.wind import LayeredProfile, PowerLawProfile, SteadyWind, gust_config_from_spec
from .guidance.plan import GuidanceState, PlannerConfig
from .sim.closed_loop import FlightSetup, GuidanceSettings
from .vehicle.parameters import KinematicParams
from .vehicle.reference import REFERENCE_FIT

SCHEMA_VERSION = 1
SCENARIO_DIR = Path(__file__).resolve().parent / "data" / "scenarios"


class ScenarioError(ValueError):
    """A scenario failed validation; ``errors`` lists ``(field path, reason)`` pairs."""

    def __init__(self, errors: list[tuple[str, str]], source: str = ""):
        self.errors = errors
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(where + "; ".join(f"{loc}: {msg}" for loc, msg in errors))


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


Angle = Annotated[float, Field(ge=0.0, lt=360.0)]


class TerrainSpec(_Model):
    """Terrain: a built-in name or a DEM file (GeoTIFF, DTED, SRTM .hgt[.zip], NPZ)."""

    builtin: str | None = None
    file: str | None = None

    @model_validator(mode="after")
    def _one(self):
        if (self.builtin is None) == (self.file is None):
            raise ValueError("give exactly one of 'builtin' or 'file'")
        return self


class Point(_Model):
    north_m: float = Field(0.0, ge=-1e6, le=1e6)
    east_m: float = Field(0.0, ge=-1e6, le=1e6)


class Handoff(_Model):
    """State at hand-off to terminal guidance; altitude above the target's ground."""

    north_m: float = Field(ge=-1e6, le=1e6)
    east_m: float = Field(ge=-1e6, le=1e6)
    altitude_m: float = Field(gt=0.0, le=20_000.0)
    heading_deg: Angle


class GustSpec(_Model):
    """Gusts: ``none``; ``dryden`` (MIL-F-8785C or MIL-HDBK-1797 low-altitude forms);
    ``paper`` (σ in magnitude and direction about the mean wind, Fowler & Rogers Sec. IV.B)."""

    model: Literal["none", "dryden", "paper"] = "none"
    form: Literal["MIL-F-8785C", "MIL-HDBK-1797"] = "MIL-F-8785C"
    intensity: Literal["light", "moderate", "severe"] | None = None
    w20_mps: float | None = Field(None, ge=0.0, le=60.0)
    sigma_speed_mps: float = Field(4 * 0.3048, ge=0.0, le=20.0)
    sigma_direction_deg: float = Field(30.0, ge=0.0, le=180.0)
    correlation_time_s: float = Field(8.0, gt=0.0, le=600.0)


class ProfileSpec(_Model):
    """Mean-wind altitude profile: power law about a reference height, or layers."""

    kind: Literal["uniform", "power-law", "layers"] = "uniform"
    reference_altitude_m: float = Field(10.0, gt=0.0)
    exponent: float = Field(1.0 / 7.0, ge=0.0, le=1.0)
    layers: list[tuple[float, float, float]] | None = Field(
        None, description="(altitude_m, speed_mps, from_deg) rows, increasing altitude")


class WindSpec(_Model):
    speed_mps: float = Field(0.0, ge=0.0, le=60.0)
    from_deg: Angle = 0.0
    gusts: GustSpec = GustSpec()
    profile: ProfileSpec = ProfileSpec()


class VehicleSpec(_Model):
    """Kinematic overrides of the reference vehicle (planner model, Eqs. 6-7)."""

    v_ss_mps: float | None = Field(None, gt=0.5, le=100.0)
    v_z_mps: float | None = Field(None, gt=0.1, le=50.0)
    k_yr_m_per_rad: float | None = Field(None, ge=0.0, le=100.0)
    yaw_rate_max_rad_s: float | None = Field(None, gt=0.01, le=5.0)


class PlannerSpec(_Model):
    """Overrides of :class:`foilpath.guidance.plan.PlannerConfig` (same names)."""

    n_per_curve: int | None = Field(None, ge=5, le=500)
    fap_distance_m: float | None = Field(None, ge=0.0, le=2000.0)
    z_r_m: float | None = Field(None, gt=0.0, le=100.0)
    k_m: float | None = Field(None, ge=0.0, le=10.0)
    k_cp: float | None = Field(None, ge=0.0, le=10.0)
    ftol_rel: float | None = Field(None, gt=0.0, lt=1.0)
    ftol_abs_m: float | None = Field(None, ge=0.0, le=100.0)
    max_evals: int | None = Field(None, ge=10, le=100_000)
    max_total_evals: int | None = Field(None, ge=10, le=1_000_000)
    attempt_time_cap_s: float | None = Field(None, gt=0.0, le=60.0)
    total_time_cap_s: float | None = Field(None, gt=0.0, le=300.0)
    clearance_buffer_m: float | None = Field(None, ge=0.0, le=500.0)
    circle_radius_m: float | None = Field(None, gt=1.0, le=5000.0)
    max_curves: int | None = Field(None, ge=1, le=6)
    high_wind_factor: float | None = Field(None, gt=0.1, lt=1.0)
    grouped_rate_constraints: bool | None = None
    fap_aware_fallback: bool | None = None


class GuidanceSpec(_Model):
    """Closed-loop guidance settings (Fowler & Rogers Eqs. 13-14, Sec. III)."""

    d_tol_m: float = Field(150 * 0.3048, ge=0.0, le=10_000.0)
    d_0_m: float = Field(50 * 0.3048, ge=0.0, le=10_000.0)
    replan_lead_s: float = Field(1.0, ge=0.0, le=30.0)
    circle_retry_s: float = Field(5.0, gt=0.0, le=600.0)
    min_replan_interval_s: float = Field(2.0, ge=0.0, le=600.0)
    mpc_horizon_s: float = Field(2.5, gt=0.0, le=30.0)
    mpc_preturn_s: float = Field(1.0, ge=0.0, le=30.0)
    method: Literal["bezier", "baseline"] = "bezier"
    cross_track_lookahead_m: float = Field(5.0, ge=0.0, le=10_000.0)
    cross_track_lookahead_s: float = Field(2.0, ge=0.0, le=60.0)
    cross_track_filter_s: float = Field(0.5, ge=0.0, le=60.0)
    cross_track_max_rad: float = Field(0.5, ge=0.0, le=1.5)
    replan_period_s: float = Field(1.0, ge=0.0, le=600.0)
    crab_compensation: bool = True
    keep_bezier: bool = False
    dubins_refresh: bool = True


class EstimatorSpec(_Model):
    """Wind estimator: ``true`` (guidance sees the true wind) or the paper's moving average."""

    kind: Literal["true", "moving-average"] = "true"
    window_s: float = Field(4.0, gt=0.0, le=600.0)
    noise_fraction: float = Field(0.1, ge=0.0, le=2.0)


class SimulationSpec(_Model):
    seed: int = Field(1, ge=0, le=2**63 - 1)
    dt_s: float = Field(0.02, gt=0.0, le=0.2)
    max_time_s: float = Field(600.0, gt=0.0, le=7200.0)


class Scenario(_Model):
    """A Foilpath scenario, schema version 1."""

    schema_version: Literal[1] = 1
    name: str = Field("unnamed", max_length=200)
    description: str = Field("", max_length=5000)
    terrain: TerrainSpec = TerrainSpec(builtin="flat")
    target: Point = Point()
    handoff: Handoff
    wind: WindSpec = WindSpec()
    vehicle: Literal["reference"] | VehicleSpec = "reference"
    planner: PlannerSpec = PlannerSpec()
    guidance: GuidanceSpec = GuidanceSpec()
    estimator: EstimatorSpec = EstimatorSpec()
    simulation: SimulationSpec = SimulationSpec()

    def to_json(self) -> dict:
        return self.model_dump(mode="json")


def _loc(loc: tuple) -> str:
    parts = []
    for p in loc:
        if isinstance(p, int):
            parts.append(f"[{p}]")
        elif p in ("VehicleSpec", "literal['reference']") or str(p).startswith("function-"):
            continue
        else:
            parts.append(("." if parts else "") + str(p))
    return "".join(parts) or "(root)"


def validate_document(model, data: Any, error_cls: type, kind: str, source: str = "",
                      context: dict | None = None, field_path=None):
    """Validate a decoded, versioned JSON document against a pydantic ``model``.

    The one place that turns the file contracts' problems into ``(field path, reason)``
    pairs: not an object, a ``schema_version`` newer than this Foilpath (refused) or below
    1, unknown fields, out-of-range or non-finite values.  Used by scenarios and campaigns.

    Raises
    ------
    error_cls
        A :class:`ScenarioError` (or subclass) listing every problem.
    """
    if not isinstance(data, dict):
        raise error_cls([("(root)", f"a {kind} must be a JSON object")], source)
    version = data.get("schema_version", SCHEMA_VERSION)
    if isinstance(version, int) and not isinstance(version, bool):
        if version > SCHEMA_VERSION:
            raise error_cls([("schema_version", f"version {version} is newer than this "
                              f"Foilpath understands ({SCHEMA_VERSION}); upgrade Foilpath")],
                            source)
        if version < 1:
            raise error_cls([("schema_version", "must be >= 1")], source)
    path_of = field_path or _loc
    try:
        return model.model_validate(data, context=context)
    except ValidationError as exc:
        errs = []
        for e in exc.errors():
            msg = e["msg"]
            if e["type"] == "extra_forbidden":
                msg = "unknown field"
            elif msg.startswith("Value error, "):
                msg = msg[len("Value error, "):]
            errs.append((path_of(e["loc"]), msg))
        raise error_cls(errs, source) from None


def parse_scenario(data: Any, source: str = "") -> Scenario:
    """Validate a decoded scenario document.

    Raises
    ------
    ScenarioError
        With one ``(field path, reason)`` per problem.
    """
    return validate_document(Scenario, data, ScenarioError, "scenario", source)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (or an embedded scenario by name)."""
    p = Path(path)
    if not p.exists() and (SCENARIO_DIR / f"{path}.json").exists():
        p = SCENARIO_DIR / f"{path}.json"
    try:
        text = p.read_text()
    except OSError as exc:
        raise ScenarioError([("(file)", f"cannot read {p}: {exc.strerror}")], str(p)) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError([("(file)", f"not valid JSON: {exc.msg} at line {exc.lineno} "
                              f"column {exc.colno}")], str(p)) from None
    return parse_scenario(data, str(p))


def embedded_scenarios() -> list[str]:
    """Names of the scenarios shipped with Foilpath."""
    return sorted(q.stem for q in SCENARIO_DIR.glob("*.json"))


@dataclass(frozen=True)
class ScenarioSetup:
    """A validated scenario turned into core objects.

    Attributes
    ----------
    scenario : Scenario
    terrain : Heightfield
        Heights relative to the target's ground level (m).
    target_ground_elevation_m : float
        Target ground height in the DEM's datum (m), 0 for ``flat``.
    target_ne : tuple
    state : GuidanceState
    wind_ne : tuple
        Mean wind at the hand-off altitude (m/s, air velocity).
    kinematics : KinematicParams
    planner : PlannerConfig
    """

    scenario: Scenario
    terrain: Heightfield
    target_ground_elevation_m: float
    target_ne: tuple
    state: GuidanceState
    wind_ne: tuple
    kinematics: KinematicParams
    planner: PlannerConfig
    flight: FlightSetup | None = None


def reference_kinematics() -> KinematicParams:
    """Kinematic parameters of the reference vehicle (identified from its 6DOF model)."""
    return REFERENCE_FIT.kinematic


def kinematics_of(sc: Scenario) -> KinematicParams:
    base = reference_kinematics()
    if sc.vehicle == "reference":
        return base
    over = {k: v for k, v in sc.vehicle.model_dump().items() if v is not None}
    return KinematicParams(**{**{f.name: getattr(base, f.name) for f in fields(base)}, **over})


def planner_config_of(sc: Scenario) -> PlannerConfig:
    over = {k: v for k, v in sc.planner.model_dump().items() if v is not None}
    return PlannerConfig(**over)


def build(sc: Scenario, terrain: Heightfield | None = None) -> ScenarioSetup:
    """Load the terrain and run the terrain-aware checks.

    Raises
    ------
    ScenarioError
        ``terrain``: unknown built-in or unreadable file; ``target``/``handoff``: off the
        grid; ``handoff.altitude_m``: below the ground under the hand-off point.
    """
    if terrain is None:
        terrain = _load_terrain(sc)
    tn, te = sc.target.north_m, sc.target.east_m
    hn, he = sc.handoff.north_m, sc.handoff.east_m
    errs = []
    g_t = float(terrain.height(tn, te))
    if math.isnan(g_t):
        errs.append(("target", f"({tn:.1f}, {te:.1f}) m is outside the terrain grid "
                     f"{_bounds_text(terrain)}"))
    g_h = float(terrain.height(hn, he))
    if math.isnan(g_h):
        errs.append(("handoff", f"({hn:.1f}, {he:.1f}) m is outside the terrain grid "
                     f"{_bounds_text(terrain)}"))
    if errs:
        raise ScenarioError(errs, sc.name)
    if sc.handoff.altitude_m <= g_h - g_t:
        raise ScenarioError([("handoff.altitude_m", f"{sc.handoff.altitude_m:.1f} m is below the "
                              f"ground under the hand-off point ({g_h - g_t:.1f} m above the "
                              "target's ground)")], sc.name)
    rel = terrain.relative_to(g_t)
    state = GuidanceState(hn, he, sc.handoff.altitude_m, math.radians(sc.handoff.heading_deg))
    mean = mean_wind_of(sc)
    kin = kinematics_of(sc)
    cfg = planner_config_of(sc)
    try:
        gusts = gust_config_from_spec(sc.wind.gusts.model_dump())
    except (TypeError, ValueError) as exc:
        raise ScenarioError([("wind.gusts", str(exc))], sc.name) from None
    gd = sc.guidance.model_dump()
    flight = FlightSetup(
        name=sc.name, seed=sc.simulation.seed, terrain=rel, target_ne=(tn, te), state=state,
        mean_wind=mean, gusts=gusts, estimator=sc.estimator.model_dump() if
        sc.estimator.kind != "true" else {"kind": "true"}, kinematics=kin, planner=cfg,
        guidance=GuidanceSettings(**gd), dt_s=sc.simulation.dt_s,
        max_time_s=sc.simulation.max_time_s)
    return ScenarioSetup(sc, rel, g_t, (tn, te), state, mean.at(sc.handoff.altitude_m), kin,
                         cfg, flight)


def mean_wind_of(sc: Scenario):
    """Mean wind model of the scenario (steady, power law or layers)."""
    w, prof = sc.wind, sc.wind.profile
    if prof.kind == "power-law":
        return PowerLawProfile.from_meteorological(w.speed_mps, w.from_deg,
                                                   ref_height_m=prof.reference_altitude_m,
                                                   exponent=prof.exponent)
    if prof.kind == "layers":
        if not prof.layers or len(prof.layers) < 2:
            raise ScenarioError([("wind.profile.layers", "give at least two "
                                  "(altitude_m, speed_mps, from_deg) rows")], sc.name)
        alts, spd, frm = zip(*prof.layers)
        if any(b <= a for a, b in zip(alts, alts[1:])):
            raise ScenarioError([("wind.profile.layers", "altitudes must increase")], sc.name)
        return LayeredProfile.from_meteorological(list(alts), list(spd), list(frm))
    return SteadyWind.from_meteorological(w.speed_mps, w.from_deg)


def _bounds_text(hf: Heightfield) -> str:
    b = hf.bounds
    return (f"(north {b.north_min_m:.0f}..{b.north_max_m:.0f} m, "
            f"east {b.east_min_m:.0f}..{b.east_max_m:.0f} m)")


def _load_terrain(sc: Scenario) -> Heightfield:
    spec = sc.terrain
    if spec.builtin == "flat":
        return Heightfield.flat()
    try:
        from .io.terrains import load_terrain
        return load_terrain(spec.model_dump(exclude_none=True))
    except (ValueError, OSError) as exc:
        raise ScenarioError([("terrain", str(exc))], sc.name) from None
