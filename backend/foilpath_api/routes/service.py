"""Service routes: health, limits, the scenario and campaign JSON Schemas, the vocabulary."""

from __future__ import annotations

import typing

from fastapi import APIRouter

from foilpath.campaign.spec import Dispersions
from foilpath.guidance.plan import PLAN_KINDS
from foilpath.scenario import EstimatorSpec, GustSpec
from foilpath.sim.results import FALLBACK_KINDS
from foilpath.sim.settings import PROFILES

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


def vocabulary() -> dict:
    """The names a client shows or sends, from the core's declarations."""
    return {"plan_kinds": list(PLAN_KINDS), "fallback_kinds": list(FALLBACK_KINDS),
            "estimator_kinds": _choices(EstimatorSpec, "kind"),
            "gust_models": _choices(GustSpec, "model"), "profiles": list(PROFILES),
            "campaign_dispersions": Dispersions().model_dump(mode="json")}


@router.get("/v1/vocabulary", response_model=dm.Vocabulary, responses=error_responses())
async def get_vocabulary():
    return vocabulary()
