"""A job's panel records as the API hands them out: JSON with the units people read, CSV, and the recordings.

The process keeps the records (SI on the bus: m, rad); the API adds the PBVS residual in mm and degrees and the
recording that holds each one. The recordings of a job are ``<job>_<UTC>.mcap`` (a job held after a fault and
resumed has one per run); a panel's is the last closed one with a record of it on ``/process/panels``, or the
recording being written when none is closed yet.
"""

from __future__ import annotations

import csv
import functools
import io
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Annotated, Any

import msgspec
from msgspec import Meta

import schemas
from services.api.recorder import PANELS_TOPIC, messages


class RecordOut(schemas.PanelRecord):
    """A panel's record with the PBVS residual in the units of the tolerance, and where it was recorded."""

    placement_error_mm: Annotated[list[float], Meta(description="PBVS translation error at release [mm]")] = []
    rotation_error_deg: Annotated[list[float], Meta(description="PBVS rotation error at release [deg]")] = []
    recording: Annotated[str, Meta(description="the MCAP recording holding this record ('' if none)")] = ""


class JobOut(schemas.JobInfo):
    """A job, its records and its recordings."""

    # the same field, each record with the API's additions (a subtype: what msgspec encodes and validates)
    records: Annotated[list[RecordOut],
                       Meta(description="one record per panel, in order")] = []  # type: ignore[assignment]
    recordings: Annotated[list[str], Meta(description="the job's recordings, oldest first")] = []
    tolerance_mm: Annotated[float, Meta(description="the in-plane PBVS tolerance a placement is held to [mm]")] = 0.0


class JobsOut(msgspec.Struct, kw_only=True):
    data: Annotated[list[schemas.JobInfo], Meta(description="newest first; records left out")]
    count: int


def recordings_of(directory: Path, job_id: str) -> list[Path]:
    """The job's recordings, oldest first (their names carry the UTC start)."""
    return sorted(directory.glob(f"{job_id}_*.mcap")) if directory.is_dir() else []


def panels_recorded(path: Path) -> frozenset[int]:
    """Indices of the panels with a record in a recording ({} when it cannot be read, as while being written).

    Read once per version of the file (its size and mtime): a closed recording never changes, and a whole job's
    recording takes seconds to read on a loaded machine, too long for every ``GET /jobs/{id}``."""
    try:
        st = path.stat()
    except OSError:
        return frozenset()
    return _panels_recorded(path, st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=512)
def _panels_recorded(path: Path, _size: int, _mtime_ns: int) -> frozenset[int]:
    try:
        return frozenset(int(msg["panel_index"]) for _t, _s, msg in messages(path, [PANELS_TOPIC]))
    except Exception:  # noqa: BLE001 - a file still being written, or cut short by a kill
        return frozenset()


def job_out(info: schemas.JobInfo, directory: Path, active: str | None, tolerance_m: float = 0.0) -> JobOut:
    files = recordings_of(directory, info.id)
    where: dict[int, str] = {}
    for path in files:
        if path.name != active:
            where |= dict.fromkeys(panels_recorded(path), path.name)
    records = []
    for rec in info.records:
        fields = msgspec.structs.asdict(rec)
        recording = where.get(rec.panel_index, active if active in {p.name for p in files} else "")
        records.append(RecordOut(**fields, placement_error_mm=[round(x * 1000, 4) for x in rec.placement_error],
                                 rotation_error_deg=[round(math.degrees(x), 5) for x in rec.rotation_error],
                                 recording=recording or ""))
    base = {k: v for k, v in msgspec.structs.asdict(info).items() if k != "records"}
    return JobOut(**base, records=records, recordings=[p.name for p in files],
                  tolerance_mm=round(tolerance_m * 1000, 4))


def row(record: Any) -> dict[str, Any]:
    """One record (a struct or its JSON) as a flat CSV row: nested fields dotted, lists space-separated, events as
    ``kind@step[user]: text`` joined by ' | '."""
    data = msgspec.to_builtins(record) if isinstance(record, msgspec.Struct) else dict(record)
    return _flat(data)


def to_csv(records: Iterable[Any]) -> str:
    rows = [row(r) for r in records]
    columns: list[str] = []
    for r in rows:
        columns += [k for k in r if k not in columns]
    out = io.StringIO()
    writer = csv.DictWriter(out, columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def panels_csv(path: Path) -> str | None:
    """The per-panel records of a recording as CSV (one row per record message); None if it has none."""
    found = [msg for _topic, _schema, msg in messages(path, [PANELS_TOPIC])]
    return to_csv(found) if found else None


def _event(e: dict[str, Any]) -> str:
    who = f"[{e['user']}]" if e.get("user") else ""
    return f"{e.get('kind', '')}@{e.get('step', '')}{who} t={e.get('stamp', '')}: {e.get('text', '')}".rstrip(": ")


def _flat(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out |= _flat(v, f"{prefix}{k}.")
        return out
    if isinstance(value, list):
        if value and all(isinstance(v, dict) for v in value):
            return {prefix[:-1]: " | ".join(_event(v) for v in value)}
        return {prefix[:-1]: " ".join(str(v) for v in value)}
    return {prefix[:-1]: "" if value is None else value}
