"""The Celery application, queue names and task names: one queue per pipeline stage.

The API enqueues by task *name* (``send_task``), so it imports no worker code and its image
needs no torch. Each worker service consumes exactly its stage's queue."""

from __future__ import annotations

from typing import Protocol

from celery import Celery
from kombu import Queue

from splatscan.stages import STAGES, spec


def task_name(stage: str) -> str:
    return f"splatscan.stage.{stage}"


def queue_name(stage: str, prefix: str) -> str:
    return f"{prefix}.{spec(stage).queue}"


# a sharded codebook (docs/shards.md): its shards, a group on the codebook queue, and the chord
# callback merging them; the only tasks whose results are kept (the chord counts them in Redis)
SHARD_TASKS = ("splatscan.codebook.shard", "splatscan.codebook.merge")


def make_celery(settings) -> Celery:
    redis = str(settings.broker_url).startswith(("redis://", "rediss://"))
    app = Celery("splatscan", broker=settings.broker_url, backend=settings.broker_url if redis else None)
    # each queue its own routing key: Celery's default key ("celery") would bind every stage
    # queue (and every deployment sharing the Redis database) to every message
    queues = [Queue(queue_name(s, settings.queue_prefix), routing_key=queue_name(s, settings.queue_prefix))
              for s in STAGES]
    app.conf.update(
        task_queues=queues,
        task_routes={**{task_name(s): {"queue": queue_name(s, settings.queue_prefix)} for s in STAGES},
                     **{t: {"queue": queue_name("codebook", settings.queue_prefix)} for t in SHARD_TASKS}},
        task_create_missing_queues=False,
        task_acks_late=True,                  # a task is acknowledged once it finished…
        task_reject_on_worker_lost=True,      # …and redelivered if its worker died
        worker_prefetch_multiplier=1,         # one long task at a time per worker process
        broker_transport_options={"visibility_timeout": settings.visibility_timeout_s},
        broker_connection_retry_on_startup=True,
        task_serializer="json", accept_content=["json"],
        task_ignore_result=True,              # state lives in the database, not the result backend
        result_expires=7 * 24 * 3600,         # the shard tasks' results, once their chord has merged them
        worker_hijack_root_logger=False,
        worker_send_task_events=True, task_send_sent_event=True,   # for flower
    )
    return app


class Enqueuer(Protocol):
    """How the API and the workers start a stage of a job."""

    def enqueue(self, stage: str, job_id: str) -> str: ...
    def revoke(self, task_id: str) -> None: ...


class CeleryEnqueuer:
    def __init__(self, app: Celery, prefix: str):
        self.app, self.prefix = app, prefix

    def enqueue(self, stage: str, job_id: str) -> str:
        # the task id derives from (job, stage): a re-sent message names the same task
        task_id = f"{job_id}-{stage}"
        self.app.send_task(task_name(stage), args=[job_id], queue=queue_name(stage, self.prefix),
                           task_id=task_id)
        return task_id

    def revoke(self, task_id: str) -> None:
        self.app.control.revoke(task_id)

    def holds(self, stage: str, task_id: str) -> bool | None:
        """Whether the broker holds ``task_id``'s message: in the stage's queue (any priority
        level) or reserved by a worker and not yet acknowledged. None for brokers other than
        Redis (the watchdog then treats a long wait as a lost message)."""
        if not str(self.app.conf.broker_url or "").startswith(("redis://", "rediss://")):
            return None
        needle = task_id.encode()  # "<job id>-<stage>": unique within the broker
        with self.app.connection_for_read() as conn:
            channel = conn.default_channel
            client = channel.client
            queue = queue_name(stage, self.prefix)
            levels = [queue] + [f"{queue}{channel.sep}{p}" for p in channel.priority_steps if p]
            for key in levels:
                if any(needle in raw for raw in client.lrange(key, 0, -1)):
                    return True
            return any(needle in raw for raw in client.hvals(channel.unacked_key))


def _default_app() -> Celery:
    from splatscan.infra.settings import get_settings

    return make_celery(get_settings())


celery_app = _default_app()  # `celery -A splatscan.infra.queue:celery_app flower`
