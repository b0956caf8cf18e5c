"""Service routes: health, limits, the scenario and campaign JSON Schemas, the vocabulary,
the vehicle presets."""

from __future__ import annotations

import functools
import json
import math
import typing

from fastapi import APIRouter

from foilpath.campaign.presets import preset_path
from foilpath.campaign.spec import Dispersions
from foilpath.guidance.plan import PLAN_KINDS
from foilpath.scenario import EstimatorSpec, GustSpec, reference_kinematics
from foilpath.sim.results import FALLBACK_KINDS
from foilpath.sim.settings import PROFILES
from foilpath.vehicle.presets import CLASSES, PRESETS, SOURCES

from .. import docs_models as dm
from ..models import json_schemas
from ..openapi import error_responses
from ..service import ServiceDep

router = APIRouter(tags=["service"])


@router.get("/healthz", response_model=dm.Health)
async def healthz(svc: ServiceDep):
    return {"status": "ok", "version": svc.version, "workers": svc.settings.workers}


@router.get("/v1/limits", response_model=dm.Limits, responses=error_responses())
async def limits(svc: ServiceDep):
    return svc.settings.limits()


@router.get("/v1/schema/scenario", response_model=dm.JsonSchemaDocument,
            responses=error_responses())
async def schema_scenario(svc: ServiceDep):
    return json_schemas(svc.settings)["scenario"]


@router.get("/v1/schema/campaign", response_model=dm.JsonSchemaDocument,
            responses=error_responses())
async def schema_campaign(svc: ServiceDep):
    return json_schemas(svc.settings)["campaign"]


def _choices(model, field: str) -> list[str]:
    """The values of a core model's ``Literal`` field (its declaration, not a copy)."""
    return [str(a) for a in typing.get_args(model.model_fields[field].annotation)]


SUGGESTED_FROM = "paper-flat"
"""The campaign preset whose dispersions a campaign form starts from (Fowler & Rogers
2014, Sec. IV.B: the paper's flat Monte Carlo; docs/campaigns.md)."""


@functools.lru_cache(maxsize=1)
def suggested_dispersions() -> dict:
    """The paper's Monte Carlo dispersions, about a drop, for a campaign form to start from
    (``GET /v1/vocabulary``'s ``suggested_campaign_dispersions``; docs/api.md).

    Taken from the :data:`SUGGESTED_FROM` preset's ``dispersions``, with what is not
    about a drop made so: its hand-off square (800 × 800 ft about the target) becomes the
    disc of the same area about the target (radius ``2 h / sqrt(pi)``, 137.6 m); its fixed
    hand-off altitude (500 ft) is left out (the drop's altitude is kept); its wind speed
    range as a fraction of the airspeed, U(0, 0.9 V_ss), becomes m/s with the reference
    vehicle's V_ss (0 to 6.8 m/s).  Heading at the target ± 90 deg with a positive
    altitude margin, wind from any direction, the paper's gusts (sigma 4 ft/s and 30 deg)
    and the moving-average wind estimator (4 s, noise 10 %) are the preset's.

    Returns
    -------
    dict
        A campaign file's ``"dispersions"`` object (valid as it is).
    """
    doc = json.loads(preset_path(SUGGESTED_FROM).read_text())["dispersions"]
    h = dict(doc["handoff"])
    square = h.pop("region")
    assert square["shape"] == "square"
    h["region"] = {"shape": "disc",
                   "radius_m": round(2.0 * square["half_side_m"] / math.sqrt(math.pi), 2)}
    h.pop("altitude_m", None)
    w = dict(doc["wind"])
    frac = w.pop("speed_fraction_of_airspeed")
    v_ss = reference_kinematics().v_ss_mps
    w["speed_mps"] = {"min": round(frac["min"] * v_ss, 3), "max": round(frac["max"] * v_ss, 3)}
    out = {**doc, "handoff": h, "wind": w}
    return Dispersions.model_validate(out).model_dump(mode="json")


def vocabulary() -> dict:
    """The names a client shows or sends, from the core's declarations."""
    return {"plan_kinds": list(PLAN_KINDS), "fallback_kinds": list(FALLBACK_KINDS),
            "estimator_kinds": _choices(EstimatorSpec, "kind"),
            "gust_models": _choices(GustSpec, "model"), "profiles": list(PROFILES),
            "campaign_dispersions": Dispersions().model_dump(mode="json"),
            "suggested_campaign_dispersions": suggested_dispersions()}


@router.get("/v1/vocabulary", response_model=dm.Vocabulary, responses=error_responses())
async def get_vocabulary():
    return vocabulary()


def vehicle_doc(name: str) -> dict:
    """One preset as ``GET /v1/vehicles`` lists it: its figures as a scenario's ``vehicle``
    object, its class, label and source, and the figures that follow from them.  Nothing
    is synthesised (that is slow for a new vehicle): figures only."""
    fig = PRESETS[name]
    return {"name": name, "label": fig.name, "vehicle_class": CLASSES[name],
            "source": SOURCES[name],
            "figures_status": "sourced",  # every preset's figures are (presets.SOURCES)
            "figures": fig.to_json(),
            "derived": {"span_m": fig.span, "line_length_m": fig.line_length,
                        "wing_loading_kgm2": fig.wing_loading_kgm2,
                        "glide_ratio": fig.polar.glide_ratio,
                        "trim_lift_coefficient": fig.lift_coefficient}}


@functools.lru_cache(maxsize=1)
def vehicles() -> dict:
    """Every vehicle preset (``foilpath.vehicle.presets``), in its declaration order."""
    return {"default": "reference", "vehicles": [vehicle_doc(n) for n in PRESETS]}


@router.get("/v1/vehicles", response_model=dm.VehicleList, responses=error_responses())
async def get_vehicles():
    return vehicles()
