"""Planning, in the motion process or in a process of its own.

:class:`Planning` is the planner's side of motion: planned paths, straight tool lines (MoveTool)
timed for the loop, its collision scene and the held panel's mode. :class:`PlanningProcess` runs
the same object in a child process and forwards every call to it over a pipe, so that a plan (tens
of milliseconds to seconds of CPU) never shares the 4 ms loop's interpreter: the loop's thread
does not wait for the GIL behind it. The service uses the process; tests and benchmarks that want
one process use :class:`Planning` directly (the same interface).

A planner process that dies or does not answer within its deadline is replaced; the call fails
with :class:`PlanningError` naming why, and the new process is given the scene and mode again.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import threading
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

import schemas
from services.common.config import CellConfig
from services.common.frames import pose_to_matrix
from services.motion.collision import CollisionError
from services.motion.planner import TOOL_SPACING, Planner, PlanningError
from services.motion.timing import PathTiming, TimingError

log = logging.getLogger("motion.planning")

CALL_TIMEOUT_S = 60.0  # the longest a plan may take before its process is replaced [s]
START_TIMEOUT_S = 60.0  # spawn, imports, robot and collision models [s]
PLANNER_NICE = 5  # below the services that serve people; the loop's threads are real-time anyway


class Planning:
    """The planner and its scene, answering motion's planning calls (in whichever process it lives)."""

    def __init__(self, config: CellConfig) -> None:
        self.config = config
        self.cell = config.cell()
        self.planner = Planner(self.cell, config.motion, config.description.robot.egm_cycle_s)

    @property
    def mode(self) -> tuple[float, float]:
        """The mode plans are shaped for: (frequency [Hz], damping ratio)."""
        return self.planner.mode_hz, self.planner.mode_damping

    def set_mode(self, frequency_hz: float, damping: float) -> None:
        self.planner.set_mode(frequency_hz, damping)

    def reset_mode(self) -> None:
        self.planner.reset_mode()

    def plan(self, request: schemas.PlanRequest, start: np.ndarray) -> tuple[schemas.PlanReply, PathTiming | None]:
        return self.planner.plan(request, start)

    def line(self, q0: np.ndarray, T_target: np.ndarray, ignore: frozenset[str], tolerance: float,
             limits: tuple[np.ndarray, np.ndarray, np.ndarray]) -> PathTiming:
        """A straight tool line from q0 to T_target, timed within ``limits`` (v, a, j) and shaped for the held
        panel's mode (ZVD, as planned paths are); PlanningError or TimingError when it cannot be done."""
        path = self.planner.line(q0, T_target, ignore, tolerance)
        v, a, j = limits
        return PathTiming(path, v, a, j, self.planner.held_shaper(), s_path=self.planner.tool_arc_length(path),
                          spacing=TOOL_SPACING)

    def scene(self, update: schemas.SceneUpdate) -> None:
        """Apply a scene change to the planner's collision model (raises CollisionError or ValueError)."""
        apply_scene(self.planner.collision, update)
        if update.attach:
            self.planner.reset_mode()  # a new grasp: its panel's own mode until ft identifies it

    def close(self) -> None:
        pass


def apply_scene(model: Any, update: schemas.SceneUpdate) -> None:
    """Add, remove, attach or detach as ``update`` says, checking everything before changing anything."""
    for name in update.remove:
        if name not in model.obstacles:
            raise CollisionError(f"no obstacle {name!r} to remove")
    for obj in update.add:
        if not np.all(np.isfinite(obj.size)):
            raise ValueError(f"size of {obj.name} is not finite")
    if update.attach not in ("", "-") and update.T_tool_panel is None:
        raise ValueError("attach needs T_tool_panel (the grasp)")
    for name in update.remove:
        model.remove(name)
    for obj in update.add:
        model.add_box(obj.name, obj.size, pose_to_matrix(obj.pose.p, obj.pose.q))
    if update.attach == "-":
        model.detach()
    elif update.attach:
        assert update.T_tool_panel is not None
        model.attach(update.attach, pose_to_matrix(update.T_tool_panel.p, update.T_tool_panel.q))


# ---- the planner's own process ---------------------------------------------------------------------

def _serve(conn: Connection, config: CellConfig) -> None:
    """The child's loop: one call at a time, (method, args) in, ("ok", result) or ("error", kind, text) out."""
    try:  # a child spawned from a real-time thread inherits its class: planning runs as an ordinary process
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        os.nice(PLANNER_NICE)
    except (OSError, AttributeError):
        pass
    planning = Planning(config)
    conn.send(("ok", None))
    while True:
        try:
            method, args = conn.recv()
        except (EOFError, OSError):
            return  # motion is gone
        try:
            result = getattr(planning, method)(*args)
        except (PlanningError, TimingError, CollisionError, ValueError) as exc:
            conn.send(("error", type(exc).__name__, str(exc)))
        except Exception as exc:  # noqa: BLE001 - a planner bug is the caller's error, not the process's end
            log.exception("planning call %s failed", method)
            conn.send(("error", "PlanningError", f"{type(exc).__name__}: {exc}"))
        else:
            conn.send(("ok", result))


