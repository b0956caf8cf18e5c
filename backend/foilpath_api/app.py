"""The FastAPI application of the REST service (routes and shapes: docs/api.md).

:func:`create_app` builds it from :class:`~foilpath_api.settings.Settings`: the
:class:`~foilpath_api.service.Service` (store, worker pool started in the lifespan,
campaign and reach jobs), the error handlers (installed here, so a NaN body or any other
bad input is a 4xx, never a 500), authentication, CORS, the routers of
:mod:`foilpath_api.routes` (one per resource) and the OpenAPI document
(:mod:`foilpath_api.openapi`).
"""

from __future__ import annotations

import contextlib
import hmac
import logging

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse
from fastapi.routing import APIRoute
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

import foilpath

from .models import ApiValidationError, error
from .openapi import build_openapi
from .routes import ROUTERS
from .routes.docs import mount_assets
from .service import ApiError, Service
from .settings import Settings

log = logging.getLogger("foilpath_api")
API_VERSION = foilpath.__version__
"""``info.version`` of the OpenAPI document and ``/healthz``'s ``version``: the package's
version (the REST paths carry the API's major version, ``/v1``; docs/api.md, "Versions")."""

#: POST paths whose work runs in the worker pool (shed early when it is saturated).
_POOL_SUFFIXES = ("/v1/plan", "/v1/simulate", "/plan", "/simulate")


def _allowed_methods(app: FastAPI, scope: dict) -> list[str]:
    """Methods of every route whose path matches the request's (for a 405's Allow)."""
    methods: set[str] = set()
    for route in app.router.routes:
        match, _ = route.matches({**scope, "method": "\x00"})
        if match != Match.NONE and getattr(route, "methods", None):
            methods |= set(route.methods)
    return sorted(methods - {"HEAD", "OPTIONS"})


def _operation_id(route: APIRoute) -> str:
    """The OpenAPI ``operationId``: the route function's name (``post_plan``,
    ``get_campaign``), which a generated client names its function after."""
    return route.name


def _install_errors(app: FastAPI) -> None:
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


def _install_middleware(app: FastAPI, svc: Service) -> None:
    settings = svc.settings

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

    app = FastAPI(title="Foilpath", version=API_VERSION, lifespan=lifespan,
                  description="Mission planning for autonomous parafoil airdrop (docs/api.md).",
                  docs_url=None, redoc_url=None, generate_unique_id_function=_operation_id)
    app.state.service = svc
    _install_errors(app)
    _install_middleware(app, svc)
    for router in ROUTERS:
        app.include_router(router)
    mount_assets(app)
    app.openapi = lambda: build_openapi(app, settings, settings.api_token)
    return app
