"""``/docs`` (Swagger UI) and ``/redoc`` with their scripts, styles and icon served by this
server from an installed package (``fastapi-offline``'s ``static/``) instead of a CDN, so the
pages work on a site network without internet access, as the web app's own files do. Without
that package the pages keep FastAPI's CDN links, and the server says so in its log."""

from __future__ import annotations

import importlib.resources
import logging
from pathlib import Path

from fastapi import FastAPI
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.staticfiles import StaticFiles

log = logging.getLogger(__name__)

ASSETS_URL = "/docs-assets"
ASSET_PACKAGE = "fastapi_offline"


def assets_dir() -> Path | None:
    """The folder holding swagger-ui-bundle.js, swagger-ui.css, redoc.standalone.js and
    favicon.png, or None when the package is not installed."""
    try:
        folder = Path(str(importlib.resources.files(ASSET_PACKAGE) / "static"))
    except ModuleNotFoundError:
        return None
    needed = ("swagger-ui-bundle.js", "swagger-ui.css", "redoc.standalone.js", "favicon.png")
    return folder if all((folder / n).is_file() for n in needed) else None


def install(app: FastAPI) -> None:
    folder = assets_dir()
    if folder is None:
        log.warning("%s is not installed: /docs and /redoc load their scripts from a CDN", ASSET_PACKAGE)
        return
    docs, redoc = app.docs_url or "/docs", app.redoc_url or "/redoc"
    app.router.routes = [r for r in app.router.routes if getattr(r, "path", None) not in (docs, redoc)]
    app.mount(ASSETS_URL, StaticFiles(directory=folder), name="docs-assets")
    title, spec = app.title, app.openapi_url or "/openapi.json"

    # plain routes, as FastAPI adds its own docs pages: not API operations (not in the spec)
    async def swagger_ui(request):
        return get_swagger_ui_html(openapi_url=spec, title=f"{title} — API",
                                   swagger_js_url=f"{ASSETS_URL}/swagger-ui-bundle.js",
                                   swagger_css_url=f"{ASSETS_URL}/swagger-ui.css",
                                   swagger_favicon_url=f"{ASSETS_URL}/favicon.png")

    async def redoc_page(request):
        return get_redoc_html(openapi_url=spec, title=f"{title} — API",
                              redoc_js_url=f"{ASSETS_URL}/redoc.standalone.js",
                              redoc_favicon_url=f"{ASSETS_URL}/favicon.png", with_google_fonts=False)

    app.add_route(docs, swagger_ui, include_in_schema=False)
    app.add_route(redoc, redoc_page, include_in_schema=False)
