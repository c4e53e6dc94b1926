"""Vision figures (services/vision), as one JSON document on stdout.

What it measures, on frames the simulator renders with its *true* cameras (the nominal ones perturbed by the seeded
calibration error, default blur and noise), detected with the *nominal* camera vision is told:
- ``gripper_pose_rate``: frames per second of BoardDetector.detect (markers, IPPE + LM, covariance for every board)
  on 2448 x 2048 gripper frames with two boards in view, on one core (cv2.setNumThreads(1)); goal >= 20 Hz.
- ``overhead_localisation``: time to localise the fed panel in one 5472 x 3648 overhead frame (detect + joint fit
  of both boards) on one core and with OpenCV's default threads; goal <= 300 ms. Its error against the true panel.
- ``gripper_accuracy``: the relative pose of the panel's 4x4 board in the nest's reference board (5 cm lower, 0.25 m
  beside it), the camera 0.5 m above the panel board, over ``--frames`` noisy frames: error of x, y, z [mm] in the
  reference board's frame and of the rotation [deg] (mean, std, max |.|) — what PBVS uses; goal 0.1 mm in x, y and
  0.02°. And the absolute pose error of the panel board in the camera frame.

- ``--independent``: instead, the issue-17 table on frames of ``tests/renderer.py`` (OpenCV's own board images
  through the camera model, blur σ 0.7 px, 15 % vignetting, noise σ 2 unless the case says): per case the error of
  the board's position in the camera frame across (x, y) and along (z) the line of sight [mm], median and max over
  ``--frames`` seeds, and the range bias in ppm; the gripper camera at 0.3-0.6 m, the overhead at 2.5 and 3.2 m,
  blur σ 0.5-1.5 px, a lighting gradient and 2 px of motion blur; and the Mahalanobis² of the true error against the
  reported covariance; and the PBVS pair's relative pose at blur σ 0.5-1.5 px (issue 17, item 4). Timings there are
  indicative only: the rates are the default run's.
- ``--times subpix,edges,edges+half,...``: BoardDetector.detect on the PBVS pair's frame of tests/renderer.py, one
  core, the methods taken in turn on each frame, so that a shared machine's load falls on all alike; a refinement
  alone at full resolution, with ``+half`` (``+third``, ``+quarter``) the markers found on the reduced frame
  (``vision.detect_downscale``). ``--independent --downscale 1`` gives the table without the gripper's reduction.
- ``--occlusion``: boards partly hidden by a flat occluder (tests/renderer.py's Occluder, 10-50 % of the board, at
  its edge or across its middle, grey, black, white or a checker): the gripper's PBVS pair and an overhead board,
  measured within 2x the goals, rejected with a reason, or silently wrong (``occlusion``).
- ``--blur edges,apriltag_roi``: each board case of ``--independent`` (the gripper's 4x4 at 0.3-0.6 m, the overhead's
  4x4 and 3x8 at 2.5 and 3.2 m) at blur σ 0.5, 0.7, 1.0 and 1.5 px, each refinement given as the camera's own (its
  per-camera covariance settings too): range bias [ppm], lateral error, Mahalanobis² of the position, fallbacks.
- ``--aspect``: the aspect refinement (issue 17, item 3) on the same renderer, per camera (the gripper's PBVS pair, the
  overhead's panel on the pick-up nest) and its default corner refinement, exact and 0.1 %-off fy/fx: the estimate,
  the pose errors with and without it, and the Mahalanobis² of the true error against the reported covariance.

    .venv/bin/python bench/vision.py [--frames 20]
    .venv/bin/python bench/vision.py --independent [--frames 5]
    .venv/bin/python bench/vision.py --aspect [--frames 16]
    .venv/bin/python bench/vision.py --times subpix,edges,edges+half [--frames 20]
    .venv/bin/python bench/vision.py --occlusion [--frames 3]
    .venv/bin/python bench/vision.py --blur edges,apriltag_roi [--frames 5]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from typing import Any

import cv2
import msgspec
import numpy as np

from services.common import config as config_mod
from services.common.cell import BoardSpec, PoseSpec
from services.common.config import VisionConfig
from services.common.frames import inverse
from services.sim_robot.camera_rig import CameraRig
from services.sim_robot.cameras import render
from services.sim_robot.service import SimController
from services.vision import localise, pbvs, pose
from services.vision.calibration_file import CameraCalibration
from services.vision.detector import BoardDetector


def _stats(values: np.ndarray) -> dict[str, float]:
    return {
        "mean": round(float(np.mean(values)), 4),
        "std": round(float(np.std(values)), 4),
        "max_abs": round(float(np.max(np.abs(values))), 4),
    }


def _errors(T: np.ndarray, T_true: np.ndarray) -> np.ndarray:
    """x, y, z [mm] and rotation angle [deg] of T against T_true, translation in T_true's parent frame."""
    return np.r_[(T[:3, 3] - T_true[:3, 3]) * 1e3, np.degrees(pose.angle(T[:3, :3] @ T_true[:3, :3].T))]


