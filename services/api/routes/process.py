"""``/process``: the assembly process's state, steps, events, and commands to it.

Thin over the process service's bus messages (ProcessState, ProcessEvent, ProcessCommand): its
job model is rebuilt later, and these routes follow it.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

import schemas
from services.api import problems
from services.api.deps import AuditDep, LinkDep, OperatorDep, ViewerDep
from services.api.link import ProcessStateSeen
from services.api.models import CommandReply, ProcessCommandRequest, ProcessEvents, Step, Steps, bus_model, respond

router = APIRouter(prefix="/process", tags=["process"])


def latest_state(link: LinkDep) -> schemas.ProcessState:
    state = link.process_state
    if state is None:
        raise problems.Problem(
            503,
            "no process state received yet (is the process service running?)",
            type_=problems.problem_type("no-state"),
            title="No process state",
        )
    return state


@router.get("", response_model=bus_model(ProcessStateSeen), responses=problems.responses(401, 403, 503))
async def get_process(link: LinkDep, _user: ViewerDep) -> Response:
    """The latest process state published by the process service (state, its PackML name, step, job, progress);
    ``stale`` (with ``stale_since``) while the process service is gone: its last state, not the cell's now."""
    latest_state(link)  # 503 before any
    return respond(link.process_seen())


@router.get("/steps", response_model=Steps, responses=problems.responses(401, 403, 503))
async def get_process_steps(link: LinkDep, _user: ViewerDep) -> Steps:
    """The current job's steps: done, current, pending; names of steps not reached yet are empty
    (the process service publishes the current step only)."""
    state = latest_state(link)
    job, names = link.steps()
    if job != state.job:
        names = {}
    done_below = state.step_index if state.packml != "Complete" else state.step_count
    steps = [
        Step(
            index=i, name=names.get(i, ""),
            status="done" if i < done_below else "current" if i == state.step_index else "pending"
        )
        for i in range(state.step_count)
    ]
    return Steps(job=state.job, steps=steps)


@router.get("/events", response_model=ProcessEvents, responses=problems.responses(401, 403))
async def get_process_events(
    link: LinkDep, _user: ViewerDep, limit: Annotated[int | None, Query(ge=1, le=10_000)] = None
) -> Response:
    """The most recent process events (the API keeps the last ``events_kept``), oldest first: the error log."""
    events = link.events(limit)
    return respond({"data": events, "count": len(events)})


@router.post("/commands", response_model=CommandReply, responses=problems.responses(401, 403, 409, 422, 502, 503, 504))
async def post_process_command(body: ProcessCommandRequest, link: LinkDep, user: OperatorDep,
                               audit: AuditDep) -> Response:
    """Send a command to the process state machine and return its answer (operator).

    409 when the process rejects it in its current state (the reason in ``detail``, the state in
    ``state``), 503 when the process service is not running, 504 when it does not answer in time.
    """
    command = schemas.ProcessCommand(command=body.command, job=body.job or "", user=user.name)
    with audit.entry(user, f"process.{body.command.value}", body.model_dump(exclude_none=True)) as entry:
        reply = await run_in_threadpool(link.command, command)
        entry.outcome = "accepted" if reply.accepted else f"rejected: {reply.reason}"
    if not reply.accepted:
        raise problems.Problem(
            409,
            reply.reason or f"{body.command.value} rejected in state {reply.state}",
            type_=problems.problem_type("command-rejected"),
            title="Command rejected",
            command=body.command.value,
            state=reply.state,
        )
    return respond(reply)
