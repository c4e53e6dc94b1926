"""The FastAPI application: REST + WebSocket under ``/api/v1``, the operator page at ``/``."""

from __future__ import annotations

from fastapi import FastAPI
from fastapi.routing import APIRoute

from services.api import problems
from services.api.auth import Tickets
from services.api.limits import BodyLimit
from services.api.link import CellLink
from services.api.routes import api_router, page
from services.api.settings import API_V1, Settings
from services.common.audit import AuditLog
from services.common.config import CellConfig
from services.common.scene3d import CellScene

DESCRIPTION = """\
REST and WebSocket API of the panel-assembly cell, for the operator page, MES and HMI.

- **Auth**: `Authorization: Bearer <token>`, tokens and roles (viewer < operator < admin) from the
  cell configuration (`api.tokens`); commands that move the robot need operator. A development
  machine may run without tokens (`api.auth = "dev"`, or "auto" on loopback with no tokens).
- **Errors** are RFC 9457 problem details (`application/problem+json`): 401 no or unknown token,
  403 role too low, 404 unknown resource, 409 illegal in the current state, 422 invalid input,
  502 a service answered with an error, 503 a service is not running, 504 it did not answer in time.
- **Live data**: WebSocket `/api/v1/ws`, see the `live` tag; it authenticates with a one-use ticket
  (`POST /api/v1/auth/ws-ticket`, then `?ticket=`), or `?token=`.
"""


def _operation_id(route: APIRoute) -> str:
    """Operation ids are the route functions' names (``get_health``, ...): stable for clients."""
    return route.name


def create_app(link: CellLink, settings: Settings, config: CellConfig | None = None) -> FastAPI:
    app = FastAPI(
        title="Panel-assembly cell API",
        version="1",
        description=DESCRIPTION,
        openapi_url=f"{API_V1}/openapi.json",
        docs_url=f"{API_V1}/docs",
        redoc_url=None,
        generate_unique_id_function=_operation_id,
    )
    app.state.link = link
    app.state.settings = settings
    app.state.config = config if config is not None else _default_config(settings)
    app.state.cell = app.state.config.cell()
    if link.view is None:  # the links' poses (WebSocket) and the 3D scene (/cell/scene) need the cell's 3D view
        link.view = CellScene(app.state.cell)
    app.state.audit = AuditLog(settings.audit_log)
    app.state.tickets = Tickets()
    problems.install(app)
    app.add_middleware(BodyLimit)
    app.include_router(api_router, prefix=API_V1)
    app.include_router(page.router)
    return app


def _default_config(settings: Settings) -> CellConfig:
    from services.common.config import load

    return load()