def gripper(cfg: config_mod.CellConfig, rig: CameraRig, frames: int) -> dict[str, object]:
    d = cfg.description
    cam = next(c for c in rig.cameras if c.name == "gripper")
    moving, reference = d.panels[0].boards[0], d.nests[1].boards[0]
    T_cam_moving = PoseSpec(xyz=[-0.2, -0.05, 0.5], rpy_deg=[0.0, 0.0, 10.0]).matrix()
    T_cam_ref = PoseSpec(xyz=[0.05, -0.02, 0.55], rpy_deg=[1.0, -1.0, 5.0]).matrix()
    T_ref_moving_true = inverse(T_cam_ref) @ T_cam_moving
    boards = [b for p in d.panels for b in p.boards] + [b for n in d.nests for b in n.boards]
    detector = BoardDetector(boards, CameraCalibration.nominal(cam.spec), VisionConfig())
    rng = np.random.default_rng(7)
    images = [render(cam.model, np.eye(4), [(moving, T_cam_moving), (reference, T_cam_ref)], [], rng)
              for _ in range(frames)]
    cv2.setNumThreads(1)
    times, rel, absolute = [], [], []
    for image in images:
        t0 = time.perf_counter()
        det = detector.detect(image)
        times.append(time.perf_counter() - t0)
        T_ref_moving = inverse(det.poses[reference.name].T_camera_board) @ det.poses[moving.name].T_camera_board
        rel.append(_errors(T_ref_moving, T_ref_moving_true))
        absolute.append(_errors(det.poses[moving.name].T_camera_board, T_cam_moving))
    cv2.setNumThreads(-1)
    r, a = np.array(rel), np.array(absolute)
    names = ["x_mm", "y_mm", "z_mm", "rotation_deg"]
    rate = 1.0 / float(np.median(times))
    relative = {n: _stats(r[:, i]) for i, n in enumerate(names)}
    met = {
        "xy_every_frame": all(relative[n]["max_abs"] <= 0.1 for n in ("x_mm", "y_mm")),
        "rotation_every_frame": relative["rotation_deg"]["max_abs"] <= 0.02,
        "rotation_mean": relative["rotation_deg"]["mean"] <= 0.02,
    }
    return {
        "gripper_pose_rate": {
            "size": [cam.spec.width, cam.spec.height],
            "hz_one_core": round(rate, 1),
            "detect_ms_median": round(1e3 * float(np.median(times)), 1),
            "goal_hz": 20,
            "met": rate >= 20,
        },
        "gripper_accuracy": {
            "frames": frames,
            "distance_m": 0.5,
            "relative_in_reference_board": relative,
            "absolute_panel_board_in_camera": {n: _stats(a[:, i]) for i, n in enumerate(names)},
            "goal": "x, y <= 0.1 mm, rotation <= 0.02 deg (relative)",
            "met": met,
        },
    }


def overhead(cfg: config_mod.CellConfig, sim: SimController, rig: CameraRig) -> dict[str, object]:
    cam = next(c for c in rig.cameras if c.name == "overhead")
    image = rig.render(cam, sim.snapshot)
    calib = CameraCalibration.nominal(cam.spec)
    boards = [b for p in cfg.description.panels for b in p.boards] \
        + [b for n in cfg.description.nests for b in n.boards]
    detector = BoardDetector(boards, calib, VisionConfig())
    target = localise.find_target(cfg.description, "panel", sim.snapshot.panels[0][1])
    out: dict[str, object] = {"size": [cam.spec.width, cam.spec.height]}
    for label, threads in (("one_core", 1), ("default_threads", -1)):
        cv2.setNumThreads(threads)
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            est = localise.estimate(target, detector.detect(image), calib.T, calib.K, calib.dist)
            times.append(time.perf_counter() - t0)
        out[f"ms_{label}"] = round(1e3 * float(np.median(times)), 1)
    cv2.setNumThreads(-1)
    assert est is not None
    e = _errors(est.T_world_target, sim.snapshot.panels[0][2])
    out |= {
        "goal_ms": 300,
        "met": float(str(out["ms_one_core"])) <= 300,
        "panel_error_vs_truth": {
            "x_mm": round(e[0], 2),
            "y_mm": round(e[1], 2),
            "z_mm": round(e[2], 2),
            "rotation_deg": round(e[3], 3),
        },
        "note": "absolute error with the nominal camera model: the seeded calibration error "
        "(fx +0.2 %, fy -0.26 % at seed 0) "
        "shows as range and tilt; calibrate intrinsics to remove it",
    }
    return out


def main(frames: int) -> dict[str, object]:
    cfg = config_mod.load(environ={"CELL__SIM__EGM_REMOTE": "127.0.0.1:9", "CELL__SIM__EGM_BIND": "127.0.0.1:0"})
    sim = SimController(cfg)
    try:
        rig = CameraRig(cfg, sim.nests, np.random.default_rng(cfg.sim.seed + 3))
        result: dict[str, object] = {"opencv": cv2.__version__, "seed": cfg.sim.seed}
        result |= gripper(cfg, rig, frames)
        result["overhead_localisation"] = overhead(cfg, sim, rig)
        return result
    finally:
        sim.close()


