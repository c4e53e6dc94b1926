"""The simulated cameras: frames a real ArUco pipeline reads back to the true geometry.

Cameras and boards are the reference cell's (REFERENCE-CELL.md): the gripper camera (2448 x 2048, no
distortion) at 0.5 m, the overhead camera (5472 x 3648, its calibrated distortion) at 3.2 m, the panel's
4 x 4 board of 40 mm markers and 3 x 8 board of 25 mm markers with 7.5 mm gaps. Unless a test says
otherwise the world is the camera's optical frame (T_camera_world = identity).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from services.common.boards import board_object
from services.common.cell import BoardSpec, CellError, PoseSpec
from services.sim_robot import cameras
from services.sim_robot.cameras import CameraModel, render

BOARD_4X4 = BoardSpec(name="tip_4x4", cols=4, rows=4, marker_length=0.040, gap=0.0075, first_id=0)
BOARD_3X8 = BoardSpec(name="tip_3x8", cols=8, rows=3, marker_length=0.025, gap=0.0075, first_id=16)
NEST_BOARD = BoardSpec(name="nest_ref", cols=4, rows=4, marker_length=0.040, gap=0.0075, first_id=200)
FACE_DOWN = np.diag([-1.0, 1.0, -1.0, 1.0])  # 180° about y: a camera (or a print, which faces −z) looking down


@pytest.fixture(scope="module")
def gripper() -> CameraModel:
    K = np.array([[2446.9, 0.0, 1259.4], [0.0, 2430.9, 1130.1], [0.0, 0.0, 1.0]])
    return CameraModel(K, np.zeros(5), 2448, 2048)


@pytest.fixture(scope="module")
def overhead() -> CameraModel:
    K = np.array([[4968.1, 0.0, 2822.0], [0.0, 4958.9, 1736.7], [0.0, 0.0, 1.0]])
    return CameraModel(K, np.array([-0.120, 0.145, -0.0027, 0.0057, -0.048]), 5472, 3648)


Vec3 = tuple[float, float, float]


def centred(spec: BoardSpec, xyz: Vec3, rpy_deg: Vec3 = (0.0, 0.0, 0.0)) -> np.ndarray:
    """T_camera_board of a board whose centre is at xyz [m], turned by rpy [deg] about its centre."""
    T_centre_board = np.eye(4)
    T_centre_board[:2, 3] = [
        -(spec.cols * spec.marker_length + (spec.cols - 1) * spec.gap) / 2,
        -(spec.rows * spec.marker_length + (spec.rows - 1) * spec.gap) / 2,
    ]
    return PoseSpec(xyz=list(xyz), rpy_deg=list(rpy_deg)).matrix() @ T_centre_board


def translation(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def detect(image: np.ndarray, spec: BoardSpec) -> tuple[list[np.ndarray], np.ndarray]:
    """Marker corners (4, 2) and ids found by OpenCV with subpixel corners (as the vision service would)."""
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.minMarkerPerimeterRate = 0.01  # the default (3 % of 5472 px) drops the overhead's 25 mm markers
    corners, ids, _ = cv2.aruco.ArucoDetector(board_object(spec).getDictionary(), params).detectMarkers(image)
    return [c.reshape(4, 2) for c in corners], (np.zeros(0, int) if ids is None else ids.ravel())


def solve_pose(camera: CameraModel, spec: BoardSpec, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """T_camera_board by solvePnP (ITERATIVE) from the detected markers, and their ids."""
    corners, ids = detect(image, spec)
    obj, img = board_object(spec).matchImagePoints([c.reshape(1, 4, 2) for c in corners], ids.reshape(-1, 1))
    ok, rvec, tvec = cv2.solvePnP(obj, img, camera.K, camera.distortion, flags=cv2.SOLVEPNP_ITERATIVE)
    assert ok
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = tvec.ravel()
    return T, ids


def pose_error(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    """Translation error [mm] and rotation angle error [deg]."""
    cos = (np.trace(T_est[:3, :3].T @ T_true[:3, :3]) - 1.0) / 2.0
    return float(np.linalg.norm(T_est[:3, 3] - T_true[:3,
                                                      3]) * 1e3), float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def true_corners(
    camera: CameraModel, spec: BoardSpec, T_camera_board: np.ndarray, ids: np.ndarray,
    distortion: np.ndarray | None = None
) -> np.ndarray:
    """cv2.projectPoints of the corners (N, 4, 2) of the markers ids, with the camera's distortion unless given."""
    board = board_object(spec)
    obj = np.array(board.getObjPoints(), dtype=float)[ids - spec.first_id].reshape(-1, 3)
    rvec = cv2.Rodrigues(T_camera_board[:3, :3])[0]
    d = camera.distortion if distortion is None else distortion
    uv, _ = cv2.projectPoints(obj, rvec, T_camera_board[:3, 3], camera.K, d)
    return uv.reshape(-1, 4, 2)


