"""Cost of the simulated camera frames (services/sim_robot/cameras.py), as one JSON document on stdout.

What it measures
- Wall time and CPU time (all threads: OpenCV runs remap and blur in parallel) of ``render`` per frame [ms]
  (median, p90, max) for the two cameras of the cell file:
  the overhead camera (5472 x 3648, with the reference distortion) looking down at a "tip" panel on the
  pick-up nest (the panel's two boards on it) and a nest board beside it; the gripper camera
  (2448 x 2048) 0.5 m above a gripped panel's 4x4 board and a nest board 0.3 m lower, the panel's edge
  across the view. The first frame of each camera (the undistortion maps, the textures) is timed apart.
- The CPU share that implies at the cameras' rates (overhead 2 Hz, gripper 10 Hz) [cores]: median CPU time
  x rate, whether the overhead camera fits in half a core at 2 Hz, and
  whether all the boards are detected in the last frame (cv2.aruco, subpixel corners).
- Both cameras rendered at their rates for ``--seconds`` in one thread (as the simulator's camera process
  does), beside a 250 Hz ticker thread standing for an EGM-like loop sharing the process: the measured
  CPU share [cores] (process time / wall time, the ticker's own included), the frames per second
  reached, and how late the ticker woke [ms] (median, p99, max, the share of wake-ups over 1 ms late [%]; and
  idle, without the cameras): what the render leaves of the GIL and of the two cores. Other load on the
  machine shows in the lateness too: compare with the idle figures, and repeat.

In OpenCV's board frame the print faces −z: the cell file's panel boards already face up (T_carrier_board
turned 180° about y); the nest boards made up here are turned to face the cameras.

``--threads 1`` renders as the simulator's camera process does (services/sim_robot/camera_process.py).

    .venv/bin/python bench/render_cost.py [--frames 20] [--seconds 10] [--threads 1]
"""

from __future__ import annotations

import argparse
import json
import threading
import time

import cv2
import numpy as np

from services.common import config as config_mod
from services.common.boards import board_object
from services.common.cell import BoardSpec, CellDescription
from services.sim_robot.cameras import Board, CameraModel, render

FACE_UP = np.diag([-1.0, 1.0, -1.0, 1.0])  # 180° about y: the print faces the carrier's +z
RATES_HZ = {"overhead": 2.0, "gripper": 10.0}
TICK_S = 0.004  # the EGM loop's period


