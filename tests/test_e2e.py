"""The whole cell through the launcher (`cell up`), as `make run` starts it."""

from __future__ import annotations

import io
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

import schemas
from services import launcher
from tests import cellkit

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]
ALL = {"egm_gateway", "motion", "vision", "ft", "process", "api", "opcua", "viz", "sim_robot"}
# Jobs run in lock-step so a loaded test machine cannot make them miss EGM deadlines (the
# real-time loop has tests of its own in test_integration and test_egm_peer).
LOCKSTEP = {"CELL__SIM__MODE": "lockstep", "CELL__EGM__ANSWER_DEADLINE_S": "0.1"}


def _cell_up(env: dict[str, str], *args: str, log: Path) -> subprocess.Popen[bytes]:
    """``cell up`` with its state (process store, loads, taught poses, recordings, audit) beside ``log``, not in the
    checkout's ``var/``, where a later ``make run`` would carry on from it."""
    work = log.parent
    state = {"CELL__PROCESS__DB": str(work / "process.db"), "CELL__FT__DATA_DIR": str(work / "ft"),
             "CELL__VISION__DATA_DIR": str(work / "vision"), "CELL__API__RECORDINGS_DIR": str(work / "recordings"),
             "CELL__API__AUDIT_LOG": str(work / "audit.jsonl"), "CELL__OPCUA__DATA_DIR": str(work / "opcua")}
    full = dict(os.environ, PYTHONPATH=str(ROOT), **(state | env))
    return subprocess.Popen([sys.executable, "-m", "services.launcher", "up", *args], cwd=ROOT, env=full,
                            stdout=open(log, "wb"), stderr=subprocess.STDOUT, start_new_session=True)  # noqa: SIM115


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*/children"):
        out += [int(c) for c in task.read_text().split()]
    return out


def _stop(proc: subprocess.Popen[bytes]) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        raise AssertionError("launcher did not stop within 20 s of SIGINT") from None


def test_launcher_runs_the_skeleton_job(tmp_path: Path) -> None:
    """`cell up --run-job --exit-when-done` brings every service up, completes the job and exits 0."""
    log = tmp_path / "cell.log"
    proc = _cell_up(cellkit.cell_env(**LOCKSTEP), "--run-job", "--exit-when-done", log=log)
    try:
        code = proc.wait(timeout=120)
    finally:
        _stop(proc)
    text = log.read_text()
    assert code == 0, text[-3000:]
    assert "job complete" in text
    for name in ALL:
        assert f"\n{name}" in text or text.startswith(name), f"no output prefixed {name}"
    assert "process: approach [Execute] step 2/3" in text


def test_cell_through_the_api(tmp_path: Path) -> None:
    """Through REST: health shows every service, start runs the job through its steps to complete,
    the WebSocket streams joint state, commands illegal in a state are 409; Ctrl-C stops everything."""
    env = cellkit.cell_env(**LOCKSTEP)
    base = f"http://127.0.0.1:{env['CELL__API__PORT']}/api/v1"
    proc = _cell_up(env, log=tmp_path / "cell.log")
    try:
        def healthy() -> bool:
            try:
                health = httpx.get(f"{base}/health", timeout=2).json()
            except (httpx.HTTPError, ValueError):
                return False
            alive = {s["service"] for s in health["services"] if s["alive"]}
            return ALL <= alive and health["ok"]

        cellkit.wait_until(healthy, 60, 0.5, "every service alive and ok through the API")
        # the container health check agrees
        check = subprocess.run([sys.executable, "-m", "services.healthcheck", "motion"], cwd=ROOT,
                               env=dict(os.environ, PYTHONPATH=str(ROOT), **env), capture_output=True, timeout=30)
        assert check.returncode == 0, check.stdout + check.stderr
        check = subprocess.run([sys.executable, "-m", "services.healthcheck", "nobody"], cwd=ROOT,
                               env=dict(os.environ, PYTHONPATH=str(ROOT), **env), capture_output=True, timeout=30)
        assert check.returncode == 1

        assert httpx.post(f"{base}/process/commands", json={"command": "resume"}, timeout=5).status_code == 409
        r = httpx.post(f"{base}/process/commands", json={"command": "start"}, timeout=5)
        assert r.status_code == 200, r.text
        seen: list[str] = []

        def complete() -> bool:
            st = httpx.get(f"{base}/process", timeout=2).json()
            if not seen or seen[-1] != st["state"]:
                seen.append(st["state"])
            return st["state"] == "complete"

        cellkit.wait_until(complete, 60, 0.05, "job complete")
        assert "approach" in seen, seen

        from websockets.sync.client import connect

        with connect(f"ws://127.0.0.1:{env['CELL__API__PORT']}/api/v1/ws", open_timeout=5) as ws:
            ws.send(json.dumps({"subscribe": ["joints"]}))
            msg = json.loads(ws.recv(timeout=5))
            while msg["topic"] != "joints":
                msg = json.loads(ws.recv(timeout=5))
            assert len(msg["data"]["position"]) == 6
        children = _children(proc.pid)
        assert len(children) == len(ALL)
    finally:
        code = _stop(proc)
    assert code == 0
    time.sleep(0.5)
    assert not [c for c in children
                if Path(f"/proc/{c}").exists() and "zombie" not in Path(f"/proc/{c}/status").read_text()]


