"""``/jobs``: the plant's jobs (work orders of panels) and their per-panel records, over the process's ``process/jobs``.

Create validates against the cell in the process (an impossible job is refused with the reason, 422); start runs a
created job by id through the process command (the same refusals as ``/process/commands``); cancel ends a job
that has not started. Records come from the process's store; CSV and JSON from ``/jobs/{id}/records``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Path, Query
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool

import schemas
from schemas import keys
from services.api import problems
from services.api.deps import AuditDep, ConfigDep, LinkDep, OperatorDep, RecorderDep, SettingsDep, ViewerDep
from services.api.link import CellLink
from services.api.models import CommandReply, bus_model, respond
from services.api.records import JobOut, JobsOut, RecordOut, job_out, to_csv
from services.api.settings import Settings

router = APIRouter(prefix="/jobs", tags=["jobs"])
JobId = Annotated[str, Path(pattern=r"^[A-Za-z0-9_\-]+$", max_length=64, description="a job's id, as created")]
_ERRORS = {"invalid": 422, "not_found": 404, "conflict": 409}


class JobPanelIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    panel: str = Field(min_length=1, max_length=64, description="panel type from the cell description, e.g. 'tip'")
    nest: str = Field(min_length=1, max_length=64, description="assembly nest to place it in, e.g. 'assembly_a'")
    reference: str = Field(default="", max_length=64,
                           description="board PBVS aligns to: the nest's board or a board of a panel placed before it")


class JobCreateIn(BaseModel):
    """A job: its panels in placing order, and the plant's work order."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "order": "WO-2026-0117", "panels": [{"panel": "tip", "nest": "assembly_a", "reference": "nest_a_ref"},
                                            {"panel": "mid", "nest": "assembly_b", "reference": "tip_3x8"}]}]})

    panels: list[JobPanelIn] = Field(min_length=1, max_length=64)
    order: str = Field(default="", max_length=200, description="the plant's work order or label")


class JobStartIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    mode: Literal["auto", "step"] = Field(default="auto", description="'auto' runs the job; 'step' one step, then held")


def _jobs(link: CellLink, settings: Settings, request: schemas.JobCreate | schemas.JobList | schemas.JobGet
          | schemas.JobCancel) -> schemas.JobReply:
    return link.query("process", keys.process_jobs(settings.cell_id), request, schemas.JobReply,
                      settings.command_timeout_s)


def _refused(reply: schemas.JobReply) -> problems.Problem:
    status = _ERRORS.get(reply.error, 502)
    return problems.Problem(status, reply.reason, type_=problems.problem_type(f"job-{reply.error or 'error'}"),
                            title={422: "Job refused", 404: "Not Found",
                                   409: "Job conflict"}.get(status, "Bad Gateway"))


async def _get(link: CellLink, settings: Settings, job_id: str) -> schemas.JobInfo:
    reply = await run_in_threadpool(_jobs, link, settings, schemas.JobGet(id=job_id))
    if not reply.ok or reply.job is None:
        raise _refused(reply)
    return reply.job


@router.post("", status_code=201, response_model=bus_model(JobOut),
             responses=problems.responses(401, 403, 409, 422, 503, 504))
async def post_job(body: JobCreateIn, link: LinkDep, settings: SettingsDep, recorder: RecorderDep, user: OperatorDep,
                   audit: AuditDep) -> Response:
    """Create a job (operator): checked against the cell at once, 422 with the reason when it cannot run (an unknown
    panel type, a nest that does not exist, a reference no panel placed before it carries). It does not start."""
    req = schemas.JobCreate(panels=[schemas.JobPanel(**p.model_dump()) for p in body.panels], order=body.order,
                            user=user.name)
    with audit.entry(user, "jobs.create", body.model_dump()) as entry:
        reply = await run_in_threadpool(_jobs, link, settings, req)
        entry.outcome = f"created {reply.job.id}" if reply.ok and reply.job else f"rejected: {reply.reason}"
    if not reply.ok or reply.job is None:
        raise _refused(reply)
    return respond(job_out(reply.job, settings.recordings_dir, recorder.active if recorder else None), 201)


@router.get("", response_model=bus_model(JobsOut), responses=problems.responses(401, 403, 503, 504))
async def get_jobs(link: LinkDep, settings: SettingsDep, _user: ViewerDep,
                   state: Annotated[Literal["created", "active", "complete", "aborted", "cancelled"] | None,
                                    Query(description="only jobs in this state")] = None,
                   limit: Annotated[int, Query(ge=1, le=1000)] = 100) -> Response:
    """The jobs, newest first (their records left out: ``GET /jobs/{id}``)."""
    reply = await run_in_threadpool(_jobs, link, settings, schemas.JobList(limit=limit, state=state or ""))
    if not reply.ok:
        raise _refused(reply)
    return respond(JobsOut(data=reply.jobs, count=len(reply.jobs)))


