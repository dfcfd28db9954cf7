"""The ingestion stage's Celery task: ``splatscan.stage.ingestion``."""

from services.worker import stage_task

run_ingestion = stage_task("ingestion")
