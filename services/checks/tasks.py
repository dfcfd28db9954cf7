"""The checks stage's Celery task: ``splatscan.stage.checks``."""

from services.worker import stage_task

run_checks = stage_task("checks")
