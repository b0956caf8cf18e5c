"""Response shapes for the OpenAPI document (docs/api.md).  Most routes return JSON built
elsewhere (the core's ``to_json``); these models describe it for clients and for the
schemathesis conformance checks, and allow fields the core may add."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field


class _Open(BaseModel):
    model_config = ConfigDict(extra="allow")


class ScenarioDocument(_Open):
    """A scenario file (schema: ``GET /v1/schema/scenario``; as a request body it is the
    component ``ServiceScenario``)."""


class CampaignDocument(_Open):
    """A campaign file (schema: ``GET /v1/schema/campaign``; as a request body it is the
    component ``ServiceCampaign``)."""


class JsonSchemaDocument(_Open):
    """A JSON Schema document (draft 2020-12, ``$defs`` inside)."""


class ReachResult(_Open):
    """The reach.json document of a reach map (docs/contracts.md, "Reach map")."""


class ReleaseResult(_Open):
    """The release.json document of a release map (docs/release.md, "Where to release")."""


class ErrorItem(BaseModel):
    loc: list[str | int]
    msg: str
    type: str


class ValidationErrorBody(BaseModel):
    detail: list[ErrorItem]


class ErrorBody(BaseModel):
    detail: str


class Health(BaseModel):
    status: Literal["ok"]
    version: str
    workers: int


class Limits(BaseModel):
    min_dt_s: float
    max_dt_s: float
    max_sim_time_s: float
    max_mpc_horizon_s: float
    max_total_time_cap_s: float
    max_total_evals: int
    max_campaign_runs: int
    max_reach_plans: int
    max_reach_fly: int
    max_release_cells: int
    max_release_fly: int
    max_upload_bytes: int
    max_body_bytes: int
    plan_timeout_s: float
    simulate_timeout_s: float
    workers: int
    queue_limit: int


class Sample(BaseModel):
    name: str
    description: str
    terrain: str


class SampleList(BaseModel):
    samples: list[Sample]


class Preset(BaseModel):
    name: str
    description: str
    runs: int


class PresetList(BaseModel):
    presets: list[Preset]


class PlanOut(_Open):
    kind: Literal["bezier", "circle", "dubins", "spiral", "drift", "homing"] | str
    n_curves: int
    path: dict[str, Any]
    predicted_miss_m: float | None
    solve_time_s: float | None
    reason: str
    target_ground_elevation_m: float | None
    height_datum: str
    raw_plan: dict[str, Any] | None = Field(
        None, description="With `?raw=true` only: the planner's answer alone (nominal wind, "
        "no energy reserve). The plan above is the one the flight starts on.")


class TerrainRefOut(BaseModel):
    id: str
    kind: Literal["builtin", "uploaded"]


class SimulationOut(_Open):
    id: str
    created: str
    terrain: TerrainRefOut
    scenario: str
    miss_distance_m: float | None
    plans: list[dict[str, Any]]
    events: list[dict[str, Any]]
    target_ground_elevation_m: float | None
    height_datum: str


class SimulationItem(BaseModel):
    id: str
    scenario: str
    created: str
    miss_distance_m: float | None
    terrain: str


class SimulationList(BaseModel):
    simulations: list[SimulationItem]


class ScenarioMeta(BaseModel):
    id: str
    name: str
    created: str
    updated: str


class ScenarioList(BaseModel):
    scenarios: list[ScenarioMeta]


class NE(BaseModel):
    north_m: float
    east_m: float


class Bounds(BaseModel):
    north_min_m: float
    north_max_m: float
    east_min_m: float
    east_max_m: float


class HeightRange(BaseModel):
    min: float
    max: float


class TerrainVoids(BaseModel):
    samples: int = Field(description="void source samples filled")
    source_samples: int = Field(description="source samples read (the source window)")
    fraction: float = Field(description="samples / source_samples")
    fill: str = Field(description="how they were filled (\"none\" when there were none)")


class TerrainWater(BaseModel):
    nodes: int = Field(description="grid nodes at or below sea_level_m")
    fraction: float = Field(description="nodes / all grid nodes")
    sea_level_m: float = Field(description="the height taken as sea level, m in the datum")


class TerrainMeta(_Open):
    id: str
    kind: Literal["builtin", "uploaded"]
    name: str
    created: str | None
    datum: str
    shape: list[int]
    spacing_m: NE
    origin_m: NE
    bounds_m: Bounds
    height_range_m: HeightRange
    georef: dict[str, Any]
    suggested_target: dict[str, Any] | None
    voids: TerrainVoids | None = Field(None, description=(
        "source samples with no data (SRTM -32768, DTED -32767, the file's nodata, NaN) "
        "that were filled at load; null when the grid does not record them"))
    water: TerrainWater | None = Field(None, description=(
        "grid nodes at or below sea level (0 m in the datum); null for heights not about "
        "sea level (flat)"))
    warnings: list[str] = Field(default_factory=list, description=(
        "one sentence per thing an operator should know: voids filled, water"))
    sha256: str | None = Field(None, description="uploads: SHA-256 (hex) of the bytes "
                               "uploaded")


class TerrainUploadResult(TerrainMeta):
    """The answer of ``POST /v1/terrains``: the terrain's metadata and whether it was
    already stored."""

    already_stored: bool = Field(description=(
        "true when the same bytes, read with the same options, were already stored: this "
        "is that terrain, and nothing was written"))


class TerrainList(BaseModel):
    terrains: list[TerrainMeta]


class Heights(BaseModel):
    id: str
    shape: list[int]
    stride: int
    origin_m: NE
    spacing_m: NE
    datum: str
    dtype: Literal["float32"]
    byte_order: Literal["little"]
    order: str
    values_b64: str


Status = Literal["queued", "running", "done", "cancelled", "failed", "interrupted"]


class CampaignAccepted(BaseModel):
    id: str
    status: Status


class CampaignItem(BaseModel):
    id: str
    name: str
    status: Status
    done: int
    total: int
    methods: list[str]
    created: str
    started: str | None
    finished: str | None
    error: str | None


class CampaignStatus(CampaignItem):
    summary: dict[str, Any] | None = None


class CampaignList(BaseModel):
    campaigns: list[CampaignItem]


class CampaignRuns(BaseModel):
    id: str
    status: Status
    runs: list[dict[str, Any]]


class ReachAccepted(BaseModel):
    id: str
    status: Status


class ReachStatus(BaseModel):
    id: str
    name: str
    status: Status
    done: int
    total: int
    created: str
    started: str | None
    finished: str | None
    error: str | None
    params: dict[str, Any]
    summary: dict[str, Any] | None = None


class ReleaseAccepted(BaseModel):
    id: str
    status: Status


class ReleaseStatus(BaseModel):
    """A release-map job (``GET /v1/release/{id}``): ``done`` / ``total`` are the cells
    screened, then the closed-loop flights flown."""

    id: str
    name: str
    status: Status
    done: int
    total: int
    created: str
    started: str | None
    finished: str | None
    error: str | None
    params: dict[str, Any]
    summary: dict[str, Any] | None = None


class Vocabulary(BaseModel):
    """The names a client shows or sends, from the core's declarations
    (``GET /v1/vocabulary``)."""

    plan_kinds: list[str] = Field(description="every kind a plan (and a flight's plans) can "
                                  "report (foilpath.guidance.plan.PLAN_KINDS)")
    fallback_kinds: list[str] = Field(description="the plan kinds that are fallbacks "
                                      "(foilpath.sim.results.FALLBACK_KINDS)")
    estimator_kinds: list[str] = Field(description="values of a scenario's estimator.kind")
    gust_models: list[str] = Field(description="values of a scenario's wind.gusts.model")
    profiles: list[str] = Field(description="guidance profile names (guidance.profile)")
    campaign_dispersions: dict[str, Any] = Field(
        description="the dispersions a new campaign starts from, as a campaign file's "
        "\"dispersions\" object (null: the base scenario's value)")
    suggested_campaign_dispersions: dict[str, Any] = Field(
        description="the dispersions of the paper's flat Monte Carlo (Fowler & Rogers "
        "2014 Sec. IV.B, the paper-flat preset) about a drop, as a campaign file's "
        "\"dispersions\" object, for a campaign form to start from: hand-off in a disc "
        "of 137.6 m about the target (the paper's 800 x 800 ft square's area), heading at "
        "the target +-90 deg with a positive altitude margin, wind from any direction at "
        "0 to 0.9 V_ss (6.8 m/s), the paper's gusts and wind estimator.  The service "
        "applies them only when a campaign file gives them: one without \"dispersions\" "
        "flies campaign_dispersions")


class VehiclePolarOut(BaseModel):
    airspeed_mps: float = Field(description="horizontal airspeed of the brakes-up glide, m/s")
    sink_rate_mps: float = Field(description="sink rate of that glide, m/s (positive down)")
    max_yaw_rate_rad_s: float = Field(description="steady yaw rate with one brake fully "
                                      "down, rad/s")
    full_brake_airspeed_mps: float | None = Field(
        None, description="horizontal airspeed with both brakes down, m/s (absent: not "
        "given)")
    full_brake_sink_rate_mps: float | None = Field(
        None, description="sink rate with both brakes down, m/s (absent: not given)")


class VehicleFiguresOut(BaseModel):
    """A vehicle's figures, as a scenario's ``vehicle`` object (docs/contracts.md)."""

    polar: VehiclePolarOut
    mass_kg: float = Field(description="all-up mass, kg")
    canopy_area_m2: float = Field(description="canopy reference area, m2")
    span_m: float | None = Field(None, description="canopy span, m (absent: the reference's "
                                 "aspect ratio)")
    line_length_m: float | None = Field(None, description="canopy to payload, m (absent: "
                                        "the reference's proportion of the span)")


class VehicleDerived(BaseModel):
    """What follows from the figures (no synthesis)."""

    span_m: float = Field(description="span flown (given, or from the reference's aspect "
                          "ratio), m")
    line_length_m: float = Field(description="rigging length flown, m")
    wing_loading_kgm2: float = Field(description="mass / canopy area, kg/m2")
    glide_ratio: float = Field(description="airspeed / sink rate, brakes up")
    trim_lift_coefficient: float = Field(description="trim C_L the figures imply at sea "
                                         "level")


class VehicleOut(BaseModel):
    name: str = Field(description="the preset's name: a scenario's \"vehicle\" value")
    label: str = Field(description="one-line description")
    vehicle_class: Literal["small", "uav", "cargo"] | str = Field(
        description="small (the reference parafoil), uav (UAV-class foils) or cargo")
    source: str = Field(description="where the figures come from (docs/vehicle.md §6.3)")
    figures_status: Literal["sourced", "estimated"] = Field(
        description="sourced: from the cited source (every preset is); estimated: no "
        "preset since the class presets with estimated figures were retired (uav-10kg, "
        "cargo-900kg: read as their figures), kept for clients that read it")
    figures: VehicleFiguresOut
    derived: VehicleDerived


class VehicleList(BaseModel):
    """The vehicle presets (``GET /v1/vehicles``; ``foilpath.vehicle.presets``)."""

    default: str = Field(description="the vehicle of a scenario that names none")
    vehicles: list[VehicleOut]
