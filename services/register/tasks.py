"""The register stage's Celery task: ``splatscan.stage.register``."""

from services.worker import stage_task

run_register = stage_task("register")
