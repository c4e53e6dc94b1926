"""Calibration (services/vision/calibration.py, calibration_file.py, calibrate.py) on images the simulator renders
with its *true* cameras: the nominal camera perturbed by the seeded calibration error
(services/sim_robot/camera_rig.py)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from services.common import config
from services.common.cell import BoardSpec, PoseSpec
from services.common.frames import inverse
from services.sim_robot.camera_rig import CameraRig
from services.sim_robot.cameras import CameraModel, render
from services.vision import calibrate, calibration, calibration_file, pose
from services.vision.errors import CalibrationFailed, CalibrationFileError

CFG = config.load(environ={})
TARGET = BoardSpec(name="calib", cols=10, rows=8, marker_length=0.03, gap=0.008, first_id=300)  # 0.37 x 0.29 m
FACE_DOWN = np.diag([-1.0, 1.0, -1.0, 1.0])


@pytest.fixture(scope="module")
def rig() -> CameraRig:
    nests = {n.name: n.T_world_nest.matrix() for n in CFG.description.nests}
    return CameraRig(CFG, nests, np.random.default_rng(CFG.sim.seed + 3))


def centred(spec: BoardSpec, xyz, rpy_deg) -> np.ndarray:
    T = np.eye(4)
    T[:2, 3] = [
        -(spec.cols * spec.marker_length + (spec.cols - 1) * spec.gap) / 2,
        -(spec.rows * spec.marker_length + (spec.rows - 1) * spec.gap) / 2,
    ]
    return PoseSpec(xyz=list(xyz), rpy_deg=list(rpy_deg)).matrix() @ T


def views_of(camera: CameraModel, spec: BoardSpec, count: int, seed: int) -> list[np.ndarray]:
    """Images of the target at varied poses (0.35..0.6 m, tilted up to 30° about x and y), all of it in view."""
    rng = np.random.default_rng(seed)
    images = []
    for k in range(count):
        tilt = 30.0 * np.array([math.cos(2 * math.pi * k / count), math.sin(2 * math.pi * k / count)])
        xyz = (rng.uniform(-0.05, 0.05), rng.uniform(-0.04, 0.04), rng.uniform(0.45, 0.6))
        images.append(render(camera, np.eye(4), [(spec, centred(spec, xyz, (*tilt, rng.uniform(-20, 20))))], [], rng))
    return images


def test_intrinsics_recover_the_true_camera(rig: CameraRig) -> None:
    """From 12 views of a grid board, calibrateCamera recovers the simulator's true gripper camera (which is off the
    nominal by ~0.04 % in focal length and ~1 px in principal point): fx, fy within 0.02 %, cx, cy within 0.5 px
    (measured
    0.1 px; closer than the nominal), distortion near zero, RMS < 0.3 px."""
    cam = next(c for c in rig.cameras if c.name == "gripper")
    images = views_of(cam.model, TARGET, 12, seed=1)
    views, used = calibration.collect(calibration.grid_target(TARGET), images)
    assert len(views) == 12
    result = calibration.calibrate_intrinsics(
        views, (cam.model.width, cam.model.height), K_guess=cam.spec.K(), flags=cv2.CALIB_FIX_K3
    )
    true, nominal = cam.model.K, cam.spec.K()
    for i, j in ((0, 0), (1, 1)):
        assert abs(result.K[i, j] / true[i, j] - 1) < 2e-4
    for i in (0, 1):
        assert abs(result.K[i, 2] - true[i, 2]) < 0.5
    assert np.linalg.norm(np.diag(result.K)[:2] - np.diag(true)[:2]) \
        < np.linalg.norm(np.diag(nominal)[:2] - np.diag(true)[:2])
    assert np.abs(result.distortion[:2]).max() < 0.02
    assert result.rms_px < 0.3


def test_intrinsics_recover_a_distortion() -> None:
    """A camera with barrel distortion (k1 = -0.1, k2 = 0.05):
    calibration recovers k1 within 0.01 and fx within 0.2 %."""
    K = np.array([[2446.9, 0.0, 1259.4], [0.0, 2430.9, 1130.1], [0.0, 0.0, 1.0]])
    cam = CameraModel(K, np.array([-0.1, 0.05, 0.0, 0.0, 0.0]), 2448, 2048)
    views, _ = calibration.collect(calibration.grid_target(TARGET), views_of(cam, TARGET, 12, seed=2))
    result = calibration.calibrate_intrinsics(views, (2448, 2048), K_guess=K, flags=cv2.CALIB_FIX_K3)
    assert abs(result.distortion[0] + 0.1) < 0.01
    assert abs(result.K[0, 0] / K[0, 0] - 1) < 2e-3


def test_too_few_views_fail_with_a_reason() -> None:
    """Two views are not enough: CalibrationFailed says how many are needed."""
    with pytest.raises(CalibrationFailed, match="at least 3 views"):
        calibration.calibrate_intrinsics([(np.zeros((4, 3)), np.zeros((4, 2)))] * 2, (100, 100))


def test_extrinsics_from_a_reference_board(rig: CameraRig) -> None:
    """The overhead camera (true intrinsics known) sees a 1 m reference board at a known pose on the pick-up nest: the
    calibrated T_world_camera is within 1.5 mm and 0.01° of the true mounting, nearer than the nominal one."""
    cam = next(c for c in rig.cameras if c.name == "overhead")
    ref = BoardSpec(name="ref", cols=12, rows=9, marker_length=0.07, gap=0.015, first_id=300)
    T_world_ref = PoseSpec(xyz=[0.4, -1.1, 0.5], rpy_deg=[0.0, 0.0, 0.0]).matrix() @ FACE_DOWN
    image = render(cam.model, inverse(cam.T_mount_camera), [(ref, T_world_ref)], [], np.random.default_rng(3))
    views, _ = calibration.collect(calibration.grid_target(ref), [image])
    T, rms = calibration.calibrate_extrinsics(views, cam.model.K, cam.model.distortion, T_world_ref)
    dp = np.linalg.norm(T[:3, 3] - cam.T_mount_camera[:3, 3])
    dr = np.degrees(pose.angle(T[:3, :3] @ cam.T_mount_camera[:3, :3].T))
    assert dp < 1.5e-3 and dr < 0.01, (dp, dr)
    assert dp < np.linalg.norm(cam.spec.T_mount_camera.matrix()[:3, 3] - cam.T_mount_camera[:3, 3])
    assert rms < 0.5


def test_hand_eye_recovers_the_tool_camera(rig: CameraRig) -> None:
    """Eight robot poses around a fixed board, the gripper camera on the tool: calibrateHandEye recovers the true
    T_tool_camera within 0.5 mm and 0.05°; the board's implied world pose agrees across views."""
    cam = next(c for c in rig.cameras if c.name == "gripper")
    T_world_board = PoseSpec(xyz=[1.2, 0.1, 0.5]).matrix() @ FACE_DOWN @ centred(TARGET, (0, 0, 0), (0, 0, 0))
    rng = np.random.default_rng(4)
    robot, images = [], []
    for k in range(8):
        # a camera above the board looking at it, then the tool that carries it there
        a = 2 * math.pi * k / 8
        T_world_camera = PoseSpec(
            xyz=[1.2 + 0.05 * math.cos(a), 0.1 + 0.05 * math.sin(a), 1.05],
            rpy_deg=[180.0 + 15 * math.cos(a), 15 * math.sin(a), 30.0 * k],
        ).matrix()
        T_world_tool = T_world_camera @ inverse(cam.T_mount_camera)
        robot.append(T_world_tool)
        images.append(render(cam.model, inverse(T_world_camera), [(TARGET, T_world_board)], [], rng))
    views, used = calibration.collect(calibration.grid_target(TARGET), images)
    assert len(views) == 8
    he = calibration.calibrate_hand_eye(views, robot, cam.model.K, cam.model.distortion)
    dp = np.linalg.norm(he.T_tool_camera[:3, 3] - cam.T_mount_camera[:3, 3])
    dr = np.degrees(pose.angle(he.T_tool_camera[:3, :3] @ cam.T_mount_camera[:3, :3].T))
    assert dp < 0.5e-3 and dr < 0.05, (dp, dr)
    assert he.spread_m < 1e-3 and he.rms_px < 1.0