def independent(frames: int, refine: str = "subpix", decimate: float = 0.0,
                downscale: int | None = None) -> dict[str, object]:
    """Board position errors on tests/renderer.py's frames (see the module docstring)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the renderer lives with the tests
    from tests.renderer import Board, Camera, Look, render

    cfg = config_mod.load(environ={})
    boards = {b.name: b for p in cfg.description.panels for b in p.boards}
    cases: list[tuple[str, str, str, float, Look]] = []
    for z in (0.3, 0.45, 0.6):
        cases.append((f"gripper 4x4 at {z} m", "gripper", "tip_4x4", z, Look()))
    for sigma in (0.5, 1.0, 1.5):
        cases.append((f"gripper 4x4 at 0.45 m, blur {sigma} px", "gripper", "tip_4x4", 0.45, Look(blur_sigma_px=sigma)))
    cases.append(("gripper 4x4 at 0.45 m, gradient 40 %", "gripper", "tip_4x4", 0.45, Look(gradient=0.4)))
    cases.append(("gripper 4x4 at 0.45 m, motion 2 px", "gripper", "tip_4x4", 0.45, Look(motion_px=2.0, motion_deg=30)))
    for name in ("tip_4x4", "tip_3x8"):
        for z in (2.5, 3.2):
            cases.append((f"overhead {name} at {z} m", "overhead", name, z, Look()))
    out: dict[str, object] = {"renderer": "tests/renderer.py (OpenCV GridBoard.generateImage, 28 px/mm)",
                              "frames": frames, "opencv": cv2.__version__, "corner_refinement": refine,
                              "apriltag_quad_decimate": decimate,
                              "detect_downscale": "the cameras' defaults" if downscale is None else downscale}
    reduce = {} if downscale is None else {"detect_downscale": downscale, "detect_downscale_by_camera": {}}
    table = {}
    for label, cam_name, board_name, z, look in cases:
        spec, cam = boards[board_name], cfg.cell().camera(cam_name)
        camera = Camera(cam.width, cam.height, np.asarray(cam.K(), float), np.asarray(cam.distortion, float))
        board = Board(spec.cols, spec.rows, spec.marker_length, spec.gap, spec.first_id)
        settings = VisionConfig(corner_refinement=refine, corner_refinement_by_camera={},  # type: ignore[arg-type]
                                apriltag_quad_decimate=decimate, **reduce)
        detector = BoardDetector([spec], CameraCalibration.nominal(cam), settings)
        T = PoseSpec(xyz=[-0.05, -0.04, z] if cam_name == "gripper" else [0.3, -0.2, z],
                     rpy_deg=[4.0, -3.0, 12.0] if cam_name == "gripper" else [2.0, -1.0, 30.0]).matrix()
        errors, missed, walls, m2, markers = [], 0, [], [], []
        for seed in range(frames):
            image = render(camera, [(board, T)], look, np.random.default_rng(seed))
            t0 = time.perf_counter()
            found = detector.detect(image).poses.get(board_name)
            walls.append(time.perf_counter() - t0)
            if found is None:
                missed += 1
                continue
            markers.append(found.markers)
            errors.append((found.T_camera_board[:3, 3] - T[:3, 3]) * 1e3)
            xi = _xi(found.T_camera_board, T)
            m2.append((float(xi[:3] @ np.linalg.solve(found.covariance[:3, :3], xi[:3])),
                       float(xi @ np.linalg.solve(found.covariance, xi))))
        e = np.asarray(errors).reshape(-1, 3)
        lateral = np.linalg.norm(e[:, :2], axis=1) if len(e) else np.zeros(0)
        table[label] = {
            "found": len(e), "missed": missed, "markers": [min(markers), max(markers)] if markers else None,
            "lateral_mm": {"median": round(float(np.median(lateral)), 4), "max": round(float(lateral.max()), 4)}
            if len(e) else None,
            "depth_mm": {"median": round(float(np.median(e[:, 2])), 4),
                         "max_abs": round(float(np.abs(e[:, 2]).max()), 4)}
            if len(e) else None,
            "depth_bias_ppm": round(1e3 * float(np.median(e[:, 2])) / z) if len(e) else None,
            # of the true error against the reported covariance, mean: 3 (position) and 6 (pose) if honest
            "mahalanobis2_position": round(float(np.mean([m[0] for m in m2])), 2) if m2 else None,
            "mahalanobis2_pose": round(float(np.mean([m[1] for m in m2])), 2) if m2 else None,
            "detect_ms_median": round(1e3 * float(np.median(walls)), 1),  # one core, the whole frame
        }
    out["cases"] = table
    out["goal_depth_bias_ppm"] = 50
    out["pbvs_pair"] = pbvs_pair(frames, refine, reduce)
    return out


def blur_sweep(frames: int, refinements: list[str]) -> dict[str, object]:
    """The board cases over blur σ 0.5-1.5 px per refinement (see the module docstring), ``frames`` seeds each."""
    r = _renderer()
    cfg = config_mod.load(environ={})
    boards = {b.name: b for p in cfg.description.panels for b in p.boards}
    cases = [("gripper", "tip_4x4", z) for z in (0.3, 0.45, 0.6)]
    cases += [("overhead", name, z) for name in ("tip_4x4", "tip_3x8") for z in (2.5, 3.2)]
    out: dict[str, object] = {"renderer": "tests/renderer.py, Look(blur_sigma_px=...) (15 % vignetting, noise 2)",
                              "frames": frames, "opencv": cv2.__version__, "refinements": refinements}
    table: dict[str, object] = {}
    cv2.setNumThreads(1)
    for cam_name, board_name, z in cases:
        spec, cam = boards[board_name], cfg.cell().camera(cam_name)
        camera = r.Camera(cam.width, cam.height,  # type: ignore[attr-defined]
                          np.asarray(cam.K(), float), np.asarray(cam.distortion, float))
        board = r.Board(spec.cols, spec.rows, spec.marker_length, spec.gap, spec.first_id)  # type: ignore[attr-defined]
        T = PoseSpec(xyz=[-0.05, -0.04, z] if cam_name == "gripper" else [0.3, -0.2, z],
                     rpy_deg=[4.0, -3.0, 12.0] if cam_name == "gripper" else [2.0, -1.0, 30.0]).matrix()
        light = r.scene(camera, [(board, T)])  # type: ignore[attr-defined]
        for sigma in (0.5, 0.7, 1.0, 1.5):
            images = [r.expose(light, camera, r.Look(blur_sigma_px=sigma),  # type: ignore[attr-defined]
                               np.random.default_rng(seed)) for seed in range(frames)]
            for refine in refinements:
                settings = msgspec.structs.replace(cfg.vision, corner_refinement_by_camera={cam_name: refine})
                detector = BoardDetector([spec], CameraCalibration.nominal(cam), settings)
                errors, m2, walls = [], [], []
                for image in images:
                    t0 = time.perf_counter()
                    found = detector.detect(image).poses.get(board_name)
                    walls.append(time.perf_counter() - t0)
                    if found is not None:
                        xi = _xi(found.T_camera_board, T)
                        errors.append(xi[:3] * 1e3)
                        m2.append(float(xi[:3] @ np.linalg.solve(found.covariance[:3, :3], xi[:3])))
                e = np.asarray(errors).reshape(-1, 3)
                table[f"{cam_name} {board_name} at {z} m, blur {sigma} px, {refine}"] = {
                    "found": len(e),
                    "depth_bias_ppm": round(1e3 * float(np.median(e[:, 2])) / z) if len(e) else None,
                    "lateral_mm_median": round(float(np.median(np.hypot(e[:, 0], e[:, 1]))), 4) if len(e) else None,
                    "mahalanobis2_position": round(float(np.mean(m2)), 2) if m2 else None,
                    "edge_fallbacks": dict(detector.edge_fallbacks),
                    "detect_ms_median": round(1e3 * float(np.median(walls)), 1),  # one core; indicative only
                }
    cv2.setNumThreads(-1)
    out["cases"] = table
    out["goals"] = {"depth_bias_ppm": 50, "mahalanobis2_position_mean": [2, 5]}
    return out


def _pair_scene() -> tuple[Any, Any, Any, list[tuple[BoardSpec, np.ndarray]], Any]:
    """The gripper's PBVS pair at 0.5 m on tests/renderer.py: (renderer, camera spec, its renderer camera, the placed
    boards, the scene's light)."""
    r = _renderer()
    cfg = config_mod.load(environ={})
    cam_name, placed = aspect_scenes(cfg)["gripper, PBVS pair at 0.5 m"]
    cam = cfg.cell().camera(cam_name)
    camera = r.Camera(cam.width, cam.height,  # type: ignore[attr-defined]
                      np.asarray(cam.K(), float), np.asarray(cam.distortion, float))
    drawn = [(r.Board(b.cols, b.rows, b.marker_length, b.gap, b.first_id), T)  # type: ignore[attr-defined]
             for b, T in placed]
    return r, cam, camera, placed, r.scene(camera, drawn)  # type: ignore[attr-defined]


