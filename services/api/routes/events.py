"""GET /v1/jobs/{id}/events: a job's progress as server-sent events (docs/events.md).

The stream replays the job's recorded events after ``Last-Event-ID`` (all of them without
it), then polls for new ones every ``events_poll_s`` until the job's ``end``. Each poll is one
short session on a worker thread: a stream holds no database connection or transaction, and
no thread, while it waits."""

from __future__ import annotations

import asyncio
import json
import time
from typing import Annotated

from fastapi import APIRouter, Header, HTTPException, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse

from services.api.deps import CurrentOrg, OrgRef, org_job
from splatscan.infra import events
from splatscan.infra.scrub import scrub

router = APIRouter(tags=["jobs"])

BATCH = 200
RECONNECT_MS = 2000  # the client's wait before it reconnects (the SSE "retry" field)
MAX_EVENT_ID = 2**53


def _owned(sessions, job_id: str, org: OrgRef) -> None:
    with sessions() as s:
        org_job(job_id, s, org)  # 404 unless the job is the organisation's


def _frame(event: dict) -> str:
    data = {**scrub(event["data"]), "created_at": event["created_at"].isoformat()}
    return f"id: {event['seq']}\nevent: {event['kind']}\ndata: {json.dumps(data, separators=(',', ':'))}\n\n"


def _end_frame(status: str, error: str | None) -> str:
    """The end of a job whose end was not recorded (it finished before events existed)."""
    return f"event: end\ndata: {json.dumps({'status': status, 'error': scrub(error)}, separators=(',', ':'))}\n\n"


async def _stream(sessions, job_id: str, after: int, first: tuple, poll_s: float, keepalive_s: float):
    yield f"retry: {RECONNECT_MS}\n\n"
    status, error, batch = first
    quiet_since = time.monotonic()
    while True:
        for event in batch:
            yield _frame(event)
            after = event["seq"]
            if event["kind"] == "end":
                return
        if batch:
            quiet_since = time.monotonic()
        if len(batch) < BATCH:
            if status is None:  # the job (its scan) was deleted
                return
            if status in events.TERMINAL:
                yield _end_frame(status, error)
                return
            if time.monotonic() - quiet_since >= keepalive_s:
                yield ": keep-alive\n\n"
                quiet_since = time.monotonic()
            await asyncio.sleep(poll_s)
        status, error, batch = await run_in_threadpool(events.read_after, sessions, job_id, after, BATCH)


@router.get("/jobs/{job_id}/events", response_class=StreamingResponse, responses={
    200: {"content": {"text/event-stream": {}},
          "description": "`stage`, `progress` and `end` events (ids count per job), `: keep-alive` comments; "
                         "closed after `end`"},
    204: {"description": "the job ended and the client already has every event (Last-Event-ID): stop "
                         "reconnecting"},
    404: {"description": "no such job in this organisation"}})
async def job_events(job_id: str, request: Request, org: CurrentOrg,
                     last_event_id: Annotated[str | None, Header(description="resume after this event id")] = None):
    """The job's events as server-sent events (`text/event-stream`); see docs/events.md."""
    after = 0
    if last_event_id is not None and last_event_id.strip():
        try:
            after = int(last_event_id.strip())
        except ValueError:
            raise HTTPException(422, f"Last-Event-ID must be an event id (an integer), not {last_event_id[:40]!r}") \
                from None
        if not 0 <= after <= MAX_EVENT_ID:
            raise HTTPException(422, f"Last-Event-ID must be between 0 and {MAX_EVENT_ID}")
    sessions, settings = request.app.state.sessions, request.app.state.settings
    await run_in_threadpool(_owned, sessions, job_id, org)
    first = await run_in_threadpool(events.read_after, sessions, job_id, after, BATCH)
    status, _, batch = first
    if after > 0 and not batch and status in events.TERMINAL:
        return Response(status_code=204)
    stream = _stream(sessions, job_id, after, first, settings.events_poll_s, settings.events_keepalive_s)
    return StreamingResponse(stream, media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})
