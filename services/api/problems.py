"""Errors as RFC 9457 problem details (``application/problem+json``), for every route.

``type`` is ``about:blank`` where the status code says it all (its ``title`` is then the
status phrase), else ``urn:cell:problem:<name>`` for errors with their own meaning.
"""

from __future__ import annotations

import logging
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException

from services.api.link import ServiceDown
from services.api.models import Problem as ProblemModel
from services.common.bus import QueryFailed, QueryTimeout

PROBLEM_JSON = "application/problem+json"
log = logging.getLogger("api")
BLANK = "about:blank"


def problem_type(name: str) -> str:
    return f"urn:cell:problem:{name}"


class Problem(Exception):
    """Raise from a route to answer with a problem details document."""

    def __init__(
        self,
        status: int,
        detail: str,
        *,
        type_: str = BLANK,
        title: str | None = None,
        headers: dict[str, str] | None = None,
        **extensions: Any,
    ) -> None:
        super().__init__(detail)
        self.status = status
        self.headers = headers or {}
        self.detail = detail
        self.type = type_
        self.title = title or HTTPStatus(status).phrase
        self.extensions = extensions

    def body(self) -> dict[str, Any]:
        body = {"type": self.type, "title": self.title, "status": self.status, "detail": self.detail, **self.extensions}
        return dict(jsonable_encoder(body))

    def response(self) -> JSONResponse:
        return JSONResponse(self.body(), status_code=self.status, media_type=PROBLEM_JSON, headers=self.headers)


def responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses=`` entries documenting problem details for ``statuses``."""
    return {s: {"model": ProblemModel, "description": HTTPStatus(s).phrase,
                "content": {PROBLEM_JSON: {}}} for s in statuses}


async def _on_problem(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, Problem)
    return exc.response()


async def _on_http(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, HTTPException)
    return Problem(exc.status_code, str(exc.detail), headers=dict(exc.headers or {})).response()


async def _on_unexpected(_request: Request, exc: Exception) -> JSONResponse:
    log.error("unhandled %s: %s", type(exc).__name__, exc, exc_info=exc)
    return Problem(500, f"{type(exc).__name__}: {exc}", type_=problem_type("internal"),
                   title="Internal error").response()


async def _on_validation(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = [{"loc": list(e["loc"]), "msg": e["msg"], "type": e["type"]} for e in exc.errors()]
    detail = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in errors)
    return Problem(422, detail, type_=problem_type("validation"), title="Invalid request", errors=errors).response()


async def _on_service_down(_request: Request, exc: Exception) -> JSONResponse:
    return Problem(503, str(exc), type_=problem_type("service-down"), title="Service not running").response()


async def _on_timeout(_request: Request, exc: Exception) -> JSONResponse:
    return Problem(504, str(exc), type_=problem_type("no-answer"), title="No answer in time").response()


async def _on_query_failed(_request: Request, exc: Exception) -> JSONResponse:
    return Problem(502, str(exc), type_=problem_type("query-failed"), title="Service answered with an error").response()


def install(app: FastAPI) -> None:
    """Make every error of ``app`` a problem details response."""
    app.add_exception_handler(Problem, _on_problem)
    app.add_exception_handler(HTTPException, _on_http)
    app.add_exception_handler(RequestValidationError, _on_validation)
    app.add_exception_handler(ServiceDown, _on_service_down)
    app.add_exception_handler(QueryTimeout, _on_timeout)
    app.add_exception_handler(QueryFailed, _on_query_failed)
    app.add_exception_handler(Exception, _on_unexpected)
