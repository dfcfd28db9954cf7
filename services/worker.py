"""The stage workers: the Celery task around ``splatscan.infra.worker.process_stage`` and the
one entry every stage's worker runs, ``splatscan worker --stage NAME`` (``main``). A stage needs
nothing here: its task is the generic one, unless it has a ``services/<stage>/tasks.py`` of its
own (the sharded codebook: a chord of shard tasks instead of one)."""

from __future__ import annotations

import logging
from functools import lru_cache

from celery import Task

from splatscan.infra.queue import CeleryEnqueuer, celery_app, queue_name, task_name
from splatscan.infra.settings import get_settings
from splatscan.infra.worker import TRANSIENT_ERRORS, StageBusy, WorkerContext, fail_stage, make_context, process_stage

log = logging.getLogger(__name__)


@lru_cache
def context() -> WorkerContext:
    return make_context(get_settings())


class StageTask(Task):
    stage: str = ""

    def on_failure(self, exc, task_id, args, kwargs, einfo):
        # reached when a transient error outlived its retries: fail the job, readably
        fail_stage(context(), args[0], self.stage,
                   f"{self.stage} failed after {self.request.retries} retries: {type(exc).__name__}: {exc}")


def stage_task(stage: str, dispatch=None):
    """Register the Celery task of ``stage`` (name ``splatscan.stage.<stage>``). ``dispatch(task,
    job_id) -> bool``: a stage that hands its work to other tasks (the sharded codebook) returns
    True when it did, and the stage is then ended by them."""
    settings = get_settings()

    @celery_app.task(name=task_name(stage), bind=True, base=StageTask, acks_late=True,
                     reject_on_worker_lost=True, autoretry_for=TRANSIENT_ERRORS, retry_backoff=5,
                     retry_backoff_max=600, retry_jitter=True, max_retries=settings.task_max_retries)
    def run(self, job_id: str) -> None:
        if dispatch is not None and dispatch(self, job_id):
            return
        try:
            next_stage = process_stage(context(), job_id, stage, self.request.id)
        except StageBusy as busy:  # a duplicate delivery while a live attempt holds the stage
            raise self.retry(countdown=busy.retry_in_s, max_retries=None, exc=busy) from None
        if next_stage is not None:  # chain: enqueue the next stage, never wait on it
            CeleryEnqueuer(celery_app, settings.queue_prefix).enqueue(next_stage, job_id)

    run.stage = stage
    return run


def import_native_libraries() -> None:
    """Import pycolmap before the server installs its signal handlers: its glog installs a
    SIGTERM handler at import that kills the process on the spot (no warm shutdown, children
    orphaned). Handlers installed afterwards (Celery's, uvicorn's) take precedence."""
    try:
        import pycolmap  # noqa: F401
    except ImportError:
        pass


def _take_flag(argv: list[str], name: str, with_value: bool = False) -> str | bool | None:
    if name not in argv:
        return None
    i = argv.index(name)
    if with_value:
        if i + 1 >= len(argv):
            raise SystemExit(f"{name} needs a value (seconds)")
        value = argv[i + 1]
        del argv[i:i + 2]
        return value
    del argv[i]
    return True


def _exit_after_one_task(idle_exit_s: float | None) -> list[str]:
    """A Kubernetes Job's worker (deploy/worker-*.yaml, docs/kubernetes.md): run one task and
    exit 0; with ``idle_exit_s``, exit 0 when no task arrived that long after start (a sibling
    Job took the message). Both are Celery's own warm shutdown, so the task is acknowledged
    first. Returns the Celery options this needs (the solo pool: one process, no child)."""
    import threading

    from celery import signals
    from celery.worker import state

    def stop(**_):
        state.should_stop = 0  # EX_OK: the worker loop ends after acknowledging

    signals.task_postrun.connect(stop, weak=False)
    if idle_exit_s is not None:
        timer = threading.Timer(idle_exit_s, stop)
        timer.daemon = True
        signals.worker_ready.connect(lambda **_: timer.start(), weak=False)
        signals.task_received.connect(lambda **_: timer.cancel(), weak=False)
    return ["--pool", "solo"]


def load_stage_task(stage: str) -> Task:
    """Register ``stage``'s Celery task and return it: ``services/<stage>/tasks.py``'s
    ``run_<stage>`` where the stage has such a module, else the generic task."""
    import importlib
    import importlib.util

    from splatscan.stages import spec

    spec(stage)  # an unknown stage: refused with the list of stages
    if task_name(stage) in celery_app.tasks:
        return celery_app.tasks[task_name(stage)]
    if importlib.util.find_spec(f"services.{stage}") is not None:
        return getattr(importlib.import_module(f"services.{stage}.tasks"), f"run_{stage}")
    return stage_task(stage)


def main(stage: str, argv: list[str] | None = None) -> None:
    """Consume ``stage``'s queue, one task at a time per process. Own options (removed before
    Celery sees the rest): ``--one-task`` (run one task, then exit 0) and ``--idle-exit-s N``
    (with it: exit 0 when no task came within N seconds)."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    import_native_libraries()
    load_stage_task(stage)
    argv = list(argv or [])
    one_task = _take_flag(argv, "--one-task")
    idle = _take_flag(argv, "--idle-exit-s", with_value=True)
    if idle is not None and not one_task:
        raise SystemExit("--idle-exit-s goes with --one-task")
    extra = _exit_after_one_task(float(idle) if idle is not None else None) if one_task else []
    settings = get_settings()
    from splatscan.infra.log_redaction import install_log_redaction, settings_secrets

    install_log_redaction(settings_secrets(settings))  # no keys or secrets in worker logs
    celery_app.worker_main(["worker", "-Q", queue_name(stage, settings.queue_prefix), "-n",
                            f"{stage}.{settings.queue_prefix}@%h", "--concurrency", "1", "--loglevel", "INFO",
                            "--without-gossip", "--without-mingle", *extra, *argv])

