"""One instance of each service per cell: a second one refuses to start, a restarted one is not refused.

In-process claims (:class:`services.common.bus.SingletonClaim`) test the rule; real
``python -m services.motion`` processes on a private cell test what an operator sees (exit code
3 and the message) and that a SIGKILLed instance's successor starts.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest
import zenoh

from schemas import keys
from services.common.bus import AlreadyRunning, NoRouter, SingletonClaim
from services.common.service import EXIT_ALREADY_RUNNING
from tests import cellkit

FAST = {"settle_s": 0.1, "linger_s": 0.5}


@pytest.fixture
def cell():
    cfg = cellkit.load(cellkit.cell_env())
    with cellkit.router(cfg):
        yield cfg


def test_second_claim_is_refused_and_names_the_first(cell) -> None:
    """While one instance holds the claim, a second of the same service on the same cell is refused, with the
    first one's pid in the reason; once the first lets go, a new one gets it."""
    with SingletonClaim(cell, "motion", **FAST) as first:
        assert first.held
        t0 = time.monotonic()
        with pytest.raises(AlreadyRunning,
                           match=rf"motion is already running on cell {cell.cell_id} \(pid {os.getpid()} "):
            SingletonClaim(cell, "motion", **FAST).__enter__()
        assert time.monotonic() - t0 >= FAST["linger_s"]  # it gave a dying predecessor's token time to go
    with SingletonClaim(cell, "motion", **FAST) as again:
        assert again.held


def test_other_services_and_other_cells_do_not_conflict(cell) -> None:
    """The claim is per service and per cell: motion and process, or motion on two cells, run side by side."""
    other = cellkit.load(cellkit.cell_env())
    with cellkit.router(other), SingletonClaim(cell, "motion",
                                               **FAST) as a, SingletonClaim(cell, "process", **FAST) as b, \
            SingletonClaim(other, "motion", **FAST) as c:
        assert a.held and b.held and c.held


def test_the_services_own_alive_token_counts_as_an_instance(cell) -> None:
    """An instance that holds only the service's liveliness token (no claim) still keeps a second one out."""
    with cellkit.bus(cell, "vision") as incumbent:
        incumbent.declare_alive()
        with pytest.raises(AlreadyRunning, match="its liveliness token is on the bus"):
            SingletonClaim(cell, "vision", **FAST).__enter__()


def test_claims_are_invisible_to_liveliness_watchers(cell) -> None:
    """A claim does not make a service look alive: alive_services and watch_alive see only alive/<service>."""
    seen: list[tuple[str, bool]] = []
    with cellkit.bus(cell, "watcher") as watcher, SingletonClaim(cell, "motion", **FAST):
        watcher.watch_alive(lambda s, up: seen.append((s, up)))
        time.sleep(0.2)
        assert watcher.alive_services() == set()
        assert seen == []