def pbvs_pair(frames: int, refine: str, reduce: dict[str, Any] | None = None) -> dict[str, object]:
    """The gripper's PBVS pair (aspect_scenes) on tests/renderer.py's frames at blur σ 0.5-1.5 px: the held board's
    pose in the reference board's frame against the truth, in its plane (x, y) [mm], about its normal [deg] and along
    it [mm] (issue 17, item 4: ≤ 0.05 mm, ≤ 0.02°, ≤ 0.1 mm), median and max over ``frames`` seeds."""
    r, cam, camera, placed, light = _pair_scene()
    settings = VisionConfig(corner_refinement=refine, corner_refinement_by_camera={},  # type: ignore[arg-type]
                            **(reduce or {}))
    (moving, T_cam_moving), (reference, T_cam_ref) = placed
    truth = inverse(T_cam_ref) @ T_cam_moving
    out: dict[str, object] = {}
    for sigma in (0.5, 1.0, 1.5):
        detector = BoardDetector([b for b, _ in placed], CameraCalibration.nominal(cam), settings)
        rows, markers = [], []
        for seed in range(frames):
            image = r.expose(light, camera, r.Look(blur_sigma_px=sigma),  # type: ignore[attr-defined]
                             np.random.default_rng(seed))
            found = detector.detect(image).poses
            markers.append(sum(bp.markers for bp in found.values()))
            rel = inverse(found[reference.name].T_camera_board) @ found[moving.name].T_camera_board
            e = (rel[:3, 3] - truth[:3, 3]) * 1e3
            about_normal = np.degrees(pose.rotation_vector(rel[:3, :3] @ truth[:3, :3].T)[2])
            rows.append((float(np.hypot(e[0], e[1])), float(about_normal), float(e[2])))
        a = np.asarray(rows)
        out[f"blur {sigma} px"] = {
            name: {"median": round(float(np.median(a[:, i])), 4), "max_abs": round(float(np.abs(a[:, i]).max()), 4)}
            for i, name in enumerate(("in_plane_mm", "about_normal_deg", "depth_mm"))
        } | {"edge_fallbacks": dict(detector.edge_fallbacks), "markers": [min(markers), max(markers)]}
    out["goal"] = {"in_plane_mm": 0.05, "about_normal_deg": 0.02, "depth_mm": 0.1}
    return out


