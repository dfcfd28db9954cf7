"""No job stays "running" forever: running stages prove they are alive with a heartbeat,
and a sweep fails the ones whose worker is gone, with a message that says how to resume.

- ``Heartbeat``: while a worker runs a stage, a thread stamps ``stage_runs.heartbeat_at``
  every ``every_s`` seconds. A worker killed with SIGKILL, or cut off from the database, stops
  stamping.
- ``sweep()``: one pass over the active jobs.
  * a *running* stage whose last heartbeat is older than ``stale_after_s`` lost its worker:
    the stage and the job become "failed" and the error names the stage to resume from
    (``POST /v1/scans/{id}/jobs`` with ``from_stage``). Its outputs were never published (a
    stage publishes only when it finished), so nothing half-made is visible as finished.
  * a *pending* stage that nothing picked up for ``queued_after_s`` is looked up in the
    broker: while its message is still queued (a long queue) it only says so; a message the
    broker no longer holds (lost, e.g. the broker restarted without persistence) is sent
    again, up to ``max_requeues`` times; then the job fails the same resumable way. A re-sent
    message never runs next to the first one: the worker takes a stage under a row lock
    (``worker.py``).
  A redelivered message of a job the sweep failed is dropped by the worker (the job is no
  longer active), so a late worker cannot resurrect it.
- ``run_forever()``: the sweep every ``interval_s`` (``splatscan watchdog``)."""

from __future__ import annotations

import logging
import os
import threading
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import overload

from sqlalchemy import select, update
from sqlalchemy.orm import object_session, selectinload, sessionmaker

from splatscan.infra import events
from splatscan.infra.db import Job, StageRun, utcnow
from splatscan.infra.jobs import ACTIVE

log = logging.getLogger(__name__)



@dataclass(frozen=True)
class WatchdogConfig:
    stale_after_s: float = 600.0    # running stage without a heartbeat this long: its worker is gone
    queued_after_s: float = 1800.0  # pending stage not started this long: its message was lost
    max_requeues: int = 2
    interval_s: float = 60.0

    @classmethod
    def from_settings(cls, settings) -> WatchdogConfig:
        stale = float(getattr(settings, "watchdog_stale_s", cls.stale_after_s))
        return cls(stale_after_s=stale, queued_after_s=max(stale, cls.queued_after_s * stale / cls.stale_after_s),
                   interval_s=max(1.0, min(cls.interval_s, stale / 4)))


@dataclass
class SweepReport:
    failed: list[tuple[str, str]] = field(default_factory=list)    # (job id, stage)
    requeued: list[tuple[str, str]] = field(default_factory=list)  # (job id, stage)
    waiting: list[tuple[str, str]] = field(default_factory=list)   # (job id, stage): still in its queue


@overload
def as_utc(t: datetime) -> datetime: ...


@overload
def as_utc(t: None) -> None: ...


def as_utc(t: datetime | None) -> datetime | None:
    """A stored time as timezone-aware UTC (SQLite hands back naive datetimes)."""
    return t.replace(tzinfo=UTC) if t is not None and t.tzinfo is None else t


def resume_hint(job: Job, stage: str) -> str:
    return (f"resume with POST /v1/scans/{job.scan_id}/jobs {{\"from_stage\": \"{stage}\"}} "
            f"(or `splatscan run --from {stage}`)")


def _fail(job: Job, run: StageRun, reason: str, now: datetime) -> None:
    fail_run(job, run, f"{run.stage} {reason}; nothing of this attempt was published; {resume_hint(job, run.stage)}",
             now)


def fail_run(job: Job, run: StageRun, message: str, now: datetime | None = None) -> None:
    """The stage run and its job failed with ``message``; the stages after it are skipped
    (the worker's and the sweep's one way to fail a stage)."""
    now = now or utcnow()
    run.status, run.error, run.finished_at, run.owner = "failed", message, now, None
    job.status, job.error, job.finished_at = "failed", message, now
    for r in job.stage_runs:
        if r.status == "pending":
            r.status = "skipped"
    session = object_session(job)
    if session is None:
        raise RuntimeError(f"job {job.id} is not attached to a session: its events cannot be recorded")
    events.stage(session, job, run)
    events.end(session, job)


