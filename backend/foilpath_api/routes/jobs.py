"""Job routes: campaigns (``/v1/campaigns``) and reach maps (``/v1/reach``), one module for
both kinds of job of :mod:`foilpath_api.campaigns` (docs/api.md, "Campaigns", "Reach
maps").  A :class:`JobKind` says where a kind's rows live and how its status reads; the
status, cancel and result-file routes of both kinds are thin wrappers of one code path
(:func:`job_status`, :func:`job_cancel`, :meth:`JobKind.file`), not copies.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Literal

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, JSONResponse, Response
from starlette.concurrency import run_in_threadpool

from foilpath.campaign import parse_campaign
from foilpath.campaign.spec import CampaignError

from .. import docs_models as dm
from ..campaigns import cancel_and_wait
from ..models import ApiValidationError, error, parse_campaign_body, parse_reach_body
from ..openapi import JSON, error_responses, example_scenario, json_body
from ..service import (
    ApiError,
    IdPath,
    Service,
    ServiceDep,
    not_found,
    read_json_body,
    split_loc,
)

campaigns = APIRouter(tags=["campaigns"])
reach = APIRouter(tags=["reach"])

_PNG = {200: {"description": "PNG", "content": {"image/png": {"schema": {
    "type": "string", "format": "binary"}}}}, **error_responses(404, 409)}


@dataclass(frozen=True)
class JobKind:
    """One kind of job.

    Attributes
    ----------
    noun : str
        In messages ("unknown campaign id ...").
    table : str
        The store's name for it: ``Store.get_<table>``, ``Store.<table>_dir``.
    columns : str
        Columns of its status object.
    json_columns : tuple of str
        Columns stored as JSON text.
    live_total : bool
        A running job's live progress also gives the total (reach maps: the plans
        actually made).
    cancel_timeout_s : float
        Longest wait of a cancel for the job to stop.
    """

    noun: str
    table: str
    columns: str
    json_columns: tuple[str, ...]
    live_total: bool
    cancel_timeout_s: float

    def row(self, svc: Service, jid: str, columns: str = "*") -> dict:
        row = getattr(svc.store, f"get_{self.table}")(jid, columns)
        if row is None:
            raise not_found(self.noun, jid)
        return row

    def status(self, svc: Service, jid: str, with_summary: bool = True) -> dict:
        """The job's status object (404 for an unknown id)."""
        row = self.row(svc, jid, self.columns)
        live = svc.campaigns.live_progress(jid)
        if live is not None and row["status"] == "running":
            if not self.live_total:
                row["done"] = live[0]
            elif live[1] > 0:
                row["done"], row["total"] = live
        for c in self.json_columns:
            row[c] = json.loads(row[c])
        summary = row.pop("summary")
        if with_summary and summary is not None:
            row["summary"] = json.loads(summary)
        return row

    def file(self, svc: Service, jid: str, name: str, flag: str, why: str):
        """Path of a result file, 409 while the job has none."""
        row = self.row(svc, jid, f"status, {flag}")
        path = getattr(svc.store, f"{self.table}_dir")(jid) / name
        if not row[flag] or not path.is_file():
            raise ApiError(409, why.format(id=jid, name=name, status=row["status"]))
        return path


CAMPAIGN = JobKind("campaign", "campaign", "id, name, status, done, total, methods, created, "
                   "started, finished, error, summary", ("methods",), False, 5.0)
REACH = JobKind("reach map", "reach", "id, name, status, done, total, created, started, "
                "finished, error, params, summary", ("params",), True, 10.0)


async def job_status(kind: JobKind, svc: Service, jid: str) -> dict:
    return await run_in_threadpool(kind.status, svc, jid)


async def job_cancel(kind: JobKind, svc: Service, jid: str) -> dict:
    """Cancel and wait (a running job stops within a poll of its executor)."""
    return await cancel_and_wait(svc.campaigns, lambda j: kind.status(svc, j), jid,
                                 timeout_s=kind.cancel_timeout_s)


_STATUS = {"response_model_exclude_unset": True, "responses": error_responses(404)}


# ------------------------------------------------------------------------ campaigns
@campaigns.post("/v1/campaigns", status_code=202, openapi_extra=json_body("ServiceCampaign"),
                response_model=dm.CampaignAccepted, responses=error_responses(413, 415, 422))
async def create_campaign(
        svc: ServiceDep, request: Request,
        guidance: Literal["campaign", "bezier", "baseline", "both"] = "campaign"):
    raw = await read_json_body(request, svc.settings.max_body_bytes)
    methods = ["bezier", "baseline"] if guidance == "both" else None
    c = parse_campaign_body(raw, svc.settings, 2 if methods else 1)
    methods = methods or [c.method if guidance == "campaign" else guidance]
    doc, _, _ = svc.scenario_request(c.base, ("body", "base"))
    core = c.model_dump(mode="json")
    core["base"] = doc
    _check_campaign(core, c.name)
    row = await run_in_threadpool(svc.campaigns.submit, c.name, core, methods, guidance)
    return JSONResponse(row, 202, headers={"Location": f"/v1/campaigns/{row['id']}"})