def empty(camera: CameraModel, seed: int = 0) -> np.ndarray:
    return render(camera, np.eye(4), [], [], np.random.default_rng(seed))


def test_board_object_is_the_spec() -> None:
    """The OpenCV board has the spec's grid and ids,
    marker (row, col) at (col, row) x (marker + gap), corners clockwise."""
    board = board_object(BOARD_3X8)
    assert board.getGridSize() == (8, 3)
    assert board.getIds().ravel().tolist() == list(range(16, 40))
    obj = np.array(board.getObjPoints())
    pitch = 0.025 + 0.0075
    for k, (row, col) in enumerate((r, c) for r in range(3) for c in range(8)):
        origin = np.array([col * pitch, row * pitch, 0.0])
        np.testing.assert_allclose(obj[k], origin + [[0, 0, 0], [0.025, 0, 0], [0.025, 0.025, 0], [0, 0.025, 0]],
                                   atol=1e-7)
    with pytest.raises(CellError, match="DICT_NOPE"):
        board_object(BoardSpec(name="x", dictionary="DICT_NOPE"))
    with pytest.raises(CellError, match="ids 1020..1035"):
        board_object(BoardSpec(name="x", first_id=1020))


@pytest.mark.parametrize("yaw_deg", [0.0, 20.0])
def test_marker_edges_are_where_the_pinhole_puts_them(gripper: CameraModel, yaw_deg: float) -> None:
    """Without blur or noise, each marker's left and right edges
    (paper fraction summed across them) are within 0.05 px."""
    T = centred(BOARD_4X4, (0.013, -0.007, 0.5), (0.0, 0.0, yaw_deg))
    image = render(gripper, np.eye(4), [(BOARD_4X4, T)], [], np.random.default_rng(0), blur_sigma_px=0.0,
                   noise_sigma=0.0)
    ink, paper = float(image.min()), float(image.max())
    corners = true_corners(gripper, BOARD_4X4, T, np.arange(16))
    errors = []
    for c in corners:
        for top, bottom, ink_on_right in [(c[0], c[3], True), (c[1], c[2], False)]:
            y = round((top[1] + bottom[1]) / 2)
            x_true = top[0] + (bottom[0] - top[0]) * (y - top[1]) / (bottom[1] - top[1])
            a, b = round(x_true) - 6, round(x_true) + 6
            paper_px = ((image[y, a : b + 1].astype(float) - ink) / (paper - ink)).sum()
            x_edge = a - 0.5 + paper_px if ink_on_right else b + 0.5 - paper_px
            errors.append(x_edge - x_true)
    assert np.abs(errors).max() < 0.05


def test_undistortion_maps_invert_the_distortion(overhead: CameraModel) -> None:
    """The canvas point each image pixel is read from projects back, through the distortion,
    onto that pixel (< 0.02 px)."""
    canvas = overhead.canvas
    assert canvas.maps is not None
    map_x, map_y = cv2.convertMaps(*canvas.maps, cv2.CV_32FC1)
    rng = np.random.default_rng(3)
    u, v = rng.integers(0, overhead.width, 5000), rng.integers(0, overhead.height, 5000)
    xy = (np.column_stack([map_x[v, u], map_y[v, u]]) - canvas.K[:2, 2]) / np.diag(canvas.K)[:2]
    rays = np.column_stack([xy, np.ones(len(xy))])
    back, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), overhead.K, overhead.distortion)
    assert np.abs(back.reshape(-1, 2) - np.column_stack([u, v])).max() < 0.02


@pytest.mark.parametrize(
    ("spec", "xyz", "rpy_deg"),
    [
        (BOARD_4X4, (0.0, 0.0, 0.5), (0.0, 0.0, 0.0)),
        (BOARD_4X4, (0.06, -0.04, 0.52), (12.0, -8.0, 35.0)),
        (BOARD_4X4, (-0.08, 0.05, 0.47), (-15.0, 10.0, -120.0)),
        (BOARD_3X8, (0.03, 0.02, 0.5), (8.0, 12.0, 10.0)),
    ],
)
def test_gripper_camera_board_pose(gripper: CameraModel, spec: BoardSpec, xyz: Vec3, rpy_deg: Vec3) -> None:
    """At 0.5 m every marker is detected and solvePnP recovers the pose within 0.5 mm and 0.1°
    (measured <= 0.10 mm, 0.05°)."""
    T = centred(spec, xyz, rpy_deg)
    image = render(gripper, np.eye(4), [(spec, T)], [], np.random.default_rng(1))
    T_est, ids = solve_pose(gripper, spec, image)
    assert sorted(ids) == list(range(spec.first_id, spec.first_id + spec.cols * spec.rows))
    dt_mm, dr_deg = pose_error(T_est, T)
    assert dt_mm < 0.5 and dr_deg < 0.1


