"""Sample routes: the embedded scenarios and campaign presets."""

from __future__ import annotations

import json

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from foilpath.campaign.presets import preset_names, preset_path
from foilpath.scenario import SCENARIO_DIR, embedded_scenarios

from .. import docs_models as dm
from ..openapi import error_responses
from ..service import ApiError, IdPath

router = APIRouter(tags=["samples"])


def _sample(name: str) -> dict:
    return json.loads((SCENARIO_DIR / f"{name}.json").read_text())


@router.get("/v1/samples", response_model=dm.SampleList, responses=error_responses())
async def samples():
    out = []
    for name in embedded_scenarios():
        doc = _sample(name)
        out.append({"name": name, "description": doc.get("description", ""),
                    "terrain": (doc.get("terrain") or {}).get("builtin", "flat")})
    return {"samples": out}


@router.get("/v1/samples/{name}", responses={
    200: {"model": dm.ScenarioDocument, "description": "The sample scenario file"},
    **error_responses(404)})
async def sample(name: IdPath):
    if name not in embedded_scenarios():
        raise ApiError(404, f"unknown sample {name!r}; samples: "
                       f"{', '.join(embedded_scenarios())}")
    return JSONResponse(_sample(name))


@router.get("/v1/campaign-presets", response_model=dm.PresetList,
            responses=error_responses())
async def presets():
    out = []
    for name in preset_names():
        doc = json.loads(preset_path(name).read_text())
        out.append({"name": name, "description": doc.get("description", ""),
                    "runs": int(doc.get("runs", 100))})
    return {"presets": out}


@router.get("/v1/campaign-presets/{name}", responses={
    200: {"model": dm.CampaignDocument, "description": "The preset's campaign file"},
    **error_responses(404)})
async def preset(name: IdPath):
    if name not in preset_names():
        raise ApiError(404, f"unknown campaign preset {name!r}; presets: "
                       f"{', '.join(preset_names())}")
    return JSONResponse(json.loads(preset_path(name).read_text()))
