"""The reconstruction stage's Celery task: ``splatscan.stage.reconstruction``."""

from services.worker import stage_task

run_reconstruction = stage_task("reconstruction")