@pytest.mark.parametrize(
    ("xyz", "rpy_deg"),
    [((0.0, 0.0, 3.2), (0.0, 0.0, 0.0)), ((0.9, -0.6, 3.2), (6.0, -4.0, 30.0)),
     ((-1.4, 1.0, 3.15), (-5.0, 8.0, -75.0))],
)
def test_overhead_camera_board_pose(overhead: CameraModel, xyz: Vec3, rpy_deg: Vec3) -> None:
    """At 3.2 m, distorted, all markers of the 4x4 board are found, the pose within 5 mm and 0.5° (measured <= 4.0 mm,
    0.25°).

    The error is mostly range, +0.09 % from OpenCV's subpixel corners sitting ~0.2 px inside each 62 px marker
    (the marker centres are right: see the next test), not from the rendering.
    """
    T = centred(BOARD_4X4, xyz, rpy_deg)
    image = render(overhead, np.eye(4), [(BOARD_4X4, T)], [], np.random.default_rng(2))
    T_est, ids = solve_pose(overhead, BOARD_4X4, image)
    assert sorted(ids) == list(range(16))
    dt_mm, dr_deg = pose_error(T_est, T)
    assert dt_mm < 5.0 and dr_deg < 0.5


def test_overhead_corners_follow_the_distortion(overhead: CameraModel) -> None:
    """Off axis, detected corners are within 0.5 px of cv2.projectPoints with the distortion (marker centres within 0.15
    px), where the undistorted projection is over 10 px away."""
    T = centred(BOARD_4X4, (1.1, 0.75, 3.2), (4.0, -3.0, 15.0))
    image = render(overhead, np.eye(4), [(BOARD_4X4, T)], [], np.random.default_rng(4))
    corners, ids = detect(image, BOARD_4X4)
    assert sorted(ids) == list(range(16))
    error = np.array(corners) - true_corners(overhead, BOARD_4X4, T, ids)
    assert np.abs(error).max() < 0.5
    assert np.abs(error.mean(axis=1)).max() < 0.15
    pinhole = true_corners(overhead, BOARD_4X4, T, ids, distortion=np.zeros(5))
    assert np.linalg.norm(np.array(corners) - pinhole, axis=-1).min() > 10.0


def test_occluder_hides_the_markers_it_covers(gripper: CameraModel) -> None:
    """A polygon 5 mm nearer than the board over its two left columns removes exactly those markers; 5 mm behind,
    none."""
    T = centred(BOARD_4X4, (0.0, 0.0, 0.5))
    split_x = T[0, 3] + 2 * 0.040 + 1.5 * 0.0075  # the middle of the gap between columns 1 and 2

    def cover(z: float) -> np.ndarray:
        return np.array([[-0.5, -0.5, z], [split_x, -0.5, z], [split_x, 0.5, z], [-0.5, 0.5, z]])

    rng = np.random.default_rng(5)
    _, ids = detect(render(gripper, np.eye(4), [(BOARD_4X4, T)], [cover(0.495)], rng), BOARD_4X4)
    assert sorted(ids) == [k for k in range(16) if k % 4 >= 2]
    _, ids = detect(render(gripper, np.eye(4), [(BOARD_4X4, T)], [cover(0.505)], rng), BOARD_4X4)
    assert sorted(ids) == list(range(16))


def test_occluder_across_the_board_hides_only_where_it_is_nearer(gripper: CameraModel) -> None:
    """A polygon at 45° through the board's plane, crossing it in the gap between columns 1 and 2, hides columns 0 and
    1 (where it is nearer than the board), not 2 and 3 (where it is behind)."""
    T = centred(BOARD_4X4, (0.0, 0.0, 0.5))
    split_x = T[0, 3] + 2 * 0.040 + 1.5 * 0.0075

    def z(x: float) -> float:
        return 0.5 + (x - split_x)

    tilted = np.array([[-0.2, -0.5, z(-0.2)], [0.2, -0.5, z(0.2)], [0.2, 0.5, z(0.2)], [-0.2, 0.5, z(-0.2)]])
    _, ids = detect(render(gripper, np.eye(4), [(BOARD_4X4, T)], [tilted], np.random.default_rng(8)), BOARD_4X4)
    assert sorted(ids) == [k for k in range(16) if k % 4 >= 2]


