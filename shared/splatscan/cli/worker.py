"""`splatscan worker --stage NAME`: one stage's queue consumer, the command of every worker in
docker-compose.yml and deploy/worker-<stage>.yaml (services/worker.py)."""

from __future__ import annotations

import typer

from splatscan.cli.app import app


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def worker(ctx: typer.Context,
           stage: str = typer.Option(..., "--stage", help="the stage whose queue it consumes (splatscan.stages)"),
           one_task: bool = typer.Option(False, "--one-task", help="run one task, then exit 0 (a Kubernetes Job)"),
           idle_exit_s: float = typer.Option(None, "--idle-exit-s", help="with --one-task: exit 0 when no task "
                                             "came within this many seconds (another Job took it)")) -> None:
    """Consume one stage's queue, one task at a time (the settings come from SPLATSCAN_* variables
    and .env, docs/deployment.md). Options it does not know are Celery's worker options."""
    from splatscan.errors import InputError
    from splatscan.stages import spec

    spec(stage)  # an unknown stage: refused with the list of stages, before Celery starts
    if idle_exit_s is not None and not one_task:
        raise InputError("--idle-exit-s goes with --one-task")
    argv = (["--one-task"] if one_task else []) + (["--idle-exit-s", str(idle_exit_s)] if idle_exit_s else [])
    # the composition root of a worker: the service's Celery tasks around the library's stages
    from services.worker import main

    main(stage, [*argv, *ctx.args])
