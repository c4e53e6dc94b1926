"""What naming a job's recordings costs ``GET /jobs/{id}``, as one JSON document on stdout.

For each MCAP recording given (a job's, as the api writes them): its messages, the time to decode every message
(what the api did per request before), the panels channel alone (``messages(path, [PANELS_TOPIC])``), and
``records.panels_recorded`` the first time and again (kept per file version) [s].

    .venv/bin/python bench/recording_read.py RECORDING.mcap [...]
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from services.api import records
from services.api.recorder import PANELS_TOPIC, messages


def timed(fn) -> tuple[object, float]:  # type: ignore[no-untyped-def]
    t = time.perf_counter()
    out = fn()
    return out, round(time.perf_counter() - t, 6)


def main() -> None:
    out = {}
    for path in map(Path, sys.argv[1:]):
        n, every = timed(lambda p=path: sum(1 for _ in messages(p)))
        k, channel = timed(lambda p=path: len(list(messages(p, [PANELS_TOPIC]))))
        _, first = timed(lambda p=path: records.panels_recorded(p))
        _, again = timed(lambda p=path: records.panels_recorded(p))
        out[path.name] = {"size_mb": round(path.stat().st_size / 1e6, 2), "messages": n, "panel_records": k,
                          "every_message_s": every, "panels_channel_s": channel,
                          "panels_recorded_first_s": first, "panels_recorded_again_s": again}
    print(json.dumps({"bench": "recording_read", "loadavg": os.getloadavg(), "recordings": out}, indent=1))


if __name__ == "__main__":
    main()
