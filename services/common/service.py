"""What every service process does around its ``main(config, stop)``.

``cli("motion", main)`` loads and validates the configuration (exit 2 with the bad key on
error), sets up structured logs, turns SIGTERM and SIGINT into the ``stop`` event, claims the
service on its cell (:class:`services.common.bus.SingletonClaim`: a second instance of the same
service on the same cell exits 3 before it opens anything, with the first one's host, pid and
start time), and runs ``main``. A ``main`` that raises exits 1, so the launcher or the container
runtime sees it.
"""

from __future__ import annotations

import ctypes
import logging
import signal
import sys
import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext

import schemas
from schemas import keys
from services.common import config as config_mod
from services.common import logs
from services.common.bus import AlreadyRunning, Bus, NoRouter, SingletonClaim
from services.common.config import CellConfig, ConfigError

Main = Callable[[CellConfig, threading.Event], None]

PR_SET_NAME = 15  # prctl(2)
EXIT_FAILED = 1  # main raised
EXIT_CONFIG = 2  # the configuration is invalid
EXIT_ALREADY_RUNNING = 3  # another instance of this singleton service is alive on the cell


def name_process(name: str) -> None:
    """Name the calling process in ``/proc/<pid>/comm`` (what ``ps``, ``top`` and the tests see): a service's child
    processes are all ``python`` otherwise. Linux only; elsewhere nothing."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_NAME, ctypes.c_char_p(name.encode()[:15]), 0, 0, 0)
    except (OSError, AttributeError):
        pass


def cli(service: str, main: Main, *, singleton: bool = True) -> None:
    """Entry point of ``python -m services.<service>``; ``singleton``: at most one instance per cell."""
    try:
        cfg = config_mod.load()
    except ConfigError as exc:
        print(f"{service}: configuration error: {exc}", file=sys.stderr)
        sys.exit(EXIT_CONFIG)
    logs.setup(service, cfg.log.level, cfg.log.json)
    log = logging.getLogger(service)
    stop = threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        log.info("%s received, stopping", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    claim: AbstractContextManager[object] = SingletonClaim(cfg, service, stop=stop) if singleton else nullcontext()
    try:
        with claim:
            if not stop.is_set():
                main(cfg, stop)
    except AlreadyRunning as exc:
        log.error("%s", exc)
        sys.exit(EXIT_ALREADY_RUNNING)
    except NoRouter as exc:
        log.error("%s", exc)
        sys.exit(EXIT_FAILED)
    except Exception:
        log.exception("%s failed", service)
        sys.exit(EXIT_FAILED)
    log.info("stopped")


class Health:
    """Publishes the service's :class:`schemas.ServiceHealth` at 1 Hz from a probe function.

    ``probe()`` returns the changing fields (ok, detail, loop_hz, deadline_misses, counters).
    """

    def __init__(self, bus: Bus, probe: Callable[[], dict[str, object]], period: float = 1.0) -> None:
        self._bus = bus
        self._probe = probe
        self._period = period
        self._pub = bus.publisher(keys.health(bus.cell_id, bus.service))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="health", daemon=True)

    def __enter__(self) -> Health:
        """Start reporting, and declare the service alive: everything it serves is declared by now."""
        self._thread.start()
        self._bus.declare_alive()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    def publish_now(self) -> None:
        fields = {"ok": True, **self._probe()}
        fields.setdefault("decode_errors", self._bus.decode_errors)
        if self._bus.callback_errors:  # a handler bug shows in health, not only in the log
            counters = dict(fields.get("counters") or {})  # type: ignore[call-overload]
            counters["callback_errors"] = float(self._bus.callback_errors)
            fields["counters"] = counters
        self._pub.put(schemas.ServiceHealth(stamp=time.monotonic(), service=self._bus.service,
                                            **fields))  # type: ignore[arg-type]

    def _run(self) -> None:
        log = logging.getLogger("health")
        while not self._stop.is_set():
            try:
                self.publish_now()
            except Exception:  # noqa: BLE001 - health must keep trying
                log.exception("health probe failed")
            self._stop.wait(self._period)
