"""The codebook stage's Celery task: ``splatscan.stage.codebook``."""

from services.worker import stage_task

run_codebook = stage_task("codebook")