def _held(enqueuer, stage: str, task_id: str) -> bool:
    """Whether the broker still holds the stage's message (queued, or reserved by a worker).
    An enqueuer that cannot tell answers None: the message counts as lost after the wait."""
    holds = getattr(enqueuer, "holds", None)
    if holds is None:
        return False
    try:
        return bool(holds(stage, task_id))
    except Exception as exc:  # the broker is down: nothing can be re-sent now anyway
        log.warning("watchdog: cannot look into the %s queue: %s", stage, exc)
        return True


def sweep(sessions: sessionmaker, enqueuer=None, config: WatchdogConfig = WatchdogConfig(),
          now: datetime | None = None) -> SweepReport:
    """One pass; see the module doc. ``enqueuer`` (``splatscan.infra.queue.Enqueuer``) re-sends
    lost stages; without one, lost stages fail at once."""
    now = now or utcnow()
    report, resend = SweepReport(), []
    with sessions.begin() as s:
        if s.get_bind().dialect.name == "sqlite":  # no row locks: the write lock, or a stage's end may race it
            s.execute(update(Job).where(Job.status.in_(ACTIVE)).values(status=Job.status)
                      .execution_options(synchronize_session=False))
        jobs = s.scalars(select(Job).options(selectinload(Job.stage_runs))
                         .where(Job.status.in_(ACTIVE)).with_for_update(of=Job, skip_locked=True)).all()
        for job in jobs:
            runs = list(job.stage_runs)
            running = [r for r in runs if r.status == "running"]
            for r in running:
                beat = as_utc(r.heartbeat_at or r.started_at)
                age = (now - beat).total_seconds() if beat else float("inf")
                if age > config.stale_after_s:
                    _fail(job, r, f"lost its worker: no heartbeat for {age:.0f} s (attempt {r.attempts})", now)
                    report.failed.append((job.id, r.stage))
                    log.warning("watchdog: job %s stage %s stale for %.0f s: failed (resumable)", job.id, r.stage, age)
            if running or job.status not in ACTIVE:
                continue
            waiting = next((r for r in runs if r.status == "pending"), None)
            if waiting is None:
                continue
            previous = [r for r in runs if r.position < waiting.position]
            since = max([t for t in (as_utc(job.created_at), as_utc(waiting.heartbeat_at),
                                     *(as_utc(r.finished_at) for r in previous)) if t is not None])
            age = (now - since).total_seconds()
            if age <= config.queued_after_s:
                continue
            if _held(enqueuer, waiting.stage, f"{job.id}-{waiting.stage}"):
                # a long queue, not a lost message: re-sending would only duplicate it
                waiting.message = f"waiting in the {waiting.stage} queue for {age:.0f} s (its workers are busy)"
                report.waiting.append((job.id, waiting.stage))
                continue
            if enqueuer is not None and (waiting.requeues or 0) < config.max_requeues:
                waiting.requeues = (waiting.requeues or 0) + 1
                waiting.heartbeat_at = now
                waiting.message = f"re-sent by the watchdog ({waiting.requeues}): not started after {age:.0f} s"
                resend.append((waiting.stage, job.id))
                report.requeued.append((job.id, waiting.stage))
            else:
                _fail(job, waiting, f"was never started: its queue message was lost ({age:.0f} s, "
                                    f"{waiting.requeues or 0} re-send(s))", now)
                report.failed.append((job.id, waiting.stage))
    for stage, job_id in resend:  # after the commit: a fast worker must see the updated row
        try:
            enqueuer.enqueue(stage, job_id)
            log.warning("watchdog: re-sent %s of job %s", stage, job_id)
        except Exception as exc:  # the broker is down: the next sweep tries again
            log.warning("watchdog: could not re-send %s of job %s: %s", stage, job_id, exc)
    return report


def run_forever(sessions: sessionmaker, enqueuer, config: WatchdogConfig,
                stop: threading.Event | None = None) -> None:
    stop = stop or threading.Event()
    while not stop.is_set():
        try:
            rep = sweep(sessions, enqueuer, config)
            if rep.failed or rep.requeued:
                log.info("watchdog: failed %s, re-sent %s", rep.failed, rep.requeued)
        except Exception as exc:  # the database is unreachable: try again next interval
            log.warning("watchdog sweep failed: %s: %s", type(exc).__name__, exc)
        stop.wait(config.interval_s)


