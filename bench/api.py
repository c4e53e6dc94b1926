"""The API under load, as one JSON document on stdout.

What it measures
- **REST latency** under ``--rest-clients`` (50) concurrent clients, each sending GET requests back
  to back for ``--rest-seconds``: p50, p99, max [ms] and requests per second, for ``GET /process``
  (the latest bus state) and ``GET /health`` (a document built per request). The clients run in
  their own process (one asyncio loop, a minimal keep-alive HTTP/1.1 client), so their cost does not
  land on the API or the measured loop.
- **WebSocket fan-out** to ``--ws-clients`` (20) clients subscribed to joints (the API at its
  highest rate, ``api.ws_rate_hz`` = 50 Hz) while joint state is published at 250 Hz: messages per
  second each client gets, and the latency from publishing a state to a client receiving it
  (p50, p99 [ms], the stamp is the publisher's ``CLOCK_MONOTONIC``, shared by the processes).
- **Loop latency with and without clients**: a stand-in of the EGM loop on the same bus — this
  process publishes ``JointState`` at 250 Hz (as egm_gateway does) and a child process answers each
  with a ``JointCommand`` (as motion does); the round trip (p50, p99, max [ms]) is measured idle,
  with the WebSocket clients, and with the REST clients. The API subscribes to the same joint
  state, so a fan-out that slowed the bus would show here.
- **CPU** share of the api process in each phase, and of the REST clients' process [cores]; the
  machine's load average at start and end (other work shares the cores and shows in the latencies).

How: a private cell (own router in this process, free ports), the api service as a child process
(``python -m services.api``, recordings and audit log in a temporary directory), the echo peer and
the client groups as children of this script (``--role``). Logs go to stderr.

    .venv/bin/python bench/api.py [--seconds 10] [--rest-clients 50] [--ws-clients 20]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import schemas  # noqa: E402
from schemas import keys  # noqa: E402
from services.common import localcell  # noqa: E402
from services.common.bus import Bus  # noqa: E402

log = logging.getLogger("bench.api")
PERIOD_S = 0.004  # 250 Hz, the EGM rate


def percentiles(values_s: list[float]) -> dict[str, float]:
    if not values_s:
        return {"n": 0}
    ms = np.asarray(values_s) * 1e3
    return {"n": int(ms.size), "p50_ms": round(float(np.percentile(ms, 50)), 3),
            "p99_ms": round(float(np.percentile(ms, 99)), 3),
            "max_ms": round(float(ms.max()), 3)}  # fmt: skip


# ---- roles run as children ---------------------------------------------------------------------


def run_echo(env: dict[str, str], seconds: float) -> None:
    """motion's stand-in: answer every joint state with a joint command."""
    cfg = localcell.load(env)
    with Bus(cfg, "motion") as bus:
        pub = bus.publisher(keys.robot_command(cfg.cell_id), express=True)

        def on_state(st: schemas.JointState) -> None:
            pub.put(schemas.JointCommand(stamp=st.stamp, state_seq=st.seq, position=st.position, source="echo"))

        bus.subscribe(keys.robot_state(cfg.cell_id), schemas.JointState, on_state)
        bus.declare_alive()
        time.sleep(seconds)


