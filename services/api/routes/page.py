"""``/``: the operator page (one static HTML file with inline JS), and ``/static/vendor/``: the libraries it
loads, kept in the repository so the page needs no network beyond the cell's (three.js for the 3D view)."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse

from services.api import problems

STATIC = Path(__file__).resolve().parent.parent / "static"
PAGE = STATIC / "index.html"
VENDOR = STATIC / "vendor"

router = APIRouter(tags=["page"])


@router.get("/", include_in_schema=False)
def get_page() -> FileResponse:
    return FileResponse(PAGE, media_type="text/html; charset=utf-8")


@router.get("/static/vendor/{path:path}", include_in_schema=False)
def get_vendor(path: str) -> FileResponse:
    """A vendored file, no auth (public libraries); nothing outside ``static/vendor`` is served."""
    file = (VENDOR / path).resolve()
    if not file.is_relative_to(VENDOR) or not file.is_file():
        raise problems.Problem(404, f"no vendored file {path!r}")
    # .js as text/javascript: browsers refuse ES modules of any other type
    return FileResponse(file, media_type="text/javascript" if file.suffix == ".js" else None)
