"""The detection stage's Celery task: ``splatscan.stage.detection``."""

from services.worker import stage_task

run_detection = stage_task("detection")