async def _ws_clients(port: int, n: int, seconds: float) -> dict[str, Any]:
    from websockets.asyncio.client import connect

    times: list[list[float]] = [[] for _ in range(n)]
    latencies: list[float] = []
    url = f"ws://127.0.0.1:{port}/api/v1/ws"

    async def one(i: int) -> None:
        async with connect(url, open_timeout=10) as ws:
            await ws.send(json.dumps({"subscribe": ["joints"]}))
            seen_first = False
            t_end = time.monotonic() + seconds
            while (left := t_end - time.monotonic()) > 0:
                try:
                    raw = await asyncio.wait_for(ws.recv(), timeout=left)
                except TimeoutError:
                    break
                msg = json.loads(raw)
                if msg["topic"] == "joints" and msg["data"]["received_at"] > 0:
                    if (snapshot := not seen_first):  # the latest state, sent on subscribing: not a live one
                        seen_first = True
                    if snapshot:
                        continue
                    now = time.monotonic()
                    times[i].append(now)
                    latencies.append(now - msg["data"]["received_at"])

    await asyncio.gather(*(one(i) for i in range(n)))
    # the rate while joint state was being published: messages over the span they arrived in
    rates = [(len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 else 0.0 for t in times]
    return {"clients": n, "rate_hz_min": round(min(rates), 2), "rate_hz_mean": round(float(np.mean(rates)), 2),
            "messages": sum(len(t) for t in times), "latency": percentiles(latencies)}  # fmt: skip


async def _hammer(port: int, path: str, t_end: float, latencies: list[float]) -> int:
    """GET ``path`` back to back on one keep-alive connection until ``t_end``; returns the non-200 answers.

    A minimal HTTP/1.1 client on asyncio streams: httpx spent 6x the server's CPU per request, so the
    clients, not the API, set the pace on a 2-core machine.
    """
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    request = f"GET /api/v1{path} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n".encode()
    errors = 0
    try:
        while time.monotonic() < t_end:
            t0 = time.monotonic()
            writer.write(request)
            head = await reader.readuntil(b"\r\n\r\n")
            length = next(int(line.split(b":")[1]) for line in head.split(b"\r\n")
                          if line.lower().startswith(b"content-length"))
            await reader.readexactly(length)
            latencies.append(time.monotonic() - t0)
            errors += not head.startswith(b"HTTP/1.1 200")
    finally:
        writer.close()
    return errors


async def _rest_clients(port: int, n: int, seconds: float) -> dict[str, Any]:
    out: dict[str, Any] = {"clients": n, "seconds": seconds}
    for path in ("/process", "/health"):
        latencies: list[float] = []
        t0 = time.monotonic()
        errors = await asyncio.gather(*(_hammer(port, path, t0 + seconds / 2, latencies) for _ in range(n)))
        out[path] = {**percentiles(latencies), "requests_per_s": round(len(latencies) / (time.monotonic() - t0), 1),
                     "errors": sum(errors)}  # fmt: skip
    return out


def run_clients(role: str, port: int, n: int, seconds: float) -> None:
    result = asyncio.run(_ws_clients(port, n, seconds) if role == "ws" else _rest_clients(port, n, seconds))
    print(json.dumps(result))


# ---- the bench -------------------------------------------------------------------------------


class Loop:
    """Publishes joint state at 250 Hz and times each echoed command."""

    def __init__(self, cfg: Any, bus: Bus) -> None:
        self.pub = bus.publisher(keys.robot_state(cfg.cell_id), express=True)
        self.sent: dict[int, float] = {}
        self.rtts: list[float] = []
        self.seq = 0
        self.late_ticks = 0
        bus.subscribe(keys.robot_command(cfg.cell_id), schemas.JointCommand, self._on_command)

    def _on_command(self, cmd: schemas.JointCommand) -> None:
        t = time.monotonic()
        sent = self.sent.pop(cmd.state_seq, None)
        if sent is not None:
            self.rtts.append(t - sent)

    def run(self, seconds: float) -> dict[str, Any]:
        self.rtts, self.late_ticks = [], 0
        start = time.monotonic()
        next_t = start
        ticks = 0
        while (now := time.monotonic()) < start + seconds:
            if now > next_t + PERIOD_S:
                self.late_ticks += 1
                next_t = now
            self.seq += 1
            ticks += 1
            self.sent[self.seq] = time.monotonic()
            self.pub.put(schemas.JointState(stamp=self.seq * PERIOD_S, seq=self.seq,
                                            position=[0.001 * (self.seq % 1000)] * 6,
                                            velocity=[0.0] * 6, received_at=time.monotonic(), armed=True))  # fmt: skip
            next_t += PERIOD_S
            time.sleep(max(0.0, next_t - time.monotonic()))
        time.sleep(0.05)
        lost = len(self.sent)
        self.sent.clear()
        return {"states": ticks, "unanswered": lost, "late_ticks": self.late_ticks,
                "round_trip": percentiles(self.rtts)}


CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_s(pid: int) -> float:
    """CPU time (user + system) a process has used [s]."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def child(role: str, env: dict[str, str], *args: str) -> subprocess.Popen[str]:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--role", role, *args]
    return subprocess.Popen(cmd, env={**os.environ, **env, "PYTHONPATH": str(ROOT)}, stdout=subprocess.PIPE, text=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=10.0, help="length of each phase [s]")
    parser.add_argument("--rest-clients", type=int, default=50)
    parser.add_argument("--ws-clients", type=int, default=20)
    parser.add_argument("--role", choices=["bench", "echo", "ws", "rest"], default="bench", help=argparse.SUPPRESS)
    parser.add_argument("--port", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role == "echo":
        run_echo(dict(os.environ), args.seconds)
        return
    if args.role in ("ws", "rest"):
        run_clients(args.role, args.port, args.ws_clients if args.role == "ws" else args.rest_clients, args.seconds)
        return

    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(name)s: %(message)s")
    load_start = round(os.getloadavg()[0], 2)  # other work on the machine shares its cores
    with tempfile.TemporaryDirectory(prefix="bench_api") as tmp:
        env = localcell.cell_env("bapi", CELL__API__WS_RATE_HZ="50", CELL__API__RECORDINGS_DIR=f"{tmp}/rec",
                                 CELL__API__AUDIT_LOG=f"{tmp}/audit.jsonl", CELL__LOG__LEVEL="WARNING")  # fmt: skip
        cfg = localcell.load(env)
        port = cfg.api.port
        phases = 4 * args.seconds + 30
        with localcell.router(cfg), localcell.services(["api"], env) as procs, Bus(cfg, "egm_gateway") as bus:
            api_pid = procs["api"].pid
            cpu: dict[str, float] = {}
            bus.declare_alive()
            echo = child("echo", env, "--seconds", str(phases))
            try:
                state_pub = bus.publisher(keys.process_state(cfg.cell_id), drop=False)
                state = schemas.ProcessState(stamp=0.0, state="home", packml="Idle", job="", step_count=3)
                deadline = time.monotonic() + 60
                while not {"api", "motion"} <= bus.alive_services() and time.monotonic() < deadline:
                    time.sleep(0.2)
                _wait_http(port, deadline)
                loop = Loop(cfg, bus)
                loop.run(1.0)  # warm up: peers linked, the API's subscription matched
                stop = threading.Event()
                threading.Thread(target=_keep_publishing, args=(state_pub, state, stop), daemon=True).start()
                log.info("loop without clients")
                c0, t0 = cpu_s(api_pid), time.monotonic()
                idle = loop.run(args.seconds)
                cpu["no_clients"] = (cpu_s(api_pid) - c0) / (time.monotonic() - t0)
                log.info("loop with %d WebSocket clients", args.ws_clients)
                ws = child("ws", env, "--port", str(port), "--ws-clients", str(args.ws_clients),
                           "--seconds", str(args.seconds + 2))  # fmt: skip
                time.sleep(1.0)  # connected
                c0, t0 = cpu_s(api_pid), time.monotonic()
                with_ws = loop.run(args.seconds)
                cpu["ws_clients"] = (cpu_s(api_pid) - c0) / (time.monotonic() - t0)
                ws_result = json.loads(ws.communicate(timeout=60)[0])
                log.info("loop with %d REST clients", args.rest_clients)
                rest = child("rest", env, "--port", str(port), "--rest-clients", str(args.rest_clients),
                             "--seconds", str(args.seconds))  # fmt: skip
                c0, t0 = cpu_s(api_pid), time.monotonic()
                c_client = cpu_s(rest.pid)
                with_rest = loop.run(args.seconds)
                cpu["rest_clients"] = (cpu_s(api_pid) - c0) / (time.monotonic() - t0)
                cpu["rest_client_process"] = (cpu_s(rest.pid) - c_client) / (time.monotonic() - t0)
                rest_result = json.loads(rest.communicate(timeout=120)[0])
                stop.set()
            finally:
                echo.terminate()
                echo.wait(10)
    print(json.dumps({
        "bench": "api",
        "cpu_count": os.cpu_count(),
        "load_average_1min": {"start": load_start, "end": round(os.getloadavg()[0], 2)},
        "seconds_per_phase": args.seconds,
        "rest": rest_result,
        "websocket": ws_result,
        "loop": {"no_clients": idle, "ws_clients": with_ws, "rest_clients": with_rest},
        "api_cpu_cores": {k: round(v, 3) for k, v in cpu.items()},  # CPU share of the api process in each phase
    }, indent=2))  # fmt: skip


def _keep_publishing(pub: Any, state: Any, stop: threading.Event) -> None:
    while not stop.wait(0.5):
        pub.put(state)


def _wait_http(port: int, deadline: float) -> None:
    import httpx

    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/v1/health", timeout=1.0).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    raise RuntimeError("the api did not answer in time")


if __name__ == "__main__":
    main()