REDUCTIONS = {"full": 1, "half": 2, "third": 3, "quarter": 4}  # --times' suffixes: vision.detect_downscale


def timed_settings(name: str) -> VisionConfig:
    """The settings --times names: "<refinement>[+<reduction>]" ("edges", "edges+half"); without one, full
    resolution."""
    refinement, _, reduction = name.partition("+")
    return VisionConfig(corner_refinement=refinement, corner_refinement_by_camera={},  # type: ignore[arg-type]
                        detect_downscale=REDUCTIONS[reduction or "full"], detect_downscale_by_camera={})


def detect_times(frames: int, refinements: list[str]) -> dict[str, object]:
    """BoardDetector.detect [ms] on the PBVS pair's frame (2448 x 2048), one core, the methods (``timed_settings``)
    taken in turn on each frame so that the machine's load falls on all alike: median and minimum, and the markers
    each found (summed over the frames)."""
    r, cam, camera, placed, light = _pair_scene()
    detectors = {name: BoardDetector([b for b, _ in placed], CameraCalibration.nominal(cam), timed_settings(name))
                 for name in refinements}
    markers: dict[str, int] = dict.fromkeys(refinements, 0)
    times: dict[str, list[float]] = {name: [] for name in refinements}
    cv2.setNumThreads(1)
    for seed in range(frames):
        image = r.expose(light, camera, r.Look(), np.random.default_rng(seed))  # type: ignore[attr-defined]
        for name, detector in detectors.items():
            t0 = time.perf_counter()
            markers[name] += detector.detect(image).markers
            times[name].append(1e3 * (time.perf_counter() - t0))
    cv2.setNumThreads(-1)
    return {name: {"median_ms": round(float(np.median(t)), 1), "min_ms": round(float(np.min(t)), 1),
                   "markers": markers[name]} for name, t in times.items()}


OCCLUDERS = {"grey": {"grey": 128.0}, "black": {"grey": 20.0}, "white": {"grey": 230.0},
             "checker": {"grey": 128.0, "checker_mm": 4.0, "contrast": 100.0}}  # --occlusion's faces


def _occluder(r: Any, where: str, share: float, face: str) -> Any:
    """tests/renderer.py's Occluder: ``where`` "edge" (from the board's left, its margin too) or "middle" (a band
    across its middle, along its rows' direction), hiding ``share`` of the board, of ``face`` (OCCLUDERS)."""
    shape = r.Occluder.edge_on(share) if where == "edge" else r.Occluder.across(share)
    return r.Occluder(shape.box, **OCCLUDERS[face])


def sliver(spec: BoardSpec, mm: float = 1.0) -> float:
    """The share of the board an occluder at its edge hides when its edge lies ``mm`` into the second column's
    markers (their contours then follow the occluder's edge, a few pixels off the markers')."""
    width = spec.cols * spec.marker_length + (spec.cols - 1) * spec.gap
    return (spec.marker_length + spec.gap + 1e-3 * mm) / width


