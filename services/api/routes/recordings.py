"""``/recordings``: the jobs' MCAP recordings (list, download) and their per-panel records as CSV."""

from __future__ import annotations

import datetime
import re
from pathlib import Path as FsPath
from typing import Annotated

from fastapi import APIRouter, Path
from fastapi.responses import FileResponse, Response

from services.api import problems
from services.api.deps import RecorderDep, SettingsDep, ViewerDep
from services.api.models import Recording, Recordings
from services.api.recorder import PANELS_TOPIC, job_of
from services.api.records import panels_csv
from services.api.settings import Settings

router = APIRouter(prefix="/recordings", tags=["recordings"])
NAME = r"^[A-Za-z0-9_\-]+\.mcap$"
Name = Annotated[str, Path(pattern=NAME, max_length=200, description="a recording's file name, as listed")]


def _file(settings: Settings, name: str, active: str | None) -> FsPath:
    if not re.match(NAME, name):
        raise problems.Problem(404, f"no recording {name}")
    path = settings.recordings_dir / name
    if not path.is_file():
        raise problems.Problem(404, f"no recording {name}")
    if name == active:
        raise problems.Problem(
            409,
            f"{name} is still being recorded (its job runs)",
            type_=problems.problem_type("recording-active"),
            title="Still recording",
        )
    return path


@router.get("", response_model=Recordings, responses=problems.responses(401, 403))
def get_recordings(settings: SettingsDep, recorder: RecorderDep, _user: ViewerDep) -> Recordings:
    """Every job's recording, newest first; ``active`` is the one being written."""
    active = recorder.active if recorder is not None else None
    files = (
        sorted(settings.recordings_dir.glob("*.mcap"), key=lambda p: p.stat().st_mtime, reverse=True)
        if settings.recordings_dir.is_dir()
        else []
    )
    data = []
    for path in files:
        stat = path.stat()
        modified = datetime.datetime.fromtimestamp(stat.st_mtime, datetime.UTC).isoformat(timespec="seconds")
        is_active = path.name == active
        data.append(
            Recording(
                name=path.name,
                job="" if is_active else job_of(path),
                size_bytes=stat.st_size,
                modified=modified,
                active=is_active,
            )
        )
    return Recordings(data=data, count=len(data), dropped=recorder.dropped if recorder is not None else 0)


@router.get(
    "/{name}",
    response_class=FileResponse,
    responses={
        200: {
            "content": {"application/octet-stream": {"schema": {"type": "string", "format": "binary"}}},
            "description": "the MCAP file (open it in Foxglove)",
        },
        **problems.responses(401, 403, 404, 409, 422),
    },
)
def get_recording(name: Name, settings: SettingsDep, recorder: RecorderDep, _user: ViewerDep) -> FileResponse:
    """Download one recording (MCAP: JSON messages with JSON schemas); 409 while its job still runs."""
    path = _file(settings, name, recorder.active if recorder is not None else None)
    return FileResponse(path, media_type="application/octet-stream", filename=name)


@router.get(
    "/{name}/panels.csv",
    response_class=Response,
    responses={
        200: {"content": {"text/csv": {"schema": {"type": "string"}}}, "description": "one row per panel"},
        **problems.responses(401, 403, 404, 409, 422),
    },
)
def get_recording_panels(name: Name, settings: SettingsDep, recorder: RecorderDep, _user: ViewerDep) -> Response:
    """The per-panel records of a job as CSV (messages on /process/panels, one row each, nested fields dotted).
    404 when the recording has none (a job stopped before any step of a panel ended)."""
    path = _file(settings, name, recorder.active if recorder is not None else None)
    try:
        text = panels_csv(path)
    except Exception as exc:  # noqa: BLE001 - a truncated file (the api was killed while writing)
        raise problems.Problem(
            409,
            f"{name} cannot be read: {exc}",
            type_=problems.problem_type("recording-unreadable"),
            title="Unreadable recording",
        ) from None
    if text is None:
        raise problems.Problem(
            404,
            f"{name} has no per-panel records ({PANELS_TOPIC}): the job ended before a step of a panel did",
            type_=problems.problem_type("no-panel-records"),
            title="No panel records",
        )
    return Response(
        text, media_type="text/csv", headers={"Content-Disposition": f'attachment; filename="{name[:-5]}_panels.csv"'}
    )
