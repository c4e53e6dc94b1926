"""The bus runtime: typed publish/subscribe/query over Zenoh, liveliness, and what bad input does."""

from __future__ import annotations

import gc
import json
import logging
import threading
import time

import msgspec
import pytest
import zenoh

import schemas
from schemas import keys
from services.common.bus import Bus, QueryFailed, QueryTimeout, zenoh_config
from tests import cellkit


@pytest.fixture
def cell():
    cfg = cellkit.load(cellkit.cell_env())
    with cellkit.router(cfg):
        a, b = Bus(cfg, "motion"), Bus(cfg, "process")
        try:
            yield cfg, a, b
        finally:
            a.close()
            b.close()


def test_typed_publish_subscribe(cell) -> None:
    """A struct published on a key arrives decoded as that struct."""
    cfg, a, b = cell
    got: list[schemas.MotionStatus] = []
    arrived = threading.Event()
    b.subscribe(keys.motion_status(cfg.cell_id), schemas.MotionStatus, lambda m: (got.append(m), arrived.set()))
    pub = a.publisher(keys.motion_status(cfg.cell_id))
    msg = schemas.MotionStatus(stamp=1.0, goal_id="g", state=schemas.GoalState.ACTIVE, mode="trajectory")
    cellkit.wait_until(lambda: (pub.put(msg), arrived.is_set())[1], 5, 0.05, "delivery")
    assert got[0] == msg


def test_a_typed_key_pairs_only_with_its_own_types(cell) -> None:
    """Each key builder names the message that travels on it: a subscriber, publisher, queryable or query of
    another type is refused with TypeError before anything is sent, and the right types pass."""
    cfg, a, b = cell
    cid = cfg.cell_id
    with pytest.raises(TypeError, match="carries JointState as its message, not Wrench"):
        b.subscribe(keys.robot_state(cid), schemas.Wrench, lambda m: None)
    with pytest.raises(TypeError, match="carries MotionStatus, not ProcessState"):
        a.publisher(keys.motion_status(cid)).put(schemas.ProcessState(stamp=0.0, state="idle", packml="Idle"))
    with pytest.raises(TypeError, match="as its request, not ArmRequest"):
        a.queryable(keys.ft_guard(cid), schemas.ArmRequest, lambda r: None)
    with pytest.raises(TypeError, match="as its reply, not ArmReply"):
        a.query(keys.ft_guard(cid), schemas.GuardSet(armed=False), schemas.ArmReply, 0.1)
    with pytest.raises(TypeError, match="takes a GuardSet request, not ArmRequest"):
        a.query(keys.ft_guard(cid), schemas.ArmRequest(stamp=0.0, state_seq=0, position=[0.0] * 6),
                schemas.GuardReply, 0.1)
    # a union request (every motion goal) takes each of its members; a queryable may take one member only
    other = f"{cid}x"  # (a second queryable on this cell's key would answer the query below)
    a.queryable(keys.motion_goal(other), schemas.MoveJoints, lambda g: schemas.GoalReply(accepted=False, goal_id="-"))
    with pytest.raises(TypeError, match="as its request, not PlanRequest"):
        a.queryable(keys.motion_goal(other), schemas.PlanRequest, lambda r: None)
    b.queryable(keys.motion_goal(cid), schemas.MotionGoal, lambda g: schemas.GoalReply(accepted=True, goal_id="x"))
    cellkit.wait_served(a, keys.motion_goal(cid))
    assert a.query(keys.motion_goal(cid), schemas.Halt(), schemas.GoalReply, 5.0).accepted
    assert keys.robot_state(cid) == f"cell/{cid}/v1/egm_gateway/robot/state"  # still the key expression


