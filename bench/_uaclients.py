"""N OPC UA clients in one process (asyncua), as a plant's SCADA would connect: bench/realtime.py --scenario opcua.

    python bench/_uaclients.py <endpoint> <n> <out.json>

Each client opens a Basic256Sha256 SignAndEncrypt session (a certificate made for the bench; anonymous: the bench's
cell runs in development mode on loopback), subscribes at 100 ms to the three PackML current states and the cell's
ProcessState, CurrentStep, StepIndex and JobProgress, and keeps (monotonic time, value) of every ProcessState
notification. Prints ``ready`` once all are subscribed; on SIGTERM writes ``{"clients": [[[t, state], ...], ...],
"errors": [...]}`` to out.json and exits.
"""

from __future__ import annotations

import asyncio
import json
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from asyncua import Client, ua
from asyncua.crypto.cert_gen import setup_self_signed_certificate
from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256
from cryptography.x509.oid import ExtendedKeyUsageOID

PACKML, CELL = "http://opcfoundation.org/UA/PackML/", "urn:panel-cell"


class Handler:
    def __init__(self, watched: Any) -> None:
        self.watched, self.seen = watched, []

    def datachange_notification(self, node: Any, val: Any, data: Any) -> None:
        if node == self.watched:
            self.seen.append([time.monotonic(), val])


async def one(url: str, cert: Path, key: Path) -> tuple[Client, Handler]:
    c = Client(url, timeout=10)
    c.application_uri = "urn:panel-cell:bench-client"
    await c.set_security(SecurityPolicyBasic256Sha256, str(cert), str(key), mode=ua.MessageSecurityMode.SignAndEncrypt)
    await c.connect()
    pns, ns = await c.get_namespace_index(PACKML), await c.get_namespace_index(CELL)
    root = await c.nodes.objects.get_child([f"{ns}:PanelCell"])
    base = await root.get_child([f"{pns}:BaseStateMachine"])
    machine = await base.get_child([f"{pns}:MachineState"])
    execute = await machine.get_child([f"{pns}:ExecuteState"])
    state = await root.get_child([f"{ns}:ProcessState"])
    watched = [await sm.get_child(["0:CurrentState"]) for sm in (base, machine, execute)]
    watched += [state] + [await root.get_child([f"{ns}:{n}"]) for n in ("CurrentStep", "StepIndex", "JobProgress")]
    handler = Handler(state)
    sub = await c.create_subscription(100, handler)
    await sub.subscribe_data_change(watched)
    return c, handler


async def main(url: str, n: int, out: Path) -> None:
    stop = asyncio.Event()
    asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, stop.set)
    errors: list[str] = []
    with tempfile.TemporaryDirectory() as d:
        cert, key = Path(d) / "cert.der", Path(d) / "key.pem"
        await setup_self_signed_certificate(key, cert, "urn:panel-cell:bench-client", "localhost",
                                            [ExtendedKeyUsageOID.CLIENT_AUTH], {"commonName": "bench client"})
        clients = []
        for _ in range(n):
            try:
                clients.append(await one(url, cert, key))
            except Exception as exc:  # noqa: BLE001 - reported, not raised: the bench says how many connected
                errors.append(f"{type(exc).__name__}: {exc}")
        print("ready" if len(clients) == n else f"only {len(clients)} of {n}: {errors[:1]}", flush=True)
        await stop.wait()
        for c, _h in clients:
            try:
                await c.disconnect()
            except Exception as exc:  # noqa: BLE001
                errors.append(f"disconnect: {exc}")
    out.write_text(json.dumps({"clients": [h.seen for _c, h in clients], "errors": errors}))


if __name__ == "__main__":
    asyncio.run(main(sys.argv[1], int(sys.argv[2]), Path(sys.argv[3])))
