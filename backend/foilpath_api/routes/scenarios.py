"""Stored scenario files."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse, Response
from starlette.concurrency import run_in_threadpool

from .. import docs_models as dm
from ..models import parse_scenario_body
from ..openapi import JSON, error_responses, json_body
from ..service import IdPath, ServiceDep, not_found, read_json_body

router = APIRouter(tags=["scenarios"])


@router.post("/v1/scenarios", status_code=201, openapi_extra=json_body("ServiceScenario"),
             response_model=dm.ScenarioMeta, responses=error_responses(413, 415, 422))
async def create_scenario(svc: ServiceDep, request: Request):
    raw = await read_json_body(request, svc.settings.max_body_bytes)
    sc = parse_scenario_body(raw, svc.settings)
    svc.scenario_request(sc)
    meta = await run_in_threadpool(svc.store.add_scenario, sc.name, raw.decode())
    return JSONResponse(meta, 201, headers={"Location": f"/v1/scenarios/{meta['id']}"})


@router.get("/v1/scenarios", response_model=dm.ScenarioList, responses=error_responses())
async def list_scenarios(svc: ServiceDep):
    return {"scenarios": await run_in_threadpool(svc.store.list_scenarios)}


@router.get("/v1/scenarios/{sid}", responses={
    200: {"model": dm.ScenarioDocument, "description": "The scenario file as it was sent"},
    **error_responses(404)})
async def get_scenario(svc: ServiceDep, sid: IdPath):
    text = await run_in_threadpool(svc.store.get_scenario, sid)
    if text is None:
        raise not_found("scenario", sid)
    return Response(text, media_type=JSON)


@router.put("/v1/scenarios/{sid}", openapi_extra=json_body("ServiceScenario"),
            response_model=dm.ScenarioMeta, responses=error_responses(404, 413, 415, 422))
async def put_scenario(svc: ServiceDep, sid: IdPath, request: Request):
    if await run_in_threadpool(svc.store.get_scenario, sid) is None:
        raise not_found("scenario", sid)
    raw = await read_json_body(request, svc.settings.max_body_bytes)
    sc = parse_scenario_body(raw, svc.settings)
    svc.scenario_request(sc)
    meta = await run_in_threadpool(svc.store.update_scenario, sid, sc.name, raw.decode())
    if meta is None:
        raise not_found("scenario", sid)
    return meta


@router.delete("/v1/scenarios/{sid}", status_code=204, responses=error_responses(404))
async def delete_scenario(svc: ServiceDep, sid: IdPath):
    if not await run_in_threadpool(svc.store.delete_scenario, sid):
        raise not_found("scenario", sid)
    return Response(status_code=204)
