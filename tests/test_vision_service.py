"""The vision service in one process (services/vision/service.py): a router, the service's Vision on a real bus,
and camera backends that hand it frames rendered by the simulator's camera model."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import cv2
import msgspec
import numpy as np
import pytest

import schemas
from schemas import keys
from services.common.cell import PoseSpec
from services.common.config import VisionConfig
from services.common.frames import inverse
from services.sim_robot.cameras import CameraModel, render
from services.vision import pose
from services.vision.backends import CameraBackend, OnFrame, frame_of
from services.vision.detector import FRAME
from services.vision.edges import IMAGE_EDGE, TOO_SMALL
from services.vision.errors import CameraTimeout, VisionError
from services.vision.service import Vision
from tests import cellkit

FACE_DOWN = np.diag([-1.0, 1.0, -1.0, 1.0])


class FakeCamera(CameraBackend):
    """Frames pushed by the test; ``grab`` renders a fresh one with ``scene``."""

    def __init__(self, name: str, scene: Callable[[int], np.ndarray] | None = None) -> None:
        super().__init__(name)
        self.on_frame: OnFrame | None = None
        self.scene = scene
        self.seq = 0

    def start(self, on_frame: OnFrame) -> None:
        self.on_frame = on_frame

    def grab(self, timeout: float) -> schemas.CameraFrame:
        if self.scene is None:
            raise CameraTimeout(f"camera {self.name!r}: nothing to grab")
        self.seq += 1
        return frame_of(self.name, self.scene(self.seq), self.seq, stamp=float(self.seq))

    def push(self, raw: bytes | schemas.CameraFrame) -> None:
        assert self.on_frame is not None
        self.on_frame(raw)


class Harness:
    def __init__(self, tmp_path: Path) -> None:
        self.env = cellkit.cell_env()
        self.cfg = cellkit.load(self.env)
        self.settings = VisionConfig(data_dir=str(tmp_path / "data"), calibration_dir=str(tmp_path / "calibration"),
                                     # every frame pushed is detected (the throttle has its own test)
                                     idle_rate_hz=1000.0)
        self.cameras = {c.name: FakeCamera(c.name) for c in self.cfg.description.cameras}
        self.received: dict[str, list[object]] = {"boards": [], "pbvs": []}
        self.event = threading.Event()

    def models(self, name: str) -> CameraModel:
        return CameraModel.from_spec(self.cfg.cell().camera(name))

    def wait(self, kind: str, count: int, timeout: float = 10.0) -> list:
        cellkit.wait_until(lambda: len(self.received[kind]) >= count, timeout, what=f"{count} {kind} messages")
        return self.received[kind]


@pytest.fixture
def harness(tmp_path: Path) -> Iterator[tuple[Harness, Vision]]:
    h = Harness(tmp_path)
    with cellkit.router(h.cfg), cellkit.bus(h.cfg, "vision") as bus, cellkit.bus(h.cfg, "observer") as obs:
        cid = h.cfg.cell_id
        obs.subscribe(keys.board_detections(cid, "gripper"), schemas.BoardDetections, h.received["boards"].append)
        obs.subscribe(keys.pbvs_error(cid), schemas.PbvsError, h.received["pbvs"].append)
        vision = Vision(h.cfg, h.settings, bus, backends=dict(h.cameras))
        with vision:
            time.sleep(0.3)  # the observer's subscriptions reach the router
            yield h, vision


def gripper_scene(h: Harness, moving_offset: np.ndarray | None = None) -> Callable[[int], np.ndarray]:
    """The gripper camera 0.5 m above a held panel's 4x4 board, a nest board 5 cm lower beside it."""
    d = h.cfg.description
    moving, reference = d.panels[0].boards[0], d.nests[1].boards[0]
    T_cam_moving = PoseSpec(xyz=[-0.2, -0.05, 0.5], rpy_deg=[0.0, 0.0, 10.0]).matrix()
    T_cam_ref = PoseSpec(xyz=[0.05, -0.02, 0.55], rpy_deg=[1.0, -1.0, 5.0]).matrix()
    if moving_offset is not None:
        T_cam_moving = T_cam_ref @ moving_offset @ inverse(T_cam_ref) @ T_cam_moving
    cam = h.models("gripper")
    return lambda seed: render(cam, np.eye(4), [(moving, T_cam_moving), (reference, T_cam_ref)], [],
                               np.random.default_rng(seed))


