"""The FastAPI application of the REST service (routes and shapes: docs/api.md).

:func:`create_app` builds it from :class:`~foilpath_api.settings.Settings`: the store,
the worker pool (started in the lifespan), the campaign jobs, the error handlers (installed
here, so a NaN body or any other bad input is a 4xx, never a 500), authentication and CORS.
"""

from __future__ import annotations

import contextlib
import hmac
import json
import logging
import math
import shutil
from pathlib import Path
from typing import Annotated, Literal

from fastapi import FastAPI, Query, Request
from fastapi import Path as PathParam
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse, JSONResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.formparsers import MultiPartException, MultiPartParser

import foilpath
from foilpath.io.files import write_bytes_atomic
from foilpath.io.terrains import BUILTIN_NAMES
from foilpath.scenario import SCENARIO_DIR, embedded_scenarios

from . import docs_models as dm
from . import vocabulary
from .campaigns import Campaigns, cancel_and_wait
from .exports import ExportError, export
from .models import (
    ApiValidationError,
    core_scenario_doc,
    error,
    json_schemas,
    openapi_components,
    parse_campaign_body,
    parse_scenario_body,
)
from .pool import Busy, TimedOut, WorkerDied, WorkerPool
from .settings import Settings
from .store import Store, new_id, now
from .terrains import Terrains, heights_payload, mesh_glb, upload_file_name

log = logging.getLogger("foilpath_api")
JSON = "application/json"
DRAIN_FACTOR = 4
"""An oversized body is read (and discarded) up to this many times the limit before the
413 is sent, so that an HTTP/1.1 client that writes its whole body first still reads
the answer instead of a reset; past that the connection is dropped."""


class ApiError(Exception):
    """An error answer: status, detail text, extra headers."""

    def __init__(self, status: int, detail: str, headers: dict | None = None):
        self.status = status
        self.detail = detail
        self.headers = headers or {}
        super().__init__(detail)


def not_found(kind: str, ident: str) -> ApiError:
    return ApiError(404, f"unknown {kind} id {ident!r}")


class _TooLarge(Exception):
    pass


async def _limited(request: Request, limit: int):
    """The request body in chunks; past ``limit`` bytes it drains (bounded) and raises."""
    n = 0
    stream = request.stream()
    async for chunk in stream:
        n += len(chunk)
        if n > limit:
            drained = n
            async for more in stream:
                drained += len(more)
                if drained > DRAIN_FACTOR * limit:
                    break
            raise _TooLarge()
        yield chunk


def _check_length(request: Request, limit: int, what: str) -> None:
    cl = request.headers.get("content-length")
    if cl is not None and cl.isdigit() and int(cl) > DRAIN_FACTOR * limit:
        raise ApiError(413, f"{what} of {int(cl)} bytes is over the limit of {limit} bytes")


async def read_json_body(request: Request, limit: int) -> bytes:
    """The raw JSON body, size-checked while it streams in (413) and typed (415)."""
    ctype = request.headers.get("content-type", "")
    media = ctype.split(";")[0].strip().lower()
    if media != JSON and not media.endswith("+json"):
        raise ApiError(415, f"the body must be JSON (Content-Type: {JSON}), got "
                       f"{ctype or 'no Content-Type'}")
    _check_length(request, limit, "the body")
    chunks = []
    try:
        async for chunk in _limited(request, limit):
            chunks.append(chunk)
    except _TooLarge:
        raise ApiError(413, f"the body is over the limit of {limit} bytes "
                       "(FOILPATH_MAX_BODY_MB)") from None
    return b"".join(chunks)


def _reply(raw: bytes, kind: str) -> bytes:
    """Result bytes of a worker reply, or the error it stands for."""
    tag, body = raw[:1], raw[1:]
    if tag == b"R":
        return body
    if tag == b"E":
        doc = json.loads(body)
        where = "form" if doc["type"] == "dem" else "body"
        raise ApiValidationError([error([where, *_split(loc)], msg, doc["type"])
                                  for loc, msg in doc["errors"]])
    log.error("%s failed in the worker:\n%s", kind, body.decode(errors="replace"))
    raise ApiError(500, f"{kind} failed inside the service (logged); this is a bug")


def _split(loc: str) -> list:
    if loc in ("(root)", "(file)", ""):
        return []
    out: list = []
    for part in loc.replace("[", ".[").split("."):
        if not part:
            continue
        if part.startswith("[") and part.endswith("]") and part[1:-1].isdigit():
            out.append(int(part[1:-1]))
        else:
            out.append(part)
    return out


