"""``/auth/me`` (who the token is) and ``/audit`` (the audit log, admin)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query

from services.api import problems
from services.api.auth import TICKET_TTL_S
from services.api.deps import AdminDep, AuditDep, SettingsDep, TicketsDep, ViewerDep
from services.api.models import AuditEntries, Me, WsTicket

router = APIRouter(tags=["auth"])


@router.get("/auth/me", response_model=Me, responses=problems.responses(401, 403))
async def get_me(user: ViewerDep, settings: SettingsDep) -> Me:
    """The user and role of the request's bearer token."""
    return Me(user=user.name, role=user.role, dev_mode=settings.dev_mode)


@router.post("/auth/ws-ticket", response_model=WsTicket, responses=problems.responses(401, 403))
async def post_ws_ticket(user: ViewerDep, tickets: TicketsDep) -> WsTicket:
    """A one-use ticket opening the WebSocket as the request's user: the long-lived token stays out of URLs."""
    return WsTicket(ticket=tickets.issue(user), expires_in_s=TICKET_TTL_S)


@router.get("/audit", response_model=AuditEntries, responses=problems.responses(401, 403))
def get_audit(audit: AuditDep, _user: AdminDep, limit: Annotated[int, Query(ge=1, le=10_000)] = 100) -> AuditEntries:
    """The last ``limit`` audit entries (who commanded what, when, and the outcome), oldest first (admin)."""
    entries = audit.tail(limit)
    return AuditEntries.model_validate({"data": entries, "count": len(entries)})