def test_undecodable_messages_are_counted_and_logged_once(cell, caplog) -> None:
    """Garbage on a typed key is dropped, counted, logged once per key; the subscriber keeps working."""
    cfg, a, b = cell
    got: list[schemas.MotionStatus] = []
    key = keys.motion_status(cfg.cell_id)
    b.subscribe(key, schemas.MotionStatus, got.append)
    good = schemas.MotionStatus(stamp=1.0, goal_id="g", state=schemas.GoalState.IDLE, mode="hold")
    with caplog.at_level(logging.WARNING, logger="bus"):
        cellkit.wait_until(lambda: (a.session.put(key, b"\xc1garbage"), b.decode_errors >= 3)[1], 5, 0.05, "errors")
        cellkit.wait_until(lambda: (a.publisher(key).put(good), bool(got))[1], 5, 0.05, "a good message after")
    assert sum("undecodable" in r.message for r in caplog.records) == 1


def test_a_failing_subscriber_callback_is_counted_and_logged_once(cell, caplog) -> None:
    """A callback that raises does not end the subscription: every failure is counted, only the first is logged
    (with its traceback), and later messages still reach the callback."""
    cfg, a, b = cell
    key = keys.motion_status(cfg.cell_id)
    calls: list[str] = []

    def callback(m: schemas.MotionStatus) -> None:
        calls.append(m.goal_id)
        if m.goal_id == "bad":
            raise TypeError("a handler bug")

    b.subscribe(key, schemas.MotionStatus, callback)
    pub = a.publisher(key)
    bad = schemas.MotionStatus(stamp=1.0, goal_id="bad", state=schemas.GoalState.IDLE, mode="hold")
    good = schemas.MotionStatus(stamp=1.0, goal_id="good", state=schemas.GoalState.IDLE, mode="hold")
    with caplog.at_level(logging.ERROR, logger="bus"):
        cellkit.wait_until(lambda: (pub.put(bad), b.callback_errors >= 5)[1], 5, 0.02, "failures")
        cellkit.wait_until(lambda: (pub.put(good), "good" in calls)[1], 5, 0.05, "a good message after")
    assert sum("subscriber callback" in r.message for r in caplog.records) == 1


def test_query_replies_and_errors(cell) -> None:
    """A query gets the handler's reply; a bad request and a failing handler come back as QueryFailed with the
    reason; a key nobody serves is a QueryTimeout."""
    cfg, a, b = cell
    key = keys.motion_goal(cfg.cell_id)

    def handler(goal: schemas.MoveJoints | schemas.Halt) -> schemas.GoalReply:
        if isinstance(goal, schemas.Halt):
            raise RuntimeError("cannot halt now")
        return schemas.GoalReply(accepted=True, goal_id="x", duration=1.5)

    a.queryable(key, schemas.MotionGoal, handler)
    cellkit.wait_served(b, key)
    assert b.query(key, schemas.MoveJoints(target=[0.0] * 6), schemas.GoalReply, 2.0).duration == 1.5
    with pytest.raises(QueryFailed, match="bad request"):  # the plain key: a peer the typed keys do not check
        b.query(str(key), schemas.ProcessCommand(command=schemas.ProcessCommandKind.START), schemas.GoalReply, 2.0)
    with pytest.raises(QueryFailed, match="cannot halt now"):
        b.query(key, schemas.Halt(), schemas.GoalReply, 2.0)
    with pytest.raises(QueryTimeout, match="nobody serves"):  # ends at once, and says so
        b.query(keys.key(cfg.cell_id, "nobody", "goal"), schemas.Halt(), schemas.GoalReply, 5.0)


