"""``python -m services.healthcheck SERVICE``: exit 0 when SERVICE's liveliness token is on the bus.

The container health check: it opens a short-lived session to the router (client mode, no
listener), asks for the token, and exits 1 when it is absent, 2 on a configuration error.
"""

from __future__ import annotations

import sys

from services.common import config as config_mod
from services.common.bus import Bus


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python -m services.healthcheck SERVICE", file=sys.stderr)
        return 2
    service = argv[0]
    try:
        cfg = config_mod.load()
    except config_mod.ConfigError as exc:
        print(f"healthcheck: {exc}", file=sys.stderr)
        return 2
    with Bus(cfg, f"healthcheck-{service}", identity=service) as bus:  # not one of bus.peers: a client of the router
        alive = service in bus.alive_services(timeout=2.0)
    print(f"{service}: {'alive' if alive else 'not alive'}")
    return 0 if alive else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
