"""A Zenoh router with zenohd's command line, on the eclipse-zenoh wheel: the stand-in of the ``eclipse/zenoh``
image on a host with no image registry (docker/standins.py). It takes what compose.yaml and compose.tls.yaml give
the official image: ``--listen ENDPOINT`` (repeatable), ``--no-multicast-scouting``, ``--config FILE`` (json5), and
routes until SIGTERM or SIGINT."""

from __future__ import annotations

import argparse
import json
import signal
import sys

import zenoh


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="zenohd", description=__doc__)
    ap.add_argument("-c", "--config", help="a Zenoh configuration file (json5)")
    ap.add_argument("-l", "--listen", action="append", default=[], help="an endpoint to listen on (repeatable)")
    ap.add_argument("--no-multicast-scouting", action="store_true", help="do not scout for peers by UDP multicast")
    args = ap.parse_args(argv)
    conf = zenoh.Config.from_file(args.config) if args.config else zenoh.Config()
    conf.insert_json5("mode", '"router"')
    if args.listen:
        conf.insert_json5("listen/endpoints", json.dumps(args.listen))
    if args.no_multicast_scouting:
        conf.insert_json5("scouting/multicast/enabled", "false")
    stop = {signal.SIGTERM, signal.SIGINT}
    signal.pthread_sigmask(signal.SIG_BLOCK, stop)  # before the session's threads start: they inherit the mask
    session = zenoh.open(conf)
    print(f"zenohd (stand-in on the eclipse-zenoh wheel): router {session.info.zid()} up", flush=True)
    try:
        signal.sigwait(stop)
    finally:
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
