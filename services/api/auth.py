"""Bearer tokens with roles viewer < operator < admin, from the configuration.

HTTP requests carry ``Authorization: Bearer <token>``. A WebSocket (whose browser API cannot set
headers) passes a **ticket**, ``?ticket=<ticket>``: fetched with the bearer token from
``POST /auth/ws-ticket``, good for one handshake within ``TICKET_TTL_S``, so the long-lived token is
never in a URL (proxies and browsers keep URLs); ``?token=<token>`` still works. In development
mode (``Settings.dev_mode``) no token is needed and every request is the admin ``dev`` (or the name
in an ``X-Operator`` header, for the audit log).
"""

from __future__ import annotations

import hmac
import secrets
import threading
import time
from collections.abc import Awaitable, Callable
from typing import Annotated

from fastapi import Depends, Header
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from starlette.requests import HTTPConnection

from services.api.problems import Problem, problem_type
from services.api.settings import ROLES, Role, Settings, User

bearer = HTTPBearer(auto_error=False, description="a token from the cell configuration (api.tokens)")
TICKET_TTL_S = 30.0  # a WebSocket ticket opens one socket within this long of being issued [s]
TICKETS_MAX = 1000  # tickets outstanding at most (the oldest are forgotten)


class Tickets:
    """One-use WebSocket tickets: issued to an authenticated user, taken by the handshake that uses it."""

    def __init__(self, ttl_s: float = TICKET_TTL_S, clock: Callable[[], float] = time.monotonic) -> None:
        self.ttl_s, self.clock = ttl_s, clock
        self._issued: dict[str, tuple[User, float]] = {}
        self._lock = threading.Lock()

    def issue(self, user: User) -> str:
        ticket = secrets.token_urlsafe(24)
        now = self.clock()
        with self._lock:
            self._issued = {t: v for t, v in self._issued.items() if v[1] > now}
            while len(self._issued) >= TICKETS_MAX:
                self._issued.pop(next(iter(self._issued)))
            self._issued[ticket] = (user, now + self.ttl_s)
        return ticket

    def take(self, ticket: str) -> User:
        """The ticket's user, once; a 401 :class:`Problem` for an unknown, used or expired ticket."""
        with self._lock:
            found = self._issued.pop(ticket, None)
        if found is None or found[1] <= self.clock():
            raise _unauthorized("the WebSocket ticket is unknown, used or expired (POST /auth/ws-ticket for another)")
        return found[0]


def authenticate(settings: Settings, token: str | None, operator: str = "") -> User:
    """The user of ``token``; raises a 401 :class:`Problem` when it is missing or unknown."""
    if token:
        for secret, user in settings.tokens.items():
            if hmac.compare_digest(secret.encode(), token.encode()):
                return user
        raise _unauthorized("the bearer token is not one of the configured tokens")
    if settings.dev_mode:
        return User(operator or "dev", "admin")
    raise _unauthorized("this route needs a bearer token (Authorization: Bearer <token>)")


def authorize(user: User, role: Role) -> User:
    """``user`` if its role is at least ``role``; else a 403 :class:`Problem`."""
    if ROLES.index(user.role) < ROLES.index(role):
        raise Problem(
            403,
            f"{user.name} is {user.role}; this needs {role} or above",
            type_=problem_type("forbidden"),
            title="Role too low",
            role=user.role,
            needed=role,
        )
    return user


def _unauthorized(detail: str) -> Problem:
    return Problem(
        401,
        detail,
        type_=problem_type("unauthorized"),
        title="Not authenticated",
        headers={"WWW-Authenticate": 'Bearer realm="cell"'},
    )


def _settings(conn: HTTPConnection) -> Settings:
    settings: Settings = conn.app.state.settings
    return settings


def require(role: Role) -> Callable[..., Awaitable[User]]:
    """A dependency giving the request's user, who must be ``role`` or above."""

    async def dependency(  # async: no thread-pool hop for a dictionary look-up
        conn: HTTPConnection,
        credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)],
        x_operator: Annotated[str, Header(max_length=64, description="who commands (development mode only)")] = "",
    ) -> User:
        token = credentials.credentials if credentials is not None else None
        return authorize(authenticate(_settings(conn), token, x_operator), role)

    dependency.__name__ = f"require_{role}"
    return dependency