class Service:
    """What the routes share: settings, store, terrains, pool, campaigns."""

    def __init__(self, settings: Settings):
        self.settings = settings
        self.store = Store(settings.data_dir)
        self.terrains = Terrains(self.store)
        self.pool = WorkerPool(settings.workers, settings.queue_limit, settings.queue_timeout_s,
                               warm=settings.warm_workers)
        self.campaigns = Campaigns(self.store, settings)
        self.interrupted_at_start = self.store.interrupt_unfinished()

    # ------------------------------------------------------------ scenario bodies
    def scenario_request(self, sc, loc_prefix: tuple = ("body",)) -> tuple[dict, str, str]:
        """(core scenario doc, terrain id, terrain kind) of a validated scenario."""
        ref = sc.terrain
        if hasattr(ref, "uploaded") and self.store.get_terrain(ref.uploaded) is None:
            raise ApiValidationError([error([*loc_prefix, "terrain", "uploaded"],
                                            f"no uploaded terrain has the id {ref.uploaded!r}",
                                            "unknown_terrain")])
        spec, tid = self.terrains.core_spec(ref)
        kind = "builtin" if "builtin" in spec else "uploaded"
        return core_scenario_doc(sc, spec, self.settings), tid, kind

    async def run(self, task: str, payload: dict, timeout_s: float, env: str) -> bytes:
        msg = json.dumps({"task": task, **payload}, allow_nan=False).encode()
        try:
            raw = await self.pool.call(msg, timeout_s)
        except Busy as exc:
            s = self.settings.retry_after_s
            raise ApiError(503, f"server busy: {exc}; retry after {s} s",
                           {"Retry-After": str(s)}) from None
        except TimedOut:
            raise ApiError(504, f"{task} exceeded the service's time limit of {timeout_s:g} s "
                           f"({env}); the computation was stopped") from None
        except WorkerDied as exc:
            if task == "terrain":
                raise ApiValidationError([error(["form", "file"], "the file could not be read "
                                                "as a DEM (the reader crashed)", "dem")]) from None
            raise ApiError(500, f"the worker running {task} died: {exc}") from None
        return _reply(raw, task)

    async def plan(self, sc, raw: bool = False) -> Response:
        doc, _, _ = self.scenario_request(sc)
        body = await self.run("plan", {"scenario": doc, "raw": raw},
                              self.settings.plan_timeout_s,
                              "FOILPATH_PLAN_TIMEOUT_S")
        return Response(body, media_type=JSON)

    async def simulate(self, sc, histories: bool) -> Response:
        doc, tid, kind = self.scenario_request(sc)
        body = await self.run("simulate", {"scenario": doc, "histories": histories},
                              self.settings.simulate_timeout_s, "FOILPATH_SIMULATE_TIMEOUT_S")
        sim_id, created = new_id("sim"), now()
        head = json.dumps({"id": sim_id, "created": created,
                           "terrain": {"id": tid, "kind": kind}})
        text = head[:-1] + "," + body.decode()[1:]
        miss = _miss(body)
        await run_in_threadpool(self.store.add_simulation, sim_id, created, sc.name, tid, miss,
                                text)
        return Response(text, status_code=201, media_type=JSON,
                        headers={"Location": f"/v1/simulations/{sim_id}"})


def _miss(body: bytes) -> float | None:
    i = body.find(b'"miss_distance_m":')
    if i < 0:
        return None
    j = i + len(b'"miss_distance_m":')
    k = j
    while k < len(body) and body[k:k + 1] not in (b",", b"}"):
        k += 1
    try:
        v = float(body[j:k])
    except ValueError:
        return None
    return v if math.isfinite(v) else None


# --------------------------------------------------------------------------- app

def _allowed_methods(app: FastAPI, scope: dict) -> list[str]:
    """Methods of every route whose path matches the request's (for a 405's Allow)."""
    from starlette.routing import Match

    methods: set[str] = set()
    for route in app.router.routes:
        match, _ = route.matches({**scope, "method": "\x00"})
        if match != Match.NONE and getattr(route, "methods", None):
            methods |= set(route.methods)
    return sorted(methods - {"HEAD", "OPTIONS"})