def _offset(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _panel_corners(T_world_panel: np.ndarray, size: list[float]) -> np.ndarray:
    hx, hy = size[0] / 2, size[1] / 2
    corners = np.array([[-hx, -hy, 0.0, 1.0], [hx, -hy, 0.0, 1.0], [hx, hy, 0.0, 1.0], [-hx, hy, 0.0, 1.0]])
    return (T_world_panel @ corners.T).T[:, :3]


def overhead_scene(description: CellDescription) -> tuple[np.ndarray, list[Board], list[np.ndarray]]:
    """T_camera_world, boards and occluders: a tip panel on the pick-up nest, a nest board beside it."""
    camera = next(c for c in description.cameras if c.name == "overhead")
    panel = next(p for p in description.panels if p.name == "tip")
    T_world_nest = next(n for n in description.nests if n.name == "pickup").T_world_nest.matrix()
    T_world_panel = T_world_nest @ _offset(0.02, -0.03, panel.thickness / 2)
    boards = [(b, T_world_panel @ b.T_carrier_board.matrix()) for b in panel.boards]
    nest_board = BoardSpec(name="pickup_ref", first_id=240)
    boards.append((nest_board, T_world_nest @ _offset(1.25, 0.4, 0.0) @ FACE_UP))
    top = _panel_corners(T_world_panel @ _offset(0.0, 0.0, panel.thickness / 2), panel.size)  # as the camera rig has it
    return np.linalg.inv(camera.T_mount_camera.matrix()), boards, [top]


def gripper_scene(description: CellDescription) -> tuple[np.ndarray, list[Board], list[np.ndarray]]:
    """T_camera_world, boards and occluders: the camera 0.5 m above a panel's 4x4 board, a nest board 0.3 m lower."""
    panel = next(p for p in description.panels if p.name == "tip")
    board = next(b for b in panel.boards if b.cols == 4)
    T_world_panel = _offset(0.0, 0.0, 1.0)
    T_world_board = T_world_panel @ _offset(-0.04, -0.09, 0.0) @ FACE_UP
    T_world_camera = T_world_panel @ _offset(0.0, 0.0, 0.5) @ FACE_UP  # looking down
    occluder = _panel_corners(T_world_panel @ _offset(-0.95, 0.0, 0.0), panel.size)  # panel edge at x = +0.05 m
    nest_board = (BoardSpec(name="nest_ref", first_id=200), _offset(0.30, -0.23, 0.7) @ FACE_UP)
    return np.linalg.inv(T_world_camera), [(board, T_world_board), nest_board], [occluder]


def _detected(image: np.ndarray, boards: list[Board]) -> dict[str, str]:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.minMarkerPerimeterRate = 0.01
    out = {}
    for spec, _ in boards:
        board = board_object(spec)
        _, ids, _ = cv2.aruco.ArucoDetector(board.getDictionary(), params).detectMarkers(image)
        found = set() if ids is None else set(ids.ravel().tolist()) & set(np.asarray(board.getIds()).ravel().tolist())
        out[spec.name] = f"{len(found)}/{spec.cols * spec.rows}"
    return out


def _stats(ms: list[float]) -> dict[str, float]:
    return {"median": round(float(np.median(ms)), 1), "p90": round(float(np.percentile(ms, 90)), 1),
            "max": round(max(ms), 1)}


def measure(description: CellDescription, name: str, frames: int) -> dict[str, object]:
    spec = next(c for c in description.cameras if c.name == name)
    camera = CameraModel.from_spec(spec)
    T_camera_world, boards, occluders = (overhead_scene if name == "overhead" else gripper_scene)(description)
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    image = render(camera, T_camera_world, boards, occluders, rng)
    first_ms = (time.perf_counter() - t0) * 1e3
    wall, cpu = [], []
    for _ in range(frames):
        t0, c0 = time.perf_counter(), time.process_time()
        image = render(camera, T_camera_world, boards, occluders, rng)
        wall.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    return {
        "size": [spec.width, spec.height],
        "first_frame_ms": round(first_ms, 1),
        "render_ms": _stats(wall),
        "render_cpu_ms": _stats(cpu),
        "rate_hz": RATES_HZ[name],
        "cpu_cores_at_rate": round(float(np.median(cpu)) * 1e-3 * RATES_HZ[name], 3),
        "detected": _detected(image, boards),
    }


def _ticker(stop: threading.Event, late_ms: list[float]) -> None:
    """Wake every TICK_S on a deadline, as the EGM loop does, and record how late each wake-up was [ms]."""
    deadline = time.perf_counter()
    while not stop.is_set():
        deadline += TICK_S
        time.sleep(max(deadline - time.perf_counter(), 0.0))
        late_ms.append((time.perf_counter() - deadline) * 1e3)
        deadline = max(deadline, time.perf_counter() - TICK_S)  # a late tick is not made up for


def _late(ms: list[float]) -> dict[str, float]:
    late = {"median": round(float(np.median(ms)), 2), "p99": round(float(np.percentile(ms, 99)), 2),
            "max": round(max(ms), 2)}
    return late | {"over_1ms_pct": round(100.0 * float(np.mean(np.asarray(ms) > 1.0)), 2)}


def _ticking(work: float) -> list[float]:
    """The ticker's lateness [ms] over ``work`` seconds of this thread sleeping."""
    stop, late_ms = threading.Event(), []
    thread = threading.Thread(target=_ticker, args=(stop, late_ms))
    thread.start()
    time.sleep(work)
    stop.set()
    thread.join()
    return late_ms


def at_rates(description: CellDescription, seconds: float) -> dict[str, object]:
    """Both cameras at their rates in this thread, the ticker in another: CPU share,
    frames per second, ticks' lateness."""
    scenes = {}
    for name in RATES_HZ:
        camera = CameraModel.from_spec(next(c for c in description.cameras if c.name == name))
        scenes[name] = (camera, *(overhead_scene if name == "overhead" else gripper_scene)(description))
    rng = np.random.default_rng(0)
    for scene in scenes.values():
        render(*scene, rng)  # maps, textures, noise bank
    idle_ms = _ticking(1.0)
    stop, late_ms = threading.Event(), []
    thread = threading.Thread(target=_ticker, args=(stop, late_ms))
    frames = dict.fromkeys(scenes, 0)
    t0, c0 = time.perf_counter(), time.process_time()
    thread.start()
    due = dict.fromkeys(scenes, t0)
    while time.perf_counter() - t0 < seconds:
        name = min(due, key=due.__getitem__)
        time.sleep(max(due[name] - time.perf_counter(), 0.0))
        render(*scenes[name], rng)
        frames[name] += 1
        due[name] = max(due[name] + 1.0 / RATES_HZ[name], time.perf_counter() - 0.5 / RATES_HZ[name])  # no catching up
    stop.set()
    thread.join()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {
        "seconds": round(wall, 1),
        "cpu_cores": round(cpu / wall, 3),
        "frames_per_s": {name: round(n / wall, 2) for name, n in frames.items()},
        "tick_late_ms": _late(late_ms),
        "tick_late_idle_ms": _late(idle_ms),
    }


def main(frames: int, seconds: float) -> dict[str, object]:
    description = config_mod.load().description
    result: dict[str, object] = {"opencv": cv2.__version__, "opencv_threads": cv2.getNumThreads(), "frames": frames}
    cameras = {name: measure(description, name, frames) for name in RATES_HZ}
    cores = {name: float(str(c["cpu_cores_at_rate"])) for name, c in cameras.items()}
    result["cameras"] = cameras
    result["total_cpu_cores"] = round(sum(cores.values()), 3)
    result["overhead_within_half_core_at_2hz"] = cores["overhead"] <= 0.5
    if seconds > 0.0:
        result["at_rates"] = at_rates(description, seconds)
    return result


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=10.0,
                        help="both cameras at their rates, beside the ticker; 0: skip")
    parser.add_argument("--threads", type=int, default=None, help="cv2.setNumThreads (default: OpenCV's choice)")
    args = parser.parse_args()
    if args.threads is not None:
        cv2.setNumThreads(args.threads)
    print(json.dumps(main(args.frames, args.seconds), indent=2))
