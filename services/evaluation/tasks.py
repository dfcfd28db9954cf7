"""The evaluation stage's Celery task: ``splatscan.stage.evaluation``."""

from services.worker import stage_task

run_evaluation = stage_task("evaluation")
