"""Plan and simulate routes (inline or stored scenarios) and the stored simulations."""

from __future__ import annotations

import json
from typing import Annotated, Literal

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from .. import docs_models as dm
from ..exports import ExportError, export
from ..models import ApiValidationError, error, parse_scenario_body
from ..openapi import JSON, error_responses, json_body
from ..service import IdPath, ServiceDep, not_found, read_json_body

router = APIRouter()

_PLAN = {200: {"model": dm.PlanOut, "description": "The plan"}}
_SIM = {201: {"model": dm.SimulationOut, "description": "The stored result"}}
_HISTORIES = Query(description="include the time histories in the result")
RawQuery = Annotated[bool, Query(description=(
    "Also return the planner's answer alone (the scenario's nominal wind, no energy "
    "reserve) as `raw_plan`. The plan itself is always the one the flight starts on."))]


@router.post("/v1/plan", openapi_extra=json_body("ServiceScenario"), tags=["plan"],
             responses={**_PLAN, **error_responses(413, 415, 422, 503, 504)})
async def post_plan(svc: ServiceDep, request: Request, raw: RawQuery = False):
    body = await read_json_body(request, svc.settings.max_body_bytes)
    return await svc.plan(parse_scenario_body(body, svc.settings), raw)


@router.post("/v1/simulate", openapi_extra=json_body("ServiceScenario"), status_code=201,
             tags=["simulate"], responses={**_SIM, **error_responses(413, 415, 422, 503, 504)})
async def post_simulate(svc: ServiceDep, request: Request,
                        histories: Annotated[bool, _HISTORIES] = True):
    raw = await read_json_body(request, svc.settings.max_body_bytes)
    return await svc.simulate(parse_scenario_body(raw, svc.settings), histories)


def _stored_scenario(svc, sid: str):
    text = svc.store.get_scenario(sid)
    if text is None:
        raise not_found("scenario", sid)
    return parse_scenario_body(text, svc.settings)


@router.post("/v1/scenarios/{sid}/plan", tags=["plan"],
             responses={**_PLAN, **error_responses(404, 422, 503, 504)})
async def plan_stored(svc: ServiceDep, sid: IdPath, raw: RawQuery = False):
    return await svc.plan(await run_in_threadpool(_stored_scenario, svc, sid), raw)


@router.post("/v1/scenarios/{sid}/simulate", status_code=201, tags=["simulate"],
             responses={**_SIM, **error_responses(404, 422, 503, 504)})
async def simulate_stored(svc: ServiceDep, sid: IdPath,
                          histories: Annotated[bool, _HISTORIES] = True):
    return await svc.simulate(await run_in_threadpool(_stored_scenario, svc, sid), histories)


@router.get("/v1/simulations", response_model=dm.SimulationList, tags=["simulate"],
            responses=error_responses())
async def list_simulations(svc: ServiceDep):
    return {"simulations": await run_in_threadpool(svc.store.list_simulations)}


@router.get("/v1/simulations/{sim_id}", tags=["simulate"],
            responses={200: {"model": dm.SimulationOut, "description": "The stored result"},
                       **error_responses(404)})
async def get_simulation(svc: ServiceDep, sim_id: IdPath):
    text = await run_in_threadpool(svc.store.get_simulation, sim_id)
    if text is None:
        raise not_found("simulation", sim_id)
    return Response(text, media_type=JSON)


@router.delete("/v1/simulations/{sim_id}", status_code=204, tags=["simulate"],
               responses=error_responses(404))
async def delete_simulation(svc: ServiceDep, sim_id: IdPath):
    if not await run_in_threadpool(svc.store.delete_simulation, sim_id):
        raise not_found("simulation", sim_id)
    return Response(status_code=204)


@router.get("/v1/simulations/{sim_id}/export", tags=["simulate"], response_class=Response,
            responses={200: {"description": "The export file", "content": {
                "application/vnd.google-earth.kml+xml": {"schema": {
                    "type": "string", "format": "binary"}},
                "application/geo+json": {"schema": {
                    "type": "object", "description": "a GeoJSON FeatureCollection (RFC 7946)",
                    "required": ["type", "features"], "properties": {
                        "type": {"type": "string", "enum": ["FeatureCollection"]},
                        "features": {"type": "array", "items": {"type": "object"}}}}},
                "text/csv": {"schema": {"type": "string", "format": "binary"}}}},
                **error_responses(404, 422)})
async def export_simulation(
        svc: ServiceDep, sim_id: IdPath,
        format: Literal["kml", "geojson", "csv"] = "geojson",
        ref_lat: Annotated[float | None, Query(ge=-90, le=90)] = None,
        ref_lon: Annotated[float | None, Query(ge=-180, le=180)] = None,
        ground_elevation_m: Annotated[float | None, Query(ge=-500, le=9000)] = None):
    text = await run_in_threadpool(svc.store.get_simulation, sim_id)
    if text is None:
        raise not_found("simulation", sim_id)
    if (ref_lat is None) != (ref_lon is None):
        raise ApiValidationError([error(["query", "ref_lat"], "give both ref_lat and "
                                        "ref_lon, or neither", "value_error")])
    doc = json.loads(text)
    georef = svc.terrains.georef(doc.get("terrain", {}).get("id", "flat"))
    try:
        data, media = await run_in_threadpool(
            export, doc, format, georef, ref_lat=ref_lat, ref_lon=ref_lon,
            ground_elevation_m=ground_elevation_m)
    except ExportError as exc:
        raise ApiValidationError([error(["query", exc.field], str(exc),
                                        "value_error")]) from None
    return Response(data, media_type=media, headers={
        "Content-Disposition": f'attachment; filename="{sim_id}.{format}"'})
