"""The record of what happens to a job (docs/events.md): the state machine (``worker.py``,
``jobs.cancel_job``, ``watchdog.py``) calls ``record`` inside the transaction of each change,
so an event exists exactly when its change was committed:

- ``stage``: a stage started (``running``) or ended (``succeeded`` / ``failed`` / ``cancelled``);
- ``progress``: a stage's progress, as often as the worker writes it (at most once a second);
- ``end``: the job's final status and error.

Each event gets the next ``seq`` of its job under the job's row lock, so the events of a job
commit in ``seq`` order and a reader asking for ``seq > n`` never skips one (GET
/v1/jobs/{id}/events polls exactly that). The same call writes the webhook outbox: one
``WebhookDelivery`` per organisation webhook subscribed to the event's type
(``splatscan.infra.webhooks`` sends them)."""

from __future__ import annotations

import json
from datetime import UTC

from sqlalchemy import func, select
from sqlalchemy.orm import Session, sessionmaker

from splatscan.infra.db import Job, JobEvent, Scan, StageRun, Webhook, WebhookDelivery, utcnow

KINDS = ("stage", "progress", "end")
TERMINAL = ("succeeded", "failed", "cancelled")
# what a webhook may subscribe to: the job's end and the stages' starts and ends (no progress)
WEBHOOK_EVENT_TYPES = ("job.succeeded", "job.failed", "job.cancelled",
                       "stage.started", "stage.succeeded", "stage.failed", "stage.cancelled")


def webhook_type(kind: str, data: dict) -> str | None:
    """The webhook event type of a job event, or None (progress is for the stream only)."""
    if kind == "end":
        return f"job.{data['status']}"
    if kind == "stage":
        return "stage.started" if data["status"] == "running" else f"stage.{data['status']}"
    return None


def record(session: Session, job: Job | str, kind: str, data: dict) -> JobEvent:
    """Add the event (and its webhook deliveries) to ``session``'s transaction."""
    if kind not in KINDS:
        raise ValueError(f"unknown job event kind {kind!r}; kinds are {KINDS}")
    job_id = job if isinstance(job, str) else job.id
    # the job's row lock first (a no-op where the caller holds it), before anything pending is
    # flushed: the workers and the cancel route lock the job before its stage runs
    with session.no_autoflush:
        session.execute(select(Job.id).where(Job.id == job_id).with_for_update())
    session.flush()
    seq = (session.scalar(select(func.max(JobEvent.seq)).where(JobEvent.job_id == job_id)) or 0) + 1
    event = JobEvent(job_id=job_id, seq=seq, kind=kind, data=data, created_at=utcnow())
    session.add(event)
    etype = webhook_type(kind, data)
    if etype is not None:
        session.flush()  # the event's id names the payload
        _outbox(session, job_id, event, etype)
    return event


def stage(session: Session, job: Job, run: StageRun) -> JobEvent:
    """The stage run's current status (running when it started; its end otherwise)."""
    return record(session, job, "stage", {"stage": run.stage, "status": run.status, "attempt": run.attempts,
                                          "error": run.error})


def progress(session: Session, run: StageRun) -> JobEvent:
    return record(session, run.job_id, "progress", {"stage": run.stage, "progress": run.progress,
                                                    "message": run.message})


def end(session: Session, job: Job) -> JobEvent:
    return record(session, job, "end", {"status": job.status, "error": job.error})


def _outbox(session: Session, job_id: str, event: JobEvent, etype: str) -> None:
    scan_id, org_id = session.execute(select(Job.scan_id, Scan.org_id).join(Scan, Scan.id == Job.scan_id)
                                      .where(Job.id == job_id)).one()
    hooks = [h for h in session.scalars(select(Webhook).where(Webhook.org_id == org_id)).all() if etype in h.events]
    if not hooks:
        return
    from splatscan.infra.scrub import scrub  # what clients see names no server path or host (as the API does)

    event_id = f"evt_{event.id}"
    body = json.dumps({"id": event_id, "type": etype, "created_at": event.created_at.isoformat(),
                       "data": scrub({"job_id": job_id, "scan_id": scan_id, **event.data})},
                      separators=(",", ":"), sort_keys=True)
    for h in hooks:
        session.add(WebhookDelivery(webhook_id=h.id, event_id=event_id, event_type=etype, body=body,
                                    status="pending", attempts=0, next_attempt_at=event.created_at,
                                    created_at=event.created_at))


def read_after(sessions: sessionmaker, job_id: str, after: int, limit: int = 200
               ) -> tuple[str | None, str | None, list[dict]]:
    """(the job's status, its error, its events with ``seq > after`` in order, at most
    ``limit``); status None when the job is gone. One short session: nothing is held after.
    The status is read first: an ``end`` committed with a final status is then among the
    events read after it."""
    with sessions() as s:
        row = s.execute(select(Job.status, Job.error).where(Job.id == job_id)).first()
        if row is None:
            return None, None, []
        events = s.execute(select(JobEvent.seq, JobEvent.kind, JobEvent.data, JobEvent.created_at)
                           .where(JobEvent.job_id == job_id, JobEvent.seq > after)
                           .order_by(JobEvent.seq).limit(limit)).all()
    return row.status, row.error, [{"seq": e.seq, "kind": e.kind, "data": e.data,
                                    "created_at": e.created_at if e.created_at.tzinfo else  # SQLite: naive UTC
                                    e.created_at.replace(tzinfo=UTC)} for e in events]