def _error_responses(*codes: int) -> dict:
    base = {422: {"model": dm.ValidationErrorBody, "description": "Validation error"}}
    texts = {400: "Malformed request", 401: "Missing or wrong bearer token",
             404: "Unknown id", 409: "Conflict with the resource's state",
             413: "Body over the size limit", 415: "Body is not JSON",
             503: "Server busy (header Retry-After)", 504: "Time limit exceeded",
             500: "Internal error (a bug)"}
    out = {c: base[c] if c == 422 else {"model": dm.ErrorBody, "description": texts[c]}
           for c in (*codes, 401)}
    return out


def _json_body(ref: str) -> dict:
    if ref == "ServiceScenario":
        example = json.loads((SCENARIO_DIR / "paper-nominal.json").read_text())
    else:
        example = {"name": "example", "base": "paper-nominal", "runs": 2, "seed": 1}
    return {"requestBody": {"required": True, "content": {JSON: {"schema": {
        "$ref": f"#/components/schemas/{ref}"}, "example": example}}}}


_UPLOAD_BODY = {"requestBody": {"required": True, "content": {"multipart/form-data": {
    "schema": {"type": "object", "required": ["file"], "properties": {
        "file": {"type": "string", "format": "binary"},
        "name": {"type": "string", "maxLength": 200},
        "ref_lat": {"type": "number", "minimum": -90, "maximum": 90},
        "ref_lon": {"type": "number", "minimum": -180, "maximum": 180},
        "crop_north_min_m": {"type": "number"}, "crop_north_max_m": {"type": "number"},
        "crop_east_min_m": {"type": "number"}, "crop_east_max_m": {"type": "number"},
        "spacing_m": {"type": "number", "exclusiveMinimum": 0, "maximum": 10000},
        "fill_voids": {"type": "string", "enum": ["interpolate", "refuse"]}}}}}}}

IdPath = Annotated[str, PathParam(max_length=64)]
RawQuery = Annotated[bool, Query(description=(
    "Also return the planner's answer alone (the scenario's nominal wind, no energy "
    "reserve) as `raw_plan`. The plan itself is always the one the flight starts on."))]


#: POST paths whose work runs in the worker pool (shed early when it is saturated).
_POOL_SUFFIXES = ("/v1/plan", "/v1/simulate", "/plan", "/simulate")


