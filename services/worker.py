"""What every stage's worker service shares: the Celery task around
``splatscan.infra.worker.process_stage`` and the ``python -m services.<stage>`` entry."""

from __future__ import annotations

import logging
from functools import lru_cache

from celery import Task

from splatscan.infra.queue import CeleryEnqueuer, celery_app, queue_name, task_name
from splatscan.infra.settings import get_settings
from splatscan.infra.worker import TRANSIENT_ERRORS, WorkerContext, fail_stage, make_context, process_stage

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


def stage_task(stage: str):
    """Register the Celery task of ``stage`` (name ``splatscan.stage.<stage>``)."""
    settings = get_settings()

    @celery_app.task(name=task_name(stage), bind=True, base=StageTask, acks_late=True,
                     reject_on_worker_lost=True, autoretry_for=TRANSIENT_ERRORS, retry_backoff=5,
                     retry_backoff_max=600, retry_jitter=True, max_retries=settings.task_max_retries)
    def run(self, job_id: str) -> None:
        next_stage = process_stage(context(), job_id, stage, self.request.id)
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


def main(stage: str, argv: list[str] | None = None) -> None:
    """Consume ``stage``'s queue, one task at a time per process."""
    import importlib

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    import_native_libraries()
    importlib.import_module(f"services.{stage}.tasks")
    settings = get_settings()
    from splatscan.infra.log_redaction import install_log_redaction, settings_secrets

    install_log_redaction(settings_secrets(settings))  # no keys or secrets in worker logs
    celery_app.worker_main(["worker", "-Q", queue_name(stage, settings.queue_prefix), "-n",
                            f"{stage}.{settings.queue_prefix}@%h", "--concurrency", "1", "--loglevel", "INFO",
                            "--without-gossip", "--without-mingle", *(argv or [])])
