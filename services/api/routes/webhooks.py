"""/v1/webhooks: an organisation's webhook subscriptions and their recorded deliveries
(docs/events.md; the sender is ``splatscan.infra.webhooks``)."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from fastapi import APIRouter, HTTPException, Query, Response, status
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy import select
from sqlalchemy.orm import selectinload

from services.api.deps import CurrentOrg, SessionDep, SettingsDep
from splatscan.errors import InputError
from splatscan.infra import webhooks as hooks
from splatscan.infra.db import Webhook, WebhookDelivery
from splatscan.infra.events import WEBHOOK_EVENT_TYPES

router = APIRouter(tags=["webhooks"])

EventType = Literal[WEBHOOK_EVENT_TYPES]


class WebhookCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")
    url: str = Field(max_length=2048, description="https:// URL the events are POSTed to")
    events: list[EventType] = Field(min_length=1, max_length=len(WEBHOOK_EVENT_TYPES))


class WebhookPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)
    id: str
    url: str
    events: list[str]
    created_at: datetime


class WebhookCreated(WebhookPublic):
    secret: str = Field(description="signs every delivery (SplatScan-Signature); shown only now")


class WebhooksPublic(BaseModel):
    items: list[WebhookPublic]


class AttemptPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)
    attempt: int
    status_code: int | None = Field(description="the answer's status; null when there was none")
    error: str | None
    duration_ms: float
    created_at: datetime


class DeliveryPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)
    id: int
    event_id: str
    event_type: str
    status: str = Field(description="pending (retries due), succeeded, or failed (retries given up)")
    attempts: int
    last_status_code: int | None
    last_error: str | None
    created_at: datetime
    last_attempt_at: datetime | None
    next_attempt_at: datetime | None
    delivered_at: datetime | None
    attempt_log: list[AttemptPublic]


class DeliveriesPublic(BaseModel):
    items: list[DeliveryPublic]


def _org_webhook(session, webhook_id: str, org_id: int) -> Webhook:
    hook = session.scalar(select(Webhook).where(Webhook.id == webhook_id, Webhook.org_id == org_id))
    if hook is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"webhook {webhook_id} not found")
    return hook


@router.post("/webhooks", status_code=status.HTTP_201_CREATED, response_model=WebhookCreated)
def create_webhook(body: WebhookCreate, session: SessionDep, org: CurrentOrg, settings: SettingsDep):
    try:
        hook, secret = hooks.create_webhook(session, org.id, body.url, list(body.events),
                                            loopback_ok=hooks.allow_loopback(settings))
    except InputError as exc:
        raise HTTPException(422, str(exc)) from None
    session.commit()
    return {**WebhookPublic.model_validate(hook).model_dump(), "secret": secret}


@router.get("/webhooks", response_model=WebhooksPublic)
def list_webhooks(session: SessionDep, org: CurrentOrg):
    rows = session.scalars(select(Webhook).where(Webhook.org_id == org.id).order_by(Webhook.created_at)).all()
    return {"items": rows}


@router.delete("/webhooks/{webhook_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_webhook(webhook_id: str, session: SessionDep, org: CurrentOrg) -> Response:
    session.delete(_org_webhook(session, webhook_id, org.id))  # its deliveries go with it (nothing more is sent)
    session.commit()
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get("/webhooks/{webhook_id}/deliveries", response_model=DeliveriesPublic)
def list_deliveries(webhook_id: str, session: SessionDep, org: CurrentOrg,
                    limit: int = Query(50, ge=1, le=500, description="the newest this many")):
    hook = _org_webhook(session, webhook_id, org.id)
    rows = session.scalars(select(WebhookDelivery).options(selectinload(WebhookDelivery.attempt_log))
                           .where(WebhookDelivery.webhook_id == hook.id)
                           .order_by(WebhookDelivery.id.desc()).limit(limit)).all()
    return {"items": rows}
