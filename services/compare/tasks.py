"""The comparison stage's Celery task: ``splatscan.stage.compare``."""

from services.worker import stage_task

run_compare = stage_task("compare")
