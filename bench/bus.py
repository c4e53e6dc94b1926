"""The bus's timing figures (services/common/bus.py), as one JSON document on stdout.

The tests check what the bus does (a reply is returned, a timeout is a QueryTimeout, a late router is found);
how soon is measured here, on a private cell (a router in this process, two client sessions, free ports).

- ``query``: ``Bus.query`` answered at once by a queryable on the other session: the round trip [ms].
- ``query_kept_open``: the queryable replies and keeps the query open (a replica that never says it is done):
  the time to the reply [ms], against the deadline ``--deadline`` it would be held to under Zenoh's default
  consolidation.
- ``timeout``: a handler slower than the deadline: the time from the query to its ``QueryTimeout``, less the
  deadline [ms] (the API's 504 comes this long after ``api.command_timeout_s``).
- ``late_router``: a peer (motion) started ``--router-late`` s before the router: from the call opening the
  router to its return, to the peer linked to it, and to a new session (opened then: included) seeing the peer's
  liveliness token [ms]; the peer's retry period is ``bus.connect_retry_ms``.

    .venv/bin/python bench/bus.py [--queries 200] [--timeouts 5] [--late-router 2]
"""

from __future__ import annotations

import argparse
import json
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import zenoh
from _cell import BenchError, cell_env, distribution_ms, load, router

import schemas
from schemas import keys
from services.common.bus import Bus, QueryTimeout, zenoh_config

COMMAND = schemas.ProcessCommand(command=schemas.ProcessCommandKind.START)
REPLY = schemas.CommandReply(accepted=True, state="idle")


def queries(n: int, deadline_s: float, timeouts: int) -> dict[str, Any]:
    cfg = load(cell_env())
    with router(cfg), Bus(cfg, "process") as server, Bus(cfg, "api") as client:
        cid = cfg.cell_id
        server.queryable(keys.process_command(cid), schemas.ProcessCommand, lambda _c: REPLY)
        kept: list[zenoh.Query] = []

        def reply_and_keep(query: zenoh.Query) -> None:
            query.reply(query.key_expr, schemas.encode(REPLY))
            kept.append(query)

        kept_open_queryable = server.session.declare_queryable(keys.key(cid, "kept", "open"), reply_and_keep)
        release = threading.Event()

        def slow(_c: schemas.ProcessCommand) -> schemas.CommandReply:
            release.wait(10 * deadline_s)
            return REPLY

        pool = ThreadPoolExecutor(1)
        server.queryable(keys.key(cid, "slow", "command"), schemas.ProcessCommand, slow, executor=pool)
        time.sleep(0.5)  # the queryables' declarations reach the client
        client.query(keys.process_command(cid), COMMAND, schemas.CommandReply, 2.0)  # warm up

        def timed(key: str, timeout: float) -> float:
            t0 = time.perf_counter()
            client.query(key, COMMAND, schemas.CommandReply, timeout)
            return time.perf_counter() - t0

        answered = [timed(keys.process_command(cid), 2.0) for _ in range(n)]
        kept_open = []
        for _ in range(max(1, n // 4)):
            kept_open.append(timed(keys.key(cid, "kept", "open"), deadline_s))
            for q in kept:
                q.drop()
            kept.clear()
        overshoot = []
        for _ in range(timeouts):
            t0 = time.perf_counter()
            try:
                client.query(keys.key(cid, "slow", "command"), COMMAND, schemas.CommandReply, deadline_s)
            except QueryTimeout:
                overshoot.append(time.perf_counter() - t0 - deadline_s)
            else:
                raise BenchError("the slow handler's query was answered")
            release.set()  # the handler returns; the next one waits again
            time.sleep(0.05)
            release.clear()
        release.set()
        pool.shutdown(wait=True)
        kept_open_queryable.undeclare()
    return {"query": distribution_ms(answered),
            "query_kept_open": distribution_ms(kept_open) | {"deadline_s": deadline_s},
            "timeout": {"deadline_s": deadline_s, "after_deadline": distribution_ms(overshoot)}}  # fmt: skip


def late_router(trials: int, late_s: float) -> dict[str, Any]:
    opened, linked, seen = [], [], []
    for _ in range(trials):
        cfg = load(cell_env())
        with Bus(cfg, "motion") as early:  # no router yet: it keeps retrying
            early.declare_alive()
            time.sleep(late_s)
            t0 = time.perf_counter()
            with router(cfg):
                opened.append(time.perf_counter() - t0)
                deadline = t0 + 30.0
                while not list(early.session.info.routers_zid()):
                    if time.perf_counter() > deadline:
                        raise BenchError("the peer did not link to the late router within 30 s")
                    time.sleep(0.001)
                linked.append(time.perf_counter() - t0)
                with Bus(cfg, "watcher") as watcher:
                    while "motion" not in watcher.alive_services(timeout=0.2):
                        if time.perf_counter() > deadline:
                            raise BenchError("the peer's token was not seen within 30 s")
                        time.sleep(0.001)
                    seen.append(time.perf_counter() - t0)
        connect = zenoh_config(cfg.bus, peer=True).get_json("connect/retry")
    return {"router_late_s": late_s, "retry": json.loads(connect), "router_opened": distribution_ms(opened),
            "peer_linked": distribution_ms(linked), "token_seen_by_a_new_session": distribution_ms(seen)}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--queries", type=int, default=200, help="answered queries (a quarter as many kept open)")
    parser.add_argument("--deadline", type=float, default=0.3, help="deadline of the slow and kept-open queries [s]")
    parser.add_argument("--timeouts", type=int, default=5, help="queries to the slow handler")
    parser.add_argument("--late-router", type=int, default=2, help="trials of a router started late")
    parser.add_argument("--router-late", type=float, default=0.5, help="how late [s]")
    args = parser.parse_args()
    load_start = round(os.getloadavg()[0], 2)
    out: dict[str, Any] = {"bench": "bus", "cpu_count": os.cpu_count()}
    out |= queries(args.queries, args.deadline, args.timeouts)
    out["late_router"] = late_router(args.late_router, args.router_late)
    out["load_average_1min"] = {"start": load_start, "end": round(os.getloadavg()[0], 2)}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
