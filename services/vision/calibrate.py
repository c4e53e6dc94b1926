"""Calibrate the cell's cameras and write ``config/calibration/<camera>.json`` (or ``--out DIR``).

    python -m services.vision.calibrate nominal [--camera NAME ...]
        write each camera's file from the cell description (the nominal values)
    python -m services.vision.calibrate intrinsics --camera gripper TARGET IMAGE...
        fx, fy, cx, cy and the distortion from images of a target (keeps the mounting)
    python -m services.vision.calibrate extrinsics --camera overhead --T-world-target "x y z roll pitch yaw" TARGET
    IMAGE...
        a world camera's mounting from a target at a known pose (translation [m], roll-pitch-yaw [deg], as cell.toml)
    python -m services.vision.calibrate hand-eye --camera gripper --poses poses.json TARGET
        a tool camera's mounting from images of a fixed target at several robot poses; poses.json is a list of
        {"image": "path", "T_world_tool": [[4x4]]} or {"image": "path", "joints_deg": [6 values]}

TARGET is ``--target grid|charuco|checkerboard --cols C --rows R --square S`` with, for grid, ``--gap G`` (and
``--square`` the marker side) and for charuco ``--marker M``; ``--dictionary``, ``--first-id`` as the boards of
the cell; or ``--board NAME`` for a board of the cell description. Each step prints its RMS reprojection error
and stores it in the file under ``reprojection_error_px``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

from services.common import config as config_mod
from services.common.cell import BoardSpec, CameraSpec, Cell, PoseSpec
from services.vision import calibration, calibration_file
from services.vision.errors import VisionError


def _target(args: argparse.Namespace, cell: Cell) -> calibration.Target:
    if args.board:
        boards = {b.name: b for p in cell.description.panels for b in p.boards} | {
            b.name: b for n in cell.description.nests for b in n.boards
        }
        if args.board not in boards:
            raise VisionError(f"no board {args.board!r} in the cell description; known: {sorted(boards)}")
        return calibration.grid_target(boards[args.board])
    if args.target == "grid":
        spec = BoardSpec(
            name="target",
            dictionary=args.dictionary,
            cols=args.cols,
            rows=args.rows,
            marker_length=args.square,
            gap=args.gap,
            first_id=args.first_id,
        )
        return calibration.grid_target(spec)
    if args.target == "charuco":
        return calibration.charuco_target(args.cols, args.rows, args.square, args.marker, args.dictionary)
    return calibration.checkerboard_target(args.cols, args.rows, args.square)


def _read(path: str) -> np.ndarray:
    image = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise VisionError(f"cannot read image {path}")
    return image


def _current(directory: Path, spec: CameraSpec) -> calibration_file.CameraCalibration:
    return calibration_file.load_or_nominal(directory, spec)[0]


def run(args: argparse.Namespace) -> dict[str, object]:
    cfg = config_mod.load()
    cell = cfg.cell()
    directory = Path(args.out) if args.out else cfg.vision.path("calibration_dir")
    if args.command == "nominal":
        names = args.camera or [c.name for c in cfg.description.cameras]
        written = [
            str(calibration_file.save(calibration_file.CameraCalibration.nominal(cell.camera(n)),
                                      directory)) for n in names
        ]
        return {"written": written}
    spec = cell.camera(args.camera)
    calib = _current(directory, spec)
    target = _target(args, cell)
    if args.command == "hand-eye":
        entries = json.loads(Path(args.poses).read_text())
        images = [_read(e["image"]) for e in entries]
        robot = [
            np.asarray(e["T_world_tool"]) if "T_world_tool" in e
            else cell.kinematics.fk(np.radians(e["joints_deg"]), "tool")
            for e in entries
        ]
    else:
        images = [_read(p) for p in args.images]
    views, used = calibration.collect(target, images)
    figures: dict[str, object] = {"camera": spec.name, "images": len(images), "views": len(views)}
    if args.command == "intrinsics":
        size = (images[0].shape[1], images[0].shape[0])
        result = calibration.calibrate_intrinsics(views, size, K_guess=calib.K)
        calib = calib.replace(
            width=size[0],
            height=size[1],
            fx=float(result.K[0, 0]),
            fy=float(result.K[1, 1]),
            cx=float(result.K[0, 2]),
            cy=float(result.K[1, 2]),
            distortion=result.distortion.tolist(),
            reprojection_error_px=calib.reprojection_error_px | {"intrinsics": result.rms_px},
            views=calib.views | {"intrinsics": len(views)},
            source="calibrate intrinsics",
        )
        figures["rms_px"] = result.rms_px
    elif args.command == "extrinsics":
        values = [float(v) for v in args.T_world_target.replace(",", " ").split()]
        T_world_target = PoseSpec(xyz=values[:3], rpy_deg=values[3:]).matrix()
        T, rms = calibration.calibrate_extrinsics(views, calib.K, calib.dist, T_world_target)
        calib = calib.replace(
            T_mount_camera=T.tolist(),
            reprojection_error_px=calib.reprojection_error_px | {"extrinsics": rms},
            views=calib.views | {"extrinsics": len(views)},
            source=f"{calib.source}; calibrate extrinsics",
        )
        figures["rms_px"] = rms
    else:
        he = calibration.calibrate_hand_eye(views, [robot[i] for i in used], calib.K, calib.dist)
        calib = calib.replace(
            T_mount_camera=he.T_tool_camera.tolist(),
            reprojection_error_px=calib.reprojection_error_px | {"hand_eye": he.rms_px},
            views=calib.views | {"hand_eye": len(views)},
            source=f"{calib.source}; calibrate hand-eye",
        )
        figures |= {"rms_px": he.rms_px, "spread_mm": he.spread_m * 1e3, "spread_deg": float(np.degrees(he.spread_rad))}
    figures["written"] = str(calibration_file.save(calib, directory))
    return figures


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m services.vision.calibrate", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out",
                   help="folder of the calibration files (default: vision.calibration_dir of the configuration)")
    sub = p.add_subparsers(dest="command", required=True)
    nominal = sub.add_parser("nominal", help="write the files from the cell description")
    nominal.add_argument("--camera", action="append", help="camera name (repeat; default: all)")
    for name in ("intrinsics", "extrinsics", "hand-eye"):
        s = sub.add_parser(name)
        s.add_argument("--camera", required=True)
        s.add_argument("--board", help="a board of the cell description as the target")
        s.add_argument("--target", choices=["grid", "charuco", "checkerboard"], default="grid")
        s.add_argument("--cols", type=int, default=4)
        s.add_argument("--rows", type=int, default=4)
        s.add_argument("--square", type=float, default=0.04, help="marker side (grid) or square side [m]")
        s.add_argument("--marker", type=float, default=0.03, help="charuco marker side [m]")
        s.add_argument("--gap", type=float, default=0.0075, help="grid gap between markers [m]")
        s.add_argument("--first-id", type=int, default=0)
        s.add_argument("--dictionary", default="DICT_ARUCO_ORIGINAL")
        if name == "extrinsics":
            s.add_argument("--T-world-target", required=True, help='"x y z roll pitch yaw" [m, deg]')
        if name == "hand-eye":
            s.add_argument("--poses", required=True, help="JSON list of {image, T_world_tool | joints_deg}")
        else:
            s.add_argument("images", nargs="+")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        print(json.dumps(run(args), indent=2))
    except (VisionError, config_mod.ConfigError, OSError, KeyError, ValueError) as exc:
        print(f"calibrate: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