def test_panel_hides_the_nest_board_under_it_not_its_own(gripper: CameraModel) -> None:
    """Looking down from 0.5 m: a panel's own board (on its plane) shows,
    a nest board 6 mm under it not; the panel is grey."""
    T_world_camera = translation(0.0, 0.0, 1.5) @ FACE_DOWN
    panel_z = 1.0
    panel = np.array([[-1.0, -1.0, panel_z], [1.0, -1.0, panel_z], [1.0, 1.0, panel_z], [-1.0, 1.0, panel_z]])
    own = translation(-0.02, -0.09, panel_z) @ FACE_DOWN  # board x = -world x: it spans x -0.02..-0.2025
    under = translation(0.2025, -0.09, panel_z - 0.006) @ FACE_DOWN
    boards = [(BOARD_4X4, own), (NEST_BOARD, under)]
    rng = np.random.default_rng(6)
    image = render(gripper, np.linalg.inv(T_world_camera), boards, [panel], rng, noise_sigma=0.0, surface=150.0)
    assert sorted(detect(image, BOARD_4X4)[1]) == list(range(16))  # and none of the nest board's
    assert image[100, 100] == 150  # panel, far from both boards
    uncovered = render(gripper, np.linalg.inv(T_world_camera), boards, [], rng)
    assert sorted(detect(uncovered, NEST_BOARD)[1]) == list(range(16)) + list(range(200, 216))


@pytest.mark.parametrize(
    "T_camera_board",
    [
        centred(BOARD_4X4, (0.0, 0.0, -0.5), (180.0, 0.0, 0.0)),  # behind the camera, its print towards it
        centred(BOARD_4X4, (0.0, 0.0, 0.5), (180.0, 0.0, 0.0)),  # its print faces away
        centred(BOARD_4X4, (2.0, 0.0, 0.5)),  # beside the field of view
    ],
    ids=["behind", "facing-away", "outside"],
)
def test_boards_not_in_view_are_not_drawn(gripper: CameraModel, T_camera_board: np.ndarray) -> None:
    """A board behind the camera, turned away from it,
    or outside the field of view leaves the frame as the empty one."""
    image = render(gripper, np.eye(4), [(BOARD_4X4, T_camera_board)], [], np.random.default_rng(0))
    np.testing.assert_array_equal(image, empty(gripper, seed=0))


def test_frames_are_seeded_and_noise_exposure_as_asked(gripper: CameraModel) -> None:
    """Same rng seed, same frame; another seed, another; on empty space the mean is exposure x background,
    the std noise_sigma."""
    scene = ([(BOARD_4X4, centred(BOARD_4X4, (0.0, 0.0, 0.5), (5.0, 5.0, 5.0)))], [])
    a = render(gripper, np.eye(4), *scene, np.random.default_rng(11))
    np.testing.assert_array_equal(a, render(gripper, np.eye(4), *scene, np.random.default_rng(11)))
    assert np.count_nonzero(a != render(gripper, np.eye(4), *scene, np.random.default_rng(12))) > a.size // 2
    frame = render(gripper, np.eye(4), [], [], np.random.default_rng(0), noise_sigma=3.0, exposure=1.5, background=80.0)
    assert abs(frame.mean() - 120.0) < 0.05
    assert abs(frame.std() - 3.0) < 0.05


def test_noise_is_white_and_new_each_frame(gripper: CameraModel) -> None:
    """The noise read from the bank: uncorrelated between neighbouring pixels and between successive frames (|r| <
    0.01), the mean of 16 frames has a quarter of its sigma; the frame depends on the rng's state only (not on the
    bank's history)."""
    rng = np.random.default_rng(9)
    frames = np.array([empty(gripper, seed=int(rng.integers(2**31)))[:1024, :1024] for _ in range(16)],
                      dtype=float) - 80.0
    n = frames[0]
    for a, b in [(n[:, :-1], n[:, 1:]), (n[:-1], n[1:]), (n[:-1, :-1], n[1:, 1:]), (frames[0], frames[1])]:
        assert abs(np.corrcoef(a.ravel(), b.ravel())[0, 1]) < 0.01
    assert abs(frames.mean(axis=0).std() - n.std() / 4) < 0.02
    before = empty(gripper, seed=3)
    cameras._noise_bank.cache_clear()
    np.testing.assert_array_equal(empty(gripper, seed=3), before)