def test_bad_frames_are_rejected_with_reasons_and_counted(harness: tuple[Harness, Vision]) -> None:
    """Wrong size, truncated bytes, an unknown encoding, garbage bytes and a frame without markers are each published as
    a rejection naming the problem and counted in health; a good frame after them is still detected."""
    h, vision = harness
    cam = h.cameras["gripper"]
    w, h_px = 2448, 2048
    good = frame_of("gripper", gripper_scene(h)(1), 1)
    bad_encoding = msgspec.msgpack.encode(msgspec.structs.asdict(good) | {"encoding": "rgb16"})
    cases = [
        (msgspec.structs.replace(good, width=640, height=480, data=bytes(640 * 480)), "is 640x480 px, the calibration"),
        (msgspec.structs.replace(good, data=good.data[: w * h_px // 2]), "truncated"),
        (bad_encoding, "undecodable CameraFrame"),
        (b"\x00garbage", "undecodable CameraFrame"),
        (frame_of("gripper", np.full((h_px, w), 80, np.uint8), 2), "no markers"),
    ]
    for i, (raw, _) in enumerate(cases):
        cam.push(raw)
        h.wait("boards", i + 1)
    for msg, (_, reason) in zip(h.received["boards"], cases, strict=True):
        assert reason in msg.rejected[FRAME] and not msg.boards  # type: ignore[attr-defined]
    counters = vision.probe()["counters"]
    assert counters["gripper_bad_frames"] == 4  # type: ignore[index]
    cam.push(good)
    last = h.wait("boards", len(cases) + 1)[-1]
    assert {b.board for b in last.boards} == {"tip_4x4", "nest_a_ref"}


def test_pbvs_error_is_zero_at_the_taught_pose(harness: tuple[Harness, Vision]) -> None:
    """Teach the relative pose from the current view, track it: frames of the same scene (other noise) give an error
    below 0.05 mm in the reference board's plane, 0.1 mm along its normal and 0.01° about it, 0.03° of tilt (issue 17,
    item 4; a frame's depth σ is ~0.05 mm and its tilt's ~0.009°, either refinement, which compliance owns); with the
    panel moved 1 mm along x and 0.1° about z of the reference board, the error is that (within the same bounds). The
    taught pose is in data_dir/taught.json."""
    h, vision = harness
    h.cameras["gripper"].scene = gripper_scene(h)
    no_pair = vision.track(schemas.PbvsTrack(moving="tip_4x4", reference="nest_a_ref"))
    assert not no_pair.accepted and "teach it first" in no_pair.reason
    taught = vision.teach(schemas.PbvsTeach(moving="tip_4x4", reference="nest_a_ref", frames=3))
    assert taught.accepted and taught.frames == 3, taught.reason
    assert (Path(h.settings.data_dir) / "taught.json").exists()
    assert vision.track(schemas.PbvsTrack(moving="tip_4x4", reference="nest_a_ref")).accepted
    h.cameras["gripper"].push(frame_of("gripper", gripper_scene(h)(50), 50, stamp=12.5))
    at_taught = h.wait("pbvs", 1)[-1]
    assert at_taught.valid and at_taught.stamp == 12.5
    e = np.asarray(at_taught.translation_error)
    assert np.linalg.norm(e[:2]) < 5e-5 and abs(e[2]) < 1e-4, e
    theta_deg = np.degrees(np.asarray(at_taught.rotation_error))
    assert abs(theta_deg[2]) < 0.01 and np.linalg.norm(theta_deg[:2]) < 0.03, theta_deg
    offset = PoseSpec(xyz=[0.001, 0.0, 0.0], rpy_deg=[0.0, 0.0, 0.1]).matrix()
    h.cameras["gripper"].push(frame_of("gripper", gripper_scene(h, offset)(51), 51))
    moved = h.wait("pbvs", 2)[-1]
    # the moving board's origin moves with the offset applied about the reference board's origin
    T_desired = pose.from_msg(moved.T_ref_moving_desired)
    expected_p = (offset @ T_desired)[:3, 3] - T_desired[:3, 3]
    off = np.asarray(moved.translation_error) - expected_p
    assert np.linalg.norm(off[:2]) < 5e-5 and abs(off[2]) < 1e-4, off
    theta_deg = np.degrees(np.asarray(moved.rotation_error))
    assert abs(theta_deg[2] - 0.1) < 0.01 and np.linalg.norm(theta_deg[:2]) < 0.03, theta_deg
    h.cameras["gripper"].push(frame_of("gripper", np.full((2048, 2448), 80, np.uint8), 52))
    lost = h.wait("pbvs", 3)[-1]
    assert not lost.valid and "tip_4x4" in lost.reason


def test_localise_panel_from_the_overhead_view(harness: tuple[Harness, Vision]) -> None:
    """A tip panel at a known pose on the pick-up nest, seen by the overhead camera (nominal model): localise gives its
    pose within 0.3 mm in x, y (1.5 mm in z: OpenCV's corners sit ~0.2 px inside each marker, a range bias of ~0.1 %)
    and 0.15° (0.02° in yaw), both boards fitted as one rigid object; the grasp pose as
    T_world_panel · T_panel_grasp, and a confidence above 0.5."""
    h, vision = harness
    d = h.cfg.description
    spec = h.cfg.cell().panel("tip")
    T_world_panel = d.nests[0].T_world_nest.matrix() @ PoseSpec(xyz=[0.03, -0.02, 0.006],
                                                                rpy_deg=[0.0, 0.0, 3.0]).matrix()
    cam = h.models("overhead")
    T_camera_world = inverse(h.cfg.cell().camera("overhead").T_mount_camera.matrix())
    boards = [(b, T_world_panel @ b.T_carrier_board.matrix()) for b in spec.boards]
    image = render(cam, T_camera_world, boards, [], np.random.default_rng(0))
    h.cameras["overhead"].scene = lambda seed: image
    reply = vision.localise(schemas.LocaliseRequest(target="panel", frames=2))
    assert reply.found and reply.panel is not None, reply.reason
    assert reply.panel.panel == "tip" and sorted(reply.boards) == ["tip_3x8", "tip_4x4"]
    T = pose.from_msg(reply.panel.T_world_panel)
    dx, dy, dz = np.abs(T[:3, 3] - T_world_panel[:3, 3])
    assert dx < 0.3e-3 and dy < 0.3e-3 and dz < 1.5e-3, (dx, dy, dz)
    dr = np.degrees(pose.rotation_vector(T[:3, :3] @ T_world_panel[:3, :3].T))
    assert np.linalg.norm(dr) < 0.15 and abs(dr[2]) < 0.02, dr
    np.testing.assert_allclose(pose.from_msg(reply.panel.T_world_grasp), T @ spec.T_panel_grasp.matrix(), atol=1e-9)
    assert reply.confidence > 0.5
    nest = vision.localise(schemas.LocaliseRequest(target="nest", name="assembly_a", frames=1))
    assert not nest.found and "not found" in nest.reason
    unknown = vision.localise(schemas.LocaliseRequest(target="panel", name="nope"))
    assert not unknown.found and "no panel 'nope'" in unknown.reason


def test_tool_camera_is_placed_by_the_robot_state(harness: tuple[Harness, Vision]) -> None:
    """A tool camera's T_world_camera is FK(q) · T_tool_camera of the robot state nearest the frame's stamp; with no
    state close enough (50 ms) it is refused, naming the gap."""
    h, vision = harness
    cam = vision.cameras["gripper"]
    with pytest.raises(VisionError, match="no robot state"):
        vision.T_world_camera(cam, 1.0)
    q = np.radians([10.0, 5.0, -5.0, 0.0, 80.0, 20.0])
    vision.on_robot_state(schemas.JointState(stamp=1.0, seq=1, position=q.tolist(), velocity=[0.0] * 6))
    expected = h.cfg.cell().kinematics.fk(q, "tool") @ h.cfg.cell().camera("gripper").T_mount_camera.matrix()
    np.testing.assert_allclose(vision.T_world_camera(cam, 1.01), expected, atol=1e-12)
    with pytest.raises(VisionError, match="0.500 s from the frame"):
        vision.T_world_camera(cam, 1.5)


def test_untracked_cameras_are_detected_at_the_idle_rate(tmp_path: Path) -> None:
    """Frames of a camera PBVS does not track are detected at most idle_rate_hz; the rest are skipped, counted."""
    h = Harness(tmp_path)
    h.settings = msgspec.structs.replace(h.settings, idle_rate_hz=2.0)
    with cellkit.router(h.cfg), cellkit.bus(h.cfg, "vision") as bus, cellkit.bus(h.cfg, "observer") as obs:
        obs.subscribe(keys.board_detections(h.cfg.cell_id, "gripper"), schemas.BoardDetections,
                      h.received["boards"].append)
        with Vision(h.cfg, h.settings, bus, backends=dict(h.cameras)) as vision:
            time.sleep(0.3)
            image = np.full((2048, 2448), 80, np.uint8)
            for i in range(20):  # 20 frames in about 1 s
                h.cameras["gripper"].push(frame_of("gripper", image, i))
                time.sleep(0.05)
            time.sleep(0.5)
            counters = vision.probe()["counters"]
    assert 1 <= len(h.received["boards"]) <= 4
    assert counters["gripper_skipped"] >= 15  # type: ignore[index]


def test_pbvs_law_publishes_the_servo_twist_in_world(harness: tuple[Harness, Vision]) -> None:
    """With a gain, each valid PBVS error is published as the 'pbvs' servo twist: in the reference board's axes the
    angular velocity is −λ e_θ and the board's velocity −λ e_p on the driven axes (z left to compliance), turned
    into world with the camera placed by the robot state; without a robot state near the frame no twist goes out."""
    h, vision = harness
    cid = h.cfg.cell_id
    twists: list[schemas.ServoTwist] = []
    with cellkit.bus(h.cfg, "motion-stand-in") as obs:
        obs.subscribe(keys.motion_servo(cid, "pbvs"), schemas.ServoTwist, twists.append)
        time.sleep(0.3)
        h.cameras["gripper"].scene = gripper_scene(h)
        q = h.cfg.cell().joint_pose("above_pickup")
        vision.on_robot_state(schemas.JointState(stamp=1.0, seq=1, position=q.tolist(), velocity=[0.0] * 6))
        assert vision.teach(schemas.PbvsTeach(moving="tip_4x4", reference="nest_a_ref", frames=2)).accepted
        gain, axes = 2.0, [True, True, False, False, False, True]
        assert vision.track(schemas.PbvsTrack(moving="tip_4x4", reference="nest_a_ref", gain=gain, axes=axes,
                                              max_linear_speed=0.05, max_angular_speed=0.1)).accepted
        offset = PoseSpec(xyz=[0.001, 0.0005, 0.0], rpy_deg=[0.0, 0.0, 0.1]).matrix()
        vision.on_robot_state(schemas.JointState(stamp=20.0, seq=2, position=q.tolist(), velocity=[0.0] * 6))
        h.cameras["gripper"].push(frame_of("gripper", gripper_scene(h, offset)(60), 60, stamp=20.0))
        err = h.wait("pbvs", 1)[-1]
        cellkit.wait_until(lambda: len(twists) >= 1, 5.0, what="a pbvs twist")
        twist = twists[-1]
        assert twist.source == "pbvs" and twist.frame == "world" and twist.stamp == 20.0
        T_world_camera = h.cfg.cell().kinematics.fk(q, "tool") @ vision.cameras["gripper"].calib.T
        T_cam_ref = PoseSpec(xyz=[0.05, -0.02, 0.55], rpy_deg=[1.0, -1.0, 5.0]).matrix()
        R_world_ref = (T_world_camera @ T_cam_ref)[:3, :3]
        w_ref = R_world_ref.T @ np.asarray(twist.angular)
        np.testing.assert_allclose(w_ref, -gain * np.asarray(err.rotation_error) * [0, 0, 1], atol=2e-5)
        v_ref = R_world_ref.T @ np.asarray(twist.linear)
        assert abs(v_ref[2]) < 1e-4  # the placement axis is compliance's
        assert np.linalg.norm(v_ref[:2]) > 0.5 * gain * np.linalg.norm(err.translation_error[:2])
        # a frame with no robot state near its stamp: error published, no twist
        before = len(twists)
        h.cameras["gripper"].push(frame_of("gripper", gripper_scene(h, offset)(61), 61, stamp=99.0))
        h.wait("pbvs", 2)
        time.sleep(0.3)
        assert len(twists) == before and vision.counts["pbvs_twist_unplaced"] >= 1


def test_teach_from_the_cells_geometry(harness: tuple[Harness, Vision]) -> None:
    """A desired relative pose given with the teach request is stored as taught without looking (frames 0), and the
    error is measured against it; a pose of the wrong pair or a non-finite one is refused, the taught pose unchanged."""
    h, vision = harness
    h.cameras["gripper"].scene = gripper_scene(h)
    T = PoseSpec(xyz=[-0.25, -0.03, -0.05], rpy_deg=[0.0, 0.0, 5.0]).matrix()
    p, q = T[:3, 3].tolist(), pose.pose_msg("nest_a_ref", "tip_4x4", T).q
    desired = schemas.Pose(parent="nest_a_ref", child="tip_4x4", p=p, q=q)
    reply = vision.teach(schemas.PbvsTeach(moving="tip_4x4", reference="nest_a_ref", desired=desired))
    assert reply.accepted and reply.frames == 0
    wrong = schemas.Pose(parent="tip_4x4", child="nest_a_ref", p=p, q=q)
    assert "must be of" in vision.teach(schemas.PbvsTeach(moving="tip_4x4", reference="nest_a_ref",
                                                          desired=wrong)).reason
    nan = schemas.Pose(parent="nest_a_ref", child="tip_4x4", p=[float("nan"), 0, 0], q=q)
    assert not vision.teach(schemas.PbvsTeach(moving="tip_4x4", reference="nest_a_ref", desired=nan)).accepted
    assert vision.track(schemas.PbvsTrack(moving="tip_4x4", reference="nest_a_ref")).accepted
    h.cameras["gripper"].push(frame_of("gripper", gripper_scene(h)(70), 70))
    err = h.wait("pbvs", 1)[-1]
    measured = pose.from_msg(err.T_ref_moving)
    np.testing.assert_allclose(err.translation_error, measured[:3, 3] - T[:3, 3], atol=1e-9)


def test_health_names_a_camera_whose_aspect_is_off(harness: tuple[Harness, Vision]) -> None:
    """The refined fy/fx is in health per camera; one 0.5 % off its calibration is named in the detail."""
    _h, vision = harness
    assert vision.probe()["counters"]["gripper_aspect"] == pytest.approx(1.0, abs=0.002)  # type: ignore[index]
    detector = vision.cameras["gripper"].detector
    kept, detector.aspect = detector.aspect, 1.005
    try:
        assert "gripper: fy/fx seen +0.50 % off its calibration (recalibrate)" in str(vision.probe()["detail"])
    finally:
        detector.aspect = kept


def test_health_counts_the_markers_that_kept_cornersubpixs_corners(harness: tuple[Harness, Vision]) -> None:
    """The "edges" refinement's fallbacks are in health per camera, their total and one counter per reason, and so are
    the reduced searches done again at full resolution."""
    _h, vision = harness
    detector = vision.cameras["gripper"].detector
    kept = detector.edge_fallbacks.copy()
    detector.edge_fallbacks.update({IMAGE_EDGE: 3, TOO_SMALL: 2})
    try:
        counters = vision.probe()["counters"]
        assert counters["gripper_edge_fallbacks"] == sum(kept.values()) + 5  # type: ignore[index]
        assert counters["gripper_edge_fallbacks_at_the_image_edge"] == kept[IMAGE_EDGE] + 3  # type: ignore[index]
        assert counters["gripper_edge_fallbacks_too_small_for_edge_profiles"] == kept[TOO_SMALL] + 2  # type: ignore[index]
        assert counters["overhead_edge_fallbacks"] == 0.0  # type: ignore[index]
        assert counters["gripper_full_searches"] == detector.full_searches  # type: ignore[index]
    finally:
        detector.edge_fallbacks.clear()
        detector.edge_fallbacks.update(kept)


def test_processed_frames_are_previewed_small_and_throttled(tmp_path: Path) -> None:
    """Every frame vision processes is offered to the preview; at most ``preview_rate_hz`` of them are published, as
    JPEGs ``preview_width_px`` wide of the same picture (the full frame is never put back on the bus)."""
    h = Harness(tmp_path)
    h.settings = VisionConfig(data_dir=str(tmp_path / "data"), calibration_dir=str(tmp_path / "calibration"),
                              idle_rate_hz=1000.0, preview_rate_hz=4.0, preview_width_px=612)
    spec = h.cfg.cell().camera("gripper")
    image = np.full((spec.height, spec.width), 40, np.uint8)
    image[:, : spec.width // 2] = 220  # bright left half
    previews: list[schemas.CameraFrame] = []
    with cellkit.router(h.cfg), cellkit.bus(h.cfg, "vision") as bus, cellkit.bus(h.cfg, "observer") as obs:
        obs.subscribe(keys.camera_preview(h.cfg.cell_id, "gripper"), schemas.CameraFrame, previews.append)
        with Vision(h.cfg, h.settings, bus, backends=dict(h.cameras)):
            time.sleep(0.3)
            t0 = time.monotonic()
            for seq in range(1, 61):  # 60 frames over ~1.5 s
                h.cameras["gripper"].push(frame_of("gripper", image, seq, stamp=float(seq)))
                time.sleep(0.025)
            elapsed = time.monotonic() - t0
            cellkit.wait_until(lambda: previews, 5.0, what="a preview")
            time.sleep(0.3)
    assert 1 <= len(previews) <= 4.0 * elapsed + 1, (len(previews), elapsed)
    last = previews[-1]
    assert (last.encoding, last.width, last.height) == ("jpeg", 612, 512)
    small = cv2.imdecode(np.frombuffer(last.data, np.uint8), cv2.IMREAD_GRAYSCALE)
    assert small.shape == (512, 612) and small[256, 100] > 200 and small[256, 500] < 60


def _overhead(h: Harness, panel: str, T_world_panel: np.ndarray, moved: dict[str, np.ndarray] | None = None) -> None:
    """The overhead camera sees ``panel``'s boards at ``T_world_panel`` (a board in ``moved`` displaced by its T)."""
    cam = h.models("overhead")
    T_camera_world = inverse(h.cfg.cell().camera("overhead").T_mount_camera.matrix())
    boards = [(b, T_world_panel @ b.T_carrier_board.matrix() @ (moved or {}).get(b.name, np.eye(4)))
              for b in h.cfg.cell().panel(panel).boards]
    image = render(cam, T_camera_world, boards, [], np.random.default_rng(0))
    h.cameras["overhead"].scene = lambda seed: image


def _on_pickup(h: Harness, rpy_deg: tuple[float, float, float] = (0.0, 0.0, 3.0)) -> np.ndarray:
    return h.cfg.description.nests[0].T_world_nest.matrix() @ PoseSpec(xyz=[0.03, -0.02, 0.006],
                                                                      rpy_deg=list(rpy_deg)).matrix()


def test_the_wrong_panel_on_the_nest_is_named(harness: tuple[Harness, Vision]) -> None:
    """Asked for a tip where a mid lies: not found, and the reason says the mid's boards are seen there instead."""
    h, vision = harness
    _overhead(h, "mid", _on_pickup(h))
    reply = vision.localise(schemas.LocaliseRequest(target="panel", name="tip", frames=1))
    assert not reply.found and reply.panel is None
    assert "'mid'" in reply.reason and "instead" in reply.reason, reply.reason


def test_boards_that_contradict_the_panels_geometry_are_refused(harness: tuple[Harness, Vision]) -> None:
    """The tip's 3x8 board 20 mm along the panel from where the tip's geometry puts it (each board fits well alone):
    localise refuses, naming the boards; turned 3 degrees, too; the same panel with its boards where they belong is
    found."""
    h, vision = harness
    T = _on_pickup(h)
    _overhead(h, "tip", T, {"tip_3x8": PoseSpec(xyz=[0.0, 0.02, 0.0]).matrix()})  # its y: along the panel's x
    reply = vision.localise(schemas.LocaliseRequest(target="panel", name="tip", frames=2))
    assert not reply.found and "disagree with its geometry" in reply.reason and "tip_3x8" in reply.reason, reply.reason
    assert "further apart" in reply.reason, reply.reason
    _overhead(h, "tip", T, {"tip_3x8": PoseSpec(rpy_deg=[0.0, 0.0, 3.0]).matrix()})
    turned = vision.localise(schemas.LocaliseRequest(target="panel", name="tip", frames=1))
    assert not turned.found and "px off the pose fitted" in turned.reason, turned.reason
    _overhead(h, "tip", T)
    assert vision.localise(schemas.LocaliseRequest(target="panel", name="tip", frames=2)).found


def test_a_panel_not_lying_flat_is_refused(harness: tuple[Harness, Vision]) -> None:
    """A tip tilted 20 degrees on the nest (on an edge): its boards are seen and agree, but localise refuses to
    give a grasp, saying how far from top face up it lies."""
    h, vision = harness
    _overhead(h, "tip", _on_pickup(h, (20.0, 0.0, 3.0)))
    reply = vision.localise(schemas.LocaliseRequest(target="panel", name="tip", frames=1))
    assert not reply.found and "degrees from top face up" in reply.reason, reply.reason


def _slow_detections(vision: Vision, monkeypatch: pytest.MonkeyPatch, seconds: float) -> None:
    """Each frame's decode and detection takes ``seconds`` more (a loaded host)."""
    process = vision.process

    def slow(cam, raw):  # noqa: ANN001, ANN202 - the method's own signature
        time.sleep(seconds)
        return process(cam, raw)

    monkeypatch.setattr(vision, "process", slow)


def test_a_localise_answers_within_its_deadline_when_frames_are_slow(harness: tuple[Harness, Vision],
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """A frame is asked for only with the time left to detect it: at 1 s a frame, a 2.5 s localise takes two frames
    and answers before its deadline, where taking a third would answer 0.5 s after it."""
    h, vision = harness
    h.cameras["overhead"].scene = lambda seed: np.full((8, 8), 128, np.uint8)  # refused at once: the sleep is the cost
    _slow_detections(vision, monkeypatch, 1.0)
    reply = vision.localise(schemas.LocaliseRequest(target="panel", frames=5, timeout_s=2.5))
    assert not reply.found and "deadline reached after 2 frames" in reply.reason, reply.reason


def test_a_repeated_localise_supersedes_the_one_before(harness: tuple[Harness, Vision],
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """The same request again (a process restarted mid-localize asks anew) ends the one before at its next frame,
    with the reason, instead of both sharing the camera's detections to the end; another target's does not."""
    h, vision = harness
    h.cameras["overhead"].scene = lambda seed: np.full((8, 8), 128, np.uint8)  # refused at once: the sleep is the cost
    _slow_detections(vision, monkeypatch, 0.2)
    replies: dict[str, schemas.LocaliseReply] = {}

    def ask(name: str, req: schemas.LocaliseRequest) -> None:
        replies[name] = vision.localise(req)

    first = threading.Thread(target=ask, args=("first", schemas.LocaliseRequest(target="panel", frames=20,
                                                                                timeout_s=30.0)))
    nest = threading.Thread(target=ask, args=("nest", schemas.LocaliseRequest(target="nest", name="assembly_a",
                                                                              frames=6, timeout_s=30.0)))
    first.start()
    nest.start()
    time.sleep(0.5)
    ask("again", schemas.LocaliseRequest(target="panel", frames=2, timeout_s=30.0))
    first.join(10.0)
    nest.join(10.0)
    reply = replies["first"]
    assert "a newer localise request for the same target and camera took its place" in reply.reason, reply.reason
    assert "not found in" in reply.reason and "of 20 frames" in reply.reason
    assert int(reply.reason.split(" not found in ")[1].split(" ")[0]) < 20, reply.reason  # frames it took
    assert "took its place" not in replies["again"].reason and "not found in 2 of 2 frames" in replies["again"].reason
    assert "took its place" not in replies["nest"].reason and "not found in 6 of 6 frames" in replies["nest"].reason


def test_one_slow_frame_before_leaves_a_localise_a_frame(harness: tuple[Harness, Vision]) -> None:
    """A frame that once took longer than a whole request's deadline (a stall) still leaves the next request its
    frames: the cost kept from the last frame counts for at most half the deadline."""
    h, vision = harness
    h.cameras["overhead"].scene = lambda seed: np.full((8, 8), 128, np.uint8)
    vision.cameras["overhead"].frame_cost_s = 100.0
    reply = vision.localise(schemas.LocaliseRequest(target="panel", frames=1, timeout_s=2.0))
    assert "not found in 1 of 1 frames" in reply.reason, reply.reason
