"""``/ft``: the latest compensated wrench, tare and load identification (queries to the ft service)."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

import schemas
from schemas import keys
from services.api import problems
from services.api.deps import AuditDep, LinkDep, OperatorDep, SettingsDep, ViewerDep, not_while_running
from services.api.models import IdentifyReply, IdentifyRequestIn, TareRequest, Wrench, respond

router = APIRouter(prefix="/ft", tags=["ft"])
IDENTIFY_MARGIN_S = 5.0  # the query's deadline beyond the identification's own [s]


def _refused(reply: schemas.IdentifyReply, what: str) -> problems.Problem:
    return problems.Problem(
        409,
        reply.reason or f"ft refused the {what}",
        type_=problems.problem_type(f"{what}-refused"),
        title=f"{what.capitalize()} refused",
    )


@router.get("/wrench", response_model=Wrench, responses=problems.responses(401, 403, 503))
async def get_wrench(link: LinkDep, _user: ViewerDep) -> Response:
    """The latest compensated wrench in the tool frame (ft/wrench) [N, N m]; 503 before any."""
    msg = link.wrench
    if msg is None:
        raise problems.Problem(
            503, "no wrench received yet (is the ft service running?)", type_=problems.problem_type("no-state"),
            title="No wrench"
        )
    return respond(msg)


@router.post("/tare", response_model=IdentifyReply, responses=problems.responses(401, 403, 409, 422, 502, 503, 504))
async def post_tare(body: TareRequest, link: LinkDep, settings: SettingsDep, user: OperatorDep,
                    audit: AuditDep) -> Response:
    """Re-zero the force/torque bias at the current pose with ``payload``'s load (PayloadSelect, tare: true).
    The tool must touch nothing. 409 while the process runs a job, or when ft refuses (unknown payload, no samples)."""
    not_while_running(link)
    request = schemas.PayloadSelect(payload=body.payload, tare=True)
    with audit.entry(user, "ft.tare", body.model_dump()) as entry:
        reply = await run_in_threadpool(
            link.query, "ft", keys.ft_payload(settings.cell_id), request, schemas.IdentifyReply,
            settings.query_timeout_s
        )
        entry.outcome = "ok" if reply.ok else f"refused: {reply.reason}"
    if not reply.ok:
        raise _refused(reply, "tare")
    return respond(reply)


@router.post("/identify", response_model=IdentifyReply, responses=problems.responses(401, 403, 409, 422, 502, 503, 504))
async def post_identify(
    body: IdentifyRequestIn, link: LinkDep, settings: SettingsDep, user: OperatorDep, audit: AuditDep
) -> Response:
    """Identify the load (mass, centre of mass, biases) from static poses: moves the robot (operator);
    answers when done (up to ``timeout_s``). 409 while the process runs a job, or when ft refuses or the fit fails."""
    not_while_running(link)
    request = schemas.IdentifyRequest(**body.model_dump())
    with audit.entry(user, "ft.identify", body.model_dump()) as entry:
        reply = await run_in_threadpool(
            link.query,
            "ft",
            keys.ft_identify(settings.cell_id),
            request,
            schemas.IdentifyReply,
            body.timeout_s + IDENTIFY_MARGIN_S,
        )
        entry.outcome = "ok" if reply.ok else f"refused: {reply.reason}"
    if not reply.ok:
        raise _refused(reply, "identify")
    return respond(reply)