def create_app(settings: Settings | None = None) -> FastAPI:
    """The service's ASGI application.

    Parameters
    ----------
    settings : Settings, optional
        Default: from the environment (``FOILPATH_*``).
    """
    settings = settings or Settings()
    svc = Service(settings)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI):
        svc.campaigns.start()
        await svc.pool.start()
        try:
            yield
        finally:
            await run_in_threadpool(svc.campaigns.shutdown)
            svc.pool.close()

    app = FastAPI(title="Foilpath", version=foilpath.__version__ if hasattr(
        foilpath, "__version__") else "0.1.0", lifespan=lifespan,
        description="Mission planning for autonomous parafoil airdrop (docs/api.md).")
    app.state.service = svc
    app.include_router(vocabulary.router)
    version = app.version

    # ---------------------------------------------------------------- errors
    @app.exception_handler(ApiError)
    async def _api_error(request: Request, exc: ApiError):
        return JSONResponse({"detail": exc.detail}, exc.status, headers=exc.headers)

    @app.exception_handler(ApiValidationError)
    async def _validation(request: Request, exc: ApiValidationError):
        return JSONResponse({"detail": exc.errors}, 422)

    @app.exception_handler(RequestValidationError)
    async def _request_validation(request: Request, exc: RequestValidationError):
        errs = []
        for e in exc.errors():
            msg = e.get("msg", "invalid")
            if msg.startswith("Value error, "):
                msg = msg[len("Value error, "):]
            errs.append(error(list(e.get("loc", [])), msg, e.get("type", "value_error")))
        return JSONResponse({"detail": jsonable_encoder(errs)}, 422)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException):
        headers = dict(getattr(exc, "headers", None) or {})
        if exc.status_code == 405:  # one route per method: Allow names them all
            headers["Allow"] = ", ".join(_allowed_methods(app, request.scope))
        return JSONResponse({"detail": str(exc.detail)}, exc.status_code, headers=headers)

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception):
        log.exception("unexpected error on %s %s", request.method, request.url.path)
        return JSONResponse({"detail": f"internal error ({type(exc).__name__}); this is a bug"},
                            500)

    # ------------------------------------------------------------ middleware
    @app.middleware("http")
    async def _shed(request: Request, call_next):
        # Past saturation, refuse work for the pool before its body is read and validated:
        # a 503 then costs the event loop next to nothing, so it stays fast under overload.
        if (request.method == "POST" and request.url.path.endswith(_POOL_SUFFIXES)
                and svc.pool.saturated()):
            s = settings.retry_after_s
            return JSONResponse({"detail": f"server busy: {settings.queue_limit} requests are "
                                 f"already waiting for a worker (FOILPATH_QUEUE_LIMIT); retry "
                                 f"after {s} s"}, 503, headers={"Retry-After": str(s)})
        return await call_next(request)

    token = settings.api_token
    if token:
        expected = f"Bearer {token}".encode()

        @app.middleware("http")
        async def _auth(request: Request, call_next):
            if request.url.path == "/healthz" or request.method == "OPTIONS":
                return await call_next(request)
            got = request.headers.get("authorization", "").encode()
            if not hmac.compare_digest(got, expected):
                return JSONResponse({"detail": "missing or wrong bearer token "
                                     "(Authorization: Bearer <FOILPATH_API_TOKEN>)"}, 401,
                                    headers={"WWW-Authenticate": "Bearer"})
            return await call_next(request)

    if settings.cors_origin_list:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origin_list,
                           allow_methods=["GET", "POST", "PUT", "DELETE"],
                           allow_headers=["Authorization", "Content-Type"])

    # -------------------------------------------------------------- service
    @app.get("/healthz", response_model=dm.Health, tags=["service"])
    async def healthz():
        return {"status": "ok", "version": version, "workers": settings.workers}

    @app.get("/v1/limits", responses=_error_responses(), tags=["service"],
             response_model=dm.Limits)
    async def limits():
        return settings.limits()

    @app.get("/v1/schema/scenario", responses=_error_responses(), tags=["service"])
    async def schema_scenario() -> dict:
        return json_schemas(settings)["scenario"]

    @app.get("/v1/schema/campaign", responses=_error_responses(), tags=["service"])
    async def schema_campaign() -> dict:
        return json_schemas(settings)["campaign"]

    # -------------------------------------------------------------- samples
    @app.get("/v1/samples", response_model=dm.SampleList, responses=_error_responses(),
             tags=["samples"])
    async def samples():
        out = []
        for name in embedded_scenarios():
            doc = json.loads((SCENARIO_DIR / f"{name}.json").read_text())
            out.append({"name": name, "description": doc.get("description", ""),
                        "terrain": (doc.get("terrain") or {}).get("builtin", "flat")})
        return {"samples": out}

    @app.get("/v1/samples/{name}", responses=_error_responses(404), tags=["samples"])
    async def sample(name: IdPath) -> dict:
        if name not in embedded_scenarios():
            raise ApiError(404, f"unknown sample {name!r}; samples: "
                           f"{', '.join(embedded_scenarios())}")
        return json.loads((SCENARIO_DIR / f"{name}.json").read_text())

    @app.get("/v1/campaign-presets", response_model=dm.PresetList,
             responses=_error_responses(), tags=["samples"])
    async def presets():
        from foilpath.campaign.presets import preset_names, preset_path
        out = []
        for name in preset_names():
            doc = json.loads(preset_path(name).read_text())
            out.append({"name": name, "description": doc.get("description", ""),
                        "runs": int(doc.get("runs", 100))})
        return {"presets": out}

    @app.get("/v1/campaign-presets/{name}", responses=_error_responses(404), tags=["samples"])
    async def preset(name: IdPath) -> dict:
        from foilpath.campaign.presets import preset_names, preset_path
        if name not in preset_names():
            raise ApiError(404, f"unknown campaign preset {name!r}; presets: "
                           f"{', '.join(preset_names())}")
        return json.loads(preset_path(name).read_text())

    # ------------------------------------------------------- plan / simulate
    plan_errors = _error_responses(413, 415, 422, 503, 504)

    @app.post("/v1/plan", openapi_extra=_json_body("ServiceScenario"), tags=["plan"],
              responses={200: {"model": dm.PlanOut, "description": "The plan"},
                         **plan_errors})
    async def post_plan(request: Request, raw: RawQuery = False):
        body = await read_json_body(request, settings.max_body_bytes)
        return await svc.plan(parse_scenario_body(body, settings), raw)

    @app.post("/v1/simulate", openapi_extra=_json_body("ServiceScenario"), status_code=201,
              tags=["simulate"], responses={201: {"model": dm.SimulationOut,
                                                  "description": "The stored result"},
                                            **plan_errors})
    async def post_simulate(request: Request, histories: bool = True):
        raw = await read_json_body(request, settings.max_body_bytes)
        return await svc.simulate(parse_scenario_body(raw, settings), histories)

    def _stored_scenario(sid: str):
        text = svc.store.get_scenario(sid)
        if text is None:
            raise not_found("scenario", sid)
        return parse_scenario_body(text, settings)

    @app.post("/v1/scenarios/{sid}/plan", tags=["plan"],
              responses={200: {"model": dm.PlanOut, "description": "The plan"},
                         **_error_responses(404, 422, 503, 504)})
    async def plan_stored(sid: IdPath, raw: RawQuery = False):
        return await svc.plan(_stored_scenario(sid), raw)

    @app.post("/v1/scenarios/{sid}/simulate", status_code=201, tags=["simulate"],
              responses={201: {"model": dm.SimulationOut, "description": "The stored result"},
                         **_error_responses(404, 422, 503, 504)})
    async def simulate_stored(sid: IdPath, histories: bool = True):
        return await svc.simulate(_stored_scenario(sid), histories)

    @app.get("/v1/simulations", response_model=dm.SimulationList, tags=["simulate"],
             responses=_error_responses())
    async def simulations():
        rows = await run_in_threadpool(svc.store.list_simulations)
        return {"simulations": rows}

    @app.get("/v1/simulations/{sim_id}", tags=["simulate"],
             responses={200: {"model": dm.SimulationOut, "description": "The stored result"},
                        **_error_responses(404)})
    async def simulation(sim_id: IdPath):
        text = await run_in_threadpool(svc.store.get_simulation, sim_id)
        if text is None:
            raise not_found("simulation", sim_id)
        return Response(text, media_type=JSON)

    @app.delete("/v1/simulations/{sim_id}", status_code=204, tags=["simulate"],
                responses=_error_responses(404))
    async def delete_simulation(sim_id: IdPath):
        if not await run_in_threadpool(svc.store.delete_simulation, sim_id):
            raise not_found("simulation", sim_id)
        return Response(status_code=204)

    @app.get("/v1/simulations/{sim_id}/export", tags=["simulate"],
             responses={200: {"description": "The export file", "content": {
                 "application/vnd.google-earth.kml+xml": {}, "application/geo+json": {},
                 "text/csv": {}}}, **_error_responses(404, 422)})
    async def export_simulation(
            sim_id: IdPath, format: Literal["kml", "geojson", "csv"] = "geojson",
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

    # ------------------------------------------------------------ scenarios
    @app.post("/v1/scenarios", status_code=201, openapi_extra=_json_body("ServiceScenario"),
              tags=["scenarios"], response_model=dm.ScenarioMeta,
              responses=_error_responses(413, 415, 422))
    async def create_scenario(request: Request):
        raw = await read_json_body(request, settings.max_body_bytes)
        sc = parse_scenario_body(raw, settings)
        svc.scenario_request(sc)
        meta = await run_in_threadpool(svc.store.add_scenario, sc.name, raw.decode())
        return JSONResponse(meta, 201, headers={"Location": f"/v1/scenarios/{meta['id']}"})

    @app.get("/v1/scenarios", response_model=dm.ScenarioList, tags=["scenarios"],
             responses=_error_responses())
    async def list_scenarios():
        return {"scenarios": await run_in_threadpool(svc.store.list_scenarios)}

    @app.get("/v1/scenarios/{sid}", tags=["scenarios"],
             responses={200: {"description": "The scenario file as it was sent",
                              "content": {JSON: {"schema": {"type": "object"}}}},
                        **_error_responses(404)})
    async def get_scenario(sid: IdPath):
        text = await run_in_threadpool(svc.store.get_scenario, sid)
        if text is None:
            raise not_found("scenario", sid)
        return Response(text, media_type=JSON)

    @app.put("/v1/scenarios/{sid}", openapi_extra=_json_body("ServiceScenario"),
             tags=["scenarios"], response_model=dm.ScenarioMeta,
             responses=_error_responses(404, 413, 415, 422))
    async def put_scenario(sid: IdPath, request: Request):
        if await run_in_threadpool(svc.store.get_scenario, sid) is None:
            raise not_found("scenario", sid)
        raw = await read_json_body(request, settings.max_body_bytes)
        sc = parse_scenario_body(raw, settings)
        svc.scenario_request(sc)
        meta = await run_in_threadpool(svc.store.update_scenario, sid, sc.name, raw.decode())
        if meta is None:
            raise not_found("scenario", sid)
        return meta

    @app.delete("/v1/scenarios/{sid}", status_code=204, tags=["scenarios"],
                responses=_error_responses(404))
    async def delete_scenario(sid: IdPath):
        if not await run_in_threadpool(svc.store.delete_scenario, sid):
            raise not_found("scenario", sid)
        return Response(status_code=204)

    # ------------------------------------------------------------- terrains
    def _hf(tid: str):
        hf = svc.terrains.heightfield(tid)
        if hf is None:
            raise not_found("terrain", tid)
        return hf

    @app.get("/v1/terrains", response_model=dm.TerrainList, tags=["terrains"],
             responses=_error_responses())
    async def list_terrains():
        return {"terrains": await run_in_threadpool(svc.terrains.list)}

    @app.post("/v1/terrains", status_code=201, openapi_extra=_UPLOAD_BODY, tags=["terrains"],
              response_model=dm.TerrainMeta,
              responses=_error_responses(400, 413, 422, 503, 504))
    async def upload_terrain(request: Request):
        return await _upload(svc, request)

    @app.get("/v1/terrains/{tid}", response_model=dm.TerrainMeta, tags=["terrains"],
             responses=_error_responses(404))
    async def terrain(tid: IdPath):
        meta = await run_in_threadpool(svc.terrains.metadata, tid)
        if meta is None:
            raise not_found("terrain", tid)
        return meta

    @app.delete("/v1/terrains/{tid}", status_code=204, tags=["terrains"],
                responses=_error_responses(404, 409))
    async def delete_terrain(tid: IdPath):
        if tid in BUILTIN_NAMES:
            raise ApiError(409, f"{tid!r} is a built-in terrain and cannot be deleted")
        if not await run_in_threadpool(svc.store.delete_terrain, tid):
            raise not_found("terrain", tid)
        svc.terrains.forget(tid)
        return Response(status_code=204)

    @app.get("/v1/terrains/{tid}/mesh.glb", tags=["terrains"],
             responses={200: {"description": "Binary glTF", "content": {
                 "model/gltf-binary": {}}}, **_error_responses(404, 422)})
    async def terrain_mesh(tid: IdPath,
                           max_vertices: Annotated[int, Query(ge=4, le=2_000_000)] = 250_000):
        hf = await run_in_threadpool(_hf, tid)
        data = await run_in_threadpool(mesh_glb, hf, max_vertices)
        return Response(data, media_type="model/gltf-binary")

    @app.get("/v1/terrains/{tid}/heights", response_model=dm.Heights, tags=["terrains"],
             responses=_error_responses(404, 422))
    async def terrain_heights(
            tid: IdPath, max_nodes: Annotated[int, Query(ge=4, le=25_000_000)] = 1_000_000):
        hf = await run_in_threadpool(_hf, tid)
        doc = await run_in_threadpool(heights_payload, tid, hf, max_nodes)
        return JSONResponse(doc)

    # ------------------------------------------------------------ campaigns
    def _status(cid: str, with_summary: bool = True) -> dict:
        row = svc.store.get_campaign(cid, "id, name, status, done, total, methods, created, "
                                     "started, finished, error, summary")
        if row is None:
            raise not_found("campaign", cid)
        live = svc.campaigns.live_progress(cid)
        if live is not None and row["status"] == "running":
            row["done"] = live[0]
        row["methods"] = json.loads(row["methods"])
        summary = row.pop("summary")
        if with_summary and summary is not None:
            row["summary"] = json.loads(summary)
        return row

    @app.post("/v1/campaigns", status_code=202, openapi_extra=_json_body("ServiceCampaign"),
              tags=["campaigns"], response_model=dm.CampaignAccepted,
              responses=_error_responses(413, 415, 422))
    async def create_campaign(
            request: Request,
            guidance: Literal["campaign", "bezier", "baseline", "both"] = "campaign"):
        raw = await read_json_body(request, settings.max_body_bytes)
        methods = ["bezier", "baseline"] if guidance == "both" else None
        c = parse_campaign_body(raw, settings, 2 if methods else 1)
        methods = methods or [c.method if guidance == "campaign" else guidance]
        doc, _, _ = svc.scenario_request(c.base, ("body", "base"))
        core = c.model_dump(mode="json")
        core["base"] = doc
        row = await run_in_threadpool(svc.campaigns.submit, c.name, core, methods, guidance)
        return JSONResponse(row, 202, headers={"Location": f"/v1/campaigns/{row['id']}"})

    @app.get("/v1/campaigns", response_model=dm.CampaignList, tags=["campaigns"],
             responses=_error_responses())
    async def list_campaigns():
        rows = await run_in_threadpool(svc.store.list_campaigns)
        for r in rows:
            r["methods"] = json.loads(r["methods"])
        return {"campaigns": rows}

    @app.get("/v1/campaigns/{cid}", response_model=dm.CampaignStatus,
             response_model_exclude_unset=True, tags=["campaigns"],
             responses=_error_responses(404))
    async def campaign(cid: IdPath):
        return await run_in_threadpool(_status, cid)

    @app.post("/v1/campaigns/{cid}/cancel", response_model=dm.CampaignStatus,
              response_model_exclude_unset=True, tags=["campaigns"],
              responses=_error_responses(404))
    async def cancel_campaign(cid: IdPath):
        # a running job stops within a poll of the executor
        return await cancel_and_wait(svc.campaigns, _status, cid, timeout_s=5.0)

    @app.post("/v1/campaigns/{cid}/resubmit", status_code=202, tags=["campaigns"],
              response_model=dm.CampaignAccepted, responses=_error_responses(404))
    async def resubmit_campaign(cid: IdPath):
        row = await run_in_threadpool(svc.store.get_campaign, cid)
        if row is None:
            raise not_found("campaign", cid)
        new = await run_in_threadpool(svc.campaigns.submit, row["name"], json.loads(row["doc"]),
                                      json.loads(row["methods"]), row["guidance"])
        return JSONResponse(new, 202, headers={"Location": f"/v1/campaigns/{new['id']}"})

    @app.get("/v1/campaigns/{cid}/runs", response_model=dm.CampaignRuns, tags=["campaigns"],
             responses=_error_responses(404))
    async def campaign_runs(cid: IdPath):
        row = await run_in_threadpool(svc.store.get_campaign, cid, "id, status, runs")
        if row is None:
            raise not_found("campaign", cid)
        runs = row["runs"] or "[]"
        return Response(f'{{"id":"{cid}","status":"{row["status"]}","runs":{runs}}}',
                        media_type=JSON)

    def _png(cid: str, name: str):
        row = svc.store.get_campaign(cid, "plots")
        if row is None:
            raise not_found("campaign", cid)
        path = svc.store.campaign_dir(cid) / name
        if not row["plots"] or not path.is_file():
            raise ApiError(409, f"campaign {cid} has no finished method yet: no {name}")
        return path

    png = {200: {"description": "PNG", "content": {"image/png": {}}},
           **_error_responses(404, 409)}

    @app.get("/v1/campaigns/{cid}/impacts.png", tags=["campaigns"], responses=png)
    async def impacts_png(cid: IdPath):
        return FileResponse(await run_in_threadpool(_png, cid, "impacts.png"),
                            media_type="image/png")

    @app.get("/v1/campaigns/{cid}/solve_times.png", tags=["campaigns"], responses=png)
    async def solve_times_png(cid: IdPath):
        return FileResponse(await run_in_threadpool(_png, cid, "solve_times.png"),
                            media_type="image/png")

    # ---------------------------------------------------------------- reach
    from .reach import add_reach_routes

    add_reach_routes(app, svc)

    # -------------------------------------------------------------- openapi
    def openapi() -> dict:
        if app.openapi_schema is None:
            sch = get_openapi(title=app.title, version=app.version,
                              description=app.description, routes=app.routes)
            comps = sch.setdefault("components", {}).setdefault("schemas", {})
            comps.update(openapi_components(settings))
            if token:
                sch["components"]["securitySchemes"] = {
                    "bearer": {"type": "http", "scheme": "bearer"}}
                sch["security"] = [{"bearer": []}]
            app.openapi_schema = sch
        return app.openapi_schema

    app.openapi = openapi
    return app


async def _upload(svc: Service, request: Request) -> JSONResponse:
    s = svc.settings
    limit = s.max_upload_bytes
    ctype = request.headers.get("content-type", "")
    if not ctype.lower().startswith("multipart/form-data"):
        raise ApiError(400, "upload the DEM as multipart/form-data with a 'file' field")
    _check_length(request, limit, "the upload")
    parser = MultiPartParser(request.headers, _limited(request, limit), max_files=1,
                             max_fields=20, max_part_size=64 * 1024)
    try:
        form = await parser.parse()
    except _TooLarge:
        raise ApiError(413, f"the upload is over the limit of {limit} bytes "
                       "(FOILPATH_MAX_UPLOAD_MB)") from None
    except MultiPartException as exc:
        raise ApiError(400, f"malformed multipart body: {exc.message}") from None
    try:
        return await _store_upload(svc, form)
    finally:
        await form.close()


def _form_float(form, name: str, errs: list, lo: float, hi: float) -> float | None:
    v = form.get(name)
    if v is None or v == "":
        return None
    if not isinstance(v, str):
        errs.append(error(["form", name], "must be a number, not a file", "float_type"))
        return None
    try:
        x = float(v)
    except ValueError:
        errs.append(error(["form", name], f"not a number: {v[:40]!r}", "float_parsing"))
        return None
    if not (math.isfinite(x) and lo <= x <= hi):
        errs.append(error(["form", name], f"must be a finite number in [{lo:g}, {hi:g}]",
                          "value_error"))
        return None
    return x


async def _store_upload(svc: Service, form) -> JSONResponse:
    errs: list = []
    f = form.get("file")
    if f is None or isinstance(f, str):
        raise ApiValidationError([error(["form", "file"], "a DEM file is required",
                                        "missing")])
    fname = upload_file_name(f.filename or "")
    if fname is None:
        errs.append(error(["form", "file"], "unsupported file type: give a GeoTIFF (.tif), "
                          "DTED (.dt0/.dt1/.dt2), SRTM .hgt, .zip or Foilpath .npz", "dem"))
    opts: dict = {}
    lat = _form_float(form, "ref_lat", errs, -90.0, 90.0)
    lon = _form_float(form, "ref_lon", errs, -180.0, 180.0)
    if (lat is None) != (lon is None):
        errs.append(error(["form", "ref_lat"], "give both ref_lat and ref_lon, or neither",
                          "value_error"))
    elif lat is not None:
        opts.update(ref_lat=lat, ref_lon=lon)
    crop_keys = ("crop_north_min_m", "crop_north_max_m", "crop_east_min_m", "crop_east_max_m")
    crop = [_form_float(form, k, errs, -1e6, 1e6) for k in crop_keys]
    given = [c is not None for c in crop]
    if any(given) and not all(given):
        errs.append(error(["form", "crop_north_min_m"], "give all four crop bounds or none",
                          "value_error"))
    elif all(given):
        if crop[1] <= crop[0] or crop[3] <= crop[2]:
            errs.append(error(["form", "crop_north_max_m"], "crop maxima must exceed minima",
                              "value_error"))
        opts["crop"] = crop
    sp = _form_float(form, "spacing_m", errs, 1e-3, 1e4)
    if sp is not None:
        opts["spacing_m"] = sp
    fill = form.get("fill_voids")
    if fill not in (None, "", "interpolate", "refuse"):
        errs.append(error(["form", "fill_voids"], "must be 'interpolate' or 'refuse'",
                          "literal_error"))
    elif fill:
        opts["fill_voids"] = fill
    name = form.get("name")
    if name is not None and (not isinstance(name, str) or len(name) > 200):
        errs.append(error(["form", "name"], "a text of at most 200 characters",
                          "string_too_long"))
    if fname is not None and fname.endswith(".npz") and "ref_lat" in opts:
        errs.append(error(["form", "ref_lat"], "an NPZ grid is already local: no reference "
                          "point", "value_error"))
    if errs:
        raise ApiValidationError(errs)
    tid = new_id("tr")
    d = svc.store.terrain_dir(tid)
    src = d / fname
    try:
        await run_in_threadpool(_save_upload, f.file, src)
        label = name or Path(f.filename or "upload").name.split(".")[0] or "upload"
        opts["name"] = label
        if fname.endswith(".npz"):
            opts.pop("name")
        body = await svc.run("terrain", {"path": str(src), "options": opts,
                                         "out": str(d / "grid.npz")},
                             svc.settings.terrain_timeout_s, "FOILPATH_TERRAIN_TIMEOUT_S")
        meta = {"id": tid, "kind": "uploaded", "created": now(), **json.loads(body),
                "suggested_target": None}
        meta["name"] = label
        meta["source_file"] = fname
        await run_in_threadpool(svc.store.add_terrain, tid, label, meta["created"], meta)
    except BaseException:
        shutil.rmtree(d, ignore_errors=True)
        raise
    return JSONResponse(meta, 201, headers={"Location": f"/v1/terrains/{tid}"})


def _save_upload(fh, dst: Path) -> None:
    fh.seek(0)
    chunks = []
    while True:
        b = fh.read(1 << 20)
        if not b:
            break
        chunks.append(b)
    write_bytes_atomic(dst, b"".join(chunks))
