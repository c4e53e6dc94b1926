"""The bus runtime: one Zenoh session per service, typed over the msgspec schemas.

- :func:`zenoh_config` builds the session configuration from :class:`BusConfig`: the loop's services
  (``bus.peers``) are peers with direct links, every other session a client of the router; explicit
  loopback endpoints, multicast scouting off, fast connect retries.
- :class:`Bus` wraps the session: typed publishers and subscribers, queryables whose handlers
  take and return structs, queries with deadlines, the service's liveliness token, and the set
  of services alive. A message that fails to decode is counted, logged once per key, dropped.
- :class:`SingletonClaim` makes sure only one instance of a service runs on a cell (every
  service of the cell is a singleton: ``docs/containers.md``, "Scaling").
"""

from __future__ import annotations

import json
import logging
import os
import re
import secrets
import socket
import threading
import time
import typing
from collections.abc import Callable
from concurrent.futures import Executor
from typing import Any, TypeVar

import msgspec
import zenoh

import schemas
from schemas import keys
from services.common import bus_security
from services.common.config import BusConfig, CellConfig

T = TypeVar("T")
R = TypeVar("R")
log = logging.getLogger("bus")


class BusError(RuntimeError):
    """Base of the bus errors."""


class QueryTimeout(BusError):
    """Nobody answered a query within its deadline."""


class QueryFailed(BusError):
    """A query was answered with an error, or with something that did not decode."""


class AlreadyRunning(BusError):
    """Another instance of a singleton service is alive on the same cell."""


class NoRouter(BusError):
    """The cell's Zenoh router could not be reached within the deadline."""


def zenoh_config(bus: BusConfig, *, router: bool = False, peer: bool = False, identity: str = "") -> zenoh.Config:
    """The Zenoh configuration of a session: with ``router`` the local router's; with ``peer`` a peer's (listening
    on ``bus.listen``: one of ``bus.peers``); else a client's, which only connects to the router. With
    ``bus.tls_dir`` the session shows ``identity``'s certificate (the router's with ``router``), requires one of the
    cell's CA at the other end of each link, and enforces the cell's access control (bus_security)."""
    conf = zenoh.Config()

    def put(path: str, value: Any) -> None:
        conf.insert_json5(path, json.dumps(value))

    listen = bus.router_listen if router else bus.listen if peer else []
    connect = [] if router else bus.connect
    put("mode", "router" if router else "peer" if peer else "client")
    put("listen/endpoints", listen)
    put("connect/endpoints", connect)
    if bus.tls_dir:
        plain = [e for e in listen + connect if not e.startswith("tls/")]
        if plain:
            raise bus_security.SecurityError(f"bus.tls_dir is set: every endpoint must be tls/, not {', '.join(plain)}")
        who = bus_security.ROUTER if router else identity
        if not who:
            raise bus_security.SecurityError("bus.tls_dir is set: a session needs an identity (its certificate)")
        put("transport/link/tls", bus_security.tls_block(bus.tls_dir, who))
        put("access_control", bus_security.access_control())
    put("scouting/multicast/enabled", bus.multicast_scouting)
    put("connect/timeout_ms", {"router": -1, "peer": -1, "client": 0})
    put("connect/exit_on_failure", {"router": False, "peer": False, "client": False})
    put(
        "connect/retry",
        {"period_init_ms": bus.connect_retry_ms, "period_max_ms": bus.connect_retry_max_ms,
         "period_increase_factor": 1.5},
    )
    if router:
        # The local router only routes: it keeps no storage and runs no admin plugin.
        put("adminspace/enabled", False)
    return conf


ROUTER_WAIT_S = 30.0  # a client session waits this long for the router (a service started before it) [s]


def _open_session(bus: BusConfig, peer: bool, who: str, identity: str) -> zenoh.Session:
    """A peer opens at once (it links to the others as they come); a client needs the router, and tries again
    until ``ROUTER_WAIT_S`` (between tries a stop signal is handled)."""
    conf = zenoh_config(bus, peer=peer, identity=identity)
    deadline = time.monotonic() + ROUTER_WAIT_S
    while True:
        try:
            return zenoh.open(conf)
        except zenoh.ZError as exc:
            if peer or time.monotonic() >= deadline:
                raise NoRouter(f"{who}: no Zenoh router at {', '.join(bus.connect)} within {ROUTER_WAIT_S:.0f} s: "
                               f"{exc}") from None
        time.sleep(0.1)


