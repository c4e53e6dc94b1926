"""ft on the simulated cell (lock-step): identification through motion, compensation, guard, tare, health."""

from __future__ import annotations

import contextlib
import os
import threading

import numpy as np
import pytest

import schemas
from schemas import keys
from services.common.localcell import LOCKSTEP
from tests import cellkit

pytestmark = pytest.mark.slow

SERVICES = ["egm_gateway", "motion", "sim_robot", "ft"]


class FtCell:
    """Simulator, gateway, motion and ft in lock-step, and a test bus recording ft's output."""

    def __init__(self, tmp_path) -> None:
        env = cellkit.cell_env(**LOCKSTEP, CELL__SIM__CAMERAS="false", CELL__FT__DATA_DIR=str(tmp_path / "ft"))
        self.env = env
        self.cfg = cellkit.load(self.env)
        self.tmp_path = tmp_path
        self.lock = threading.Lock()
        self.tool: list[schemas.Wrench] = []
        self.tool_count = 0
        self.diagnostics = {"raw": 0, "sensor": 0}  # ft/wrench/raw and ft/wrench/sensor messages
        self.stops: list[schemas.ProtectiveStop] = []
        self.health: dict[str, schemas.ServiceHealth] = {}

    def _on_tool(self, w: schemas.Wrench) -> None:
        with self.lock:
            self.tool.append(w)
            if len(self.tool) > 6000:
                del self.tool[:1000]
            self.tool_count += 1

    def __enter__(self) -> FtCell:
        self._router = cellkit.router(self.cfg)
        self._router.__enter__()
        self._bus_cm = cellkit.bus(self.cfg)
        self.bus = self._bus_cm.__enter__()
        cid = self.cfg.cell_id
        self.bus.subscribe(keys.wrench(cid), schemas.Wrench, self._on_tool)
        for name, key in (("raw", keys.wrench_raw(cid)), ("sensor", keys.wrench_sensor(cid))):
            self.bus.subscribe(key, schemas.Wrench, lambda w,
                               n=name: self.diagnostics.__setitem__(n, self.diagnostics[n] + 1))
        self.bus.subscribe(keys.protective_stop(cid, "ft"), schemas.ProtectiveStop, self.stops.append)
        self.bus.subscribe(keys.health_all(cid), schemas.ServiceHealth, lambda h: self.health.__setitem__(h.service, h))
        self._svc_cm = cellkit.services(SERVICES, self.env, self.tmp_path)
        self.procs = self._svc_cm.__enter__()
        try:
            cellkit.wait_until(lambda: set(SERVICES) <= self.bus.alive_services(), 30, 0.2, "all services alive")
            cellkit.wait_until(lambda: "motion" in self.health and self.health["motion"].ok, 20, what="motion armed")
            cellkit.wait_until(lambda: "ft" in self.health and self.health["ft"].ok, 20,
                               what="ft streaming with robot state")
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self._svc_cm.__exit__(None, None, None)
        self._bus_cm.__exit__(None, None, None)
        self._router.__exit__(None, None, None)

    def recent_tool(self, n: int) -> list[schemas.Wrench]:
        with self.lock:
            start = self.tool_count
        cellkit.wait_until(lambda: self.tool_count >= start + n, 30, 0.05, f"{n} wrenches")
        with self.lock:
            return self.tool[-n:]


def test_identify_compensate_guard_and_tare(tmp_path) -> None:
    """On the simulator: identification through motion's pose goals recovers the gripper's 60 kg and centre of mass
    within 1 % and saves it; the compensated tool wrench is then near zero; a guard set tighter than the noise stops
    on a sample whose own published wrench crossed the limit; a tare re-zeroes with the saved load."""
    with FtCell(tmp_path) as cell:
        cid = cell.cfg.cell_id
        tool = cell.cfg.description.tool
        req = schemas.IdentifyRequest(payload="gripper", settle_s=0.3, average_s=0.3, timeout_s=150.0)
        reply = cell.bus.query(keys.ft_identify(cid), req, schemas.IdentifyReply, 160.0)
        assert reply.ok, reply.reason
        load = reply.load
        assert load is not None and load.poses == len(cell.cfg.ft.identify_poses_deg)
        assert load.mass == pytest.approx(tool.mass, rel=0.01)
        com_true = np.asarray(tool.com_in_ft)
        assert np.linalg.norm(np.asarray(load.com) - com_true) <= 0.01 * np.linalg.norm(com_true)
        assert (tmp_path / "ft" / "gripper.json").is_file()

        # the reply can overtake wrenches ft published before it (another queue): from the first compensated one
        # on, every later one is (one publisher's samples arrive in order)
        cellkit.wait_until(lambda: bool(cell.tool) and cell.tool[-1].compensated, 5, what="a compensated wrench")
        wrenches = cell.recent_tool(300)
        assert all(w.compensated and w.frame == "tool" for w in wrenches)
        mean_force = np.mean([w.force for w in wrenches], axis=0)
        assert np.linalg.norm(mean_force) < 1.0  # noise 0.3 N per sample and axis

        reply = cell.bus.query(keys.ft_payload(cid), schemas.PayloadSelect(payload="gripper", tare=True),
                               schemas.IdentifyReply, 10.0)
        assert reply.ok, reply.reason
        assert reply.load is not None and reply.load.mass == pytest.approx(load.mass)

        guard = schemas.GuardSet(armed=True, force_limit=[0.2, 0.2, 0.2], step="test")
        assert cell.bus.query(keys.ft_guard(cid), guard, schemas.GuardReply, 5.0).accepted
        cellkit.wait_until(lambda: bool(cell.stops), 10, 0.05, "a protective stop")
        stop = cell.stops[0]
        assert stop.kind == "force" and abs(stop.value) > 0.2 and "test" in stop.reason
        cellkit.wait_until(lambda: any(w.seq == stop.seq for w in cell.tool), 5, 0.05, "the tripping sample's wrench")
        tripping = next(w for w in cell.tool if w.seq == stop.seq)
        axis = ["fx", "fy", "fz"].index(stop.axis)
        assert tripping.force[axis] == pytest.approx(stop.value)
        assert cell.bus.query(keys.ft_guard(cid), schemas.GuardSet(armed=False), schemas.GuardReply, 5.0).accepted
        cellkit.wait_until(lambda: cell.health["ft"].counters.get("identified") == 1.0, 5, 0.1, "health: identified")
        health = cell.health["ft"]
        assert health.ok and health.counters["rdt_malformed"] == 0 and "payload gripper" in health.detail
        assert 0 < health.counters["batches"] <= health.counters["samples"]
        # every Python thread of ft under SCHED_FIFO where the host allows it, the ones that came after the start
        # too (the query worker that ran the identification): an ordinary one holding the GIL would hold the loop
        # (Zenoh's runtime may start a thread between two health periods: at some moment all of them are)
        if health.counters["realtime_fifo"] == 1.0:
            pid = cell.procs["ft"].pid

            def policies() -> set[int]:
                out = set()
                for t in os.listdir(f"/proc/{pid}/task"):
                    with contextlib.suppress(OSError):  # a thread that ended meanwhile
                        out.add(os.sched_getscheduler(int(t)))
                return out

            cellkit.wait_until(lambda: policies() == {os.SCHED_FIFO}, 10, 0.2, "every thread of ft under FIFO")
        # the diagnostics go out too, at their lower rate (ft.diagnostic_rate_hz)
        assert all(0 < n < cell.tool_count for n in cell.diagnostics.values()), (cell.diagnostics, cell.tool_count)