def test_slow_queryable_is_a_timeout(cell) -> None:
    """A handler slower than the caller's deadline gives the caller a QueryTimeout at its deadline: not sooner, and
    while the handler is still working (its reply, held until the caller has given up, is not waited for)."""
    cfg, a, b = cell
    key = keys.process_command(cfg.cell_id)
    from concurrent.futures import ThreadPoolExecutor

    entered, release = threading.Event(), threading.Event()

    def slow(_c: schemas.ProcessCommand) -> schemas.CommandReply:
        entered.set()
        release.wait(10.0)
        return schemas.CommandReply(accepted=True, state="x")

    deadline_s = 0.3
    with ThreadPoolExecutor(1) as pool:
        a.queryable(key, schemas.ProcessCommand, slow, executor=pool)
        cellkit.wait_served(b, key)
        t0 = time.monotonic()
        try:
            with pytest.raises(QueryTimeout):
                b.query(key, schemas.ProcessCommand(command=schemas.ProcessCommandKind.START), schemas.CommandReply,
                        deadline_s)
            elapsed = time.monotonic() - t0
        finally:
            release.set()
    assert entered.is_set()  # the query reached the handler: not the at-once end of a query nobody serves
    assert elapsed >= 0.8 * deadline_s  # a lower bound: a slow machine only lengthens it


def test_liveliness_follows_the_token(cell) -> None:
    """A service is alive from declare_alive until it closes; watchers see both changes."""
    cfg, a, b = cell
    seen: list[tuple[str, bool]] = []
    b.watch_alive(lambda s, up: seen.append((s, up)))
    assert "motion" not in b.alive_services()
    a.declare_alive()
    cellkit.wait_until(lambda: ("motion", True) in seen, 3, what="token seen")
    assert "motion" in b.alive_services()
    a.close()
    cellkit.wait_until(lambda: ("motion", False) in seen, 3, what="token gone")


def test_a_late_router_is_found() -> None:
    """A peer started before the router keeps trying and is found once the router comes up, with no restart (how
    soon is a figure for a bench, not a test: the retry period is bus.connect_retry_ms)."""
    cfg = cellkit.load(cellkit.cell_env())
    early = Bus(cfg, "motion")  # no router yet: keeps retrying
    try:
        early.declare_alive()
        time.sleep(0.5)
        router = zenoh.open(zenoh_config(cfg.bus, router=True))
        try:
            with cellkit.bus(cfg, "watcher") as watcher:
                cellkit.wait_until(lambda: "motion" in watcher.alive_services(timeout=0.2), 10, 0.01, "late peer found")
        finally:
            router.close()
    finally:
        early.close()


def test_a_reply_is_not_held_back_by_the_query_object(cell) -> None:
    """A handler that leaves its frame in a reference cycle (an exception caught from deep in a device client
    does) still finalises the query as it answers: the querier's reply stream ends with the reply, not with
    Zenoh's timeout after the deadline, while the garbage collector has not run."""
    cfg, a, b = cell
    key = keys.process_command(cfg.cell_id)

    def handler(c: schemas.ProcessCommand) -> schemas.CommandReply:
        try:
            raise TimeoutError("the device did not answer in time")
        except TimeoutError as exc:
            kept = exc  # the handler's frame -> kept -> its traceback -> the frame: a cycle, as in requests
        assert kept.__traceback__ is not None
        return schemas.CommandReply(accepted=False, state="idle", reason=str(kept))

    a.queryable(key, schemas.ProcessCommand, handler)
    cellkit.wait_served(b, key)
    request = schemas.encode(schemas.ProcessCommand(command=schemas.ProcessCommandKind.START))
    gc.disable()
    try:
        for _ in range(3):
            replies = list(b.session.get(key, payload=request, timeout=3.0))
            assert [r.ok is not None for r in replies] == [True], [r.err.payload.to_string() for r in replies if r.err]
    finally:
        gc.enable()


