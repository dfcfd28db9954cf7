"""Every error of the API as RFC 9457 problem details (``application/problem+json``):
``type`` (a stable URI per kind of problem), ``title`` (the HTTP status phrase), ``status``,
``detail`` (a human-readable string), ``instance`` (the request path) and, for invalid
requests, ``errors``: one ``{location, name, message}`` per invalid field.

``install(app)`` registers the handlers (HTTPException, request validation, the library's
SplatScanError, anything unhandled); the request guards of ``middleware.py`` build their
413/429 bodies with ``problem()`` too. Routes raise ``HTTPException`` as before, or
``ProblemError`` when they can name the invalid fields."""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from splatscan.errors import SplatScanError

log = logging.getLogger(__name__)

MEDIA_TYPE = "application/problem+json"
TYPE_BASE = "https://splatscan.dev/problems/"
# the slug of each status' problem type; statuses not listed use their phrase ("payment-required")
_SLUGS = {400: "bad-request", 401: "unauthorized", 404: "not-found", 405: "method-not-allowed",
          409: "conflict", 413: "payload-too-large", 422: "invalid-request", 429: "rate-limited",
          500: "internal-error", 501: "not-implemented"}


def _phrase(status: int) -> str:
    try:
        return HTTPStatus(status).phrase
    except ValueError:
        return "Error"


def problem_type(status: int) -> str:
    slug = _SLUGS.get(status) or _phrase(status).lower().replace(" ", "-").replace("'", "")
    return TYPE_BASE + slug


LONG_WORD = 120      # a run of non-space characters longer than this is shortened in an answer
MAX_TEXT = 2000      # and a whole text (detail, a field's message) cut at this length
_LONG_RUN = re.compile(rf"\S{{{LONG_WORD + 1},}}")


def bounded(text: str, limit: int = MAX_TEXT) -> str:
    """``text`` as an answer may quote it: a client's huge value (a 900 kB class name, a 60 kB
    id in the path) is shortened to its start and end with the number of characters left out,
    and the whole is cut at ``limit``, so that an error's size does not grow with the input."""
    def shorten(m: re.Match) -> str:
        run = m.group(0)
        return f"{run[:60]}…({len(run) - 80} characters)…{run[-20:]}"

    text = _LONG_RUN.sub(shorten, text)
    return text if len(text) <= limit else text[:limit] + f"… ({len(text) - limit} characters cut)"


def problem(status: int, detail: str, *, instance: str | None = None,
            errors: Sequence[dict] | None = None, extensions: dict[str, Any] | None = None) -> dict[str, Any]:
    """The problem document of one error (``errors`` only when given; ``extensions``: members of
    the problem's own, RFC 9457 §3.2, e.g. ``merged_into``); every text bounded."""
    body: dict[str, Any] = {**(extensions or {}), "type": problem_type(status), "title": _phrase(status),
                            "status": status, "detail": bounded(detail)}
    if instance is not None:
        body["instance"] = bounded(instance, 512)
    if errors is not None:
        body["errors"] = [{k: bounded(v) if isinstance(v, str) else v for k, v in e.items()}
                          for e in list(errors)[:100]]
    return body


def problem_response(request: Request, status: int, detail: str, *, errors: Sequence[dict] | None = None,
                     headers: dict[str, str] | None = None, extensions: dict[str, Any] | None = None) -> JSONResponse:
    return JSONResponse(problem(status, detail, instance=request.url.path, errors=errors, extensions=extensions),
                        status_code=status, headers=headers, media_type=MEDIA_TYPE)


def field_error(location: str, name: str, message: str) -> dict[str, str]:
    """One entry of ``errors``: where (``body``, ``query``, ``path``, ``header``), which field
    (dotted, e.g. ``params.codebook.tau_overlap``) and what is wrong with it."""
    return {"location": location, "name": name, "message": message}


class ProblemError(StarletteHTTPException):
    """An HTTPException that also names the invalid fields (the problem's ``errors``), or carries
    members of its own (``extensions``)."""

    def __init__(self, status_code: int, detail: str, errors: Sequence[dict] = (),
                 headers: dict[str, str] | None = None, extensions: dict[str, Any] | None = None):
        super().__init__(status_code, detail, headers)
        self.errors = list(errors)
        self.extensions = extensions


def validation_errors(errors: Sequence[dict]) -> list[dict[str, str]]:
    """FastAPI's validation errors (pydantic's ``loc``/``msg``) as ``errors`` entries."""
    out = []
    for e in errors:
        loc = [str(p) for p in e.get("loc", ())]
        location, name = (loc[0], ".".join(loc[1:])) if loc else ("body", "")
        out.append(field_error(location, name or location, str(e.get("msg", "invalid"))))
    return out


def summary(errors: Sequence[dict[str, str]], limit: int = 5) -> str:
    """One readable line naming the invalid fields, for ``detail``."""
    parts = [f"{e['location']}.{e['name']}: {e['message']}" if e["name"] != e["location"]
             else f"{e['location']}: {e['message']}" for e in errors[:limit]]
    more = f" (and {len(errors) - limit} more)" if len(errors) > limit else ""
    return "invalid request: " + "; ".join(parts) + more


async def _http_error(request: Request, exc: StarletteHTTPException):
    detail = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
    return problem_response(request, exc.status_code, detail, errors=getattr(exc, "errors", None),
                            headers=getattr(exc, "headers", None), extensions=getattr(exc, "extensions", None))


async def _validation_error(request: Request, exc: RequestValidationError):
    errors = validation_errors(exc.errors())
    return problem_response(request, 422, summary(errors), errors=errors)


async def _library_error(request: Request, exc: SplatScanError):
    return problem_response(request, 422, str(exc))


async def _unhandled(request: Request, exc: Exception):
    # the traceback goes to the log (Starlette re-raises after this answer); the client gets no internals
    return problem_response(request, 500, "internal error: the server could not complete the request")


def install(app: FastAPI) -> None:
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(SplatScanError, _library_error)
    app.add_exception_handler(Exception, _unhandled)