class Bus:
    """One service's typed view of the Zenoh session."""

    def __init__(self, config: CellConfig, service: str, *, identity: str = "") -> None:
        """``identity``: the certificate the session shows on a TLS bus (bus_security); the service's by default."""
        self.cell_id = config.cell_id
        self.service = service
        self.peer = service in config.bus.peers
        self.session = _open_session(config.bus, self.peer, service, identity or service)
        self.decode_errors = 0
        self.callback_errors = 0  # subscriber callbacks that raised (counted; logged the first time and every 1000th)
        self._warned: set[str] = set()
        self._entities: list[Any] = []
        self._lock = threading.Lock()
        self._token: zenoh.LivelinessToken | None = None

    # ---- lifecycle --------------------------------------------------------------------------

    def close(self) -> None:
        """Undeclare everything and close the session (idempotent)."""
        with self._lock:
            entities, self._entities = self._entities, []
        for ent in reversed(entities):
            try:
                ent.undeclare()
            except Exception:  # noqa: BLE001 - closing must not fail half-way
                pass
        if self._token is not None:
            try:
                self._token.undeclare()
            except Exception:  # noqa: BLE001
                pass
            self._token = None
        try:
            self.session.close()
        except Exception:  # noqa: BLE001
            pass

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def declare_alive(self) -> None:
        """Declare the service's liveliness token: call it once the service serves its queries."""
        if self._token is None:
            self._token = self.session.liveliness().declare_token(keys.alive(self.cell_id, self.service))

    # ---- decode accounting -----------------------------------------------------------------

    def _decode(self, payload: bytes, type_: type[T], key: str) -> T | None:
        try:
            return schemas.decode(payload, type_)
        except schemas.DecodeError as exc:
            self.decode_errors += 1
            if key not in self._warned:
                self._warned.add(key)
                log.warning("dropping undecodable message on %s as %s: %s (logged once per key)", key, type_, exc)
            return None

    # ---- publish / subscribe ---------------------------------------------------------------

    def publisher(self, key: str, *, express: bool = False, drop: bool = True) -> Publisher:
        """A publisher for one key; ``express`` sends at once (no batching) for the hot path. On a
        :class:`keys.Topic` it puts only the topic's message type."""
        pub = self.session.declare_publisher(
            key,
            express=express,
            congestion_control=zenoh.CongestionControl.DROP if drop else zenoh.CongestionControl.BLOCK,
            priority=zenoh.Priority.REAL_TIME if express else zenoh.Priority.DATA,
        )
        self._entities.append(pub)
        return Publisher(pub, key.message if isinstance(key, keys.Topic) else None, key)

    def subscribe(self, key: str, type_: type[T], callback: Callable[[T], None], *,
                  direct: bool = False) -> Subscription:
        """Call ``callback(msg)`` for every message on ``key`` that decodes as ``type_``, until the returned
        subscription is undeclared (or the bus closed).

        ``direct`` runs the callback on Zenoh's receiving thread instead of handing it to a Python
        thread of zenoh-python's (one thread switch less on the 4 ms loop): only for callbacks that
        return quickly, since that thread carries everything else arriving on the link.
        """

        _same_type(key, "message", type_)
        failures = 0

        def on_sample(sample: zenoh.Sample) -> None:
            nonlocal failures
            msg = self._decode(sample.payload.to_bytes(), type_, str(sample.key_expr))
            if msg is None:
                return
            try:
                callback(msg)
            except Exception:  # noqa: BLE001 - a handler bug must not kill the subscriber
                failures += 1
                self.callback_errors += 1
                # the first with its traceback, then every 1000th: a 250 Hz stream must not drown the log
                if failures == 1 or failures % 1000 == 0:
                    log.exception("subscriber callback on %s failed (%d times so far)", key, failures)

        handler = zenoh.handlers.Callback(on_sample, indirect=False) if direct else on_sample
        subscriber = self.session.declare_subscriber(key, handler)
        with self._lock:
            self._entities.append(subscriber)
        return Subscription(self, subscriber)

    def _forget(self, entity: Any) -> None:
        with self._lock:
            if entity in self._entities:
                self._entities.remove(entity)

    # ---- queries ------------------------------------------------------------------------------

    def queryable(
        self, key: str, request_type: Any, handler: Callable[[Any], Any], executor: Executor | None = None
    ) -> None:
        """Answer queries on ``key``: ``handler(request) -> reply struct``.

        A request that does not decode, or a handler that raises, is answered with an error
        reply carrying the reason; the queryable keeps serving. A handler that blocks (device
        I/O, queries of its own) must be given an ``executor``, so it runs off Zenoh's threads.
        """
        _same_type(key, "request", request_type)

        def on_query(query: zenoh.Query) -> None:
            if executor is None:
                answer(query)
            else:
                executor.submit(answer, query)

        def answer(query: zenoh.Query) -> None:
            # The query is finalised (the querier told there is nothing more) as the block ends, not when the
            # object is collected: a handler frame caught in a reference cycle (an exception from deep in a
            # device client) would otherwise keep it, and the querier waiting, until the next GC pass.
            with query:
                payload = query.payload.to_bytes() if query.payload is not None else b""
                try:
                    request = schemas.decode(payload, request_type)
                except schemas.DecodeError as exc:
                    self.decode_errors += 1
                    query.reply_err(f"bad request: {exc}".encode())
                    return
                try:
                    reply = handler(request)
                except Exception as exc:  # noqa: BLE001
                    log.exception("query handler on %s failed", key)
                    query.reply_err(f"{type(exc).__name__}: {exc}".encode())
                    return
                query.reply(query.key_expr, schemas.encode(reply))

        self._entities.append(self.session.declare_queryable(key, on_query))

    def query(self, key: str, request: Any, reply_type: type[R], timeout: float) -> R:
        """Send ``request`` and return the first reply; raises :class:`QueryTimeout` or :class:`QueryFailed`.

        Replies are not consolidated: under Zenoh's default (latest per key) the first reply is held until
        every queryable the query reached has said it has nothing more, so one that never finishes (a frozen
        replica, a query object kept alive) would turn an answered query into a timeout.
        """
        _same_type(key, "reply", reply_type)
        if isinstance(key, keys.Query) and not isinstance(request, key.request):
            raise TypeError(f"{key} takes a {_name(key.request)} request, not {type(request).__name__}")
        t0 = time.monotonic()
        replies = self.session.get(key, payload=schemas.encode(request), timeout=timeout,
                                   consolidation=zenoh.ConsolidationMode.NONE)
        for reply in replies:
            if reply.ok is not None:
                try:
                    return schemas.decode(reply.ok.payload.to_bytes(), reply_type)
                except schemas.DecodeError as exc:
                    raise QueryFailed(f"reply on {key} did not decode as {reply_type.__name__}: {exc}") from None
            err = reply.err.payload.to_bytes().decode(errors="replace") if reply.err is not None else "error reply"
            if err == "Timeout":  # zenoh's own answer when the queryable did not reply in time
                raise QueryTimeout(f"no answer on {key} within {timeout:.3f} s")
            raise QueryFailed(f"{key}: {err}")
        if time.monotonic() - t0 < 0.5 * timeout:  # ended at once: no queryable this session knows of
            raise QueryTimeout(f"nobody serves {key} (the query ended with no reply, before its {timeout:.3f} s)")
        raise QueryTimeout(f"no answer on {key} within {timeout:.3f} s")

    # ---- liveliness ---------------------------------------------------------------------------

    def alive_services(self, timeout: float = 0.5) -> set[str]:
        """The services whose liveliness token is present now."""
        out: set[str] = set()
        for reply in self.session.liveliness().get(keys.alive_all(self.cell_id), timeout=timeout):
            if reply.ok is not None:
                out.add(keys.service_of_alive(str(reply.ok.key_expr)))
        return out

    def watch_alive(self, callback: Callable[[str, bool], None]) -> None:
        """Call ``callback(service, alive)`` for each token present now and on every change."""

        def on_sample(sample: zenoh.Sample) -> None:
            callback(keys.service_of_alive(str(sample.key_expr)), sample.kind == zenoh.SampleKind.PUT)

        sub = self.session.liveliness().declare_subscriber(keys.alive_all(self.cell_id), on_sample, history=True)
        self._entities.append(sub)


