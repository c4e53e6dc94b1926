"""vision: camera frames to board poses, panel and nest localisation, and the PBVS error.

- Each camera has a worker thread fed by its backend through a bounded queue (the oldest frame is dropped when
  full): it decodes the frame, detects the boards, publishes :class:`schemas.BoardDetections` on
  ``vision/<camera>/boards`` (rejections with their reasons, the frame's own under ``"frame"``), and, for the
  tracked pair's camera, :class:`schemas.PbvsError` on ``vision/pbvs/error``.
- Queries (on a small thread pool, off Zenoh's threads): ``vision/localise`` (fresh frames by the camera's
  trigger, averaged), ``vision/pbvs/teach`` (records the current relative pose of two boards), and
  ``vision/pbvs/track`` (which taught pair to publish the error of).
- A tool-mounted camera's pose in the world comes from the robot state nearest to the frame's stamp.
"""

from __future__ import annotations

import functools
import logging
import queue
import re
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

import schemas
from schemas import keys
from services.common.bus import Bus, Publisher
from services.common.cell import CameraSpec, CellError
from services.common.config import CellConfig
from services.common.frames import clamp_norm, inverse
from services.common.loop import RateMeter
from services.common.service import Health
from services.common.settings.vision import VisionConfig
from services.vision import calibration_file, localise, pbvs
from services.vision.backends import BusCamera, CameraBackend
from services.vision.decode import RawFrame, to_frame, to_image
from services.vision.detector import FRAME, BoardDetector, Detections
from services.vision.errors import VisionError
from services.vision.localise import Estimate, Target
from services.vision.pose import from_msg, mean_pose, pose_msg, spread
from services.vision.preview import Preview

log = logging.getLogger("vision")
ASPECT_NOTE = 0.002  # the health detail names a camera whose refined fy/fx is this far from its calibration's


@dataclass
class Camera:
    spec: CameraSpec
    calib: calibration_file.CameraCalibration
    nominal: bool  # no calibration file: the cell description's camera
    backend: CameraBackend
    detector: BoardDetector
    lock: threading.Lock = field(default_factory=threading.Lock)  # one detection at a time
    frames: queue.Queue[RawFrame] = field(default_factory=lambda: queue.Queue(1))
    rate: RateMeter = field(default_factory=RateMeter)
    counters: dict[str, float] = field(
        default_factory=lambda: dict.fromkeys(["frames", "bad_frames", "no_boards", "dropped", "skipped", "detect_ms",
                                               "outlier_markers"], 0.0)
    )
    last_streamed: float = -1e9  # monotonic time the last idle-rate frame was taken [s]
    frame_cost_s: float = 0.0  # how long the last fresh frame took to decode and detect [s]


@dataclass(frozen=True)
class Tracking:
    camera: str
    moving: str
    reference: str
    T_desired: np.ndarray
    request: schemas.PbvsTrack | None = None  # the gain, axes and speed limits of the PBVS law


