"""Shared helpers of the EGM and simulator benchmarks: a private cell on free ports, service processes, health records.

A bench cell is a Zenoh router in the bench's own process (as tests/cellkit.py does) and some
``python -m services.<name>`` child processes, on a cell id, router, EGM, RWS, RDT and API ports of
its own, so a bench can run beside a running cell. Process CPU and RSS come from
``loop_latency.sample`` (/proc).
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import subprocess
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import schemas
from schemas import keys
from services.common import config as config_mod
from services.common import localcell
from services.common.bus import Bus
from services.common.config import CellConfig

log = logging.getLogger("bench")


class BenchError(RuntimeError):
    """The bench could not measure: a service did not come up, died, or a wait ran out."""


free_port = localcell.free_port


def cell_env(**overrides: str) -> dict[str, str]:
    """CELL__ variables giving the bench its own cell id, router, EGM, RWS, RDT and API ports."""
    return localcell.cell_env("bench", **overrides)


def load(env: dict[str, str]) -> CellConfig:
    return config_mod.load(environ=dict(os.environ) | env)


router = localcell.router


def services(names: list[str],
             env: dict[str, str]) -> contextlib.AbstractContextManager[dict[str, subprocess.Popen[bytes]]]:
    """``python -m services.<name>`` for each name, output to stderr; SIGTERM, then SIGKILL, at the end."""
    return localcell.services(names, env)


def check_running(procs: dict[str, subprocess.Popen[bytes]]) -> None:
    dead = {name: p.returncode for name, p in procs.items() if p.poll() is not None}
    if dead:
        raise BenchError(f"service process(es) exited: {dead}")


def wait_until(predicate: Callable[[], bool], timeout: float, what: str,
               procs: dict[str, subprocess.Popen[bytes]] | None = None) -> None:
    """Poll ``predicate`` every 0.2 s; BenchError naming ``what`` after ``timeout`` [s] or if a process died."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if procs is not None:
            check_running(procs)
        if time.monotonic() > deadline:
            raise BenchError(f"{what}: not within {timeout:.0f} s")
        time.sleep(0.2)


class HealthLog:
    """Every ServiceHealth of some services and every EgmStats, with the bench's receive time (monotonic [s])."""

    def __init__(self, bus: Bus, services: list[str]) -> None:
        self._cond = threading.Condition()
        self.health: dict[str, list[tuple[float, schemas.ServiceHealth]]] = {name: [] for name in services}
        self.egm_stats: list[tuple[float, schemas.EgmStats]] = []
        for name in services:
            bus.subscribe(keys.health(bus.cell_id, name), schemas.ServiceHealth, self._on_health)
        bus.subscribe(keys.egm_stats(bus.cell_id), schemas.EgmStats, self._on_stats)

    def _on_health(self, h: schemas.ServiceHealth) -> None:
        with self._cond:
            self.health[h.service].append((time.monotonic(), h))
            self._cond.notify_all()

    def _on_stats(self, s: schemas.EgmStats) -> None:
        with self._cond:
            self.egm_stats.append((time.monotonic(), s))
            self._cond.notify_all()

    def latest(self, service: str) -> schemas.ServiceHealth | None:
        with self._cond:
            return self.health[service][-1][1] if self.health[service] else None

    def next(self, service: str, timeout: float = 5.0) -> schemas.ServiceHealth:
        """The first health message of ``service`` received after this call."""
        with self._cond:
            seen = len(self.health[service])
            if not self._cond.wait_for(lambda: len(self.health[service]) > seen, timeout):
                raise BenchError(f"no health from {service} within {timeout:.0f} s")
            return self.health[service][-1][1]

    def next_stats(self, timeout: float = 5.0) -> schemas.EgmStats:
        with self._cond:
            seen = len(self.egm_stats)
            if not self._cond.wait_for(lambda: len(self.egm_stats) > seen, timeout):
                raise BenchError(f"no EgmStats within {timeout:.0f} s")
            return self.egm_stats[-1][1]

    def health_between(self, service: str, t0: float, t1: float) -> list[schemas.ServiceHealth]:
        with self._cond:
            return [h for t, h in self.health[service] if t0 < t <= t1]

    def stats_between(self, t0: float, t1: float) -> list[schemas.EgmStats]:
        with self._cond:
            return [s for t, s in self.egm_stats if t0 < t <= t1]


def emit(result: object, out: Path | None, indent: int = 2) -> None:
    """Print a bench's JSON result and, with ``out``, write it there too."""
    text = json.dumps(result, indent=indent)
    print(text)
    if out is not None:
        out.write_text(text + "\n")


def distribution_ms(seconds: list[float]) -> dict[str, float]:
    """Median, p99 and max [ms] of durations [s]."""
    ms = np.asarray(seconds) * 1e3
    return {"median_ms": round(float(np.median(ms)), 4), "p99_ms": round(float(np.percentile(ms, 99)), 4),
            "max_ms": round(float(ms.max()), 4), "n": int(ms.size)}


def over_windows(windows: list[tuple[float, float, float]]) -> dict[str, float | int | None]:
    """Summary of per-window (median, p99, max) [ms]: median of the medians,
    max and median of the p99s, max of the maxima."""
    if not windows:
        return {"median_ms": None, "p99_ms": None, "p99_ms_median_window": None, "max_ms": None, "windows": 0}
    med, p99, top = (np.asarray(c) for c in zip(*windows, strict=True))
    return {"median_ms": round(float(np.median(med)), 4), "p99_ms": round(float(p99.max()), 4),
            "p99_ms_median_window": round(float(np.median(p99)), 4), "max_ms": round(float(top.max()), 4),
            "windows": len(windows)}