def _pid_of(launcher: int, service: str) -> int | None:
    for c in _children(launcher):
        try:
            if f"services.{service}" in Path(f"/proc/{c}/cmdline").read_text():
                return c
        except OSError:
            pass
    return None


def test_launcher_restarts_a_killed_service(tmp_path: Path) -> None:
    """A service killed with SIGKILL is started again by the launcher (as compose's restart policy does), each restart
    logged, the rest of the cell left running; a second crash in a row waits twice as long before its restart."""
    env = cellkit.cell_env()
    log = tmp_path / "cell.log"
    proc = _cell_up(env, log=log)
    cfg = cellkit.load(env)
    try:
        cellkit.wait_until(lambda: "services alive" in log.read_text(), 60, 0.2, "cell up")
        others = {name: _pid_of(proc.pid, name) for name in ALL - {"vision"}}
        pids = []
        with cellkit.bus(cfg) as bus:
            for crash in (1, 2):
                victim = _pid_of(proc.pid, "vision")
                assert victim is not None
                pids.append(victim)
                os.kill(victim, signal.SIGKILL)
                cellkit.wait_until(lambda v=victim: (_pid_of(proc.pid, "vision") or v) != v, 60, 0.1,
                                   f"vision started again after crash {crash}")
                cellkit.wait_until(lambda: "vision" in bus.alive_services(), 60, 0.2, "vision's token back")
        assert proc.poll() is None, "the launcher stopped"
        assert {name: _pid_of(proc.pid, name) for name in others} == others, "another service was restarted"
        text = log.read_text()
    finally:
        _stop(proc)
    assert f"vision exited with code -{int(signal.SIGKILL)}" in text
    assert f"restarting it in {launcher.backoff(1):.1f} s (crash 1 in a row)" in text
    assert f"restarting it in {launcher.backoff(2):.1f} s (crash 2 in a row)" in text
    assert text.count("vision restarted (pid") == 2


class _Clock:
    """The launcher's clock, moved by the test [s]."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_restart_backoff_grows_and_is_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    """The launcher starts a crashing service again BACKOFF_S after its first crash, twice as long after each crash
    in a row, never more than BACKOFF_MAX_S after; one that ran STABLE_S before crashing waits BACKOFF_S again.
    Measured on the launcher's clock, which the test moves, around a service that exits at once."""
    monkeypatch.setitem(launcher.SERVICES, "crasher", ["/bin/sh", "-c", "exit 3"])
    clock, step = _Clock(), 1 / 16  # binary fractions: the sums of steps are exact
    cell = launcher.Launcher(["crasher"], {}, stream=io.StringIO(), clock=clock)
    cell.start()

    def restart_delay(ran_s: float) -> float:
        """Clock time from the launcher seeing the service's exit (after it ran ``ran_s``) to starting it again."""
        crashed = cell.procs["crasher"]
        crashed.wait(timeout=10)
        clock.t += ran_s
        cell.supervise()  # sees the exit
        seen = clock.t
        for _ in range(int(2 * launcher.BACKOFF_MAX_S / step)):
            if cell.procs["crasher"] is not crashed:
                return clock.t - seen
            clock.t += step
            cell.supervise()
        raise AssertionError(f"not started again within {2 * launcher.BACKOFF_MAX_S} s of the launcher's clock")

    try:
        delays = [restart_delay(0.0) for _ in range(8)]
        after_a_stable_run = restart_delay(launcher.STABLE_S)
    finally:
        cell.stop()
    assert delays[0] == launcher.BACKOFF_S
    assert all(b == min(2 * a, launcher.BACKOFF_MAX_S) for a, b in zip(delays, delays[1:], strict=False)), delays
    assert delays[-2:] == [launcher.BACKOFF_MAX_S] * 2, delays
    assert after_a_stable_run == launcher.BACKOFF_S
    assert cell.restarts == {"crasher": 9}


def test_a_router_port_in_use_is_a_clear_error(tmp_path: Path) -> None:
    """Another cell (anything) on the router's port: the launcher says so and how to move it, exit 1, no traceback."""
    env = cellkit.cell_env()
    port = int(env["CELL__BUS__ROUTER_LISTEN"].rsplit(":", 1)[1].rstrip('"]'))
    with socket.socket() as held:
        held.bind(("127.0.0.1", port))
        held.listen()
        log = tmp_path / "cell.log"
        proc = _cell_up(env, log=log)
        try:
            code = proc.wait(timeout=30)
        finally:
            _stop(proc)
    text = log.read_text()
    assert code == 1, text
    assert "cannot open the cell's Zenoh router" in text and "CELL__BUS__ROUTER_LISTEN" in text, text
    assert "Traceback" not in text, text


