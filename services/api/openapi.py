"""The OpenAPI document, completed in one place rather than in every route decorator:

- every operation declares its error answers as problem details (``Problem``,
  ``application/problem+json``; services/api/problems.py): 422 with the invalid fields for
  operations that take input, 401 where a key is needed, 404 where the path names a
  resource, 413 where there is a body, 429 (rate limit) and ``default`` for any other error;
- the raw-body uploads declare their body and media types (the routes read the request
  stream themselves, so FastAPI sees no body parameter): a client generator then has a
  ``body`` argument to give them.

``install(app)`` replaces ``app.openapi`` (and serves the docs pages offline: ``docs_pages``)."""

from __future__ import annotations

import json

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from services.api import docs_pages
from services.api.problems import MEDIA_TYPE
from services.api.schemas import Problem

_ARCHIVE = ("application/gzip", "application/x-tar", "application/zip", "application/octet-stream")
# (method, path) -> (media types of the raw body, what it is)
UPLOAD_BODIES: dict[tuple[str, str], tuple[tuple[str, ...], str]] = {
    ("put", "/v1/scans/{scan_id}/video"): (("video/mp4", "application/octet-stream"),
                                           "the 360° equirectangular video (2:1), streamed"),
    ("put", "/v1/scans/{scan_id}/reconstruction"): (_ARCHIVE, "a .tar, .tar.gz or .zip archive holding sparse/0/ "
                                                              "(COLMAP) and gaussians.ply, optionally images/, "
                                                              "masks/ and gt/"),
    ("put", "/v1/scans/{scan_id}/ground-truth"): (_ARCHIVE, "a .tar, .tar.gz or .zip archive holding gt/ "
                                                            "(objects.json, test_views.txt, …)"),
    ("put", "/v1/scans/{scan_id}/design"): (("application/x-step", "application/octet-stream"),
                                            "the building's design model: an IFC STEP file (IFC2X3, IFC4 or IFC4X3)"),
    ("put", "/v1/scans/{scan_id}/video/uploads/{upload_id}/parts/{number}"): (
        ("application/octet-stream",), "one part of a resumable video upload: exactly the part's bytes"),
}
_ERRORS = {
    "401": "No valid API key (Authorization: Bearer …)",
    "404": "No such resource in the caller's organisation",
    "413": "The request body is over the server's limit",
    "422": "Invalid request: `errors` names each invalid field",
    "429": "Rate limit exceeded: retry after the Retry-After header's seconds",
    "default": "Any other error, as problem details",
}
_METHODS = ("get", "put", "post", "delete", "patch")


def _problem_response(description: str) -> dict:
    return {"description": description,
            "content": {MEDIA_TYPE: {"schema": {"$ref": "#/components/schemas/Problem"}}}}


def complete(schema: dict) -> dict:
    """``schema`` (FastAPI's document) with the problem responses and upload bodies added."""
    components = schema.setdefault("components", {}).setdefault("schemas", {})
    problem = Problem.model_json_schema(ref_template="#/components/schemas/{model}")
    components.update(problem.pop("$defs", {}))
    components["Problem"] = problem
    for path, item in schema.get("paths", {}).items():
        for method in _METHODS:
            op = item.get(method)
            if op is None:
                continue
            if (method, path) in UPLOAD_BODIES:
                types, what = UPLOAD_BODIES[(method, path)]
                op["requestBody"] = {"required": True, "description": what,
                                     "content": {t: {"schema": {"type": "string", "format": "binary"}}
                                                 for t in types}}
            responses = op.setdefault("responses", {})
            codes = ["default"]
            if path != "/health":
                codes.append("429")
            if op.get("parameters") or "requestBody" in op:
                codes.append("422")
            if op.get("security"):
                codes.append("401")
            if "{" in path:
                codes.append("404")
            if "requestBody" in op:
                codes.append("413")
            for code in codes:
                responses[code] = _problem_response(_ERRORS[code])
    for name in ("HTTPValidationError", "ValidationError"):  # FastAPI's 422 body, replaced above
        if name in components and f'"#/components/schemas/{name}"' not in json.dumps(schema):
            del components[name]
    return schema


def install(app: FastAPI) -> None:
    def openapi() -> dict:
        if app.openapi_schema is None:
            app.openapi_schema = complete(get_openapi(
                title=app.title, version=app.version, openapi_version=app.openapi_version,
                description=app.description, routes=app.routes, tags=app.openapi_tags, servers=app.servers))
        return app.openapi_schema

    app.openapi = openapi
    docs_pages.install(app)  # /docs and /redoc with their assets served from the package, not a CDN
