"""The simulator's cost, as one JSON document on stdout.

- ``advance``: in the bench's process, a SimController (EGM to an unused UDP port, so nothing answers;
  cameras play no part in ``advance``) whose servo target the bench switches between the joint poses
  ``home`` and ``above_pickup`` each time the robot has arrived, so the robot keeps moving. The wall
  time of ``SimController.advance()`` per tick over ``--ticks`` ticks [ms] (median, p99, max, mean),
  the ticks with a clearance query (every 25th) apart, and the share of a core that costs at 250 Hz
  (mean x rate).
- ``render``: the same simulator, driven to ``above_pickup`` (the fed panel on the pick-up nest below),
  and ``CameraRig(cfg, sim.nests, rng)``; ``CameraRig.render`` of each camera from ``sim.snapshot``,
  ``--frames`` times [ms] (median, p90, max; wall and CPU time of all threads: OpenCV runs in parallel),
  the first frame (undistortion maps, textures) apart, and the CPU share at the camera's rate.
- ``process``: ``python -m services.sim_robot`` alone (no gateway: no EGM session, every tick late, the
  robot still) in realtime with cameras on, on a Zenoh router in the bench's process. Once every camera
  has sent its first frame, for ``--seconds``: its CPU share (utime + stime of the process and its
  children from /proc / wall time [cores]), peak RSS (sampled every second [MB]), frames per second of
  each camera (received by the bench's subscriber on keys.camera_image, and published by the sim from
  the frames' seq), ticks per second and missed ticks from its health (differences over the window).
  The bench's own CPU share (decoding the frames) is given beside it: both share the machine.

Goal: ``process.cpu_cores < 1.0``, with ``met``.

    .venv/bin/python bench/sim_step.py [--ticks 20000] [--frames 10] [--seconds 60]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import socket
import sys
import threading
import time
from typing import Any

import numpy as np
from _cell import BenchError, HealthLog, cell_env, check_running, free_port, load, router, services, wait_until
from loop_latency import sample

import schemas
from schemas import keys
from services.common.bus import Bus, BusError
from services.common.config import CellConfig
from services.sim_robot.camera_rig import CameraRig
from services.sim_robot.service import CLEARANCE_EVERY, SimController

GOAL_CPU_CORES = 1.0
ARRIVED_RAD = 1e-3
log = logging.getLogger("bench")


def _ms(values: list[float], upper: int) -> dict[str, float]:
    """Median, p<upper>, max and mean [ms] of durations [s]."""
    ms = np.asarray(values) * 1e3
    return {"median_ms": round(float(np.median(ms)), 4), f"p{upper}_ms": round(float(np.percentile(ms, upper)), 4),
            "max_ms": round(float(ms.max()), 4), "mean_ms": round(float(ms.mean()), 4), "n": int(ms.size)}


def _arrived(sim: SimController) -> bool:
    return bool(np.max(np.abs(sim.servo.target - sim.servo.q)) < ARRIVED_RAD
                and np.max(np.abs(sim.servo.v)) < ARRIVED_RAD)


def measure_advance(sim: SimController, poses: list[np.ndarray], ticks: int) -> dict[str, Any]:
    plain: list[float] = []
    clearance: list[float] = []
    moves = 0
    sim.servo.set_target(poses[0])
    for _ in range(ticks):
        if _arrived(sim):
            moves += 1
            sim.servo.set_target(poses[moves % len(poses)])
        t0 = time.perf_counter()
        sim.advance()
        dt = time.perf_counter() - t0
        (clearance if sim.tick % CLEARANCE_EVERY == 0 else plain).append(dt)
    all_ticks = _ms(plain + clearance, 99)
    return {"per_tick": all_ticks, "clearance_ticks": _ms(clearance, 99), "other_ticks": _ms(plain, 99), "moves": moves,
            "cpu_cores_at_250hz": round(all_ticks["mean_ms"] * 1e-3 / sim.dt, 3)}


def measure_render(cfg: CellConfig, sim: SimController, pose: np.ndarray, frames: int) -> dict[str, Any]:
    sim.servo.set_target(pose)
    for _ in range(10_000):  # 40 s of robot time, more than any move needs
        sim.advance()
        if _arrived(sim):
            break
    rig = CameraRig(cfg, sim.nests, np.random.default_rng(cfg.sim.seed + 3))
    out: dict[str, Any] = {}
    for cam in rig.cameras:
        t0 = time.perf_counter()
        rig.render(cam, sim.snapshot)
        first = time.perf_counter() - t0
        wall, cpu = [], []
        for _ in range(frames):
            t0, c0 = time.perf_counter(), time.process_time()
            rig.render(cam, sim.snapshot)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        out[cam.name] = {"size": [cam.spec.width, cam.spec.height], "first_frame_ms": round(first * 1e3, 1),
                         "wall": _ms(wall, 90), "cpu": _ms(cpu, 90), "rate_hz": cam.spec.rate_hz,
                         "cpu_cores_at_rate": round(float(np.median(cpu)) * cam.spec.rate_hz, 3)}
    return out


def in_process(ticks: int, frames: int) -> dict[str, Any]:
    cfg = load(cell_env(CELL__SIM__EGM_REMOTE=f"127.0.0.1:{free_port(socket.SOCK_DGRAM)}"))
    cell = cfg.cell()
    poses = [cell.joint_pose("home"), cell.joint_pose("above_pickup")]
    sim = SimController(cfg)
    try:
        log.info("advance: %d ticks", ticks)
        advance = measure_advance(sim, poses, ticks)
        log.info("render: %d frames per camera", frames)
        render = measure_render(cfg, sim, poses[1], frames)
    finally:
        sim.close()
    return {"advance": advance, "render": render}


class FrameCounter:
    """Frames received per camera, and the last seq the sim gave each."""

    def __init__(self, bus: Bus, cameras: list[str]) -> None:
        self._lock = threading.Lock()
        self.received = dict.fromkeys(cameras, 0)
        self.seq = dict.fromkeys(cameras, 0)
        for name in cameras:
            bus.subscribe(keys.camera_image(bus.cell_id, name), schemas.CameraFrame, self._on)

    def _on(self, frame: schemas.CameraFrame) -> None:
        with self._lock:
            self.received[frame.camera] += 1
            self.seq[frame.camera] = max(self.seq[frame.camera], frame.seq)

    def now(self) -> tuple[dict[str, int], dict[str, int]]:
        with self._lock:
            return dict(self.received), dict(self.seq)


def process(seconds: float) -> dict[str, Any]:
    env = cell_env(CELL__SIM__MODE="realtime", CELL__SIM__CAMERAS="true")
    cfg = load(env)
    cameras = {c.name: c.rate_hz for c in cfg.description.cameras if c.rate_hz > 0}  # the streaming ones
    with router(cfg), Bus(cfg, "bench") as bus:
        book = HealthLog(bus, ["sim_robot"])
        counter = FrameCounter(bus, list(cameras))
        with services(["sim_robot"], env) as procs:
            log.info("process: sim_robot alone, waiting for a first frame of %s", ", ".join(cameras))
            wait_until(lambda: min(counter.now()[0].values()) > 0, 180.0, "a first frame of every streaming camera",
                       procs)
            roots = {"sim_robot": procs["sim_robot"].pid}
            h0 = book.next("sim_robot")
            t0, c0, (n0, s0), cpu0 = time.monotonic(), time.process_time(), counter.now(), sample(roots)
            rss_peak = cpu0["sim_robot"][1]
            log.info("process: measuring for %.0f s", seconds)
            while (left := t0 + seconds - time.monotonic()) > 0:
                time.sleep(min(1.0, left))
                check_running(procs)
                rss_peak = max(rss_peak, sample(roots)["sim_robot"][1])
            t1, c1, (n1, s1), cpu1 = time.monotonic(), time.process_time(), counter.now(), sample(roots)
            h1 = book.next("sim_robot")
    wall, health_wall = t1 - t0, h1.stamp - h0.stamp

    def delta(name: str) -> float:
        return h1.counters.get(name, 0.0) - h0.counters.get(name, 0.0)

    cpu = round((cpu1["sim_robot"][0] - cpu0["sim_robot"][0]) / wall, 3)
    return {
        "wall_s": round(wall, 2),
        "cpu_cores": cpu,
        "rss_mb_peak": round(max(rss_peak, cpu1["sim_robot"][1]), 1),
        "frames": {name: {"rate_hz": rate, "received_per_s": round((n1[name] - n0[name]) / wall, 3),
                          "published_per_s": round((s1[name] - s0[name]) / wall, 3)} for name, rate in cameras.items()},
        "ticks_per_s": round(delta("sent") / health_wall, 2),
        "missed_ticks": delta("missed_ticks"),
        "late": delta("late"),
        "bench_cpu_cores": round((c1 - c0) / wall, 3),
        "goal": {"cpu_cores_below": GOAL_CPU_CORES, "met": cpu < GOAL_CPU_CORES},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ticks", type=int, default=20_000, help="ticks of SimController.advance() timed in-process")
    parser.add_argument("--frames", type=int, default=10, help="frames rendered per camera in-process")
    parser.add_argument("--seconds", type=float, default=60.0, help="sim_robot process window [s] (0: skip)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(asctime)s bench: %(message)s")
    report: dict[str, Any] = {"cpu_cores_available": os.cpu_count()}
    try:
        report |= in_process(args.ticks, args.frames)
        if args.seconds > 0:
            report["process"] = process(args.seconds)
    except (BenchError, BusError) as exc:
        log.error("%s", exc)
        return 1
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