def test_drawn_boxes_hold_the_anti_aliased_occluders() -> None:
    """Every pixel an occluder's anti-aliased fill touches (up to 2 px beyond its vertices) lies in its drawn box:
    500 random triangles and quadrilaterals 0.5 m in front of a small camera."""
    camera = CameraModel(np.array([[400.0, 0.0, 100.0], [0.0, 400.0, 80.0], [0.0, 0.0, 1.0]]), np.zeros(5), 200, 160)
    rng = np.random.default_rng(10)
    for _ in range(500):
        xy = rng.uniform(-0.08, 0.08, 2) + rng.uniform(-0.02, 0.02, (rng.integers(3, 5), 2))
        drawn, boxes = cameras._draw(camera.canvas, np.eye(4), [], [np.column_stack([xy, np.full(len(xy), 0.5)])], 80,
                                     150)
        outside = np.ones(drawn.shape, bool)
        for x0, y0, x1, y1 in boxes:
            outside[y0:y1, x0:x1] = False
        assert np.all(drawn[outside] == 80)


@pytest.mark.parametrize(("camera", "blur"), [("gripper", 1.7), ("overhead", 0.8)])
def test_only_what_was_drawn_is_remapped_and_blurred(camera: str, blur: float, request: pytest.FixtureRequest) -> None:
    """Without noise, a frame is the whole canvas remapped and blurred (bit for bit), though only the drawn boxes are;
    every canvas pixel off the background lies in a drawn box. The scene: a board across the image's corner, one partly
    under a tilted occluder that crosses the image's edge, and a farther one."""
    model: CameraModel = request.getfixturevalue(camera)
    z = 0.5 if camera == "gripper" else 3.2
    fx, fy, cx, cy = model.K[0, 0], model.K[1, 1], model.K[0, 2], model.K[1, 2]
    corner = (-cx / fx * z, -cy / fy * z, z)  # the ray of pixel (0, 0)
    boards = [
        (BOARD_4X4, centred(BOARD_4X4, corner, (0.0, 0.0, 20.0))),
        (BOARD_3X8, centred(BOARD_3X8, (0.3 * z, 0.15 * z, z), (10.0, -5.0, 30.0))),
        (NEST_BOARD, centred(NEST_BOARD, (-0.1 * z, 0.2 * z, 1.1 * z), (-8.0, 6.0, -60.0))),
    ]
    x_edge = (model.width - cx) / fx * z
    occluder = np.array([[0.25 * z, 0.1 * z, z - 0.01], [1.2 * x_edge, 0.0, z - 0.05],
                         [1.2 * x_edge, 0.4 * z, z - 0.03]])
    scene = (np.eye(4), boards, [occluder])
    canvas = model.canvas
    drawn, boxes = cameras._draw(canvas, *scene, background=80, surface=150)
    outside = np.ones(drawn.shape, bool)
    for x0, y0, x1, y1 in boxes:
        outside[y0:y1, x0:x1] = False
    assert np.all(drawn[outside] == 80) and len(boxes) == 4
    whole = drawn if canvas.maps is None else cv2.remap(drawn, *canvas.maps, cv2.INTER_LINEAR)
    whole = cv2.GaussianBlur(whole, (0, 0), blur)
    image = render(model, *scene, np.random.default_rng(0), blur_sigma_px=blur, noise_sigma=0.0)
    assert np.count_nonzero(image != 80) > 0.003 * image.size
    np.testing.assert_array_equal(image, whole)


def test_only_the_boards_ids_are_detected(gripper: CameraModel) -> None:
    """Two boards (ids 0..15 and 200..215) yield exactly their ids: no false decodes, nothing in other dictionaries."""
    boards = [
        (BOARD_4X4, centred(BOARD_4X4, (-0.12, 0.0, 0.5), (0.0, 10.0, 0.0))),
        (NEST_BOARD, centred(NEST_BOARD, (0.12, 0.0, 0.55), (10.0, 0.0, 45.0))),
    ]
    image = render(gripper, np.eye(4), boards, [], np.random.default_rng(7))
    assert sorted(detect(image, BOARD_4X4)[1]) == list(range(16)) + list(range(200, 216))
    for other in ["DICT_4X4_1000", "DICT_6X6_1000", "DICT_APRILTAG_36h11"]:
        assert len(detect(image, BoardSpec(name="other", dictionary=other))[1]) == 0