class Subscription:
    """One subscriber of a :class:`Bus`; :meth:`undeclare` ends it before the bus closes."""

    def __init__(self, bus: Bus, subscriber: Any) -> None:
        self._bus, self._subscriber = bus, subscriber

    def undeclare(self) -> None:
        self._bus._forget(self._subscriber)
        try:
            self._subscriber.undeclare()
        except Exception:  # noqa: BLE001 - the session may be closed already
            pass


def _name(t: Any) -> str:
    return getattr(t, "__name__", str(t))


def _same_type(key: str, what: str, given: Any) -> None:
    """A typed key (:class:`keys.Topic`, :class:`keys.Query`) pairs only with its own types: raise TypeError when
    ``given`` is not the key's ``what`` ('message', 'request' or 'reply'). A plain string key is not checked. A
    queryable may take a member of a union request (it refuses the others as bad requests) or ``msgspec.Raw`` (its
    handler decodes the request itself, to answer a malformed one in kind)."""
    declared = getattr(key, what, None) if isinstance(key, keys.Topic | keys.Query) else None
    narrower = what == "request" and (given is msgspec.Raw or given in typing.get_args(declared))
    if declared is not None and given is not declared and not narrower:
        raise TypeError(f"{key} carries {_name(declared)} as its {what}, not {_name(given)}")


