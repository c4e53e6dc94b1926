"""A fake cell for the process tests: answers every query the steps make like the services would.

Motion goals that end by themselves succeed a moment later (their status arrives on a thread);
servo goals run until replaced; compliance reports settled once enabled, and its state comes every
20 ms while it runs, as robot states do (the robot's clock runs on); the vacuum rises when the
output is on. Faults are injected by setting the attributes (``panel_found``, ``vacuum_rises``, ...);
``hang_on`` makes the queries of one step hang (a process 'killed' there never gets past it).
"""

from __future__ import annotations

import threading
import time
import weakref
from typing import Any

import numpy as np

import schemas
from schemas import keys
from services.common.bus import QueryTimeout
from services.common.config import CellConfig
from services.process.steps import pose_msg

Q0 = [0.0, 0.0, 0.0, 0.0, np.pi / 2, 0.0]


class FakeCell:
    def __init__(self, config: CellConfig) -> None:
        self.config = config
        self.cid = config.cell_id
        self.cell = config.cell()
        self.proc: Any = None
        self.lock = threading.Lock()
        self.requests: list[tuple[str, Any]] = []
        self.vacuum_on = False
        self.panel_found = True
        self.localise_confidence = 0.9
        self.vacuum_rises = True
        self.vacuum_falls = True
        self.motion_up = True
        self.goals_finish = True
        self.goal_outcome = schemas.GoalState.SUCCEEDED
        self.hang = threading.Event()  # set: queries and goals never answer (until released)
        self.released = threading.Event()
        self.hang_steps: set[str] = set()  # goals sent while the process is in one of these steps hang
        self.scene: list[str] = []
        self.attached = ""
        self.q = list(Q0)
        self.taught: dict[tuple[str, str], schemas.Pose] = {}  # vision's taught PBVS pairs
        self.pbvs_error = [0.00012, -0.00008, 0.001]  # the translation error vision reports while tracking [m]
        self.pbvs_seq = 0
        self.compliance: schemas.ComplianceState | None = None  # while enabled: what it reports
        self.seal_force = 0.0  # the vacuum rises only while the cups are pressed with at least this [N]
        self.partial_kpa: float | None = None  # a partial seal: every pair reads this until the vacuum is switched off
        self.stale_compliance = False  # a new law first sees the old law's last state delivered again
        self.vacuum_writes: list[tuple[float, float]] = []  # (monotonic time, value) of each vacuum write
        self.settled_at: list[tuple[float, float]] = []  # (monotonic time, set point) of each law's settled state
        self.pressed = 0.0  # what the cups were last pressed with: kept while the robot holds, gone with a move [N]
        self.tracking: Any = None  # while vision tracks: publishes one PBVS error (a frame every 100 ms)
        self.camera_lost = False  # the gripper camera sends nothing
        self.loads = {"gripper"}  # the loads ft has identified

    def attach(self, proc: Any) -> None:
        self.proc = proc
        self._joints()
        threading.Thread(target=_tick, args=(weakref.ref(self),), daemon=True).start()

    def _joints(self) -> None:
        if self.proc is not None:
            self.proc.on_joints(schemas.JointState(stamp=time.monotonic(), seq=0, position=list(self.q),
                                                   velocity=[0.0] * 6))

    def count(self, kind: type) -> int:
        with self.lock:
            return sum(isinstance(r, kind) for _, r in self.requests)

    def _later(self, fn, delay: float = 0.01) -> None:
        threading.Timer(delay, fn).start()

    def _load(self, request: schemas.PayloadSelect) -> schemas.IdentifyReply:
        known = request.payload in self.loads
        return schemas.IdentifyReply(ok=known, reason="" if known else f"no identified load {request.payload!r}")

    def _block(self, timeout: float) -> None:
        self.released.wait(timeout)
        raise QueryTimeout("fake cell hangs")

    def query(self, key: str, request: Any, reply_type: type, timeout: float) -> Any:
        with self.lock:
            self.requests.append((key, request))
        c = self.cid
        if key == keys.ft_payload(c) and not request.select:  # the start's lookup of the gripper's load: not a step's
            return self._load(request)
        if self.hang.is_set() and key != keys.motion_goal(c):
            self._block(timeout)
        if self.proc is not None and self.proc.state_name in self.hang_steps and not isinstance(request, schemas.Halt):
            self._block(timeout)
        if key == keys.motion_goal(c):
            if not self.motion_up:
                raise QueryTimeout(f"no answer on {key}")
            gid = request.goal_id or f"g{len(self.requests)}"
            if isinstance(request, schemas.MoveJoints):
                target = list(request.target)
            else:
                target = None
            ends = isinstance(request, (schemas.MoveJoints, schemas.MoveTool, schemas.FollowPath))
            if ends:
                self.pressed = 0.0
            if self.goals_finish and not self.hang.is_set() and ends:
                def done() -> None:
                    if target is not None:
                        self.q = target
                        self._joints()
                    self.proc.on_status(schemas.MotionStatus(stamp=0.0, goal_id=gid, state=self.goal_outcome,
                                                             mode="hold", reason="" if self.goal_outcome == "succeeded"
                                                             else "injected"))
                self._later(done)
            return schemas.GoalReply(accepted=True, goal_id=gid, duration=0.05)
        if key == keys.vision_localise(c):
            if not self.panel_found:
                return schemas.LocaliseReply(found=False, reason="no board of the panel seen")
            nest = self.cell.nest("pickup").T_world_nest.matrix()
            panel = self.cell.panel(request.name)
            T_panel = nest.copy()
            T_panel[2, 3] += panel.thickness
            T_grasp = T_panel @ panel.T_panel_grasp.matrix()
            pp = schemas.PanelPose(stamp=0.0, panel=request.name, T_world_panel=pose_msg(T_panel, "panel"),
                                   T_world_grasp=pose_msg(T_grasp), confidence=self.localise_confidence)
            return schemas.LocaliseReply(found=True, panel=pp, confidence=self.localise_confidence, frames=3,
                                         reason="only one board seen" if self.localise_confidence < 0.5 else "")
        if key == keys.ft_guard(c):
            return schemas.GuardReply(accepted=True)
        if key == keys.ft_compliance(c):
            last, self.compliance = self.compliance, None
            if request.enabled and self.stale_compliance and last is not None:
                self.proc.on_compliance(last)  # the law before's last state, still in flight as the new one starts
            if request.enabled:
                def settled() -> None:
                    self.compliance = schemas.ComplianceState(stamp=0.0, force=request.force_after,
                                                              set_point=request.force_after,
                                                              contact=True, speed=0.0, settled=True)
                    self.pressed = request.force_after
                    self.settled_at.append((time.monotonic(), request.force_after))
                    self.proc.on_compliance(self.compliance)
                self._later(settled, 0.02)
            return schemas.ComplianceReply(accepted=True)
        if key == keys.ft_payload(c):
            return self._load(request)
        if key == keys.io_query(c):
            tool = self.cell.description.tool
            if request.op == "write" and request.signal == tool.vacuum_output:
                self.vacuum_on = request.value > 0.5
                self.vacuum_writes.append((time.monotonic(), request.value))
                if not self.vacuum_on:
                    self.partial_kpa = None
                return schemas.IoReply(ok=True, signal=request.signal, value=request.value)
            if request.signal in tool.pressure_inputs:
                if self.partial_kpa is not None:
                    return schemas.IoReply(ok=True, signal=request.signal, value=self.partial_kpa)
                rises = self.vacuum_rises and self.pressed >= self.seal_force
                v = 60.0 if (self.vacuum_on and rises) or (not self.vacuum_on and not self.vacuum_falls) else 0.0
                return schemas.IoReply(ok=True, signal=request.signal, value=v)
            return schemas.IoReply(ok=False, signal=request.signal, reason="unknown signal")
        if key == keys.motion_scene(c):
            self.scene += [o.name for o in request.add]
            if request.attach:
                self.attached = "" if request.attach == "-" else request.attach
            return schemas.SceneReply(accepted=True, obstacles=list(self.scene), attached=self.attached)
        if key == keys.motion_plan(c):
            return schemas.PlanReply(feasible=True, path_id=f"path{len(self.requests)}", duration=1.0)
        if key == keys.pbvs_teach(c):
            if request.desired is None:
                return schemas.PbvsReply(accepted=False, reason="the fake vision cannot look")
            self.taught[(request.moving, request.reference)] = request.desired
            return schemas.PbvsReply(accepted=True, T_ref_moving=request.desired)
        if key == keys.pbvs_track(c):
            if not request.moving:
                self.tracking = None
                return schemas.PbvsReply(accepted=True, reason="tracking stopped")
            if (request.moving, request.reference) not in self.taught:
                return schemas.PbvsReply(accepted=False, reason=f"no taught pose of {request.moving!r} in "
                                                                f"{request.reference!r}")

            def error() -> None:
                if self.camera_lost:
                    return
                self.pbvs_seq += 1
                self.proc.on_pbvs(schemas.PbvsError(stamp=0.0, camera=request.camera, moving=request.moving,
                                                    reference=request.reference, valid=True, frame_seq=self.pbvs_seq,
                                                    translation_error=list(self.pbvs_error),
                                                    rotation_error=[0.0, 0.0, 1e-4]))
            self.tracking = error
            self._later(error, 0.03)
            return schemas.PbvsReply(accepted=True, T_ref_moving=self.taught[(request.moving, request.reference)])
        raise QueryTimeout(f"fake cell does not serve {key}")


def _tick(ref: weakref.ref[FakeCell]) -> None:
    """The robot's 'state' every 20 ms, and compliance's while it runs (the process waits on both clocks); ends once
    its cell is gone (a suite of fake cells must not keep hundreds of threads ticking)."""
    tick = 0
    while True:
        time.sleep(0.02)
        tick += 1
        cell = ref()
        if cell is None:
            return
        if not cell.hang.is_set():
            cell._joints()
            if cell.tracking is not None and tick % 5 == 0:
                cell.tracking()
            cs = cell.compliance
            if cs is not None:
                cell.proc.on_compliance(cs)
        del cell
