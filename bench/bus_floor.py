"""What the bus alone costs the 4 ms loop's processes in CPU, as one JSON document on stdout.

Issue 16 asks the cell's services for <= 0.25 core standing still. This measures the floor under that figure: two
Zenoh peers linked directly (as the gateway and motion are), no service code, a JointState encoded with msgspec
and put at 250 Hz on the wall clock by one process, and in the other:

- ``null``: a subscriber whose callback does nothing;
- ``decode``: the callback decodes the JointState;
- ``round_trip``: it decodes it and puts a JointCommand back, which the first process receives and decodes (the
  gateway and motion's exchange, without the gateway's check and motion's step).

Per case, each process's CPU [core] over the window (utime + stime of the whole process: Zenoh's runtime threads
included), and the messages received. The machine's own load is reported beside them: run it with the machine
to itself.

    .venv/bin/python bench/bus_floor.py [--seconds 20] [--rate 250]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _session(endpoint: str, listen: bool):  # noqa: ANN202 - zenoh.Session, imported in the child only
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints" if listen else "connect/endpoints", json.dumps([endpoint]))
    return zenoh.open(conf)


def publisher(endpoint: str, seconds: float, rate: float) -> dict[str, float]:
    """The gateway's side: a JointState every 1/rate s, and the commands that come back."""
    import msgspec
    import zenoh

    import schemas

    s = _session(endpoint, listen=True)
    dec, enc, got = msgspec.msgpack.Decoder(schemas.JointCommand), msgspec.msgpack.Encoder(), [0]

    def on_cmd(sample: zenoh.Sample) -> None:
        dec.decode(sample.payload.to_bytes())
        got[0] += 1

    sub = s.declare_subscriber("floor/cmd", zenoh.handlers.Callback(on_cmd, indirect=False))
    pub = s.declare_publisher("floor/state", congestion_control=zenoh.CongestionControl.DROP, express=True)
    time.sleep(2.0)  # the other end links and declares
    period, t0, c0, k = 1.0 / rate, time.perf_counter(), _cpu(), 0
    while (now := time.perf_counter()) - t0 < seconds:
        k += 1
        js = schemas.JointState(stamp=k * period, seq=k, position=[0.1] * 6, velocity=[0.0] * 6, planned=[0.1] * 6,
                                armed=True, received_at=now)
        pub.put(enc.encode(js))
        time.sleep(max(0.0, t0 + k * period - time.perf_counter()))
    out = {"cpu_core": (_cpu() - c0) / seconds, "sent": k, "received": got[0]}
    del sub
    s.close()
    return out


def subscriber(endpoint: str, seconds: float, case: str) -> dict[str, float]:
    """motion's side: ``case`` null, decode or round_trip."""
    import msgspec
    import zenoh

    import schemas

    s = _session(endpoint, listen=False)
    dec, enc, got = msgspec.msgpack.Decoder(schemas.JointState), msgspec.msgpack.Encoder(), [0]
    pub = s.declare_publisher("floor/cmd", congestion_control=zenoh.CongestionControl.DROP, express=True)

    def on_state(sample: zenoh.Sample) -> None:
        got[0] += 1
        if case == "null":
            return
        js = dec.decode(sample.payload.to_bytes())
        if case == "round_trip":
            pub.put(enc.encode(schemas.JointCommand(stamp=js.stamp, state_seq=js.seq, position=js.position,
                                                    velocity=js.velocity)))

    sub = s.declare_subscriber("floor/state", zenoh.handlers.Callback(on_state, indirect=False))
    time.sleep(1.5)  # linked; the publisher starts its window at 2 s
    c0 = _cpu()
    time.sleep(seconds)
    out = {"cpu_core": (_cpu() - c0) / seconds, "received": got[0]}
    del sub
    s.close()
    return out


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def run_case(case: str, seconds: float, rate: float) -> dict[str, object]:
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    me = [sys.executable, str(Path(__file__).resolve())]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    pub = subprocess.Popen([*me, "--role", "pub", "--endpoint", endpoint, "--seconds", str(seconds), "--rate",
                            str(rate)],
                           stdout=subprocess.PIPE, env=env)
    time.sleep(0.5)
    sub = subprocess.run([*me, "--role", "sub", "--case", case, "--endpoint", endpoint, "--seconds", str(seconds)],
                         stdout=subprocess.PIPE, env=env, check=True, timeout=seconds + 60)
    out, _ = pub.communicate(timeout=seconds + 60)
    return {"case": case, "gateway_side": json.loads(out), "motion_side": json.loads(sub.stdout)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--rate", type=float, default=250.0, help="robot states a second [Hz]")
    parser.add_argument("--role", choices=["pub", "sub"], help=argparse.SUPPRESS)
    parser.add_argument("--case", default="null", help=argparse.SUPPRESS)
    parser.add_argument("--endpoint", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role == "pub":
        print(json.dumps(publisher(args.endpoint, args.seconds, args.rate)))
        return
    if args.role == "sub":
        print(json.dumps(subscriber(args.endpoint, args.seconds, args.case)))
        return
    load0 = os.getloadavg()
    cases = [run_case(c, args.seconds, args.rate) for c in ("null", "decode", "round_trip")]
    print(json.dumps({"bench": "bus_floor", "rate_hz": args.rate, "window_s": args.seconds, "cases": cases,
                      "loadavg_before": load0, "loadavg_after": os.getloadavg(),
                      "note": "CPU of each process over the window; two Zenoh peers on loopback TCP, no service code"},
                     indent=1))


if __name__ == "__main__":
    main()
