"""``cell up`` as a new user meets it: it says what is true while the robot is not there, and every wait ends on a
stop request."""

from __future__ import annotations

import io
import signal
import threading
import time
from pathlib import Path

import pytest

import schemas
from services import launcher
from tests import cellkit
from tests.test_e2e import _cell_up, _stop

STOPPED_WITHIN_S = 2.0  # the launcher's waits poll every 0.1-0.2 s: a stop request ends them well within this


def _lines(log: Path) -> list[str]:
    return [line.split("|", 1)[1].strip() for line in log.read_text().splitlines() if line.startswith("cell ")]


def _said_at(log: Path, text: str, timeout: float) -> float:
    """When the launcher first said a line starting with ``text`` (monotonic), waiting up to ``timeout``."""
    cellkit.wait_until(lambda: any(s.startswith(text) for s in _lines(log)), timeout, 0.05, repr(text))
    return time.monotonic()


@pytest.mark.slow
def test_without_the_robot_the_launcher_says_who_waits_for_what(tmp_path: Path) -> None:
    """``cell up --no-sim`` with no controller: alive, then which services wait for what (the gateway for EGM packets,
    motion for robot states); never that they, or all, are ready."""
    log = tmp_path / "cell.log"
    proc = _cell_up(cellkit.cell_env(), "--no-sim", log=log)
    try:
        _said_at(log, "waiting for:", 90)
        time.sleep(2.0)
        lines = _lines(log)
    finally:
        _stop(proc)
    alive = next(i for i, s in enumerate(lines) if s.startswith("all 8 services alive"))
    waiting = next(i for i, s in enumerate(lines) if s.startswith("waiting for:"))
    assert alive < waiting, lines
    assert "egm_gateway: no EGM packets" in lines[waiting] and "motion:" in lines[waiting], lines[waiting]
    # the loop's services wait for the robot; a service that needs none (opcua) may say it is ready
    assert not any(s in ("egm_gateway ready", "motion ready") or (s.startswith("all ") and s.endswith(" ready"))
                   for s in lines), lines


@pytest.mark.slow
@pytest.mark.parametrize("wait", ["alive", "ready"])
def test_sigterm_during_a_wait_stops_the_cell(tmp_path: Path, wait: str) -> None:
    """SIGTERM while the launcher waits for the services to be alive, or (``--run-job`` with no robot) for them to be
    ready: the wait ends at once, the children are stopped as on a normal shutdown, the launcher exits 0."""
    log = tmp_path / "cell.log"
    proc = _cell_up(cellkit.cell_env(), "--no-sim", "--run-job", log=log)
    try:
        if wait == "alive":
            _said_at(log, "router on", 30)
        else:
            _said_at(log, "waiting for:", 90)
        sent = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        assert _said_at(log, "stopping", 10) - sent < STOPPED_WITHIN_S
        code = proc.wait(timeout=launcher.GRACE_S + 10)
    finally:
        _stop(proc)
    assert code == 0, log.read_text()[-2000:]
    assert "job" not in " ".join(_lines(log)), _lines(log)  # the job was never started


def test_a_long_query_is_left_on_a_stop_request() -> None:
    """The identification's query (minutes) runs in a thread: a stop request ends the wait for it at once."""
    stop = threading.Event()
    threading.Timer(0.2, stop.set).start()
    t = time.monotonic()
    assert launcher._unless_stopped(stop, lambda: time.sleep(30) or 1) is None
    assert time.monotonic() - t < STOPPED_WITHIN_S
    assert launcher._unless_stopped(threading.Event(), lambda: 7) == 7
    with pytest.raises(ZeroDivisionError):
        launcher._unless_stopped(threading.Event(), lambda: 1 / 0)


class _Health:
    def __init__(self) -> None:
        self.cb = None

    def subscribe(self, key: str, type_: type, cb) -> None:
        self.cb = cb


def test_readiness_says_each_change_once() -> None:
    """Who waits for what at first; each service that becomes ready once; all ready once; one that stops being ready
    again."""
    out = io.StringIO()
    bus = _Health()
    r = launcher.Readiness(bus, "c", ["egm_gateway", "motion"])  # type: ignore[arg-type]
    cell = launcher.Launcher(["egm_gateway", "motion"], {}, stream=out)

    def health(name: str, ok: bool, detail: str = "") -> None:
        bus.cb(schemas.ServiceHealth(stamp=0.0, service=name, ok=ok, detail=detail))

    health("egm_gateway", False, "no EGM packets from the controller")
    health("motion", False, "no robot state")
    r.report(cell)
    r.report(cell)
    health("egm_gateway", True)
    r.report(cell)
    health("motion", True)
    r.report(cell)
    r.report(cell)
    health("motion", False, "no robot state")
    r.report(cell)
    said = [line.split("|", 1)[1].strip() for line in out.getvalue().splitlines()]
    assert said == ["waiting for: egm_gateway: no EGM packets from the controller; motion: no robot state",
                    "egm_gateway ready", "motion ready", "all 2 services ready",
                    "motion not ready: no robot state"], said
