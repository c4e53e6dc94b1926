"""Dependencies of the routes, as ``Annotated`` aliases (HTTP and WebSocket alike)."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends
from starlette.requests import HTTPConnection

from services.api import problems
from services.api.auth import Tickets, require
from services.api.link import CellLink
from services.api.recorder import Recorder
from services.api.settings import Settings, User
from services.common.audit import AuditLog
from services.common.cell import Cell
from services.common.config import CellConfig


def get_link(conn: HTTPConnection) -> CellLink:
    link: CellLink = conn.app.state.link
    return link


def get_settings(conn: HTTPConnection) -> Settings:
    settings: Settings = conn.app.state.settings
    return settings


def get_config(conn: HTTPConnection) -> CellConfig:
    config: CellConfig = conn.app.state.config
    return config


def get_cell(conn: HTTPConnection) -> Cell:
    cell: Cell = conn.app.state.cell
    return cell


def get_audit(conn: HTTPConnection) -> AuditLog:
    audit: AuditLog = conn.app.state.audit
    return audit


def get_tickets(conn: HTTPConnection) -> Tickets:
    tickets: Tickets = conn.app.state.tickets
    return tickets


def get_recorder(conn: HTTPConnection) -> Recorder | None:
    recorder: Recorder | None = conn.app.state.link.recorder
    return recorder


LinkDep = Annotated[CellLink, Depends(get_link)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
ConfigDep = Annotated[CellConfig, Depends(get_config)]
CellDep = Annotated[Cell, Depends(get_cell)]  # built once: its kinematics load the URDF
AuditDep = Annotated[AuditLog, Depends(get_audit)]
RecorderDep = Annotated[Recorder | None, Depends(get_recorder)]
TicketsDep = Annotated[Tickets, Depends(get_tickets)]
ViewerDep = Annotated[User, Depends(require("viewer"))]  # any valid token
OperatorDep = Annotated[User, Depends(require("operator"))]  # commands that move the robot
AdminDep = Annotated[User, Depends(require("admin"))]


def not_while_running(link: CellLink) -> None:
    """409 while the process runs a job: what moves the robot or changes its force reading waits for a pause."""
    state = link.process_state
    if state is not None and state.packml in ("Execute", "Starting", "Completing", "Suspending", "Unholding"):
        raise problems.Problem(
            409,
            f"the process is running ({state.state}): pause it first",
            type_=problems.problem_type("process-running"),
            title="Process running",
            state=state.state,
        )