def test_calibration_file_round_trip_and_bad_keys(tmp_path: Path) -> None:
    """A saved file loads back equal; a file with a bad or missing key fails naming it; a missing file falls back to the
    cell description's camera (and says so)."""
    spec = CFG.cell().camera("gripper")
    calib = calibration_file.CameraCalibration.nominal(spec).replace(reprojection_error_px={"intrinsics": 0.13})
    path = calibration_file.save(calib, tmp_path)
    assert calibration_file.load(path, spec) == calib
    doc = json.loads(path.read_text())
    for key, value, message in [
        ("fx", "wide", "key `fx`"),
        ("fx", -1.0, "key `fx`"),
        ("T_mount_camera", [[1.0]], "T_mount_camera"),
        ("distortion", [0.1], "key `distortion`"),
        ("mount", "world", "key `mount`"),
        ("camera", "overhead", "key `camera`"),
    ]:
        path.write_text(json.dumps(doc | {key: value}))
        with pytest.raises(CalibrationFileError, match=message):
            calibration_file.load(path, spec)
    path.write_text(json.dumps({k: v for k, v in doc.items() if k != "cy"}))
    with pytest.raises(CalibrationFileError, match="cy"):
        calibration_file.load(path, spec)
    fallback, nominal = calibration_file.load_or_nominal(tmp_path / "none", spec)
    assert nominal and fallback == calibration_file.CameraCalibration.nominal(spec)


