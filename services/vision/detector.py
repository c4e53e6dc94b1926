"""Marker boards in one image: ArUco markers, board poses with the planar ambiguity handled, covariance, rejections.

Per frame: the markers of each dictionary are detected once (sub-pixel corners: cornerSubPix, then per camera
``vision.corner_refinement``: AprilTag's edges in a box around each marker, or our own edge lines, edges.py);
each board of the cell gathers its own ids (``matchImagePoints``), so markers of other ids or dictionaries are never
ours. With
``vision.detect_downscale`` (per camera ``detect_downscale_by_camera``) above 1 the markers are found on the frame
reduced that many times, their corners refined by cornerSubPix and the refinement at full resolution
(:func:`detect_reduced`): ArUco's own search is most of a frame's time and shrinks with the area. A board's
pose comes from ``solvePnPGeneric(SOLVEPNP_IPPE)``, which returns both solutions of the planar problem (the
board and its mirror tilt about the line of sight); each is refined by Levenberg-Marquardt on the reprojection
error. The better one is the pose when the worse one's RMS error is at least ``ambiguity_ratio`` times the
better one's or times the corner noise ``ambiguity_floor_px``, whichever is larger (below the noise a smaller
error is luck, not evidence: a small far board's wrong solution often fits its four corners best). Otherwise,
if the two differ, the pose is ambiguous and the *prior normal* decides: the solution whose z axis is nearer
to the expected direction of the board's z in the camera frame (:func:`prior_normal`) wins.

**Aspect refinement** (``vision.refine_aspect``, per camera ``refine_aspect_by_camera``): the relative position of
two boards across the image scales with fx along u and with fy along v, while a board's depth follows their mean; an fx
and fy calibrated 0.1 % apart put a PBVS pair 0.32 m apart 0.3 mm off (their common scale only moves the depth, which
PBVS leaves to compliance). The boards' known square grids show the ratio. Per frame, Gauss-Newton about the running
estimate: the residual's share along d(pixels)/d(fy/fx), outside the span of each board's pose and erosion (pose.py),
is the frame's estimate, and that share's squared norm over the residual's variance its information. The running
estimate is the calibration's ratio (prior σ ``aspect_prior_sigma``) and the frames' (forgotten over
``aspect_memory_frames``). Its σ is never below ``aspect_systematic`` of a frame's: the corners' systematic errors
(a frame's residual is mostly those) are alike frame after frame and do not average out. The camera matrix moves from
the calibration's only when the estimate is more than ``aspect_evidence_sigma`` of its σ from it, and then by the
estimate shrunk towards it (a non-negative garrote: d (1 - (gate/d)²)), so the poses do not jump; they are re-fitted
with it and their covariance includes the estimate's σ.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from services.common.boards import board_object, dictionary
from services.common.cell import BoardSpec
from services.common.settings.vision import VisionConfig
from services.vision import pose
from services.vision.calibration_file import CameraCalibration
from services.vision.edges import refine_edges

FRAME = "frame"  # the rejection key of what concerns the whole frame, not one board
DISTINCT_DEG = 0.5  # IPPE's two solutions closer than this [deg] (after refinement) are one


@dataclass(frozen=True)
class BoardPose:
    """One board's pose in the camera's optical frame."""

    board: str
    T_camera_board: np.ndarray
    markers: int
    reprojection_error_px: float  # RMS
    covariance: np.ndarray  # 6x6 of ξ = (δp, δθ) in the camera frame [m², rad²] (pose.py)
    ambiguous: bool = False  # IPPE's solutions were close; the prior normal chose
    obj: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))  # corners used, board frame [m]
    img: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 2)))  # and their pixels
    outliers: int = 0  # markers left out of the fit as outlying (a false decode of one of the board's ids)
    sigma_px: tuple[float, float] = (0.0, 0.0)  # the corners' floor and board-wide shift its covariance took [px]


@dataclass(frozen=True)
class Detections:
    """What one image gave: accepted board poses, and why boards (or the frame) were rejected."""

    poses: dict[str, BoardPose]
    rejected: dict[str, str]
    markers: int  # markers decoded in the image, of any id


def prior_normal(calib: CameraCalibration) -> np.ndarray:
    """Expected board z (into the print) in the camera frame: boards lie face up, so their z points down.

    A world camera knows "down" from its mounting; a tool camera works with the tool's z down (gripping and
    placing), so down is the tool's +z.
    """
    R_mount_camera = calib.T[:3, :3]
    down_in_mount = np.array([0.0, 0.0, -1.0 if calib.mount == "world" else 1.0])
    return np.asarray(R_mount_camera.T @ down_in_mount)


def detector_parameters(settings: VisionConfig, refinement: str = "subpix") -> cv2.aruco.DetectorParameters:
    """The detector's parameters for ``refinement`` ("apriltag_roi" and "edges" find markers as "subpix" does
    first)."""
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = (cv2.aruco.CORNER_REFINE_APRILTAG if refinement == "apriltag"
                                     else cv2.aruco.CORNER_REFINE_SUBPIX)
    params.aprilTagQuadDecimate = settings.apriltag_quad_decimate
    params.minMarkerPerimeterRate = settings.min_marker_perimeter_rate
    return params


def subpix_window(corners: np.ndarray, bits: int, params: cv2.aruco.DetectorParameters) -> int:
    """cornerSubPix's half window [px] for a marker's (4, 2) corners, as ArUco's detector picks it (OpenCV 4.14,
    aruco_detector.cpp): ``relativeCornerRefinmentWinSize`` of a bit's side, at most ``cornerRefinementWinSize``."""
    perimeter = float(np.sum(np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)))
    module = perimeter / (4 * (bits + 2 * params.markerBorderBits))
    return min(params.cornerRefinementWinSize, max(1, round(params.relativeCornerRefinmentWinSize * module)))


