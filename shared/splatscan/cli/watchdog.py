"""`splatscan watchdog`: no job stays "running" forever (splatscan.infra.watchdog)."""

from __future__ import annotations

import typer

from splatscan.cli.app import app


@app.command()
def watchdog(once: bool = typer.Option(False, "--once", help="one sweep, then exit (e.g. from cron)"),
             stale_after: float = typer.Option(None, "--stale-after", help="seconds without a heartbeat before a "
                                               "running stage counts as lost (default: SPLATSCAN_WATCHDOG_STALE_S)"),
             queued_after: float = typer.Option(None, "--queued-after", help="seconds a pending stage may wait "
                                                "before it is re-sent"),
             interval: float = typer.Option(None, "--interval", help="seconds between sweeps"),
             webhooks: bool = typer.Option(True, "--webhooks/--no-webhooks", help="also deliver webhooks, on a "
                                           "thread (as `splatscan webhooks` does)")) -> None:
    """Fail stage runs whose worker is gone (resumable: the error names the stage to start
    from) and re-send stages whose queue message was lost. Runs until interrupted."""
    import dataclasses
    import logging

    from splatscan.infra.db import make_engine, make_session_factory
    from splatscan.infra.queue import CeleryEnqueuer, make_celery
    from splatscan.infra.settings import Settings
    from splatscan.infra.watchdog import WatchdogConfig, run_forever, sweep

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    settings = Settings()
    cfg = WatchdogConfig.from_settings(settings)
    cfg = dataclasses.replace(cfg, stale_after_s=cfg.stale_after_s if stale_after is None else stale_after,
                              queued_after_s=cfg.queued_after_s if queued_after is None else queued_after,
                              interval_s=cfg.interval_s if interval is None else interval)
    sessions = make_session_factory(make_engine(settings.database_url, settings.database_schema))
    enqueuer = CeleryEnqueuer(make_celery(settings), settings.queue_prefix)
    if once:
        report = sweep(sessions, enqueuer, cfg)
        typer.echo(f"failed (resumable): {len(report.failed)}  re-sent: {len(report.requeued)}")
        for job_id, stage in report.failed:
            typer.echo(f"  failed  {job_id} at {stage}")
        for job_id, stage in report.requeued:
            typer.echo(f"  re-sent {job_id} {stage}")
        return
    typer.echo(f"watchdog: stale after {cfg.stale_after_s:.0f} s, re-send after {cfg.queued_after_s:.0f} s, "
               f"every {cfg.interval_s:.0f} s")
    if webhooks:
        from splatscan.infra import webhooks as hooks

        hooks.start_thread(sessions, hooks.WebhookConfig.from_settings(settings))
    run_forever(sessions, enqueuer, cfg)