def occlusion(frames: int, shares: tuple[float, ...] = (0.1, 0.3, 0.5)) -> dict[str, object]:
    """Issue 17: a board partly hidden (tests/renderer.py's Occluder) is measured within 2x the goals or rejected with a
    reason, never a silently wrong pose. The gripper's PBVS pair (its default settings), either board hidden, and the
    overhead's 3x8 at 3.2 m alone; per case over ``frames`` seeds: frames measured within 2x, outside it (silently
    wrong), rejected (and why), the markers used, the worst errors. Goals x2 for the pair: 0.1 mm in plane, 0.04°
    about the normal, 0.2 mm in depth; for the overhead board, whose single frame tells its range to ~0.4 mm (1 σ,
    120 ppm) unhidden: per frame the larger of 2x the unhidden board's worst error across and along the line of
    sight over the same seeds (along it at least 100 ppm of range) and 3 of the σ it reports."""
    r = _renderer()
    cfg = config_mod.load(environ={})
    out: dict[str, object] = {"renderer": "tests/renderer.py, Look() (blur 0.7 px, 15 % vignetting, noise 2)",
                              "frames": frames, "opencv": cv2.__version__, "faces": OCCLUDERS}
    pair_goal = np.array([0.1, 0.04, 0.2])
    cam_name, placed = aspect_scenes(cfg)["gripper, PBVS pair at 0.5 m"]
    cam = cfg.cell().camera(cam_name)
    camera = r.Camera(cam.width, cam.height, np.asarray(cam.K(), float), np.asarray(cam.distortion, float))
    (moving, T_cam_moving), (reference, T_cam_ref) = placed
    truth = inverse(T_cam_ref) @ T_cam_moving
    cases: dict[str, object] = {}

    def summary(rows: list[np.ndarray | str], markers: list[int], bound: np.ndarray) -> dict[str, object]:
        errors = np.array([x for x in rows if not isinstance(x, str)]).reshape(-1, len(bound))
        within = int(np.sum(np.all(np.abs(errors) <= bound, axis=1)))
        return {"within_2x": within, "silently_wrong": len(errors) - within,
                "rejected": dict(Counter(x for x in rows if isinstance(x, str))),
                "markers": [min(markers), max(markers)] if markers else None,
                "worst": [round(float(v), 4) for v in np.abs(errors).max(axis=0)] if len(errors) else None}

    for hidden in (moving, reference):
        for where, share in [(w, x) for w in ("edge", "middle") for x in shares] + [("sliver", sliver(hidden))]:
            for face in OCCLUDERS:
                occ = _occluder(r, "edge" if where == "sliver" else where, share, face)
                drawn = [(r.Board(b.cols, b.rows, b.marker_length, b.gap, b.first_id,
                                  occluders=(occ,) if b is hidden else ()), T) for b, T in placed]
                light = r.scene(camera, drawn)
                detector = BoardDetector([b for b, _ in placed], CameraCalibration.nominal(cam), cfg.vision)
                rows: list[np.ndarray | str] = []
                markers = []
                for seed in range(frames):
                    det = detector.detect(r.expose(light, camera, r.Look(), np.random.default_rng(seed)))
                    rel = pbvs.relative(det, moving.name, reference.name)
                    if isinstance(rel, str):
                        rows.append(rel)
                        continue
                    markers.append(det.poses[hidden.name].markers)
                    e = (rel[:3, 3] - truth[:3, 3]) * 1e3
                    about = np.degrees(pose.rotation_vector(rel[:3, :3] @ truth[:3, :3].T)[2])
                    rows.append(np.array([np.hypot(e[0], e[1]), about, e[2]]))
                cases[f"gripper pair, {hidden.name} {share:.0%} hidden at its {where}, {face}"] = summary(
                    rows, markers, pair_goal)
    out["gripper_pair"] = {"goal_2x": {"in_plane_mm": 0.1, "about_normal_deg": 0.04, "depth_mm": 0.2},
                           "cases": cases}

    spec = next(b for p in cfg.description.panels for b in p.boards if b.name == "tip_3x8")
    cam = cfg.cell().camera("overhead")
    camera = r.Camera(cam.width, cam.height, np.asarray(cam.K(), float), np.asarray(cam.distortion, float))
    z = 3.2
    T = PoseSpec(xyz=[0.3, -0.2, z], rpy_deg=[2.0, -1.0, 30.0]).matrix()

    def overhead_rows(occluders: tuple[Any, ...]) -> tuple[list[np.ndarray | str], list[int]]:
        board = r.Board(spec.cols, spec.rows, spec.marker_length, spec.gap, spec.first_id, occluders=occluders)
        light = r.scene(camera, [(board, T)])
        detector = BoardDetector([spec], CameraCalibration.nominal(cam), cfg.vision)
        rows: list[np.ndarray | str] = []
        markers = []
        for seed in range(frames):
            det = detector.detect(r.expose(light, camera, r.Look(), np.random.default_rng(seed)))
            bp = det.poses.get(spec.name)
            if bp is None:
                rows.append(det.rejected.get(spec.name) or det.rejected.get("frame") or "not seen")
                continue
            markers.append(bp.markers)
            e = (bp.T_camera_board[:3, 3] - T[:3, 3]) * 1e3
            # its reported σ across (the larger) and along the line of sight [mm]
            sigma = 1e3 * np.sqrt([max(bp.covariance[0, 0], bp.covariance[1, 1]), bp.covariance[2, 2]])
            rows.append(np.r_[np.hypot(e[0], e[1]), e[2], sigma])
        return rows, markers

    def judged(rows: list[np.ndarray | str], markers: list[int], floor: np.ndarray) -> dict[str, object]:
        """``summary`` with each frame's bound the larger of ``floor`` and 3 of its reported σ."""
        bounded = [x if isinstance(x, str) else np.abs(x[:2]) / np.maximum(floor, 3 * x[2:]) for x in rows]
        out = summary(bounded, markers, np.ones(2))
        errors = [x for x in rows if not isinstance(x, str)]
        out["worst"] = [round(float(v), 4) for v in np.abs(np.array(errors)[:, :2]).max(axis=0)] if errors else None
        out["sigma"] = [round(float(v), 4) for v in np.array(errors)[:, 2:].max(axis=0)] if errors else None
        return out

    clear, clear_markers = overhead_rows(())
    floor = 2 * np.abs(np.array(clear))[:, :2].max(axis=0)
    floor[1] = max(floor[1], 100e-6 * z * 1e3)
    cases = {"unhidden": judged(clear, clear_markers, floor)}
    for where, share in [(w, x) for w in ("edge", "middle") for x in shares] + [("sliver", sliver(spec))]:
        for face in OCCLUDERS:
            cases[f"overhead tip_3x8 at {z} m, {share:.0%} hidden at its {where}, {face}"] = judged(
                *overhead_rows((_occluder(r, "edge" if where == "sliver" else where, share, face),)), floor)
    out["overhead_board"] = {
        "bound": "per frame, across and along the line of sight: the larger of 2x the unhidden board's worst error "
                 "(along it at least 100 ppm of range) and 3 of its reported σ",
        "bound_2x_mm": [round(float(v), 4) for v in floor], "cases": cases}
    return out


