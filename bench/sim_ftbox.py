"""The simulated Net F/T box's own send gaps under load, as one JSON document on stdout.

The box (services/sim_robot/ft_box.py, a child process, its threads under SCHED_FIFO at ``--priority`` where the
host allows) streams RDT at 500 Hz to a raw UDP client in this process while ``--hogs`` busy processes at nice -10
(the simulator's own priority) keep both cores full, ``--seconds`` per round, ``--rounds`` rounds. Per round:
records sent, samples missed and the largest gap between two sends [ms], from the box's own counters. ft's
staleness guard stops the robot at 20 ms without a sample (the real-time job's stops came from these gaps).

    .venv/bin/python bench/sim_ftbox.py [--seconds 20] [--rounds 3] [--hogs 4] [--priority 60]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import struct
import subprocess
import sys
import time
from typing import Any

from services.common.config import load
from services.sim_robot.ft_box import FtBoxProcess

HOG = "import os\nos.nice(-10)\nwhile True:\n    pass"


def round_(seconds: float, hogs: int, priority: int) -> dict[str, Any]:
    box = FtBoxProcess(load(environ={}), "127.0.0.1", 0, priority)
    busy = [subprocess.Popen([sys.executable, "-c", HOG]) for _ in range(hogs)]  # after the box is up: it spawns
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
            sock.bind(("127.0.0.1", 0))
            sock.connect(("127.0.0.1", box.port))
            sock.settimeout(1.0)
            sock.send(struct.pack(">HHI", 0x1234, 0x0002, 0))  # stream until stopped
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                sock.recv(64)
            sock.send(struct.pack(">HHI", 0x1234, 0x0000, 0))
        time.sleep(0.3)  # the box copies its counters out every 0.1 s
        stats = box.stats
    finally:
        for p in busy:
            p.kill()
            p.wait()
        box.close()
    return {"records_sent": stats["records_sent"], "missed": stats["missed"],
            "max_gap_ms": round(stats["max_gap_us"] / 1000, 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--hogs", type=int, default=4)
    parser.add_argument("--priority", type=int, default=60, help="the box's SCHED_FIFO priority (0: none)")
    args = parser.parse_args()
    rounds = [round_(args.seconds, args.hogs, args.priority) for _ in range(args.rounds)]
    print(json.dumps({"bench": "sim_ftbox", "cpus": os.cpu_count(), "seconds": args.seconds, "hogs": args.hogs,
                      "priority": args.priority, "loadavg_at_end": os.getloadavg(), "rounds": rounds,
                      "max_gap_ms": max(r["max_gap_ms"] for r in rounds),
                      "missed": sum(r["missed"] for r in rounds)}, indent=1))


if __name__ == "__main__":
    main()