def smallest_side(corners: Sequence[np.ndarray]) -> float:
    """The shortest side of any of the markers [px] (inf if none)."""
    c = np.asarray(corners, float).reshape(-1, 4, 2)
    return float(np.linalg.norm(c - np.roll(c, -1, axis=1), axis=2).min()) if len(c) else np.inf


def detect_reduced(image: np.ndarray, scale: int, coarse: cv2.aruco.ArucoDetector, bits: int,
                   params: cv2.aruco.DetectorParameters) -> tuple[tuple[np.ndarray, ...], np.ndarray | None]:
    """Markers found on ``image`` reduced ``scale`` times (an area average) and their corners refined by cornerSubPix at
    full resolution, as ``detectMarkers`` with ``params`` does them: (corners, ids) in the full image's pixels.

    ArUco's cost is the thresholds and contours of the whole frame, which shrink with its area; the corners' accuracy
    is the full image's."""
    h, w = (image.shape[0] // scale) * scale, (image.shape[1] // scale) * scale
    small = cv2.resize(image[:h, :w], (w // scale, h // scale), interpolation=cv2.INTER_AREA)
    found, ids, _ = coarse.detectMarkers(small)
    if ids is None or len(ids) == 0:
        return (), None
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, params.cornerRefinementMaxIterations,
                params.cornerRefinementMinAccuracy)
    out = []
    for c in found:
        # reduced pixel i covers full pixels scale i .. scale i + scale - 1: its centre is at scale i + (scale - 1) / 2
        full = (c.reshape(4, 2) * scale + (scale - 1) / 2).astype(np.float32)
        win = subpix_window(full, bits, params)
        out.append(cv2.cornerSubPix(image, full, (win, win), (-1, -1), criteria).reshape(1, 4, 2))
    return tuple(out), ids


# AprilTag's corners put pixel centres at +0.5 (AprilRobotics/apriltag#121), OpenCV's camera model at 0
APRILTAG_PIXEL_OFFSET = 0.5
# the reduced search finds every marker down to ~40 px (at 2: the 3x8's 25 mm markers at 1.5 m from the gripper) and
# loses some under ~30 px (2 m); a frame whose smallest marker found is under this in the reduced image, or with none,
# is searched again at full resolution (bench/vision.py --times; tests/test_vision_downscale.py)
MIN_REDUCED_SIDE_PX = 24.0
ROI_MARGIN_PX = 20  # "apriltag_roi": each marker's edges are fitted again in its box grown by this


def refine_in_boxes(image: np.ndarray, corners: Sequence[np.ndarray], ids: np.ndarray,
                    fine: cv2.aruco.ArucoDetector) -> tuple[np.ndarray, ...]:
    """Each marker's corners fitted again by AprilTag's edge lines in a crop around it (the whole-frame search costs
    seconds): the same marker found alone in its box replaces cornerSubPix's corners, else they stay."""
    h, w = image.shape[:2]
    out = []
    for c, marker in zip(corners, ids.ravel(), strict=True):
        x0, y0 = np.maximum(np.floor(c[0].min(axis=0)).astype(int) - ROI_MARGIN_PX, 0)
        x1, y1 = np.minimum(np.ceil(c[0].max(axis=0)).astype(int) + ROI_MARGIN_PX, [w, h])
        found, found_ids, _ = fine.detectMarkers(image[y0:y1, x0:x1])
        if found_ids is not None and len(found_ids) == 1 and int(found_ids[0, 0]) == int(marker):
            out.append(found[0] + np.array([x0, y0], dtype=np.float32) - APRILTAG_PIXEL_OFFSET)
        else:
            out.append(c)
    return tuple(out)


class BoardDetector:
    """The boards of one camera. Not for concurrent use (callers hold a lock per camera)."""

    def __init__(
        self, boards: Sequence[BoardSpec], calib: CameraCalibration, settings: VisionConfig,
        prior: np.ndarray | None = None
    ) -> None:
        self.calib = calib
        self.settings = settings
        self.K_nominal, self.dist = np.asarray(calib.K, dtype=float), calib.dist
        self.aspect = 1.0  # fy/fx relative to the calibration's, as used: the running estimate beyond its noise
        self.aspect_sigma = settings.aspect_prior_sigma  # the running estimate's σ (relative)
        self._frames_w = self._frames_wa = 0.0  # the frames' weights, and weights times estimates, forgotten over time
        self._frame_var = np.inf  # the latest used frame's variance of its estimate
        self.refine_aspect = settings.refine_aspect_by_camera.get(calib.camera, settings.refine_aspect)
        self.K = self.K_nominal.copy()
        self.prior = prior_normal(calib) if prior is None else np.asarray(prior, dtype=float)
        self.boards = {spec.name: (spec, board_object(spec)) for spec in boards}
        self.refinement = settings.corner_refinement_by_camera.get(calib.camera, settings.corner_refinement)
        self.sigma_floor_px = settings.sigma_floor_px_by_camera.get(calib.camera, {}).get(
            self.refinement, settings.sigma_floor_px_by_refinement.get(self.refinement, settings.sigma_floor_px))
        self.sigma_shift_px = settings.sigma_shift_px_by_camera.get(calib.camera, {}).get(
            self.refinement, settings.sigma_shift_px_by_refinement.get(self.refinement, settings.sigma_shift_px))
        # "edges": a board with markers that kept cornerSubPix's corners has cornerSubPix's σ
        self.coarse_sigma_px = (settings.sigma_floor_px_by_refinement.get("subpix", settings.sigma_floor_px),
                                settings.sigma_shift_px_by_refinement.get("subpix", settings.sigma_shift_px))
        params = detector_parameters(settings, self.refinement)
        names = {b.dictionary for b in boards}
        self.detectors = {name: cv2.aruco.ArucoDetector(dictionary(name), params) for name in names}
        # AprilTag's whole-frame refinement is its detection: it is not reduced
        self.downscale = 1 if self.refinement == "apriltag" else settings.detect_downscale_by_camera.get(
            calib.camera, settings.detect_downscale)
        self.params = params
        coarse = detector_parameters(settings, self.refinement)
        coarse.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE  # refined at full resolution
        coarse.minDistanceToBorder = max(1, params.minDistanceToBorder // self.downscale)
        self.coarse = {name: cv2.aruco.ArucoDetector(dictionary(name), coarse) for name in names}
        fine = detector_parameters(settings, "apriltag")
        self.fine = {name: cv2.aruco.ArucoDetector(dictionary(name), fine) for name in names} \
            if self.refinement == "apriltag_roi" else {}
        self.bits = {name: dictionary(name).markerSize for name in names}
        self.full_searches = 0  # reduced searches done again at full resolution: no markers, or small ones
        self.edge_fallbacks: Counter[str] = Counter()  # "edges": markers that kept cornerSubPix's corners, by reason
        self.known_ids: dict[str, set[int]] = {spec.dictionary: set() for spec in boards}
        for spec in boards:
            self.known_ids[spec.dictionary] |= set(range(spec.first_id, spec.first_id + spec.cols * spec.rows))

    def markers(self, image: np.ndarray, dict_name: str) -> tuple[tuple[np.ndarray, ...], np.ndarray | None, set[int]]:
        """The markers of one dictionary: their refined corners ((1, 4, 2) each, pixels), ids (N, 1), and the ids of
        those whose corners are cornerSubPix's though the refinement is not."""
        corners: Sequence[np.ndarray] = ()
        ids = None
        if self.downscale > 1:
            corners, ids = detect_reduced(image, self.downscale, self.coarse[dict_name], self.bits[dict_name],
                                          self.params)
            if ids is None or smallest_side(corners) < MIN_REDUCED_SIDE_PX * self.downscale:
                self.full_searches += 1  # small markers may have been lost: the full frame finds them
                ids = None
        if ids is None:
            corners, ids, _ = self.detectors[dict_name].detectMarkers(image)
        coarse: set[int] = set()
        if ids is None or len(ids) == 0:
            return tuple(corners), None, coarse
        if self.refinement == "apriltag":
            corners = tuple(c - APRILTAG_PIXEL_OFFSET for c in corners)
        elif self.refinement == "apriltag_roi":
            corners = refine_in_boxes(image, corners, ids, self.fine[dict_name])
        elif self.refinement == "edges":
            corners, reasons = refine_edges(image, corners, self.bits[dict_name], self.K_nominal, self.dist)
            self.edge_fallbacks.update(r for r in reasons if r)
            coarse = {int(i) for i, r in zip(ids.ravel(), reasons, strict=True) if r}
        return tuple(corners), ids, coarse

    def detect(self, image: np.ndarray) -> Detections:
        poses: dict[str, BoardPose] = {}
        rejected: dict[str, str] = {}
        total = 0
        foreign: set[int] = set()
        for dict_name in self.detectors:
            corners, ids, coarse = self.markers(image, dict_name)
            if ids is None:
                continue
            total += len(ids)
            foreign |= {int(i) for i in ids.ravel()} - self.known_ids[dict_name]
            for name, (spec, board) in self.boards.items():
                if spec.dictionary != dict_name:
                    continue
                own = set(range(spec.first_id, spec.first_id + spec.cols * spec.rows))
                fitted = [i for i, marker in enumerate(ids.ravel()) if int(marker) not in coarse]
                mixed = bool(coarse & own)
                if mixed and len(own & {int(ids[i, 0]) for i in fitted}) >= self.settings.min_markers:
                    # enough markers with fitted edges: the others' corners (cornerSubPix's, 0.2-0.5 px inside their
                    # markers) are left out rather than widen the whole board's covariance to cornerSubPix's
                    obj, img = board.matchImagePoints([corners[i] for i in fitted], ids[fitted])
                    mixed = False
                else:
                    obj, img = board.matchImagePoints(corners, ids)
                if obj is None or len(obj) == 0:
                    continue
                result = self.board_pose(name, obj.reshape(-1, 3).astype(float), img.reshape(-1, 2).astype(float),
                                         self.coarse_sigma_px if mixed else None)
                if isinstance(result, str):
                    rejected[name] = result
                else:
                    poses[name] = result
        if self.refine_aspect and poses:
            poses = self.update_aspect(poses)
        if total == 0:
            rejected[FRAME] = "no markers in the frame"
        elif not poses and not rejected:
            rejected[FRAME] = f"{total} markers, none of a board of this camera (ids {sorted(foreign)[:8]})"
        return Detections(poses, rejected, total)

    def _K(self, aspect: float) -> np.ndarray:
        """The calibration's camera matrix with fy/fx scaled by ``aspect``, their product kept (the depth stays)."""
        K = self.K_nominal.copy()
        K[0, 0] /= np.sqrt(aspect)
        K[1, 1] *= np.sqrt(aspect)
        return K

    def _refined(self, bp: BoardPose, K: np.ndarray) -> tuple[np.ndarray, float]:
        """The board's pose re-refined (LM) with the camera matrix K, and its summed squared residual [px²]."""
        rvec, tvec = pose.rvec_tvec(bp.T_camera_board)
        rvec, tvec = cv2.solvePnPRefineLM(bp.obj, bp.img, K, self.dist, rvec.reshape(3, 1), tvec.reshape(3, 1))
        T = pose.matrix(rvec, tvec)
        r = pose.reprojection(bp.obj, bp.img, T, K, self.dist)
        return T, float(np.sum(r * r))

    def _aspect_jacobian(self, bp: BoardPose, T: np.ndarray) -> np.ndarray:
        """d(pixels)/d(fy/fx) (2N,) at the pose T and the camera matrix in use (fx ∝ a^-½, fy ∝ a^½, so
        du/da = -(u - cx) / 2a and dv/da = (v - cy) / 2a)."""
        uv = bp.img.reshape(-1, 2) - pose.reprojection(bp.obj, bp.img, T, self.K, self.dist)
        c = self.K[:2, 2]
        return np.asarray(((uv - c) * [-0.5, 0.5] / self.aspect).reshape(-1))

    def _frame_aspect(self, poses: dict[str, BoardPose]) -> tuple[float, float]:
        """(the frame's fy/fx, its information [1/relative²]): Gauss-Newton of the reprojection in fy/fx, each board's
        pose and erosion the nuisance (their span projected out), each board's residual variance its own."""
        info = score = 0.0
        for bp in poses.values():
            r = pose.reprojection(bp.obj, bp.img, bp.T_camera_board, self.K, self.dist).reshape(-1)
            nuisance = np.column_stack([pose.projection_jacobian(bp.obj, bp.T_camera_board, self.K, self.dist),
                                        pose.inward(bp.img)])
            Q = np.linalg.qr(nuisance)[0]
            j = self._aspect_jacobian(bp, bp.T_camera_board)
            j_perp, r_perp = j - Q @ (Q.T @ j), r - Q @ (Q.T @ r)
            dof = r.size - nuisance.shape[1] - 1
            if dof <= 0:
                continue
            sigma2 = max(float(r_perp @ r_perp) / dof, self.sigma_floor_px**2)
            info += float(j_perp @ j_perp) / sigma2
            score += float(j_perp @ r_perp) / sigma2
        return (self.aspect + score / info, info) if info > 0 else (self.aspect, 0.0)

    def update_aspect(self, poses: dict[str, BoardPose]) -> dict[str, BoardPose]:
        """One frame's estimate of fy/fx into the running one, and the frame's poses re-fitted with it."""
        a_frame, weight = self._frame_aspect(poses)
        if weight > 0 and abs(a_frame - 1.0) <= self.settings.max_aspect_error:
            forget = 1.0 - 1.0 / max(self.settings.aspect_memory_frames, 1.0)
            self._frames_w = forget * self._frames_w + weight
            self._frames_wa = forget * self._frames_wa + weight * a_frame
            self._frame_var = weight**-1.0
        prior = self.settings.aspect_prior_sigma**-2  # the calibration's own ratio, never forgotten
        mean = (prior + self._frames_wa) / (prior + self._frames_w)
        # what the frames share does not average out: a share of a frame's σ stays in the estimate's
        self.aspect_sigma = float(np.sqrt(1.0 / (prior + self._frames_w)
                                          + self.settings.aspect_systematic**2 * min(self._frame_var, prior**-1.0)))
        d, gate = mean - 1.0, self.settings.aspect_evidence_sigma * self.aspect_sigma
        aspect = 1.0 + (d * (1.0 - (gate / d) ** 2) if abs(d) > gate else 0.0)  # a non-negative garrote
        if aspect == 1.0 and self.aspect == 1.0:
            return poses  # fitted with the calibration's camera matrix already
        self.aspect, self.K = aspect, self._K(aspect)
        out = {}
        for name, bp in poses.items():
            T, sq = self._refined(bp, self.K)
            error = float(np.sqrt(sq / len(bp.obj)))
            cov = pose.pose_covariance(bp.obj, bp.img, T, self.K, self.dist, *bp.sigma_px)
            if aspect != 1.0:  # the estimate's own σ, carried into the pose: ξ moves by -J⁺ j per unit of fy/fx
                g = np.linalg.pinv(pose.projection_jacobian(bp.obj, T, self.K,
                                                            self.dist)) @ self._aspect_jacobian(bp, T)
                cov = cov + self.aspect_sigma**2 * np.outer(g, g)
            out[name] = BoardPose(name, T, bp.markers, error, cov, bp.ambiguous, bp.obj, bp.img, bp.outliers,
                                  bp.sigma_px)
        return out

    def board_pose(self, name: str, obj: np.ndarray, img: np.ndarray,
                   sigma_px: tuple[float, float] | None = None) -> BoardPose | str:
        """The board's pose from its matched corners, or why not; ``sigma_px``: the corners' floor and board-wide shift
        for its covariance [px] (the refinement's unless given).

        A fit over the RMS limit drops its worst marker (largest corner residual) and fits again, while at least
        ``min_markers`` are left: DICT_ARUCO_ORIGINAL's ids are close enough that a sub-pattern of another
        board's marker now and then decodes as one of ours (a second id 0 inside the nest's board), and that
        one far-off marker put the held panel's whole board at 325 px RMS, frame after frame, until the place
        step gave up. A marker whose worst corner misses by ``outlier_ratio`` times the board's median marker's (and
        ``outlier_floor_px``) is dropped likewise: a marker partly hidden by something lying on it is found as a
        narrower one, its contour along the occluder's edge, a few pixels off on one side (tests/renderer.py's
        Occluder; 4 mm of range at 0.5 m). So is a fit over the refinement's own RMS limit (the fitted edges: 0.03 px
        clean, 1.2 px with four such markers of twelve). Markers left in one row or column are refused: the tilt
        about it would rest on one marker's width, which such a cut changes unseen."""
        markers = len(obj) // 4
        if markers < self.settings.min_markers:
            return f"{markers} markers seen, {self.settings.min_markers} needed"
        dropped = 0
        fit = self._fit(obj, img)
        limit = self.settings.max_reprojection_px_by_refinement.get(self.refinement, self.settings.max_reprojection_px)
        while not isinstance(fit, str) and len(obj) // 4 > self.settings.min_markers:
            per_marker = np.abs(pose.reprojection(obj, img, fit[1], self.K, self.dist)).reshape(-1, 8).max(axis=1)
            worst = int(np.argmax(per_marker))
            outlying = per_marker[worst] > max(self.settings.outlier_ratio * float(np.median(per_marker)),
                                               self.settings.outlier_floor_px)
            if fit[0] <= limit and not outlying:
                break
            if fit[0] <= self.settings.max_reprojection_px:  # not a far-off false decode: which one is it?
                worst = self._worst_marker(obj, img)
            keep = np.ones(len(obj), dtype=bool)
            keep[4 * worst:4 * worst + 4] = False
            obj, img, dropped = obj[keep], img[keep], dropped + 1
            fit = self._fit(obj, img)
        if isinstance(fit, str):
            return fit
        error, T, ambiguous = fit
        after = f" (with {dropped} outlying marker(s) left out)" if dropped else ""
        if error > limit:
            return f"reprojection error {error:.2f} px > {limit:.2f} px{after}"
        if line := self._one_line(name, obj):
            return f"{len(obj) // 4} markers seen, all in one {line}: its tilt across it is not measured{after}"
        sigma = sigma_px or (self.sigma_floor_px, self.sigma_shift_px)
        cov = pose.pose_covariance(obj, img, T, self.K, self.dist, *sigma)
        return BoardPose(name, T, len(obj) // 4, error, cov, ambiguous, obj, img, dropped, sigma)

    def _worst_marker(self, obj: np.ndarray, img: np.ndarray) -> int:
        """The marker whose leaving out fits the others best (lowest RMS): with several markers a few pixels off the
        fit bends towards them, and the largest residual is often a good marker's."""
        errors = []
        for i in range(len(obj) // 4):
            keep = np.ones(len(obj), dtype=bool)
            keep[4 * i:4 * i + 4] = False
            fit = self._fit(obj[keep], img[keep])
            errors.append(np.inf if isinstance(fit, str) else fit[0])
        return int(np.argmin(errors))

    def _one_line(self, name: str, obj: np.ndarray) -> str:
        """"row" or "column" when the markers whose corners are ``obj`` lie in one of the board's (of several), else
        ""."""
        spec = self.boards[name][0]
        cells = np.rint(obj[::4, :2] / (spec.marker_length + spec.gap)).astype(int)  # each marker's first corner
        if spec.rows > 1 and len(set(cells[:, 1])) == 1:
            return "row"
        if spec.cols > 1 and len(set(cells[:, 0])) == 1:
            return "column"
        return ""

    def _fit(self, obj: np.ndarray, img: np.ndarray) -> tuple[float, np.ndarray, bool] | str:
        """(RMS error [px], T_camera_board, ambiguous) of IPPE's better solution after LM, or why there is none."""
        ok, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, img, self.K, self.dist, flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            return "solvePnP (IPPE) found no pose"
        candidates = []
        for rvec, tvec in zip(rvecs, tvecs, strict=True):
            rvec, tvec = cv2.solvePnPRefineLM(obj, img, self.K, self.dist, rvec.copy(), tvec.copy())
            T = pose.matrix(rvec, tvec)
            if T[2, 3] > 0:  # in front of the camera
                candidates.append((pose.rms(pose.reprojection(obj, img, T, self.K, self.dist)), T))
        if not candidates:
            return "no pose in front of the camera"
        candidates.sort(key=lambda c: c[0])
        error, T = candidates[0]
        ambiguous = False
        if len(candidates) > 1:
            error2, T2 = candidates[1]
            distinct = pose.angle(T[:3, :3] @ T2[:3, :3].T) > np.radians(DISTINCT_DEG)
            ambiguous = distinct and error2 < self.settings.ambiguity_ratio * max(error,
                                                                                  self.settings.ambiguity_floor_px)
            if ambiguous:
                error, T = max(candidates[:2], key=lambda c: float(c[1][:3, 2] @ self.prior))
        return error, T, ambiguous