def _renderer() -> object:
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the renderer lives with the tests
    import tests.renderer

    return tests.renderer


def aspect_scenes(cfg: config_mod.CellConfig) -> dict[str, tuple[str, list[tuple[BoardSpec, np.ndarray]]]]:
    """The aspect cases: (camera, [(board, T_camera_board)]) by label, the cell's own layouts.

    - gripper, PBVS pair: the held panel's 4x4 at 0.5 m and the nest's reference board 5 cm lower, 0.25 m beside it
      (as ``gripper_accuracy``);
    - overhead, localise: a tip panel on the pick-up nest (its 4x4 and 3x8, 1.8 m apart, at 3.2 m).
    """
    d = cfg.description
    panel = d.panels[0]
    nest_b = next(n for n in d.nests if n.name == "assembly_b")
    gripper_pair = [(panel.boards[0], PoseSpec(xyz=[-0.2, -0.05, 0.5], rpy_deg=[0.0, 0.0, 10.0]).matrix()),
                    (nest_b.boards[0], PoseSpec(xyz=[0.05, -0.02, 0.55], rpy_deg=[1.0, -1.0, 5.0]).matrix())]
    overhead = cfg.cell().camera("overhead")
    pickup = next(n for n in d.nests if n.kind == "pickup")
    T_camera_panel = inverse(overhead.T_mount_camera.matrix()) @ pickup.T_world_nest.matrix() @ PoseSpec(
        xyz=[0.01, -0.02, 0.0], rpy_deg=[0.5, -0.3, 2.0]).matrix()  # a panel laid a little off the nest's centre
    on_nest = [(b, T_camera_panel @ b.T_carrier_board.matrix()) for b in panel.boards]
    return {"gripper, PBVS pair at 0.5 m": ("gripper", gripper_pair),
            "overhead, tip panel at 3.2 m": ("overhead", on_nest)}


def _xi(T: np.ndarray, T_true: np.ndarray) -> np.ndarray:
    """The error ξ = (δp [m], δθ [rad]) of T against T_true in pose.py's convention (the covariance's)."""
    return np.r_[T[:3, 3] - T_true[:3, 3], pose.rotation_vector(T[:3, :3] @ T_true[:3, :3].T)]


