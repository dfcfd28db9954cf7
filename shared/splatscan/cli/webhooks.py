"""`splatscan webhooks`: deliver the webhook outbox (splatscan.infra.webhooks)."""

from __future__ import annotations

import typer

from splatscan.cli.app import app


@app.command()
def webhooks(once: bool = typer.Option(False, "--once", help="one pass over the due deliveries, then exit"),
             poll: float = typer.Option(None, "--poll", help="seconds between passes (default: "
                                        "SPLATSCAN_WEBHOOK_POLL_S)")) -> None:
    """POST due webhook deliveries (signed; retried with backoff, every attempt recorded) until
    interrupted. `splatscan watchdog` runs the same sender on a thread unless --no-webhooks;
    several senders may run at once (each delivery is claimed by one)."""
    import dataclasses
    import logging

    from splatscan.infra.db import make_engine, make_session_factory
    from splatscan.infra.settings import Settings
    from splatscan.infra.webhooks import WebhookConfig, deliver_due, run_forever

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    settings = Settings()
    cfg = WebhookConfig.from_settings(settings)
    if poll is not None:
        cfg = dataclasses.replace(cfg, poll_s=poll)
    sessions = make_session_factory(make_engine(settings.database_url, settings.database_schema))
    if once:
        report = deliver_due(sessions, cfg)
        typer.echo(f"delivered: {len(report.succeeded)}  to retry: {len(report.retrying)}  "
                   f"given up: {len(report.failed)}")
        return
    typer.echo(f"webhooks: every {cfg.poll_s:g} s, {cfg.timeout_s:g} s per attempt, retries after "
               f"{', '.join(f'{d:g}' for d in cfg.retry_delays_s)} s")
    run_forever(sessions, cfg)