@router.get("/{job_id}", response_model=bus_model(JobOut), responses=problems.responses(401, 403, 404, 503, 504))
async def get_job(job_id: JobId, link: LinkDep, settings: SettingsDep, config: ConfigDep, recorder: RecorderDep,
                  _user: ViewerDep) -> Response:
    """One job: its state, panels, one record per panel (times, forces, PBVS residual, vacuum, interventions, on a
    simulator the truth beside it), its recordings and the placement tolerance."""
    info = await _get(link, settings, job_id)
    return respond(await run_in_threadpool(job_out, info, settings.recordings_dir,
                                           recorder.active if recorder else None,
                                           config.process.pbvs_tolerance_m))


@router.get("/{job_id}/records", response_model=list[bus_model(RecordOut)],  # type: ignore[misc]
            responses={200: {"content": {"text/csv": {"schema": {"type": "string"}}},
                             "description": "one record per panel, JSON (or CSV: ``format=csv``)"},
                       **problems.responses(401, 403, 404, 503, 504)})
async def get_job_records(job_id: JobId, link: LinkDep, settings: SettingsDep, recorder: RecorderDep, _user: ViewerDep,
                          format: Annotated[Literal["json", "csv"], Query()] = "json") -> Response:  # noqa: A002
    """The job's panel records, one per panel: JSON, or CSV (``format=csv``; nested fields dotted, events joined)."""
    info = await _get(link, settings, job_id)
    out = await run_in_threadpool(job_out, info, settings.recordings_dir, recorder.active if recorder else None)
    if format == "csv":
        return Response(to_csv(out.records), media_type="text/csv",
                        headers={"Content-Disposition": f'attachment; filename="{job_id}_records.csv"'})
    return respond(out.records)


@router.get("/{job_id}/records.csv", include_in_schema=False)
async def get_job_records_csv(job_id: JobId, link: LinkDep, settings: SettingsDep, recorder: RecorderDep,
                              user: ViewerDep) -> Response:
    return await get_job_records(job_id, link, settings, recorder, user, "csv")


@router.post("/{job_id}/start", response_model=CommandReply, responses=problems.responses(401, 403, 404, 409, 503, 504))
async def post_job_start(job_id: JobId, link: LinkDep, settings: SettingsDep, user: OperatorDep, audit: AuditDep,
                         body: JobStartIn | None = None) -> Response:
    """Start a created job (operator), as ``/process/commands`` start (or step) would: 409 with the process's reason
    when it cannot (another job holds the cell, the job is not 'created')."""
    await _get(link, settings, job_id)  # 404 for an unknown job
    kind = schemas.ProcessCommandKind.STEP if body is not None and body.mode == "step" \
        else schemas.ProcessCommandKind.START
    command = schemas.ProcessCommand(command=kind, job_id=job_id, user=user.name)
    with audit.entry(user, "jobs.start", {"job": job_id, "mode": kind.value}) as entry:
        reply = await run_in_threadpool(link.command, command)
        entry.outcome = "accepted" if reply.accepted else f"rejected: {reply.reason}"
    if not reply.accepted:
        raise problems.Problem(409, reply.reason, type_=problems.problem_type("command-rejected"),
                               title="Command rejected",
                               command=kind.value, state=reply.state)
    return respond(reply)


@router.post("/{job_id}/cancel", response_model=bus_model(JobOut),
             responses=problems.responses(401, 403, 404, 409, 503, 504))
async def post_job_cancel(job_id: JobId, link: LinkDep, settings: SettingsDep, recorder: RecorderDep, user: OperatorDep,
                          audit: AuditDep) -> Response:
    """Cancel a job that has not started (operator); 409 for a job started or ended (a running one is aborted with
    ``/process/commands``)."""
    with audit.entry(user, "jobs.cancel", {"job": job_id}) as entry:
        reply = await run_in_threadpool(_jobs, link, settings, schemas.JobCancel(id=job_id, user=user.name))
        entry.outcome = "cancelled" if reply.ok else f"rejected: {reply.reason}"
    if not reply.ok or reply.job is None:
        raise _refused(reply)
    return respond(job_out(reply.job, settings.recordings_dir, recorder.active if recorder else None))