def _race(cfg, service: str, n: int) -> tuple[list[SingletonClaim], dict[int, str]]:
    """``n`` claims of one service acquired at the same moment from ``n`` threads: the claims and each one's outcome."""
    claims = [SingletonClaim(cfg, service, **FAST) for _ in range(n)]
    outcome: dict[int, str] = {}
    gate = threading.Barrier(n)

    def run(i: int) -> None:
        gate.wait()
        try:
            claims[i].acquire()
            outcome[i] = "held"
        except AlreadyRunning:
            outcome[i] = "refused"

    threads = [threading.Thread(target=run, args=(i,)) for i in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    return claims, outcome


def test_simultaneous_starts_leave_exactly_one(cell) -> None:
    """Instances starting at the same moment see each other's claims: the oldest holds, every other is refused."""
    for _ in range(3):
        claims, outcome = _race(cell, "ft", 3)
        try:
            assert sorted(outcome.values()) == ["held", "refused", "refused"], outcome
            winner = next(i for i, o in outcome.items() if o == "held")
            assert claims[winner].instance == min(c.instance for c in claims)  # the oldest
        finally:
            for c in claims:
                c.release()


def test_a_stopped_claim_returns_without_holding(cell) -> None:
    """A stop request (SIGTERM) during the wait ends it at once: the claim is not held and nothing is refused."""
    with SingletonClaim(cell, "process", **FAST):
        stop = threading.Event()
        threading.Timer(0.15, stop.set).start()
        t0 = time.monotonic()
        with SingletonClaim(cell, "process", settle_s=0.05, linger_s=10.0, stop=stop) as second:
            assert not second.held
        assert time.monotonic() - t0 < 2.0


def test_no_router_is_an_error_within_the_deadline() -> None:
    """Without the router no rival could be seen: the claim gives up after its deadline, saying so."""
    cfg = cellkit.load(cellkit.cell_env())
    t0 = time.monotonic()
    with pytest.raises(NoRouter, match="no Zenoh router"):
        SingletonClaim(cfg, "motion", router_timeout_s=0.5, **FAST).__enter__()
    assert time.monotonic() - t0 < 3.0


# ---- real processes ---------------------------------------------------------------------------------


def _motion(env: dict[str, str], **kw) -> subprocess.Popen[str]:
    full = dict(os.environ, PYTHONUNBUFFERED="1", PYTHONPATH=str(cellkit.ROOT), **env)
    return subprocess.Popen([sys.executable, "-m", "services.motion"], cwd=cellkit.ROOT, env=full, text=True,
                            start_new_session=True, **kw)


def _stop(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.mark.slow
def test_second_motion_process_exits_3_and_a_killed_ones_successor_starts() -> None:
    """Two ``python -m services.motion`` on one cell: the second exits 3 saying motion already runs (with the
    first's pid); after SIGKILL of the first, a new one started at once is not refused by the dead one's token."""
    env = cellkit.cell_env()
    cfg = cellkit.load(env)
    cid = cfg.cell_id
    with cellkit.router(cfg), cellkit.bus(cfg) as bus:
        events: list[tuple[float, bool]] = []
        claims: list[tuple[float, bool]] = []
        bus.watch_alive(lambda s, up: events.append((time.monotonic(), up)) if s == "motion" else None)
        bus.session.liveliness().declare_subscriber(
            f"{keys.alive(cid, 'motion')}/*",
            lambda s: claims.append((time.monotonic(), s.kind == zenoh.SampleKind.PUT)))
        first = _motion(env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            cellkit.wait_until(lambda: any(up for _, up in events), 60, 0.05, "the first motion alive")
            second = _motion(env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
            out, _ = second.communicate(timeout=60)
            assert second.returncode == EXIT_ALREADY_RUNNING, out
            assert f"motion is already running on cell {cid} (pid {first.pid} " in out, out
            assert "not starting" in out
            assert first.poll() is None  # the first one goes on

            n_claims = len(claims)
            first.send_signal(signal.SIGKILL)
            killed = time.monotonic()
            first.wait()
            successor = _motion(env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            try:
                # the dead instance's claim (and alive token) go within milliseconds of the kill
                cellkit.wait_until(lambda: any(not up for _, up in claims[n_claims:]), 5, 0.01,
                                   "the dead claim dropped")
                dropped = next(t for t, up in claims[n_claims:] if not up) - killed
                assert dropped < 1.0
                cellkit.wait_until(lambda: len(events) >= 3 and events[-1][1], 60, 0.05, "the successor alive")
                assert successor.poll() is None
            finally:
                _stop(successor)
            assert successor.returncode in (0, -signal.SIGTERM)
        finally:
            _stop(first)


@pytest.mark.slow
def test_two_motion_processes_started_together_leave_one() -> None:
    """Started at the same moment, exactly one of two motion processes runs; the other exits 3."""
    env = cellkit.cell_env()
    cfg = cellkit.load(env)
    with cellkit.router(cfg), cellkit.bus(cfg) as bus:
        procs = [_motion(env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT) for _ in range(2)]
        try:
            cellkit.wait_until(lambda: any(p.poll() is not None for p in procs), 60, 0.1, "one of them refused")
            refused = next(p for p in procs if p.poll() is not None)
            running = next(p for p in procs if p is not refused)
            out, _ = refused.communicate(timeout=10)
            assert refused.returncode == EXIT_ALREADY_RUNNING, out
            cellkit.wait_until(lambda: "motion" in bus.alive_services(timeout=0.2), 60, 0.1, "the other alive")
            assert running.poll() is None
        finally:
            for p in procs:
                _stop(p)