def aspect(frames: int, settings: VisionConfig | None = None) -> dict[str, object]:
    """The aspect refinement (issue 17, item 3), per camera, on tests/renderer.py's frames.

    One scene per camera, ``frames`` noise seeds; the calibration as told is the cell's, the true camera is either that
    one (exact) or one whose fy/fx is 0.1 % higher (fx·fy kept). Two detectors with the camera's default corner
    refinement, one with ``refine_aspect`` and one without, see the same frames. Per case: the running fy/fx estimate
    (ppm from the truth), each board's position error across (x, y) and along (z) the line of sight with and without,
    the PBVS pair's relative error across the line of sight, and the Mahalanobis² of the board's true error against
    its reported covariance: of the position (3 dof, mean 3 if honest) and of the whole ξ (6 dof, mean 6).
    """
    r = _renderer()
    cfg = config_mod.load(environ={})
    base = settings or cfg.vision
    out: dict[str, object] = {"renderer": "tests/renderer.py, Look() (blur 0.7 px, 15 % vignetting, noise 2)",
                              "frames": frames, "opencv": cv2.__version__}
    cases = {}
    for label, (cam_name, placed) in aspect_scenes(cfg).items():
        cam = cfg.cell().camera(cam_name)
        drawn = [(r.Board(b.cols, b.rows, b.marker_length, b.gap, b.first_id), T)  # type: ignore[attr-defined]
                 for b, T in placed]
        calib = CameraCalibration.nominal(cam)
        specs = [b for b, _ in placed]
        for true_ppm in (0, 1000):
            K = np.asarray(cam.K(), float)
            K[0, 0] /= np.sqrt(1.0 + 1e-6 * true_ppm)
            K[1, 1] *= np.sqrt(1.0 + 1e-6 * true_ppm)
            camera = r.Camera(cam.width, cam.height, K, np.asarray(cam.distortion, float))  # type: ignore[attr-defined]
            light = r.scene(camera, drawn)  # type: ignore[attr-defined]
            detectors = {on: BoardDetector(specs, calib, msgspec.structs.replace(
                base, refine_aspect=on, refine_aspect_by_camera={})) for on in (False, True)}
            default = BoardDetector(specs, calib, base).refine_aspect
            rows: dict[bool, dict[str, list[float]]] = {on: {} for on in (False, True)}
            estimates = []
            for seed in range(frames):
                image = r.expose(light, camera, r.Look(), np.random.default_rng(seed))  # type: ignore[attr-defined]
                for on, detector in detectors.items():
                    found = detector.detect(image).poses
                    row = rows[on]
                    for b, T in placed:
                        bp = found.get(b.name)
                        if bp is None:
                            row.setdefault(f"{b.name} missed", []).append(1.0)
                            continue
                        xi = _xi(bp.T_camera_board, T)
                        row.setdefault(f"{b.name} lateral_mm", []).append(1e3 * float(np.hypot(*xi[:2])))
                        row.setdefault(f"{b.name} depth_mm", []).append(1e3 * float(xi[2]))
                        m3 = float(xi[:3] @ np.linalg.solve(bp.covariance[:3, :3], xi[:3]))
                        row.setdefault("mahalanobis2_position", []).append(m3)
                        row.setdefault("mahalanobis2_pose", []).append(float(xi @ np.linalg.solve(bp.covariance, xi)))
                    (a, Ta), (b2, Tb) = placed[0], placed[1]
                    if a.name in found and b2.name in found:
                        rel = inverse(found[b2.name].T_camera_board) @ found[a.name].T_camera_board
                        e = (rel[:3, 3] - (inverse(Tb) @ Ta)[:3, 3]) * 1e3
                        row.setdefault("pair lateral_mm", []).append(float(np.hypot(e[0], e[1])))
                estimates.append(detectors[True].aspect)
            ppm = (np.asarray(estimates) - 1.0) * 1e6 - true_ppm

            def summary(values: list[float]) -> dict[str, float]:
                v = np.asarray(values)
                return {"median": round(float(np.median(v)), 4), "mean": round(float(np.mean(v)), 4),
                        "max_abs": round(float(np.max(np.abs(v))), 4)}

            cases[f"{label}, true fy/fx {true_ppm:+d} ppm"] = {
                "camera": cam_name,
                "corner_refinement": detectors[True].refinement,
                "refine_aspect_by_default": default,
                "aspect_error_ppm": {"last": round(float(ppm[-1])), "max_abs": round(float(np.max(np.abs(ppm)))),
                                     "per_frame": [round(float(x)) for x in ppm]},
                "refine_aspect_off": {k: summary(v) for k, v in sorted(rows[False].items())},
                "refine_aspect_on": {k: summary(v) for k, v in sorted(rows[True].items())},
            }
    out["cases"] = cases
    out["goals"] = {"aspect_ppm_exact_calibration": 50, "mahalanobis2_position_mean": [2, 5],
                    "on_never_worse_than_off": True}
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--independent", action="store_true", help="the issue-17 table on tests/renderer.py's frames")
    parser.add_argument("--aspect", action="store_true",
                        help="the aspect refinement on an exact calibration (issue 17)")
    parser.add_argument("--refine", choices=["subpix", "apriltag", "apriltag_roi", "edges"], default="subpix",
                        help="with --independent: vision.corner_refinement")
    parser.add_argument("--occlusion", action="store_true",
                        help="boards partly hidden (issue 17): measured or rejected")
    parser.add_argument("--times", type=str, default="",
                        help="comma-separated refinements: detect times on the PBVS pair's frame, in turn")
    parser.add_argument("--blur", type=str, default="",
                        help="comma-separated refinements: the board cases over blur 0.5-1.5 px, each")
    parser.add_argument("--downscale", type=int, default=None,
                        help="with --independent: vision.detect_downscale for every camera (default: each camera's)")
    parser.add_argument("--decimate", type=float, default=0.0, help="with --refine apriltag: "
                                                                    "vision.apriltag_quad_decimate")
    args = parser.parse_args()
    if args.blur:
        result = blur_sweep(args.frames, args.blur.split(","))
    elif args.times:
        result = detect_times(args.frames, args.times.split(","))
    elif args.occlusion:
        result = occlusion(args.frames)
    elif args.aspect:
        result = aspect(args.frames)
    elif args.independent:
        result = independent(args.frames, args.refine, args.decimate, args.downscale)
    else:
        result = main(args.frames)
    print(json.dumps(result, indent=2))