def test_a_reply_is_returned_before_its_query_is_finished(cell) -> None:
    """A queryable that replies but keeps the query open (a query object kept alive, a replica that never says
    it is done): the caller gets the reply as it is given, not at its deadline (Zenoh's default consolidation
    holds it until then)."""
    cfg, a, b = cell
    key = keys.process_command(cfg.cell_id)
    kept: list[zenoh.Query] = []

    def on_query(query: zenoh.Query) -> None:
        query.reply(query.key_expr, schemas.encode(schemas.CommandReply(accepted=True, state="idle")))
        kept.append(query)

    queryable = a.session.declare_queryable(key, on_query)
    deadline_s = 10.0
    try:
        cellkit.wait_served(b, key)
        t0 = time.monotonic()
        reply = b.query(key, schemas.ProcessCommand(command=schemas.ProcessCommandKind.START), schemas.CommandReply,
                        deadline_s)
        assert reply.accepted and reply.state == "idle" and len(kept) == 1
        # A held reply comes out when Zenoh's timer ends the query, so never before the deadline; this fails only
        # then, or if a loopback reply took longer than the caller's own deadline (the answer, too late to use).
        assert time.monotonic() - t0 < deadline_s, "the reply was held until the deadline"
    finally:
        for query in kept:
            query.drop()
        queryable.undeclare()


def test_only_the_loops_services_are_peers() -> None:
    """The 4 ms loop's services join as peers (listening, direct links); every other session is a client of the
    router with no listener, so its joining and leaving never makes the loop's peers re-route."""
    cfg = cellkit.load(cellkit.cell_env())
    assert set(cfg.bus.peers) == {"egm_gateway", "motion", "ft", "vision", "sim_cameras"}
    assert json.loads(zenoh_config(cfg.bus, peer=True).get_json("mode")) == "peer"
    client = zenoh_config(cfg.bus)
    assert json.loads(client.get_json("mode")) == "client"
    assert json.loads(client.get_json("listen/endpoints")) == []
    with cellkit.router(cfg):
        with cellkit.bus(cfg, "motion") as motion, cellkit.bus(cfg, "api") as api:
            assert motion.peer and not api.peer
            cellkit.wait_until(lambda: list(motion.session.info.routers_zid()), 5, what="motion linked to the router")
            # the client is linked to the router only: no peer knows it
            cellkit.wait_until(lambda: list(api.session.info.routers_zid()), 5, what="api linked to the router")
            assert list(api.session.info.peers_zid()) == []
            assert str(api.session.info.zid()) not in {str(z) for z in motion.session.info.peers_zid()}


def test_a_client_waits_for_a_router_that_comes_late() -> None:
    """A client session opened before the router is up opens once it answers (a service started before it)."""
    cfg = cellkit.load(cellkit.cell_env())
    opened: list[Bus] = []
    t = threading.Thread(target=lambda: opened.append(Bus(cfg, "api")), daemon=True)
    t.start()
    time.sleep(0.5)
    assert not opened
    with cellkit.router(cfg):
        t.join(10)
        assert opened and not opened[0].peer
        opened[0].close()


def test_a_child_session_never_takes_the_containers_fixed_listen_port() -> None:
    """Two peer sessions of one container on a fixed listen port (compose's tcp/0.0.0.0:7448): the second cannot
    listen there, so a child process's session (the simulator's cameras) listens on the same host, any port."""
    port = cellkit.free_port()
    env = cellkit.cell_env(CELL__BUS__LISTEN=json.dumps([f"tcp/127.0.0.1:{port}"]))
    cfg = cellkit.load(env)
    assert cfg.bus.for_child().listen == ["tcp/127.0.0.1:0"]
    assert cellkit.load(cellkit.cell_env(CELL__BUS__LISTEN='["tcp/[::1]:7448#iface=lo"]')).bus.for_child().listen == [
        "tcp/[::1]:0#iface=lo"]
    with Bus(cfg, "vision"):  # a peer: it takes the fixed port
        with pytest.raises(Exception, match="(?i)address already in use|can not create a new tcp listener"):
            Bus(cfg, "sim_cameras").close()
        child = msgspec.structs.replace(cfg, bus=cfg.bus.for_child())
        with Bus(child, "sim_cameras") as b:
            assert b.peer  # it listens (a peer), elsewhere
