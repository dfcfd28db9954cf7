"""The embedded workers of ``splatscan serve``: the same ``process_stage`` the Celery tasks
run, chained the same way, with no broker. Stages run one at a time in a child process
(``settings`` given) so that long numeric kernels holding the GIL never stall the API, or on a
background thread over a given ``WorkerContext`` (tests)."""

from __future__ import annotations

import logging
import queue
import threading
import time

from splatscan.infra.worker import TRANSIENT_ERRORS, StageBusy, WorkerContext, fail_stage, process_stage

log = logging.getLogger(__name__)


class InProcessEnqueuer:
    """A FIFO of (stage, job) run one at a time by a daemon thread; transient errors are
    retried with exponential backoff like the Celery tasks."""

    def __init__(self, ctx: WorkerContext | None = None, *, settings=None, max_retries: int = 3,
                 backoff_s: float = 1.0):
        if (ctx is None) == (settings is None):
            raise ValueError("give either a WorkerContext (thread) or settings (child process)")
        self.ctx, self.max_retries, self.backoff_s = ctx, max_retries, backoff_s
        self._pool = None
        if settings is not None:
            self._settings = settings
            self._pool = self._new_pool()
            self.ctx = WorkerContext(None, None, settings.work_dir)  # only fail_stage below needs sessions
        self._queue: queue.Queue = queue.Queue()
        self._revoked: set[str] = set()
        self._running: str | None = None
        self._thread = threading.Thread(target=self._loop, name="splatscan-inprocess-worker", daemon=True)
        self._thread.start()

    def enqueue(self, stage: str, job_id: str) -> str:
        task_id = f"{job_id}-{stage}"
        self._queue.put((stage, job_id, task_id))
        return task_id

    def revoke(self, task_id: str) -> None:
        """A queued task is dropped; a running one is stopped by its stage's guard (the job is
        cancelled), which ends the worker child when the stage ignores it."""
        self._revoked.add(task_id)

    def holds(self, stage: str, task_id: str) -> bool:
        return task_id == self._running or any(t == task_id for _, _, t in list(self._queue.queue))

    def _new_pool(self):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        return ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_child_init, initargs=(self._settings.model_dump_json(),))

    def join(self, timeout: float = 600.0) -> None:
        """Wait until every queued stage has run (tests)."""
        deadline = time.monotonic() + timeout
        while self._queue.unfinished_tasks and time.monotonic() < deadline:
            time.sleep(0.05)

    def _loop(self) -> None:
        while True:
            stage, job_id, task_id = self._queue.get()
            try:
                if task_id not in self._revoked:
                    self._running = task_id
                    nxt = self._run(stage, job_id, task_id)
                    if nxt is not None:
                        self.enqueue(nxt, job_id)
            except Exception:  # never let the worker thread die
                log.exception("in-process worker: %s of job %s", stage, job_id)
            finally:
                self._running = None
                self._queue.task_done()

    def _run(self, stage: str, job_id: str, task_id: str) -> str | None:
        from concurrent.futures.process import BrokenProcessPool

        attempt = 0
        while True:
            try:
                if self._pool is not None:
                    return self._pool.submit(_child_process_stage, job_id, stage, task_id).result()
                return process_stage(self.ctx, job_id, stage, task_id)
            except StageBusy as busy:  # a run a previous server left "running": wait until it is stale
                time.sleep(busy.retry_in_s)
                continue
            except BrokenProcessPool:
                # the child ended: a cancelled stage's guard ended it, or it was killed (memory);
                # a new child takes the next task, and a redelivery here resumes a killed stage
                log.warning("in-process worker: the worker child of %s (job %s) ended; starting a new one",
                            stage, job_id)
                self._pool = self._new_pool()
                attempt += 1
                if attempt > self.max_retries:
                    return None
                continue
            except TRANSIENT_ERRORS as exc:
                if attempt == self.max_retries:
                    fail_stage(self._fail_ctx(), job_id, stage, f"{stage} failed after {attempt} retries: "
                                                                f"{type(exc).__name__}: {exc}")
                    return None
                time.sleep(self.backoff_s * 2 ** attempt)
                attempt += 1

    def close(self) -> None:
        """Stop the worker child (a stage in progress is abandoned; its job can be rerun)."""
        if self._pool is not None:
            procs = list(getattr(self._pool, "_processes", {}).values())
            self._pool.shutdown(wait=False, cancel_futures=True)
            for p in procs:
                p.kill()

    def _fail_ctx(self) -> WorkerContext:
        if self._pool is None:
            return self.ctx
        from splatscan.infra.worker import make_context

        return make_context(self._settings, hard_stop=False)


_CHILD_CTX: WorkerContext | None = None


def _child_init(settings_json: str) -> None:
    global _CHILD_CTX
    from splatscan.infra.settings import Settings
    from splatscan.infra.worker import make_context

    logging.basicConfig(level=logging.INFO)
    _die_with_parent()
    _CHILD_CTX = make_context(Settings.model_validate_json(settings_json))


def _child_process_stage(job_id: str, stage: str, task_id: str) -> str | None:
    return process_stage(_CHILD_CTX, job_id, stage, task_id)


def _die_with_parent() -> None:
    """Linux: the child gets SIGKILL when ``splatscan serve`` exits, however it exits."""
    import ctypes
    import signal
    import sys

    if sys.platform.startswith("linux"):
        PR_SET_PDEATHSIG = 1
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
