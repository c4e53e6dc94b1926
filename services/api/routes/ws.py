"""``/ws``: live process state, joint state, wrench, detections, motion status, events and health.

Connect with ``?token=<bearer token>`` (browsers cannot set headers on a WebSocket; any role).

Server to client, JSON text frames ``{"topic": t, "data": {...}}`` with ``t`` one of
``process``, ``joints`` and ``wrench`` (decimated to ``ws_rate_hz``), ``detections``, ``motion``,
``events``, ``health`` (the same document as ``GET /health``); plus ``subscribed`` (acknowledges a
subscription) and ``error`` (problem details of a bad client message). On connecting, and after
each subscription, the client first gets the latest process, joints, wrench, motion and health.

Client to server, each optional:
- ``{"subscribe": ["process", "joints", ...]}`` (default: all);
- ``{"teleop": {"axes": [6 × -1..1], "deadman": true, "seq": n}}`` (operator): one jog sample,
  forwarded to motion as TeleopInput; send 20–50 per second while the deadman is held and one with
  ``deadman: false`` on release. When the socket closes with the deadman held, the API sends the
  release itself, so a lost page stops the robot;
- ``{"speed": {"scale": 0..1, "seq": n}}`` (operator): shared-control speed along the path.

A client that reads too slowly loses its oldest queued messages.
"""

from __future__ import annotations

import time
from collections.abc import Awaitable, Callable
from functools import partial
from typing import Annotated

import anyio
import msgspec
from fastapi import APIRouter, WebSocket, WebSocketDisconnect

import schemas
from services.api import problems
from services.api.auth import authenticate, authorize
from services.api.deps import AuditDep, LinkDep, SettingsDep, TicketsDep
from services.api.limits import WS_MAX_BYTES, WS_RATE_HZ, RateLimit
from services.api.link import CellLink, Topic, WsClient, ws_message
from services.api.problems import problem_type
from services.api.settings import User
from services.common.audit import AuditLog

router = APIRouter(tags=["live"])


class TeleopSample(msgspec.Struct, forbid_unknown_fields=True):
    axes: Annotated[list[Annotated[float, msgspec.Meta(ge=-1.0, le=1.0)]], msgspec.Meta(min_length=6, max_length=6)]
    deadman: bool
    seq: int = 0


class SpeedSample(msgspec.Struct, forbid_unknown_fields=True):
    scale: Annotated[float, msgspec.Meta(ge=0.0, le=1.0)]
    seq: int = 0


class ClientMessage(msgspec.Struct, forbid_unknown_fields=True):
    subscribe: list[Topic] | None = None
    teleop: TeleopSample | None = None
    speed: SpeedSample | None = None


_decode = msgspec.json.Decoder(ClientMessage)


class Session:
    """One socket's user and whether its deadman is held."""

    def __init__(self, user: User) -> None:
        self.user = user
        self.deadman = False
        self.seq = 0


@router.websocket("/ws", name="ws")
async def ws(websocket: WebSocket, link: LinkDep, settings: SettingsDep, audit: AuditDep, tickets: TicketsDep) -> None:
    await websocket.accept()
    try:
        ticket = websocket.query_params.get("ticket")
        if ticket:
            user = tickets.take(ticket)
        else:
            token = websocket.query_params.get("token") or _bearer(websocket.headers.get("authorization", ""))
            user = authenticate(settings, token, websocket.query_params.get("operator", "")[:64])
    except problems.Problem as exc:
        await websocket.send_text(ws_message("error", exc.body()))
        await websocket.close(code=4401, reason=exc.detail[:120])
        return
    session = Session(user)
    client = link.connect()
    try:
        async with anyio.create_task_group() as tasks:

            async def until_done(part: Callable[[], Awaitable[None]]) -> None:
                await part()
                tasks.cancel_scope.cancel()  # either side ending ends the session

            tasks.start_soon(until_done, partial(_send, websocket, client))
            tasks.start_soon(until_done, partial(_receive, websocket, link, client, session, audit))
    finally:
        link.disconnect(client)
        if session.deadman:  # the page went away with the deadman held: stop the robot
            link.teleop(
                schemas.TeleopInput(stamp=time.monotonic(), axes=[0.0] * 6, deadman=False, seq=session.seq + 1,
                                    user=user.name)
            )
            audit.write(user, "motion.teleop.release", {"seq": session.seq + 1, "why": "socket closed"}, "sent")


def _bearer(header: str) -> str | None:
    scheme, _, token = header.partition(" ")
    return token.strip() if scheme.lower() == "bearer" and token.strip() else None


async def _send(websocket: WebSocket, client: WsClient) -> None:
    try:
        while True:
            await websocket.send_text(await client.queue.get())
    except (WebSocketDisconnect, OSError, RuntimeError):  # the client went away
        return


async def _receive(websocket: WebSocket, link: CellLink, client: WsClient, session: Session, audit: AuditLog) -> None:
    rate = RateLimit()
    while True:
        message = await websocket.receive()
        if message["type"] == "websocket.disconnect":
            return
        raw = message.get("text") or message.get("bytes") or b""
        size = len(raw.encode() if isinstance(raw, str) else raw)
        if size > WS_MAX_BYTES or not rate.allow():
            why = (f"a message of {size} bytes: at most {WS_MAX_BYTES}" if size > WS_MAX_BYTES
                   else f"more than {WS_RATE_HZ:.0f} messages per second")
            problem = {"type": problem_type("too-large" if size > WS_MAX_BYTES else "too-fast"), "status": 413 if
                       size > WS_MAX_BYTES else 429, "title": "Message refused",
                       "detail": f"{why}; the socket is closed"}
            await websocket.send_text(ws_message("error", problem))
            await websocket.close(code=1009 if size > WS_MAX_BYTES else 1008, reason=why[:120])
            return
        try:
            msg = _decode.decode(raw)
            if msg.subscribe is not None:
                link.subscribe(client, msg.subscribe)
            if msg.teleop is not None:
                _teleop(link, session, msg.teleop, audit)
            if msg.speed is not None:
                authorize(session.user, "operator")
                link.speed(
                    schemas.SpeedOverride(
                        stamp=time.monotonic(), scale=msg.speed.scale, seq=msg.speed.seq, user=session.user.name
                    )
                )
        except (msgspec.DecodeError, ValueError) as exc:
            problem = {"type": problem_type("bad-message"), "title": "Invalid message", "status": 422}
            client.offer(ws_message("error", {**problem, "detail": str(exc)}))
        except problems.Problem as exc:
            client.offer(ws_message("error", exc.body()))


def _teleop(link: CellLink, session: Session, sample: TeleopSample, audit: AuditLog) -> None:
    authorize(session.user, "operator")
    if sample.deadman != session.deadman:
        audit.write(
            session.user, "motion.teleop.press" if sample.deadman else "motion.teleop.release",
            {"seq": sample.seq}, "sent"
        )
    session.deadman, session.seq = sample.deadman, max(session.seq, sample.seq)
    link.teleop(
        schemas.TeleopInput(
            stamp=time.monotonic(), axes=sample.axes, deadman=sample.deadman, seq=sample.seq, user=session.user.name
        )
    )
