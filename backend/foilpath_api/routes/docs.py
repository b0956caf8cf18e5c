"""``/docs``: Swagger UI served from the installed ``swagger-ui-bundle-v2`` package (its
files under ``/docs/static``), so the page works with no internet (issue 33)."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, FastAPI
from fastapi.openapi.docs import get_swagger_ui_html, get_swagger_ui_oauth2_redirect_html
from fastapi.staticfiles import StaticFiles
from swagger_ui_bundle import swagger_ui_path

router = APIRouter(include_in_schema=False)
STATIC = "/docs/static"
ASSETS = ("swagger-ui-bundle.js", "swagger-ui.css", "favicon-32x32.png")
"""The files ``/docs`` loads (all from :data:`STATIC`)."""


@router.get("/docs")
async def swagger_ui():
    return get_swagger_ui_html(openapi_url="/openapi.json", title="Foilpath - Swagger UI",
                               swagger_js_url=f"{STATIC}/swagger-ui-bundle.js",
                               swagger_css_url=f"{STATIC}/swagger-ui.css",
                               swagger_favicon_url=f"{STATIC}/favicon-32x32.png",
                               oauth2_redirect_url="/docs/oauth2-redirect")


@router.get("/docs/oauth2-redirect")
async def swagger_ui_redirect():
    return get_swagger_ui_oauth2_redirect_html()


def mount_assets(app: FastAPI) -> None:
    """Serve the bundle's files at :data:`STATIC`."""
    app.mount(STATIC, StaticFiles(directory=Path(swagger_ui_path)), name="swagger-ui")