class Publisher:
    """A typed publisher: ``put(struct)``; on a :class:`keys.Topic`, only a struct of the topic's message type."""

    def __init__(self, pub: zenoh.Publisher, message: Any = None, key: str = "") -> None:
        self._pub, self._message, self._key = pub, message, key

    def put(self, msg: Any) -> None:
        if self._message is not None and not isinstance(msg, self._message):
            raise TypeError(f"{self._key} carries {_name(self._message)}, not {type(msg).__name__}")
        self._pub.put(schemas.encode(msg))

    def undeclare(self) -> None:
        self._pub.undeclare()


# ---- one instance per cell ------------------------------------------------------------------

CLAIM_SETTLE_S = 0.2  # wait this long after declaring a claim for a rival's to arrive (tokens travel in < 1 ms here)
CLAIM_LINGER_S = 2.0  # an older claim still there after this long is a live instance (a SIGKILLed one's goes in ~3 ms)
CLAIM_ROUTER_TIMEOUT_S = 30.0  # the claim needs the router: without it no rival could be seen
_CLAIM_POLL_S = 0.05
_UNSAFE_CHUNK = re.compile(r"[^A-Za-z0-9_.]")  # "-" separates the parts


class SingletonClaim:
    """Hold the claim of being ``service`` on the cell; refuse to start when another instance holds one.

    Every instance declares, on its own short client session to the router, a liveliness token
    ``alive/<service>/<instance>`` where ``<instance>`` starts with its start time (fixed-width hex
    nanoseconds), then the host and pid. Under ``alive/<service>`` it is invisible to
    :meth:`Bus.watch_alive` and :meth:`Bus.alive_services` (they match one chunk). After
    ``settle_s`` it looks at every token under ``alive/<service>/**`` (the rivals' claims and the
    service's own ``alive/<service>`` token): if none is older than its own, it is the instance;
    else it waits up to ``linger_s`` for the older ones to go (a killed predecessor's token goes
    when the router sees its TCP connection close, milliseconds), and raises
    :class:`AlreadyRunning` naming the one that stayed. Two instances starting together see each
    other's claims and the younger one gives way; one that starts later always sees the incumbent.
    (The order is the start time: on one host one clock, across hosts NTP keeps the window to
    instances started within the clock skew of each other.)

    ``stop`` ends the waits early: the claim then returns without being held (:attr:`held` False).
    """

    def __init__(
        self,
        config: CellConfig,
        service: str,
        *,
        settle_s: float = CLAIM_SETTLE_S,
        linger_s: float = CLAIM_LINGER_S,
        router_timeout_s: float = CLAIM_ROUTER_TIMEOUT_S,
        stop: threading.Event | None = None,
    ) -> None:
        self.config, self.service = config, service
        self.settle_s, self.linger_s, self.router_timeout_s = settle_s, linger_s, router_timeout_s
        self.stop = stop if stop is not None else threading.Event()
        host = _UNSAFE_CHUNK.sub("_", socket.gethostname()) or "host"
        self.instance = f"{time.time_ns():016x}-{host}-{os.getpid()}-{secrets.token_hex(2)}"
        self.key = f"{keys.alive(config.cell_id, service)}/{self.instance}"
        self.held = False
        self._session: zenoh.Session | None = None
        self._token: zenoh.LivelinessToken | None = None

    def __enter__(self) -> SingletonClaim:
        try:
            self.acquire()
        except BaseException:
            self.release()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def acquire(self) -> None:
        """Claim the service; raises :class:`AlreadyRunning` or :class:`NoRouter`."""
        self._session = self._open()
        if self._session is None:
            return
        self._token = self._session.liveliness().declare_token(self.key)
        if self.stop.wait(self.settle_s):
            return
        started = time.monotonic()
        deadline = started + self.linger_s
        waited_for: list[str] = []
        while True:
            older = self.older_instances()
            if not older:
                self.held = True
                if waited_for:
                    log.info("%s: the previous instance's token (%s) went after %.2f s", self.service,
                             _describe(next((i for i in waited_for if i), "")), time.monotonic() - started)
                return
            waited_for = older
            if time.monotonic() >= deadline:
                holder = next((i for i in older if i), "")  # a claim says who; the bare alive token does not
                raise AlreadyRunning(
                    f"{self.service} is already running on cell {self.config.cell_id} ({_describe(holder)}); "
                    "every service is a singleton on its cell (two would command the robot, or own its state, twice): "
                    "not starting; stop the other one first"
                )
            if self.stop.wait(_CLAIM_POLL_S):
                return

    def older_instances(self) -> list[str]:
        """Instance parts of the claims older than ours ('' is the service's own alive token), oldest first."""
        assert self._session is not None
        base = keys.alive(self.config.cell_id, self.service)
        found: set[str] = set()
        for reply in self._session.liveliness().get(f"{base}/**", timeout=1.0):
            if reply.ok is not None:
                key = str(reply.ok.key_expr)
                found.add(key[len(base) + 1:] if key != base else "")
        return sorted(i for i in found if i < self.instance)

    def release(self) -> None:
        """Drop the claim and close its session (idempotent)."""
        self.held = False
        if self._token is not None:
            try:
                self._token.undeclare()
            except Exception:  # noqa: BLE001 - closing must not fail half-way
                pass
            self._token = None
        if self._session is not None:
            try:
                self._session.close()
            except Exception:  # noqa: BLE001
                pass
            self._session = None

    def _open(self) -> zenoh.Session | None:
        """A client session to the router (no listener, no peer links), retried until ``router_timeout_s``."""
        bus = self.config.bus
        deadline = time.monotonic() + self.router_timeout_s
        while True:
            try:
                return zenoh.open(zenoh_config(bus, identity=self.service))
            except zenoh.ZError as exc:
                if time.monotonic() >= deadline:
                    raise NoRouter(
                        f"{self.service}: no Zenoh router at {', '.join(bus.connect)} within "
                        f"{self.router_timeout_s:.0f} s "
                        f"(needed to check that no other {self.service} runs on cell {self.config.cell_id}): {exc}"
                    ) from None
            if self.stop.wait(0.25):
                return None


def _describe(instance: str) -> str:
    """Who holds a claim, from its instance part (time-host-pid-random), for the refusal message."""
    if not instance:
        return "its liveliness token is on the bus"
    stamp, _, rest = instance.partition("-")
    host, _, rest = rest.partition("-")
    pid = rest.split("-")[0]
    try:
        since = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(int(stamp, 16) / 1e9))
    except ValueError:
        since = "unknown time"
    return f"pid {pid} on host {host}, started {since}"
