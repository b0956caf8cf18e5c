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


def _preset(name: str) -> dict:
    return json.loads(preset_path(name).read_text())


def _listing(names, read, **extra) -> list[dict]:
    """Name and description of each document ``read(name)``, with ``extra``'s fields
    (``field=lambda doc: value``)."""
    out = []
    for name in names:
        doc = read(name)
        out.append({"name": name, "description": doc.get("description", ""),
                    **{k: f(doc) for k, f in extra.items()}})
    return out


def _named(kind: str, name: str, names: list[str], read) -> JSONResponse:
    """The document ``read(name)``, or a 404 that lists the names there are."""
    if name not in names:
        raise ApiError(404, f"unknown {kind} {name!r}; {kind}s: {', '.join(names)}")
    return JSONResponse(read(name))


@router.get("/v1/samples", response_model=dm.SampleList, responses=error_responses())
async def samples():
    return {"samples": _listing(embedded_scenarios(), _sample, terrain=lambda d: (
        d.get("terrain") or {}).get("builtin", "flat"))}


@router.get("/v1/samples/{name}", responses={
    200: {"model": dm.ScenarioDocument, "description": "The sample scenario file"},
    **error_responses(404)})
async def sample(name: IdPath):
    return _named("sample", name, embedded_scenarios(), _sample)


@router.get("/v1/campaign-presets", response_model=dm.PresetList,
            responses=error_responses())
async def presets():
    return {"presets": _listing(preset_names(), _preset,
                                runs=lambda d: int(d.get("runs", 100)))}


@router.get("/v1/campaign-presets/{name}", responses={
    200: {"model": dm.CampaignDocument, "description": "The preset's campaign file"},
    **error_responses(404)})
async def preset(name: IdPath):
    return _named("campaign preset", name, preset_names(), _preset)