class _FtBus:
    """The two ft queries the launcher's ``--identify`` asks, answered from a script."""

    def __init__(self, saved: bool, identify_ok: bool = True) -> None:
        self.saved, self.identify_ok = saved, identify_ok
        self.asked: list[object] = []

    def query(self, key: str, request: object, reply_type: type, timeout: float) -> object:
        self.asked.append(request)
        load = schemas.LoadEstimate(payload="gripper", mass=60.0, com=[0.0, 0.0, 0.1], force_bias=[0.0] * 3,
                                    torque_bias=[0.0] * 3, residual_force_rms=0.02, residual_torque_rms=0.001, poses=6,
                                    stamp=1.0)
        if isinstance(request, schemas.PayloadSelect):
            assert request.payload == "gripper" and not request.tare
            return schemas.IdentifyReply(ok=self.saved, load=load if self.saved else None,
                                         reason="" if self.saved else "no identified load 'gripper'; saved: none")
        assert isinstance(request, schemas.IdentifyRequest) and request.payload == "gripper"
        assert timeout > request.timeout_s  # the caller's deadline outlasts ft's own
        return schemas.IdentifyReply(ok=self.identify_ok, load=load if self.identify_ok else None,
                                     reason="" if self.identify_ok else "pose goal g3 aborted: blocked")


@pytest.mark.parametrize("saved, identify_ok, ok, asked", [(True, True, True, 1), (False, True, True, 2),
                                                             (False, False, False, 2)])
def test_identify_before_the_job(saved: bool, identify_ok: bool, ok: bool, asked: int) -> None:
    """``--identify``: a saved gripper load is selected and nothing moves; none saved, it is identified; a failed
    identification stops the launcher before the job, saying why."""
    out = io.StringIO()
    cell = launcher.Launcher(["ft"], {}, stream=out)
    bus = _FtBus(saved, identify_ok)
    assert launcher._ensure_gripper_load(bus, cellkit.load({}), cell) is ok  # type: ignore[arg-type]
    assert len(bus.asked) == asked
    text = out.getvalue()
    if not saved:
        assert "Identifying 'gripper' now" in text
    if not ok:
        assert "failed: pose goal g3 aborted: blocked" in text


class _HeldProcessBus(_FtBus):
    """A process restored holding an earlier job (a panel may hang on the gripper), and the ft queries."""

    def __init__(self, state: str) -> None:
        super().__init__(saved=False)
        self.state = state

    def subscribe(self, key: str, msg_type: type, callback) -> None:  # type: ignore[no-untyped-def]
        if msg_type is schemas.ProcessState:
            callback(schemas.ProcessState(stamp=1.0, state=self.state, packml="Held", job="assembly-1", step="place"))


@pytest.mark.parametrize("state, says",
                         [("held", "an earlier job, now 'held'"), ("stopped", "reset the process first")])
def test_identify_never_touches_ft_under_an_earlier_job(state: str, says: str) -> None:
    """``--run-job --identify`` with the process holding an earlier job, or stopped after an abort: nothing is asked
    of ft (selecting the empty gripper's load would make a held panel's weight read as a force) and no job is
    started, saying why."""
    out = io.StringIO()
    bus = _HeldProcessBus(state)
    ok = launcher._run_job(bus, cellkit.load({}), "assembly",  # type: ignore[arg-type]
                           launcher.Launcher(["ft"], {}, stream=out),
                           threading.Event(), identify=True)
    assert ok is False and bus.asked == []
    assert says in out.getvalue()


class _RestoredCompleteBus:
    """A process restored with an earlier job complete; START is taken, and the new job's states come later."""

    def __init__(self) -> None:
        self.on_state = None

    def subscribe(self, key: str, msg_type: type, callback) -> None:  # type: ignore[no-untyped-def]
        if msg_type is schemas.ProcessState:
            self.on_state = callback
            callback(schemas.ProcessState(stamp=1.0, state="complete", packml="Complete", job="skeleton-1"))

    def query(self, key: str, request: object, reply_type: type, timeout: float) -> object:
        def later() -> None:
            time.sleep(0.3)
            for state in ("home", "fault"):
                self.on_state(  # type: ignore[misc]
                    schemas.ProcessState(stamp=2.0, state=state, packml="Execute", job="assembly-2"))

        threading.Thread(target=later, daemon=True).start()
        return schemas.CommandReply(accepted=True, state="home")


def test_the_earlier_jobs_complete_is_not_the_new_jobs() -> None:
    """The process restored an earlier job, complete; the new job started and then faulted: the launcher reports
    the new job's end (did not complete), not the earlier job's last state."""
    stop = threading.Event()
    threading.Timer(10.0, stop.set).start()
    ok = launcher._run_job(_RestoredCompleteBus(), cellkit.load({}), "assembly",  # type: ignore[arg-type]
                           launcher.Launcher(["process"], {}, stream=io.StringIO()), stop)
    assert ok is False and not stop.is_set()
    stop.set()
