"""The simulated cameras in a child process of the simulator.

The tick loop sends the truth (a small :class:`Snapshot` of poses) at 50 Hz through a bounded
queue it never waits on; the child renders each camera at its rate on the robot's clock, and on
a trigger query, and publishes the frames on its own bus session. Rendering and moving 20 MB
frames thus never compete with the 4 ms tick for the interpreter.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import queue
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import msgspec
import numpy as np

import schemas
from schemas import keys
from services.common import logs
from services.common.bus import Bus
from services.common.config import CellConfig
from services.common.service import name_process

if TYPE_CHECKING:
    from services.sim_robot.camera_rig import RigCamera
    from services.sim_robot.snapshot import Snapshot

log = logging.getLogger("sim_robot.cameras")
_CTX = mp.get_context("spawn")  # never fork a process that runs Zenoh's threads


def stop_child(proc: Any, stop: Any, grace_s: float = 3.0) -> None:
    """Stop a child of the simulator: its stop event, ``grace_s`` to end, then SIGKILL."""
    stop.set()
    proc.join(timeout=grace_s)
    if proc.is_alive():
        proc.kill()
        proc.join(timeout=1.0)


class CameraLost(RuntimeError):
    """Fault injection (sim/fault): the camera gives no frame."""


class CameraProcess:
    """The parent's handle: start, feed snapshots, stop."""

    def __init__(self, config: CellConfig, nests: dict[str, np.ndarray]) -> None:
        self._queue: Any = _CTX.Queue(maxsize=2)
        self._stop = _CTX.Event()
        self._names = [c.name for c in config.description.cameras]
        self._lost: Any = _CTX.Array("b", len(self._names))  # fault injection: 1 for a lost camera, shared
        self._ready = _CTX.Event()  # the child's caches are built and its triggers served
        self._proc = _CTX.Process(target=_run, args=(config, nests, self._queue, self._stop, self._lost, self._ready),
                                  name="sim-cameras", daemon=True)
        self._proc.start()
        self.dropped = 0

    @property
    def alive(self) -> bool:
        return self._proc.is_alive()

    @property
    def ready(self) -> bool:
        """Every camera warm and its trigger declared: a frame now costs a render, never the caches' build."""
        return self._ready.is_set()

    def set_lost(self, lost: frozenset[str]) -> None:
        """Fault injection (sim/fault): these cameras give no frame from now on (the others again)."""
        for i, name in enumerate(self._names):
            self._lost[i] = name in lost

    def send(self, snapshot: Snapshot) -> None:
        try:
            self._queue.put_nowait(snapshot)
        except queue.Full:
            self.dropped += 1  # the cameras are busy rendering: they get the next one

    def close(self) -> None:
        stop_child(self._proc, self._stop)
        self._queue.cancel_join_thread()


class _Cameras:
    """In the child: the rig, the publishers, the trigger queries."""

    def __init__(self, config: CellConfig, nests: dict[str, np.ndarray], bus: Bus, lost: Any = None) -> None:
        from services.sim_robot.camera_rig import CameraRig

        self.names = [c.name for c in config.description.cameras]
        self.lost = lost
        self.rig = CameraRig(config, nests, np.random.default_rng(config.sim.seed + 3))
        self.rig.warm()  # before the triggers: a trigger's deadline never pays for the caches
        self.pubs = {c.name: bus.publisher(keys.camera_image(config.cell_id, c.name)) for c in self.rig.cameras}
        self.seq = dict.fromkeys(self.pubs, 0)
        self.snapshot: Snapshot | None = None
        self.lock = threading.Lock()  # one render at a time: the rig's rng is shared
        self.worker = ThreadPoolExecutor(1, thread_name_prefix="trigger")
        for cam in self.rig.cameras:

            def trigger(req: schemas.CameraTrigger, cam: RigCamera = cam) -> schemas.CameraFrame:
                return self.frame(cam, req.publish)

            bus.queryable(keys.camera_trigger(config.cell_id, cam.name), schemas.CameraTrigger, trigger,
                          executor=self.worker)

    def is_lost(self, name: str) -> bool:
        return self.lost is not None and bool(self.lost[self.names.index(name)])

    def frame(self, cam: RigCamera, publish: bool = True) -> schemas.CameraFrame:
        snap = self.snapshot
        if snap is None:
            raise RuntimeError("no truth from the simulator yet")
        if self.is_lost(cam.name):
            raise CameraLost(f"camera {cam.name} lost (sim/fault)")
        with self.lock:
            image = self.rig.render(cam, snap)
            if self.is_lost(cam.name):  # lost while rendering: the frame never left the camera
                raise CameraLost(f"camera {cam.name} lost (sim/fault)")
            self.seq[cam.name] += 1
            seq = self.seq[cam.name]
        frame = schemas.CameraFrame(stamp=snap.stamp, camera=cam.name, width=image.shape[1], height=image.shape[0],
                                    encoding="mono8", data=image.tobytes(), seq=seq)
        if publish:
            self.pubs[cam.name].put(frame)
        return frame


def _run(config: CellConfig, nests: dict[str, np.ndarray], snapshots: Any, stop: Any, lost: Any = None,
         ready: Any = None) -> None:
    import os

    import cv2

    logs.setup("sim_robot", config.log.level, config.log.json)
    name_process("sim-cameras")
    cv2.setNumThreads(1)  # one core for rendering: the other stays free for the tick loop and the cell
    try:  # an ordinary process, whatever the simulator's threads run under (its tick loop may be real-time)
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except OSError:
        pass
    os.nice(5)  # and the tick loop wins when they compete
    try:
        # a session of sim_robot's container besides its own: never the container's fixed listen port
        child = msgspec.structs.replace(config, bus=config.bus.for_child())
        with Bus(child, "sim_cameras") as bus:
            cams = _Cameras(config, nests, bus, lost)
            if ready is not None:
                ready.set()
            due = dict.fromkeys(cams.pubs, 0.0)
            parent = mp.parent_process()
            while not stop.is_set() and (parent is None or parent.is_alive()):  # never outlive the simulator
                try:
                    cams.snapshot = snapshots.get(timeout=0.05)
                except queue.Empty:
                    continue
                for cam in cams.rig.cameras:
                    if cam.spec.rate_hz <= 0 or cams.is_lost(cam.name):
                        continue  # on trigger only, or lost (sim/fault)
                    stamp = cams.snapshot.stamp
                    if stamp >= due[cam.name]:
                        due[cam.name] = max(due[cam.name] + 1.0 / cam.spec.rate_hz, stamp)
                        try:
                            cams.frame(cam)
                        except CameraLost:
                            pass  # lost while it rendered (sim/fault)
            cams.worker.shutdown(wait=False, cancel_futures=True)
    except KeyboardInterrupt:
        pass  # Ctrl-C reaches the whole process group: the parent stops us
    except Exception:
        log.exception("the camera process failed")
        raise