def start_thread(sessions: sessionmaker, enqueuer, config: WatchdogConfig) -> tuple[threading.Thread, threading.Event]:
    """The sweep on a daemon thread (``splatscan serve``: no separate watchdog process); set
    the event to stop it."""
    stop = threading.Event()
    thread = threading.Thread(target=run_forever, args=(sessions, enqueuer, config, stop), name="watchdog",
                              daemon=True)
    thread.start()
    return thread, stop


def resume_orphans(sessions: sessionmaker, enqueuer) -> list[tuple[str, str]]:
    """At the start of a server whose queue lives in its own process (``splatscan serve``):
    every active job was left by an earlier process, whose queue died with it (a crash, a
    ``kill -9``). Each job's current stage, running or the first pending one, is enqueued
    again: a running one is taken over once its dead holder's heartbeat is stale (``worker.py``:
    the worker-loss count caps a stage that keeps killing its worker), a pending one starts.
    Returns (job id, stage) of what was enqueued."""
    resumed = []
    with sessions() as s:
        jobs = s.scalars(select(Job).options(selectinload(Job.stage_runs)).where(Job.status.in_(ACTIVE))
                         .order_by(Job.created_at)).all()
        for job in jobs:
            current = next((r for r in job.stage_runs if r.status in ("running", "pending")), None)
            if current is not None:
                resumed.append((job.id, current.stage))
    for job_id, stage in resumed:
        enqueuer.enqueue(stage, job_id)
        log.warning("job %s was left active by an earlier server: its %s stage is enqueued again", job_id, stage)
    return resumed


class Heartbeat:
    """The guard of a running stage, on a daemon thread: stamps the stage run's
    ``heartbeat_at`` every ``every_s`` seconds while ``owner`` (the attempt's token) holds the
    run, and every ``poll_s`` looks whether the stage must stop (its job was cancelled or
    failed, or the run was taken from this attempt). Then ``stopped`` is set (the stage's
    progress calls raise), and a stage still running ``grace_s`` later is ended with
    ``os._exit`` when ``hard_stop`` (a process that runs stages only; its queue message is
    then dropped on redelivery, the job being no longer active). Database errors are logged
    and retried at the next beat (the stage itself decides whether they are fatal)."""

    def __init__(self, sessions: sessionmaker, run_id: int, every_s: float = 30.0, *, owner: str | None = None,
                 job_id: str | None = None, poll_s: float = 1.0, grace_s: float = 5.0, hard_stop: bool = False):
        self.sessions, self.run_id, self.every_s = sessions, run_id, every_s
        self.owner, self.job_id = owner, job_id
        self.poll_s, self.grace_s, self.hard_stop = min(poll_s, every_s), grace_s, hard_stop
        self.stopped = threading.Event()
        self.reason = ""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name=f"heartbeat-{run_id}", daemon=True)

    def beat(self) -> None:
        with self.sessions.begin() as s:
            run = s.get(StageRun, self.run_id)
            if run is not None and (self.owner is None or run.owner == self.owner):
                run.heartbeat_at = utcnow()

    def check(self) -> str | None:
        """Why the stage must stop, or None."""
        if self.job_id is None:
            return None
        with self.sessions() as s:
            job = s.get(Job, self.job_id)
            run = s.get(StageRun, self.run_id)
            if job is None or run is None:
                return "the job was deleted"
            if job.status == "cancelled":
                return "cancelled by the user"
            if job.status not in ACTIVE:
                return f"the job is {job.status}"
            if self.owner is not None and run.owner != self.owner:
                return "another attempt took the stage over"
        return None

    def _loop(self) -> None:
        last_beat = float("-inf")
        stop_at = None
        while True:
            try:
                if time.monotonic() - last_beat >= self.every_s:
                    self.beat()
                    last_beat = time.monotonic()
                if stop_at is None and (reason := self.check()):
                    self.reason, stop_at = reason, time.monotonic() + self.grace_s
                    self.stopped.set()
                    log.warning("stage run %s must stop: %s", self.run_id, reason)
            except Exception as exc:
                log.warning("heartbeat of stage run %s failed: %s: %s", self.run_id, type(exc).__name__, exc)
            if stop_at is not None and time.monotonic() >= stop_at and self.hard_stop:
                log.error("stage run %s did not stop %.0f s after %s: ending the worker process",
                          self.run_id, self.grace_s, self.reason)
                os._exit(75)
            if self._stop.wait(self.poll_s):
                return

    def start(self) -> Heartbeat:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=max(5.0, self.poll_s))

    def __enter__(self) -> Heartbeat:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
