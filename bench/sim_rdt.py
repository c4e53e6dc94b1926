"""The simulated Net F/T's stream timing (services/sim_robot/rdt.py), as one JSON document on stdout.

tests/test_sim_rdt.py checks the stream's order and counts; how well it keeps time on this machine is here. An
RdtServer in this process (its thread at normal priority, as in the tests), a raw UDP client in the main thread.

- ``stream``: an infinite stream at ``--rate`` for ``--seconds``: records per second received (over the span
  they arrived in) against the rate, the time between records at the client [ms] (median, p99, max), samples
  skipped (the gaps in ft_sequence, and the server's ``missed``), the server's ``max_gap_us``.
- ``stop``: ``RdtServer.stop()`` while streaming, ``--stops`` times: how long it takes [ms] (its thread
  looks at the stop event at least every 50 ms).

    .venv/bin/python bench/sim_rdt.py [--rate 1000] [--seconds 2] [--stops 10]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import struct
import time
from typing import Any

import numpy as np
from _cell import distribution_ms

from services.sim_robot.rdt import RdtServer

START, STOP = 0x0002, 0x0000
RECORD = struct.Struct(">III6i")  # rdt_sequence, ft_sequence, status, counts


def _request(command: int, count: int = 0) -> bytes:
    return struct.pack(">HHI", 0x1234, command, count)


def _sample() -> tuple[np.ndarray, int]:
    return np.zeros(6), 0


def _client(server: RdtServer) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.connect(("127.0.0.1", server.port))
    sock.settimeout(1.0)
    return sock


def stream(rate_hz: float, seconds: float) -> dict[str, Any]:
    arrivals, ft = [], []
    with RdtServer(_sample, port=0, rate_hz=rate_hz) as server, _client(server) as sock:
        sock.send(_request(START))
        t_end = time.perf_counter() + seconds
        while time.perf_counter() < t_end:
            data = sock.recv(64)
            arrivals.append(time.perf_counter())
            ft.append(RECORD.unpack(data)[1])
        sock.send(_request(STOP))
        stats = server.stats
    span = arrivals[-1] - arrivals[0]
    skipped = int(np.sum(np.diff(ft) - 1))
    return {"rate_hz": rate_hz, "seconds": seconds, "records": len(ft),
            "records_per_s": round((len(ft) - 1) / span, 1) if span > 0 else None,
            "between_records": distribution_ms(list(np.diff(arrivals))), "samples_skipped": skipped,
            "server_missed": stats["missed"], "server_max_gap_us": stats["max_gap_us"]}  # fmt: skip


def stop(trials: int) -> dict[str, Any]:
    took = []
    for _ in range(trials):
        server = RdtServer(_sample, port=0)
        server.start()
        with _client(server) as sock:
            sock.send(_request(START))
            for _ in range(5):
                sock.recv(64)
            t0 = time.perf_counter()
            server.stop(timeout_s=10.0)
            took.append(time.perf_counter() - t0)
    return distribution_ms(took)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rate", type=float, default=1000.0, help="the server's rate_hz")
    parser.add_argument("--seconds", type=float, default=2.0, help="length of the stream [s]")
    parser.add_argument("--stops", type=int, default=10)
    args = parser.parse_args()
    load_start = round(os.getloadavg()[0], 2)
    out = {
        "bench": "sim_rdt",
        "cpu_count": os.cpu_count(),
        "stream": stream(args.rate, args.seconds),
        "stop": stop(args.stops),
        "load_average_1min": {"start": load_start, "end": round(os.getloadavg()[0], 2)},
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