_ERRORS: dict[str, type[Exception]] = {"PlanningError": PlanningError, "TimingError": TimingError,
                                       "CollisionError": CollisionError, "ValueError": ValueError}


class PlanningProcess:
    """:class:`Planning` in a child process (spawned: no copy of the parent's Zenoh threads), one call at a time."""

    def __init__(self, config: CellConfig) -> None:
        self.config = config
        self._lock = threading.Lock()
        self._mode = (config.motion.mode_hz, config.motion.mode_damping)
        self._identified: tuple[float, float] | None = None
        self._mode_sent = True  # the process shapes for self.mode (a change is sent with the next call)
        # the net scene change, replayed into a replacement process
        self._added: dict[str, schemas.SceneObject] = {}
        self._removed: set[str] = set()
        self._attached: tuple[str, schemas.Pose | None] | None = None
        self.restarts = 0
        self._proc: Any = None
        self._conn: Connection | None = None
        with self._lock:
            self._start()

    @property
    def mode(self) -> tuple[float, float]:
        return self._identified or self._mode

    @property
    def pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    def _start(self) -> None:
        ctx = multiprocessing.get_context("spawn")
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_serve, args=(child, self.config), name="motion-planner", daemon=True)
        proc.start()
        child.close()
        if not parent.poll(START_TIMEOUT_S):
            proc.kill()
            raise PlanningError(f"the planner process did not start within {START_TIMEOUT_S:.0f} s")
        parent.recv()
        self._proc, self._conn = proc, parent
        if self._added or self._removed or self._attached:
            attach, grasp = self._attached or ("", None)
            net = schemas.SceneUpdate(add=list(self._added.values()), remove=sorted(self._removed), attach=attach,
                                      T_tool_panel=grasp)
            self._call_locked("scene", (net,))
        self._mode_sent = self._identified is None

    def _replace(self, why: str) -> None:
        log.error("planner process %s: %s; starting a new one", self.pid, why)
        if self._proc is not None:
            self._proc.kill()
            self._proc.join(5.0)
        if self._conn is not None:
            self._conn.close()
        self._proc = self._conn = None
        self.restarts += 1
        self._start()

    def _call_locked(self, method: str, args: tuple[Any, ...]) -> Any:
        assert self._conn is not None
        if not self._mode_sent and method != "scene":
            mode = self._identified
            self._mode_sent = True
            self._call_locked("reset_mode", ()) if mode is None else self._call_locked("set_mode", mode)
        try:
            self._conn.send((method, args))
            if not self._conn.poll(CALL_TIMEOUT_S):
                raise TimeoutError(f"no answer to {method} within {CALL_TIMEOUT_S:.0f} s")
            answer = self._conn.recv()
        except (EOFError, OSError, TimeoutError) as exc:
            self._replace(f"{type(exc).__name__}: {exc}")
            raise PlanningError(f"the planner process failed during {method} ({exc}); it was restarted, retry") \
                from None
        if answer[0] == "error":
            raise _ERRORS.get(answer[1], PlanningError)(answer[2])
        return answer[1]

    def _call(self, method: str, *args: Any) -> Any:
        with self._lock:
            if self._proc is None:
                self._start()
            return self._call_locked(method, args)

    def set_mode(self, frequency_hz: float, damping: float) -> None:
        """Shape the next plans for this mode (never waits: sent with the next call, behind a plan running now)."""
        self._identified, self._mode_sent = (frequency_hz, damping), False

    def reset_mode(self) -> None:
        self._identified, self._mode_sent = None, False

    def plan(self, request: schemas.PlanRequest, start: np.ndarray) -> tuple[schemas.PlanReply, PathTiming | None]:
        return self._call("plan", request, start)  # type: ignore[no-any-return]

    def line(self, q0: np.ndarray, T_target: np.ndarray, ignore: frozenset[str], tolerance: float,
             limits: tuple[np.ndarray, np.ndarray, np.ndarray]) -> PathTiming:
        return self._call("line", q0, T_target, ignore, tolerance, limits)  # type: ignore[no-any-return]

    def scene(self, update: schemas.SceneUpdate) -> None:
        self._call("scene", update)
        for name in update.remove:
            if self._added.pop(name, None) is None:
                self._removed.add(name)  # one of the cell description's
        for obj in update.add:
            self._added[obj.name] = obj
        if update.attach == "-":
            self._attached = None
        elif update.attach:
            self._attached = (update.attach, update.T_tool_panel)
            self._identified = None  # the process reset its mode with the attach

    def close(self) -> None:
        with self._lock:
            if self._conn is not None:
                self._conn.close()
            if self._proc is not None:
                self._proc.join(2.0)
                if self._proc.is_alive():
                    self._proc.kill()
            self._proc = self._conn = None
