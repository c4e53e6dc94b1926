"""Bounds on what a client may send: request bodies (413 before parsing) and WebSocket messages (size and rate).

Every body is bounded: a command, a goal, a waypoint or a plan request is a few hundred bytes (the waypoints of a
plan are kept by the API, not sent with it), so ``BODY_MAX_BYTES`` is ample for all. A declared ``Content-Length``
over the bound is answered 413 without reading a byte; a body sent in chunks is counted as it comes and cut off at
the bound. WebSocket messages are bounded in size by the server (``WS_MAX_BYTES``, uvicorn's ``ws_max_size``, and
again per message here) and in rate per socket (:class:`RateLimit`).
"""

from __future__ import annotations

import json
import time
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from services.api.problems import problem_type

BODY_MAX_BYTES = 16 * 1024  # a command, a goal, a waypoint, a plan request: each well under 1 kB
WS_MAX_BYTES = 8 * 1024  # one client message: a subscription, a teleop input, a speed override
WS_RATE_HZ = 100.0  # client messages per second per socket, sustained (the page's teleop sends 20 Hz) ...
WS_BURST = 200  # ... with this many at once


class BodyLimit:
    """ASGI middleware: a request body over its route's bound is a 413 problem, before the route parses it."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = BODY_MAX_BYTES
        declared = dict(scope.get("headers") or []).get(b"content-length")
        if declared is not None:
            try:
                too_big = int(declared) > limit
            except ValueError:
                await _problem(send, 400, "Bad request", "bad-request",
                               f"Content-Length {declared[:20]!r} is not a number")
                return
            if too_big:
                await _too_large(send, limit, f"{int(declared)} bytes declared")
                return
        # a body without a declared length (chunked) is read here, up to the bound, and handed on whole
        body, more = b"", True
        while more:
            message = await receive()
            if message["type"] != "http.request":
                await self.app(scope, _replay([message]), send)
                return
            body += message.get("body", b"")
            more = message.get("more_body", False)
            if len(body) > limit:
                await _too_large(send, limit, f"more than {limit} bytes sent")
                return
        await self.app(scope, _replay([{"type": "http.request", "body": body, "more_body": False}], receive), send)


def _replay(messages: list[Message], then: Receive | None = None) -> Receive:
    """A receive callable giving ``messages`` first, then ``then``'s (a disconnect, later)."""
    queue = list(messages)

    async def receive() -> Message:
        if queue:
            return queue.pop(0)
        if then is None:
            return {"type": "http.disconnect"}
        return await then()

    return receive


async def _too_large(send: Send, limit: int, what: str) -> None:
    await _problem(send, 413, "Request body too large", "too-large",
                   f"the body of this route is at most {limit} bytes; {what}")


async def _problem(send: Send, status: int, title: str, kind: str, detail: str) -> None:
    body = json.dumps({"type": problem_type(kind), "title": title, "status": status, "detail": detail}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/problem+json"),
                            (b"content-length", str(len(body)).encode()),
                            (b"connection", b"close")]})
    await send({"type": "http.response.body", "body": body})


class RateLimit:
    """A token bucket: ``allow()`` is False once a socket sends faster than ``rate_hz`` beyond ``burst`` at once."""

    def __init__(self, rate_hz: float = WS_RATE_HZ, burst: int = WS_BURST, clock: Any = time.monotonic) -> None:
        self.rate, self.burst, self.clock = rate_hz, float(burst), clock
        self.tokens, self.at = float(burst), clock()

    def allow(self) -> bool:
        now = self.clock()
        self.tokens = min(self.burst, self.tokens + (now - self.at) * self.rate)
        self.at = now
        if self.tokens < 1.0:
            return False
        self.tokens -= 1.0
        return True
