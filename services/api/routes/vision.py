"""``/vision``: the latest board detections of each camera, and a camera snapshot as JPEG with them drawn."""

from __future__ import annotations

import time
from typing import Annotated

import cv2
import numpy as np
from fastapi import APIRouter, Query
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

import schemas
from schemas import keys
from services.api import problems
from services.api.deps import CellDep, LinkDep, SettingsDep, ViewerDep
from services.api.link import CellLink
from services.api.models import BoardDetections, Detections, respond
from services.api.settings import Settings
from services.common.cell import Cell, CellError, NestSpec, PanelSpec
from services.common.frames import pose_to_matrix

router = APIRouter(prefix="/vision", tags=["vision"])
DETECTIONS_WAIT_S = 1.5  # how long a snapshot waits for vision's detections of its own frame [s]
COLOURS = [(0, 200, 0), (0, 160, 255), (255, 80, 0), (200, 0, 200), (0, 220, 220)]  # BGR


def _camera(cell: Cell, camera: str) -> None:
    try:
        cell.camera(camera)
    except CellError as exc:
        raise problems.Problem(404, str(exc), type_=problems.problem_type("no-camera"),
                               title="No such camera") from None


@router.get("/detections", response_model=Detections, responses=problems.responses(401, 403))
async def get_detections(link: LinkDep, _user: ViewerDep) -> Response:
    """The latest BoardDetections of every camera that has sent any, with their age."""
    latest = link.detections()
    return respond({"data": {c: m for c, (m, _a) in latest.items()}, "age_s": {c: a for c, (_m, a) in latest.items()}})


@router.get("/detections/{camera}", response_model=BoardDetections, responses=problems.responses(401, 403, 404))
async def get_camera_detections(camera: str, link: LinkDep, cell: CellDep, _user: ViewerDep) -> Response:
    """The latest BoardDetections of one camera (board poses in its optical frame); 404 if none yet."""
    _camera(cell, camera)
    latest = link.detections().get(camera)
    if latest is None:
        raise problems.Problem(404, f"no detections from camera {camera} yet")
    return respond(latest[0])


@router.get(
    "/cameras/{camera}/snapshot",
    response_class=Response,
    responses={
        200: {
            "content": {"image/jpeg": {"schema": {"type": "string", "format": "binary"}}},
            "description": "JPEG; header X-Detections says whether the boards drawn are of this frame",
        },
        **problems.responses(401, 403, 404, 502, 503, 504),
    },
)
async def get_camera_snapshot(
    camera: str,
    link: LinkDep,
    cell: CellDep,
    settings: SettingsDep,
    _user: ViewerDep,
    max_width: Annotated[int, Query(ge=64, le=8192, description="downscale wider frames to this width [px]")] = 1280,
    quality: Annotated[int, Query(ge=10, le=100, description="JPEG quality")] = 80,
) -> Response:
    """Trigger one frame of ``camera`` (camera/<name>/trigger) and return it as JPEG with the boards
    vision detected in it drawn (outline, axes, name); if vision does not report on that frame in
    time, the latest detections are drawn and ``X-Detections: stale``."""
    _camera(cell, camera)
    jpeg, how = await run_in_threadpool(_snapshot, link, settings, cell, camera, max_width, quality)
    return Response(jpeg, media_type="image/jpeg", headers={"X-Detections": how, "Cache-Control": "no-store"})


def _snapshot(link: CellLink, settings: Settings, cell: Cell, camera: str, max_width: int,
              quality: int) -> tuple[bytes, str]:
    key = keys.camera_trigger(settings.cell_id, camera)
    frame = link.query(None, key, schemas.CameraTrigger(publish=True), schemas.CameraFrame, settings.snapshot_timeout_s)
    image = decode_frame(frame)
    deadline = time.monotonic() + DETECTIONS_WAIT_S
    latest = link.detections().get(camera)
    while (latest is None or latest[0].frame_seq < frame.seq) and time.monotonic() < deadline:
        time.sleep(0.02)
        latest = link.detections().get(camera)
    if latest is None:
        how = "none"
    else:
        how = "matched" if latest[0].frame_seq == frame.seq else "stale"
        draw_detections(image, latest[0], cell)
    if image.shape[1] > max_width:
        scale = max_width / image.shape[1]
        image = cv2.resize(image, (max_width, max(1, round(image.shape[0] * scale))), interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise problems.Problem(
            502, "could not encode the frame as JPEG", type_=problems.problem_type("bad-frame"), title="Bad frame"
        )
    return buf.tobytes(), how


def decode_frame(frame: schemas.CameraFrame) -> np.ndarray:
    """The frame as a BGR image."""
    raw = np.frombuffer(frame.data, dtype=np.uint8)
    if frame.encoding in ("jpeg", "png"):
        image = cv2.imdecode(raw, cv2.IMREAD_COLOR)
        if image is None:
            raise problems.Problem(
                502,
                f"camera frame does not decode as {frame.encoding}",
                type_=problems.problem_type("bad-frame"),
                title="Bad frame",
            )
        return image
    channels = 1 if frame.encoding == "mono8" else 3
    if raw.size != frame.width * frame.height * channels:
        raise problems.Problem(
            502,
            f"camera frame has {raw.size} bytes, expected {frame.width}x{frame.height}x{channels}",
            type_=problems.problem_type("bad-frame"),
            title="Bad frame",
        )
    image = raw.reshape(frame.height, frame.width, channels)
    return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if channels == 1 else image.copy()


def draw_detections(image: np.ndarray, detections: schemas.BoardDetections, cell: Cell) -> None:
    """Draw each detected board's outline, axes and name onto ``image`` (in place)."""
    spec = cell.camera(detections.camera)
    K = spec.K()
    dist = np.asarray(spec.distortion, dtype=float)
    sx, sy = image.shape[1] / spec.width, image.shape[0] / spec.height  # a frame at another resolution
    K = np.diag([sx, sy, 1.0]) @ K
    thickness = max(2, image.shape[1] // 500)
    carriers: list[PanelSpec | NestSpec] = [*cell.description.panels, *cell.description.nests]
    boards = {b.name: b for c in carriers for b in c.boards}
    for i, det in enumerate(detections.boards):
        T = pose_to_matrix(det.T_camera_board.p, det.T_camera_board.q)
        rvec, _ = cv2.Rodrigues(T[:3, :3])
        tvec = T[:3, 3].reshape(3, 1)
        colour = COLOURS[i % len(COLOURS)]
        board = boards.get(det.board)
        if board is not None:
            w = board.cols * board.marker_length + (board.cols - 1) * board.gap
            h = board.rows * board.marker_length + (board.rows - 1) * board.gap
        else:
            w = h = 0.2
        corners = np.array([[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0]], dtype=float)
        pts, _ = cv2.projectPoints(corners, rvec, tvec, K, dist)
        pts = pts.reshape(-1, 2)
        if not np.all(np.isfinite(pts)):
            continue
        cv2.polylines(image, [np.round(pts).astype(np.int32)], True, colour, thickness, cv2.LINE_AA)
        cv2.drawFrameAxes(image, K, dist, rvec, tvec, 0.5 * min(w, h), thickness)
        x, y = (int(v) for v in pts.min(axis=0))
        label = f"{det.board} ({det.markers} markers, {det.reprojection_error_px:.2f} px)"
        cv2.putText(
            image,
            label,
            (x, max(0, y - 3 * thickness)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.4 * thickness,
            colour,
            thickness,
            cv2.LINE_AA,
        )