def _check_campaign(core: dict, name: str) -> None:
    """Parse the campaign document the job will fly (its base's defaults brought within
    the limits, e.g. a shorter ``simulation.max_time_s``): what the core refuses there is
    a 422 now, not a failed job."""
    try:
        parse_campaign(core, name)
    except CampaignError as exc:
        raise ApiValidationError([error(["body", *split_loc(loc)], msg, "campaign")
                                  for loc, msg in exc.errors]) from None


@campaigns.get("/v1/campaigns", response_model=dm.CampaignList, responses=error_responses())
async def list_campaigns(svc: ServiceDep):
    rows = await run_in_threadpool(svc.store.list_campaigns)
    for r in rows:
        r["methods"] = json.loads(r["methods"])
    return {"campaigns": rows}


@campaigns.get("/v1/campaigns/{cid}", response_model=dm.CampaignStatus, **_STATUS)
async def get_campaign(svc: ServiceDep, cid: IdPath):
    return await job_status(CAMPAIGN, svc, cid)


@campaigns.post("/v1/campaigns/{cid}/cancel", response_model=dm.CampaignStatus, **_STATUS)
async def cancel_campaign(svc: ServiceDep, cid: IdPath):
    return await job_cancel(CAMPAIGN, svc, cid)


@campaigns.post("/v1/campaigns/{cid}/resubmit", status_code=202,
                response_model=dm.CampaignAccepted, responses=error_responses(404))
async def resubmit_campaign(svc: ServiceDep, cid: IdPath):
    row = await run_in_threadpool(CAMPAIGN.row, svc, cid)
    new = await run_in_threadpool(svc.campaigns.submit, row["name"], json.loads(row["doc"]),
                                  json.loads(row["methods"]), row["guidance"])
    return JSONResponse(new, 202, headers={"Location": f"/v1/campaigns/{new['id']}"})


def _runs(svc: Service, cid: str) -> dict:
    row = CAMPAIGN.row(svc, cid, "id, status, runs")
    return {"id": row["id"], "status": row["status"], "runs": json.loads(row["runs"] or "[]")}


@campaigns.get("/v1/campaigns/{cid}/runs", response_model=dm.CampaignRuns,
               responses=error_responses(404))
async def campaign_runs(svc: ServiceDep, cid: IdPath):
    return JSONResponse(await run_in_threadpool(_runs, svc, cid))


_NO_PLOT = "campaign {id} has no finished method yet: no {name}"


@campaigns.get("/v1/campaigns/{cid}/impacts.png", responses=_PNG, response_class=Response)
async def impacts_png(svc: ServiceDep, cid: IdPath):
    return FileResponse(await run_in_threadpool(
        CAMPAIGN.file, svc, cid, "impacts.png", "plots", _NO_PLOT), media_type="image/png")


@campaigns.get("/v1/campaigns/{cid}/solve_times.png", responses=_PNG, response_class=Response)
async def solve_times_png(svc: ServiceDep, cid: IdPath):
    return FileResponse(await run_in_threadpool(
        CAMPAIGN.file, svc, cid, "solve_times.png", "plots", _NO_PLOT), media_type="image/png")


# ------------------------------------------------------------------------ reach maps
_REACH_BODY = json_body("ServiceReach", {"scenario": example_scenario(), "grid": 5,
                                         "headings": 2})
_NO_REACH_FILE = ("reach map {id} is {status}: no {name} (a map has one once it is done or "
                  "cancelled)")


@reach.post("/v1/reach", status_code=202, openapi_extra=_REACH_BODY,
            response_model=dm.ReachAccepted, responses=error_responses(413, 415, 422, 503,
                                                                       504))
async def create_reach(svc: ServiceDep, request: Request):
    raw = await read_json_body(request, svc.settings.max_body_bytes)
    r = parse_reach_body(raw, svc.settings)
    doc, _, _ = svc.scenario_request(r.scenario, ("body", "scenario"))
    await svc.check_builds(doc, ("scenario",))  # a scenario the core refuses: 422 now
    row = await run_in_threadpool(svc.campaigns.submit_reach, r.scenario.name, doc,
                                  r.params(), r.cells)
    return JSONResponse(row, 202, headers={"Location": f"/v1/reach/{row['id']}"})


@reach.get("/v1/reach/{rid}", response_model=dm.ReachStatus, **_STATUS)
async def get_reach(svc: ServiceDep, rid: IdPath):
    return await job_status(REACH, svc, rid)


@reach.post("/v1/reach/{rid}/cancel", response_model=dm.ReachStatus, **_STATUS)
async def cancel_reach(svc: ServiceDep, rid: IdPath):
    return await job_cancel(REACH, svc, rid)


@reach.get("/v1/reach/{rid}/result", responses={
    200: {"model": dm.ReachResult, "description": "The reach.json document "
          "(docs/contracts.md, \"Reach map\")"}, **error_responses(404, 409)})
async def reach_result(svc: ServiceDep, rid: IdPath):
    return FileResponse(await run_in_threadpool(
        REACH.file, svc, rid, "reach.json", "files", _NO_REACH_FILE), media_type=JSON)


@reach.get("/v1/reach/{rid}/reach.png", responses=_PNG, response_class=Response)
async def reach_png(svc: ServiceDep, rid: IdPath):
    return FileResponse(await run_in_threadpool(
        REACH.file, svc, rid, "reach.png", "files", _NO_REACH_FILE), media_type="image/png")
