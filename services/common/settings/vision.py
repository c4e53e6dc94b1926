"""Vision's settings (services/vision): calibrations, taught poses, and how strict detection is."""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec

from services.common.settings.base import Section


class VisionConfig(Section):
    """The vision service: where calibrations and taught poses live, and how strict detection is."""

    calibration_dir: str = "config/calibration"  # <camera>.json files (calibration.py, calibrate.py)
    data_dir: str = "var/vision"  # taught PBVS poses (taught.json)
    min_markers: int = 3  # a board pose needs at least this many of its markers
    max_reprojection_px: float = 1.5  # RMS reprojection error above which a board pose is rejected [px]
    # and by refinement: the fitted edges' boards fit to ~0.03 px, 1.2 px with a third of their markers partly hidden
    max_reprojection_px_by_refinement: dict[str, float] = msgspec.field(default_factory=lambda: {"edges": 0.5})
    # a marker whose worst corner misses the board's fit by this many times the median marker's, and by at least the
    # floor, is left out (a marker partly hidden, found narrower; detector.py's board_pose)
    outlier_ratio: float = 4.0
    outlier_floor_px: float = 0.3
    ambiguity_ratio: float = 1.5  # IPPE's two solutions are ambiguous when err2 < ratio * max(err1, floor)
    ambiguity_floor_px: float = 0.15  # RMS errors below this are corner noise, not evidence for one solution [px]
    min_marker_perimeter_rate: float = 0.01  # of the image's larger side: the overhead camera's 25 mm markers
    # how marker corners are refined (bench/vision.py --independent --refine; docs/design.md, Vision): "subpix"
    # (cornerSubPix, ~30 ms a gripper frame, but its corners sit inside the marker: +100-1300 ppm of range);
    # "apriltag" (edge lines fitted over the whole frame: within +-50 ppm, seconds a frame; apriltag_quad_decimate 2-4
    # is fast and loses it); "apriltag_roi" (subpix finds the markers, the edges are fitted in a box around each:
    # -80..+70 ppm on the overhead's boards over blur 0.5-1.5 px, ~300 ms a gripper frame, too slow for PBVS);
    # "edges" (subpix finds the markers, each outer edge is fitted from profiles across it, services/vision/edges.py:
    # gripper within ~25 ppm over blur 0.5-1.5 px, overhead 4x4 within 10 ppm, 3x8 0..-25 ppm to blur 1 px but -70 and
    # -280 at 1.5; ~5 ms on top of subpix a gripper frame, about roi's time overhead; too small markers keep subpix's)
    corner_refinement: Literal["subpix", "apriltag", "apriltag_roi", "edges"] = "subpix"
    corner_refinement_by_camera: dict[str, Literal["subpix", "apriltag", "apriltag_roi", "edges"]] = msgspec.field(
        default_factory=lambda: {"overhead": "edges", "gripper": "edges"})  # bench/vision.py --blur
    apriltag_quad_decimate: Annotated[float, msgspec.Meta(ge=0.0, le=8.0)] = 0.0
    # markers found on the frame reduced this many times, corners refined at full size (detector.py; not "apriltag")
    detect_downscale: Annotated[int, msgspec.Meta(ge=1, le=4)] = 1
    detect_downscale_by_camera: dict[str, Annotated[int, msgspec.Meta(ge=1, le=4)]] = msgspec.field(
        default_factory=lambda: {"gripper": 2})  # "edges" 48 -> 25 ms a PBVS frame, one core (bench/vision.py --times)
    # a board whose corners miss the target fitted to all its boards by more than this RMS contradicts the target's
    # geometry: localise refuses the frame (a 5 mm displaced board at the overhead camera's 3.2 m is ~8 px)
    max_board_disagreement_px: float = 2.0
    # two boards further apart across the line of sight than the geometry says by more than this contradict it: the
    # overhead camera at 3.2 m measures the tip's boards' 1.8 m gap to 1.5 mm when calibrated, but 7 mm off with the
    # simulator's seeded 0.26 % focal error on the nominal model (a scale error is a longer gap)
    max_board_gap_m: float = 0.012
    max_panel_tilt_deg: float = 10.0  # a panel localised further than this from top face up is refused
    # corner error the pose fit absorbs whole, so that no residual shows it, in the pose covariance [px] (pose.py):
    # cornerSubPix's (measured on tests/renderer.py's frames, bench/vision.py --aspect), and by refinement
    sigma_floor_px: float = 0.07
    sigma_floor_px_by_refinement: dict[str, float] = msgspec.field(
        default_factory=lambda: {"apriltag": 0.03, "apriltag_roi": 0.03, "edges": 0.006})
    # a board's corners shifted alike [px], along u and along v: the fit takes it whole as the board's position across
    # the line of sight, so no residual shows it (0.03-0.07 px on tests/renderer.py's frames)
    sigma_shift_px: float = 0.03
    sigma_shift_px_by_refinement: dict[str, float] = msgspec.field(
        default_factory=lambda: {"edges": 0.005})  # its lateral error is ~0.005 px (bench/vision.py --independent)
    # and by camera, then refinement, where the camera's own frames measure otherwise: the overhead's fitted edges on
    # tests/renderer.py's frames (blur 0.5-1 px, bench/vision.py --blur) have position Mahalanobis² 1.0-1.6 with
    # the gripper's (0.006, 0.005) px, 2.2-3.3 with (0.002, 0.002); the gripper's are 1.7-1.9 with its own
    sigma_floor_px_by_camera: dict[str, dict[str, float]] = msgspec.field(
        default_factory=lambda: {"overhead": {"edges": 0.002}})
    sigma_shift_px_by_camera: dict[str, dict[str, float]] = msgspec.field(
        default_factory=lambda: {"overhead": {"edges": 0.002}})
    queue_size: int = 1  # frames waiting per camera; older ones are dropped
    idle_rate_hz: float = 1.0  # frames detected per second of a camera PBVS does not track
    preview_rate_hz: float = 2.0  # small JPEGs of processed frames per second and camera, for people (preview.py)
    preview_width_px: int = 960  # their width
    robot_state_max_age_s: float = 0.05  # a tool camera's frame needs robot state this close to its stamp [s]
    # the camera's aspect fy/fx refined from the boards it sees (detector.py): relative board positions across the
    # image scale with fx and fy separately, a 0.1 % difference is 0.3 mm over the 0.32 m between a PBVS pair
    refine_aspect: bool = True
    # not the overhead camera's (bench/vision.py --aspect): its boards are small at 3.2 m, a frame tells fy/fx to 0.15 %
    # (σ) and errs by as much alike every frame; localise fits the panel with the calibration's camera matrix anyway
    refine_aspect_by_camera: dict[str, bool] = msgspec.field(default_factory=lambda: {"overhead": False})
    aspect_memory_frames: float = 50.0  # the running estimate forgets older frames with this time constant [frames]
    max_aspect_error: float = 0.005  # a frame whose estimate is further than this from nominal is not used (relative)
    # how well the calibration's own fy/fx is known (1 σ, relative): the prior's weight
    aspect_prior_sigma: float = 0.001
    # the estimate leaves the calibration's ratio only when it is further than this many of its σ
    # (noise never moves it)
    aspect_evidence_sigma: float = 3.0
    # a frame's estimate errs by about this share of its σ alike frame after frame (the corners' systematic error, a
    # frame's residual is mostly that): the running estimate's σ never falls below it. On tests/renderer.py's frames
    # of an exact calibration the gripper's frames are +38 ppm off at σ 69, the overhead's -400..+1400 at σ 1500
    aspect_systematic: float = 0.5