class Vision:
    """The service's state and work, apart from the bus plumbing of :func:`main`."""

    def __init__(
        self, config: CellConfig, settings: VisionConfig, bus: Bus, backends: dict[str, CameraBackend] | None = None
    ) -> None:
        self.config = config
        self.settings = settings
        self.bus = bus
        d = config.description
        boards = [b for p in d.panels for b in p.boards] + [b for n in d.nests for b in n.boards]
        directory = settings.path("calibration_dir")
        self.cameras: dict[str, Camera] = {}
        for spec in d.cameras:
            calib, nominal = calibration_file.load_or_nominal(directory, spec)
            backend = (backends or {}).get(spec.name) or BusCamera(bus, spec.name)
            cam = Camera(spec, calib, nominal, backend, BoardDetector(boards, calib, settings))
            cam.frames = queue.Queue(settings.queue_size)
            self.cameras[spec.name] = cam
        self.taught = pbvs.TaughtStore(settings.path("data_dir") / "taught.json")
        self.tracking: Tracking | None = None
        self.states: deque[tuple[float, np.ndarray]] = deque(maxlen=500)
        self._kin_lock = threading.Lock()
        self._kin = config.cell().kinematics if any(c.mount == "tool" for c in d.cameras) else None
        cid = config.cell_id
        self.pub_boards: dict[str, Publisher] = {n: bus.publisher(keys.board_detections(cid, n)) for n in self.cameras}
        self.pub_pbvs = bus.publisher(keys.pbvs_error(cid))
        self.pub_twist = bus.publisher(keys.motion_servo(cid, "pbvs"), express=True)
        self.pub_panel = bus.publisher(keys.panel_pose(cid))
        self.previews = {n: Preview(bus.publisher(keys.camera_preview(cid, n)), n, settings.preview_rate_hz,
                                    settings.preview_width_px) for n in self.cameras}
        self.counts: dict[str, float] = dict.fromkeys(
            ["localise", "localise_found", "teach", "pbvs_published", "pbvs_valid", "pbvs_twists",
             "pbvs_twist_unplaced"], 0.0
        )
        self._localise_lock = threading.Lock()
        self._localise_generation: dict[tuple[str, str, str], int] = {}  # the newest request of each kind
        self._stop = threading.Event()
        self._threads = [
            threading.Thread(target=self._work, args=(c,), name=f"vision-{n}",
                             daemon=True) for n, c in self.cameras.items()
        ]

    # ---- lifecycle --------------------------------------------------------------------------

    def __enter__(self) -> Vision:
        for cam, thread in zip(self.cameras.values(), self._threads, strict=True):
            thread.start()
            cam.backend.start(functools.partial(self._enqueue, cam))
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        for cam in self.cameras.values():
            cam.backend.close()
        for thread in self._threads:
            thread.join(timeout=2.0)
        for preview in self.previews.values():
            preview.close()

    # ---- the stream ---------------------------------------------------------------------------

    def _enqueue(self, cam: Camera, raw: RawFrame) -> None:
        """On the backend's thread: queue the frame, dropping the oldest waiting one when full.

        Only the tracked camera's frames are all detected; the others at ``idle_rate_hz``, so an
        idle cell does not spend its cores on detections nobody waits for (localise grabs its own).
        """
        track = self.tracking
        if track is None or track.camera != cam.spec.name:
            now = time.monotonic()
            if now - cam.last_streamed < 1.0 / self.settings.idle_rate_hz:
                cam.counters["skipped"] += 1
                return
            cam.last_streamed = now
        while True:
            try:
                cam.frames.put_nowait(raw)
                return
            except queue.Full:
                try:
                    cam.frames.get_nowait()
                    cam.counters["dropped"] += 1
                except queue.Empty:
                    pass

    def _work(self, cam: Camera) -> None:
        while not self._stop.is_set():
            try:
                raw = cam.frames.get(timeout=0.2)
            except queue.Empty:
                continue
            try:
                frame, detections = self.process(cam, raw)
                self._publish_pbvs(cam, frame, detections)
            except Exception:  # noqa: BLE001 - a bug on one frame must not end the camera's worker
                log.exception("camera %s: frame processing failed", cam.spec.name)

    def process(self, cam: Camera, raw: RawFrame) -> tuple[schemas.CameraFrame | None, Detections]:
        """Decode and detect one frame, publish its BoardDetections; bad frames publish their reason."""
        cam.rate.tick()
        cam.counters["frames"] += 1
        frame: schemas.CameraFrame | None = None
        try:
            frame = to_frame(raw)
            image = to_image(frame, cam.calib)
            self.previews[cam.spec.name].offer(frame.stamp, frame.seq, image)
        except VisionError as exc:
            cam.counters["bad_frames"] += 1
            detections = Detections({}, {FRAME: str(exc)}, 0)
        else:
            t0 = time.perf_counter()
            with cam.lock:
                detections = cam.detector.detect(image)
            cam.counters["detect_ms"] += 0.2 * ((time.perf_counter() - t0) * 1e3 - cam.counters["detect_ms"])
            cam.counters["outlier_markers"] += sum(bp.outliers for bp in detections.poses.values())
        if not detections.poses:
            cam.counters["no_boards"] += 1
        self.pub_boards[cam.spec.name].put(self._boards_msg(cam, frame, detections))
        return frame, detections

    def _boards_msg(self, cam: Camera, frame: schemas.CameraFrame | None, det: Detections) -> schemas.BoardDetections:
        name = cam.spec.name
        stamp = frame.stamp if frame is not None else time.monotonic()
        boards = [
            schemas.BoardDetection(
                stamp=stamp,
                camera=name,
                board=b.board,
                T_camera_board=pose_msg(name, b.board, b.T_camera_board),
                markers=b.markers,
                reprojection_error_px=b.reprojection_error_px,
                covariance=b.covariance.reshape(-1).tolist(),
            )
            for b in det.poses.values()
        ]
        return schemas.BoardDetections(
            stamp=stamp, camera=name, frame_seq=frame.seq if frame else 0, boards=boards, rejected=det.rejected
        )

    def _publish_pbvs(self, cam: Camera, frame: schemas.CameraFrame | None, det: Detections) -> None:
        track = self.tracking
        if track is None or track.camera != cam.spec.name:
            return
        msg = schemas.PbvsError(
            stamp=frame.stamp if frame is not None else time.monotonic(),
            camera=track.camera,
            moving=track.moving,
            reference=track.reference,
            valid=False,
            frame_seq=frame.seq if frame else 0,
            T_ref_moving_desired=pose_msg(track.reference, track.moving, track.T_desired),
        )
        T = pbvs.relative(det, track.moving, track.reference)
        if isinstance(T, str):
            msg.reason = T
        else:
            e_p, e_theta = pbvs.error(T, track.T_desired)
            msg.valid = True
            msg.T_ref_moving = pose_msg(track.reference, track.moving, T)
            msg.translation_error = e_p.tolist()
            msg.rotation_error = e_theta.tolist()
            self.counts["pbvs_valid"] += 1
            if track.request is not None and track.request.gain > 0:
                self._publish_twist(cam, msg.stamp, det, track, e_p, e_theta)
        self.pub_pbvs.put(msg)
        self.counts["pbvs_published"] += 1

    def _publish_twist(self, cam: Camera, stamp: float, det: Detections, track: Tracking, e_p: np.ndarray,
                       e_theta: np.ndarray) -> None:
        """The PBVS law (seed §3.3): V = −λ e of the moving board, in the reference board's axes, masked to the
        driven axes and saturated, then as the tool centre point's twist in world for motion's servo mode.

        Not published when the camera cannot be placed (no robot state near the frame): motion then sees the
        source go stale and stops it, which is the safe reading of a frame it cannot use.
        """
        req = track.request
        assert req is not None
        mask = np.asarray(req.axes, dtype=float)
        v_ref = -req.gain * e_p * mask[:3]
        w_ref = -req.gain * e_theta * mask[3:]
        v_ref = clamp_norm(v_ref, req.max_linear_speed)
        w_ref = clamp_norm(w_ref, req.max_angular_speed)
        try:
            T_world_camera = self.T_world_camera(cam, stamp)
        except VisionError as exc:
            self.counts["pbvs_twist_unplaced"] += 1
            log.debug("no PBVS twist: %s", exc)
            return
        T_world_ref = T_world_camera @ det.poses[track.reference].T_camera_board
        p_world_moving = (T_world_camera @ det.poses[track.moving].T_camera_board)[:3, 3]
        R = T_world_ref[:3, :3]
        v_board, w = R @ v_ref, R @ w_ref
        if cam.calib.mount == "tool":
            p_world_tool = (T_world_camera @ inverse(cam.calib.T))[:3, 3]
        else:
            p_world_tool = p_world_moving  # a world camera does not know the tool: the board's own twist
        v_tool = v_board + np.cross(w, p_world_tool - p_world_moving)  # the same rigid motion at the tool centre
        self.pub_twist.put(schemas.ServoTwist(stamp=float(stamp), source="pbvs", linear=v_tool.tolist(),
                                              angular=w.tolist(),
                                              frame="world", seq=int(self.counts["pbvs_twists"]) + 1))
        self.counts["pbvs_twists"] += 1

    # ---- where the cameras are ----------------------------------------------------------------

    def on_robot_state(self, state: schemas.JointState) -> None:
        self.states.append((state.stamp, np.asarray(state.position)))

    def T_world_camera(self, cam: Camera, stamp: float) -> np.ndarray:
        if cam.calib.mount == "world":
            return cam.calib.T
        if self._kin is None or not self.states:
            raise VisionError(f"camera {cam.spec.name!r} is on the tool and there is no robot state to place it")
        t, q = min(list(self.states), key=lambda s: abs(s[0] - stamp))
        if abs(t - stamp) > self.settings.robot_state_max_age_s:
            raise VisionError(f"camera {cam.spec.name!r}: nearest robot state is {abs(t - stamp):.3f} s from the "
                              "frame's stamp")
        with self._kin_lock:
            T_world_tool = np.asarray(self._kin.fk(q, "tool"))
        return T_world_tool @ cam.calib.T

    # ---- queries ---------------------------------------------------------------------------------

    def _camera(self, name: str) -> Camera:
        if name not in self.cameras:
            raise VisionError(f"no camera {name!r}; known: {sorted(self.cameras)}")
        return self.cameras[name]

    def fresh(self, cam: Camera, count: int, deadline: float, superseded: Callable[[], bool] = lambda: False
              ) -> tuple[list[tuple[schemas.CameraFrame, Detections]], list[str]]:
        """Detections of up to ``count`` fresh frames (camera trigger) before ``deadline``, and what went wrong.

        A frame is asked for only with the time left to detect it (the last frame's cost), so the answer keeps the
        deadline on a loaded host; ``superseded``: stop taking frames (a newer identical request took over)."""
        out: list[tuple[schemas.CameraFrame, Detections]] = []
        problems: list[str] = []
        cost_cap = 0.5 * (deadline - time.monotonic())  # one slow frame before never leaves a request no frame at all
        for _ in range(count):
            if superseded():
                problems.append("a newer localise request for the same target and camera took its place")
                break
            remaining = deadline - time.monotonic() - min(cam.frame_cost_s, cost_cap)
            if remaining <= 0:
                problems.append(f"deadline reached after {len(out)} frames")
                break
            try:
                frame = cam.backend.grab(remaining)
            except VisionError as exc:
                problems.append(str(exc))
                continue
            t0 = time.monotonic()
            frame_or_none, det = self.process(cam, frame)
            cam.frame_cost_s = time.monotonic() - t0
            if FRAME in det.rejected and not det.poses:
                problems.append(det.rejected[FRAME])
            out.append((frame, det))
        return out, problems

    def localise(self, req: schemas.LocaliseRequest) -> schemas.LocaliseReply:
        self.counts["localise"] += 1
        deadline = time.monotonic() + req.timeout_s
        d = self.config.description
        try:
            cam = self._camera(req.camera)
            target = localise.find_target(d, req.target, req.name) if req.name else None
        except (VisionError, CellError) as exc:
            return schemas.LocaliseReply(found=False, reason=str(exc))
        # a request repeated (a restarted process asking again) supersedes the one before: that asker is gone, and
        # its frames would delay this one's (one detection at a time per camera)
        key = (req.camera, req.target, req.name)
        with self._localise_lock:
            generation = self._localise_generation[key] = self._localise_generation.get(key, 0) + 1
        views, problems = self.fresh(cam, req.frames, deadline,
                                     lambda: self._localise_generation.get(key) != generation)
        if target is None:
            target = localise.best_target(d, req.target, [det for _, det in views])
        what = f"{req.target} {target.name!r}" if target else f"no {req.target}"
        estimates, stamp = [], 0.0
        for frame, det in views:
            try:
                T_world_camera = self.T_world_camera(cam, frame.stamp)
            except VisionError as exc:
                problems.append(str(exc))
                continue
            est = localise.estimate(target, det, T_world_camera, cam.calib.K, cam.calib.dist) if target else None
            why_not = self._implausible(target, est) if target and est else ""
            if est is not None and not why_not:
                estimates.append(est)
                stamp = max(stamp, frame.stamp)
            elif why_not:
                problems.append(why_not)
            elif target:
                problems.append(
                    "; ".join(f"{b}: {r}" for b, r in det.rejected.items() if b in target.boards or b == FRAME)
                    or "none of its boards seen"
                )
        if target is None or not estimates:
            why = "; ".join(dict.fromkeys(problems)) or "none of its boards seen"
            others = localise.others_seen(d, req.target, target.name, [det for _, det in views]) if target else []
            if others:
                why += f"; the boards of {req.target} {', '.join(map(repr, others))} are seen there instead"
            return schemas.LocaliseReply(
                found=False,
                reason=f"{what} not found in {len(views)} of {req.frames} frames from {cam.spec.name!r}: {why}",
                frames=0,
            )
        loc = localise.combine(target, estimates, req.frames)
        self.counts["localise_found"] += 1
        reply = schemas.LocaliseReply(
            found=True,
            reason="; ".join(dict.fromkeys(problems)),
            stamp=stamp,
            confidence=loc.confidence,
            frames=loc.frames,
            boards=loc.boards,
            position_spread_m=loc.spread_m,
            rotation_spread_rad=loc.spread_rad,
        )
        if target.kind == "panel":
            T_world_grasp = loc.T_world_target @ self.config.cell().panel(target.name).T_panel_grasp.matrix()
            reply.panel = schemas.PanelPose(
                stamp=stamp,
                panel=target.name,
                T_world_panel=pose_msg("world", target.name, loc.T_world_target),
                T_world_grasp=pose_msg("world", "tool", T_world_grasp),
                confidence=loc.confidence,
            )
            self.pub_panel.put(reply.panel)
        else:
            reply.T_world_nest = pose_msg("world", target.name, loc.T_world_target)
        return reply

    def _implausible(self, target: Target, est: Estimate) -> str:
        """Why one frame's estimate of ``target`` must not be used ('' if it may): boards that contradict the target's
        geometry, or a panel not lying top face up (upside down, its boards would be hidden; on an edge, tilted)."""
        why = localise.contradiction(target, est, self.settings.max_board_disagreement_px,
                                     self.settings.max_board_gap_m)
        if not why and target.kind == "panel" and (tilt := localise.tilt_deg(est)) > self.settings.max_panel_tilt_deg:
            why = (f"panel {target.name!r} lies {tilt:.0f} degrees from top face up (at most "
                   f"{self.settings.max_panel_tilt_deg:.0f}): not lying flat on the nest")
        return why

    def teach(self, req: schemas.PbvsTeach) -> schemas.PbvsReply:
        self.counts["teach"] += 1
        try:
            cam = self._camera(req.camera)
            self._check_boards(cam, req.moving, req.reference)
        except VisionError as exc:
            return schemas.PbvsReply(accepted=False, reason=str(exc))
        if req.desired is not None:
            return self._teach_given(req)
        views, problems = self.fresh(cam, req.frames, time.monotonic() + req.timeout_s)
        poses = []
        for _, det in views:
            T = pbvs.relative(det, req.moving, req.reference)
            if isinstance(T, str):
                problems.append(T)
            else:
                poses.append(T)
        if not poses:
            return schemas.PbvsReply(
                accepted=False, reason=f"both boards not seen in {len(views)} frames: "
                                       f"{'; '.join(dict.fromkeys(problems))}"
            )
        T_mean = mean_pose(poses)
        self.taught.teach(req.moving, req.reference, req.camera, T_mean, len(poses), spread(poses, T_mean))
        log.info("taught %s in %s from %d frames", req.moving, req.reference, len(poses))
        return schemas.PbvsReply(
            accepted=True,
            reason="; ".join(dict.fromkeys(problems)),
            frames=len(poses),
            T_ref_moving=pose_msg(req.reference, req.moving, T_mean),
        )

    def _teach_given(self, req: schemas.PbvsTeach) -> schemas.PbvsReply:
        """Teach a relative pose computed from the cell's geometry (frames = 0: nothing was looked at)."""
        assert req.desired is not None
        if req.desired.parent != req.reference or req.desired.child != req.moving:
            return schemas.PbvsReply(accepted=False,
                                     reason=f"desired pose must be of {req.moving!r} in {req.reference!r}, "
                                                             f"got {req.desired.child!r} in {req.desired.parent!r}")
        try:
            T = from_msg(req.desired)
        except (ValueError, VisionError) as exc:
            return schemas.PbvsReply(accepted=False, reason=f"desired pose: {exc}")
        if not np.all(np.isfinite(T)):
            return schemas.PbvsReply(accepted=False, reason="desired pose is not finite")
        self.taught.teach(req.moving, req.reference, req.camera, T, 0, (0.0, 0.0))
        log.info("taught %s in %s from the cell's geometry", req.moving, req.reference)
        return schemas.PbvsReply(accepted=True, frames=0, T_ref_moving=pose_msg(req.reference, req.moving, T))

    def track(self, req: schemas.PbvsTrack) -> schemas.PbvsReply:
        if not req.moving:
            self.tracking = None
            return schemas.PbvsReply(accepted=True, reason="tracking stopped")
        try:
            cam = self._camera(req.camera)
            self._check_boards(cam, req.moving, req.reference)
        except VisionError as exc:
            return schemas.PbvsReply(accepted=False, reason=str(exc))
        taught = self.taught.get(req.moving, req.reference)
        if taught is None:
            return schemas.PbvsReply(
                accepted=False, reason=f"no taught pose of {req.moving!r} in {req.reference!r}: teach it first"
            )
        T = np.asarray(taught.T_ref_moving)
        self.tracking = Tracking(req.camera, req.moving, req.reference, T, req)
        return schemas.PbvsReply(accepted=True, T_ref_moving=pose_msg(req.reference, req.moving, T),
                                 frames=taught.frames)

    def _check_boards(self, cam: Camera, *names: str) -> None:
        for name in names:
            if name not in cam.detector.boards:
                raise VisionError(f"no board {name!r} in the cell description; known: {sorted(cam.detector.boards)}")

    # ---- health ------------------------------------------------------------------------------------

    def probe(self) -> dict[str, object]:
        counters: dict[str, float] = dict(self.counts)
        notes = []
        for name, cam in self.cameras.items():
            counters[f"{name}_fps"] = cam.rate.rate_hz
            counters[f"{name}_calibration_nominal"] = float(cam.nominal)
            counters |= {f"{name}_{k}": v for k, v in cam.counters.items()}
            # "edges": markers that kept cornerSubPix's corners (a board with one has cornerSubPix's covariance)
            fallbacks = cam.detector.edge_fallbacks
            counters[f"{name}_edge_fallbacks"] = float(sum(fallbacks.values()))
            counters |= {f"{name}_edge_fallbacks_{slug(reason)}": float(n) for reason, n in fallbacks.items()}
            # reduced searches done again at full size (no markers, or small ones), each at the full search's cost
            counters[f"{name}_full_searches"] = float(cam.detector.full_searches)
            aspect = cam.detector.aspect  # fy/fx refined from the boards, relative to the calibration's
            counters[f"{name}_aspect"] = aspect
            if abs(aspect - 1.0) > ASPECT_NOTE:
                notes.append(f"{name}: fy/fx seen {100 * (aspect - 1.0):+.2f} % off its calibration (recalibrate)")
            if cam.nominal:
                notes.append(f"{name}: nominal camera (no calibration file)")
        return {"detail": "; ".join(notes), "counters": counters}


def slug(reason: str) -> str:
    """A counter's name of a reason: "at the image edge" -> "at_the_image_edge"."""
    return re.sub(r"[^a-z0-9]+", "_", reason.lower()).strip("_")


def main(config: CellConfig, stop: threading.Event) -> None:
    settings = config.vision
    cid = config.cell_id
    with Bus(config, "vision") as bus, ThreadPoolExecutor(2, thread_name_prefix="vision-query") as pool:
        vision = Vision(config, settings, bus)
        bus.subscribe(keys.robot_state_decimated(cid), schemas.JointState, vision.on_robot_state)
        bus.queryable(keys.vision_localise(cid), schemas.LocaliseRequest, vision.localise, executor=pool)
        bus.queryable(keys.pbvs_teach(cid), schemas.PbvsTeach, vision.teach, executor=pool)
        bus.queryable(keys.pbvs_track(cid), schemas.PbvsTrack, vision.track, executor=pool)
        with vision, Health(bus, vision.probe):
            log.info("vision: cameras %s, calibration from %s", sorted(vision.cameras),
                     settings.path("calibration_dir"))
            stop.wait()