def test_repository_files_are_the_cell_description() -> None:
    """config/calibration/<camera>.json exist for every camera of the cell file and hold its nominal values."""
    directory = Path(__file__).resolve().parents[1] / "config" / "calibration"
    for spec in CFG.description.cameras:
        calib = calibration_file.load(calibration_file.path_of(directory, spec.name), spec)
        nominal = calibration_file.CameraCalibration.nominal(spec)
        assert (calib.fx, calib.fy, calib.cx, calib.cy, calib.distortion) == (
            nominal.fx,
            nominal.fy,
            nominal.cx,
            nominal.cy,
            nominal.distortion,
        )
        np.testing.assert_allclose(calib.T, spec.T_mount_camera.matrix(), atol=1e-12)


def test_cli_intrinsics_writes_the_file(tmp_path: Path, rig: CameraRig, capsys: pytest.CaptureFixture[str]) -> None:
    """`calibrate nominal` then `calibrate intrinsics` on PNG images writes gripper.json with the new fx and its RMS."""
    assert calibrate.main(["--out", str(tmp_path), "nominal", "--camera", "gripper"]) == 0
    cam = next(c for c in rig.cameras if c.name == "gripper")
    paths = []
    for i, image in enumerate(views_of(cam.model, TARGET, 8, seed=5)):
        paths.append(str(tmp_path / f"view{i}.png"))
        cv2.imwrite(paths[-1], image)
    argv = [
        "--out",
        str(tmp_path),
        "intrinsics",
        "--camera",
        "gripper",
        "--target",
        "grid",
        "--cols",
        "10",
        "--rows",
        "8",
        "--square",
        "0.03",
        "--gap",
        "0.008",
        "--first-id",
        "300",
        *paths,
    ]
    assert calibrate.main(argv) == 0, capsys.readouterr().err
    calib = calibration_file.load(tmp_path / "gripper.json")
    assert abs(calib.fx / cam.model.K[0, 0] - 1) < 2e-3
    assert 0 < calib.reprojection_error_px["intrinsics"] < 0.5 and calib.views["intrinsics"] == 8
    assert calibrate.main(["--out", str(tmp_path), "intrinsics", "--camera", "nope", paths[0]]) == 1
