"""The robot side of bench/realtime.py, in a process of its own: an IRC5 that never waits, and a Net F/T box.

One thread, one ``select`` loop, so nothing in it waits on a lock or the GIL of another thread:

- **EGM** (UDP, the controller side): an EgmRobot every ``period_s`` (4 ms) on the wall clock, paced on
  absolute times (tick k is due at ``start + k·period``); it never waits for an answer. A tick sent more than
  ``miss_ms`` after it was due is a *peer miss* (the peer overslept; it sends the tick at once and the next
  on its own schedule). Header: seqno k, tm = robot time [ms] = k·period; feedback and planned joints [deg];
  motors on, RAPID running, MCI running. The gateway copies the packet's robot time into its answer's
  ``header.tm`` (``egm_gateway.egm.build_sensor``), so an answer is matched to the packet it answers by
  tm (tm or tm + 1: the gateway's float to int may round a millisecond down) and timed from that
  packet's send (the timestamp just before ``sendto``) to its receipt. Datagrams that are not a usable
  EgmSensor are counted and dropped.
- **Servo** (:class:`Servo`): the joints follow the newest EgmSensor joint target and speed reference
  received at least ``lag_ms`` ago (a pure delay), then per joint the speed reference plus a position
  correction (``bandwidth_hz``), within the speed and acceleration limits.
- **RDT** (UDP, the box side): bound where ft talks to; a start request (header 0x1234, command 2 or 3,
  sample count, 0 = infinite) starts a stream of 36-byte big-endian records to its sender at
  ``rdt_rate_hz`` (absolute pacing too; rdt_sequence from 1 per stream, ft_sequence counting every
  sample slot of the box, so a slot not sent shows as a gap), command 0 stops it. The wrench is static
  plus white noise, in counts.

Control on stdin, one command a line: ``cut`` closes the current measurement window and opens the next
(its report is written once answers to its last packets had ``grace_s`` to come), ``quit`` reports the
open window and exits. Reports are JSON lines on stdout; the first line is ``{"ready": ...}``. Logs on
stderr. Started by bench/realtime.py with ``--spec '<json>'`` (see :func:`main` for the keys).
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import random
import select
import signal
import socket
import struct
import sys
import time
from collections import deque

from google.protobuf.message import DecodeError

from services.common.egm_proto import egm_pb2

BIN_S = 1e-5  # histogram resolution of latencies and send lateness [s]
BINS = 20000  # 0 .. 200 ms; anything longer lands in the last bin (the exact max is kept apart)
RDT_HEADER = 0x1234
RDT_REQUEST = struct.Struct(">HHI")
RDT_RECORD = struct.Struct(">III6i")
INT32 = (-(2**31), 2**31 - 1)


class Histogram:
    """Counts of durations in BIN_S bins, with the exact count, sum and max."""

    def __init__(self) -> None:
        self.bins = [0] * BINS
        self.top = 0  # highest bin used
        self.n = 0
        self.total = 0.0
        self.max = 0.0

    def add(self, seconds: float) -> None:
        i = min(int(seconds / BIN_S), BINS - 1) if seconds > 0 else 0
        self.bins[i] += 1
        if i > self.top:
            self.top = i
        self.n += 1
        self.total += seconds
        if seconds > self.max:
            self.max = seconds

    def quantiles_ms(self, qs: tuple[float, ...]) -> list[float | None]:
        """The upper edge of the bin holding each q-quantile [ms] (BIN_S resolution; at most the max)."""
        if not self.n:
            return [None] * len(qs)
        out: list[float | None] = []
        todo = sorted(range(len(qs)), key=lambda i: qs[i])
        res: dict[int, float] = {}
        acc, j = 0, 0
        for i in range(self.top + 1):
            acc += self.bins[i]
            while j < len(todo) and acc >= qs[todo[j]] * self.n and self.bins[i]:
                res[todo[j]] = round(min((i + 1) * BIN_S, self.max) * 1e3, 3)
                j += 1
            if j == len(todo):
                break
        for i in range(len(qs)):
            out.append(res.get(i, round(self.max * 1e3, 3)))
        return out

    def summary(self) -> dict[str, float | int | None]:
        p50, p99, p999 = self.quantiles_ms((0.5, 0.99, 0.999))
        return {"n": self.n, "p50_ms": p50, "p99_ms": p99, "p999_ms": p999,
                "max_ms": round(self.max * 1e3, 3) if self.n else None,
                "mean_ms": round(self.total / self.n * 1e3, 4) if self.n else None}


class Window:
    """What the peer saw between two cuts."""

    def __init__(self, wid: int, deadline_s: float) -> None:
        self.id = wid
        self.deadline_s = deadline_s
        self.opened = time.monotonic()
        self.closed: float | None = None
        self.sent = 0
        self.peer_misses = 0
        self.send_errors = 0
        self.send_late = Histogram()  # how long after its due time each tick left
        self.latency = Histogram()  # packet sent -> its answer received
        self.within_deadline = 0
        self.over_period = 0  # answers that came after the next tick was due
        self.unanswered = 0
        self.duplicates = 0
        self.unmatched = 0  # answers whose tm names no packet still waited for
        self.malformed = 0
        self.max_target_error_rad = 0.0  # |delayed target - joints| after the servo step
        self.clamped_ticks = 0  # ticks where a speed or acceleration clamp bound
        self.rdt_records = 0
        self.rdt_late = 0  # records sent more than a period after they were due
        self.rdt_skipped = 0  # sample slots never sent (the peer was far behind)
        self.rdt_requests = 0
        self.rdt_malformed = 0

    def report(self) -> dict[str, object]:
        answers = self.latency.n
        wall = (self.closed or time.monotonic()) - self.opened
        return {
            "window": self.id, "wall_s": round(wall, 3), "sent": self.sent, "peer_misses": self.peer_misses,
            "send_errors": self.send_errors, "send_late": self.send_late.summary(),
            "answers": answers, "unanswered": self.unanswered, "duplicates": self.duplicates,
            "unmatched": self.unmatched, "malformed": self.malformed,
            "latency": self.latency.summary(),
            "within_deadline": self.within_deadline,
            "within_deadline_fraction": round(self.within_deadline / answers, 6) if answers else None,
            "over_deadline": answers - self.within_deadline,
            "over_deadline_fraction": round(1.0 - self.within_deadline / answers, 6) if answers else None,
            "over_period": self.over_period,
            "max_target_error_deg": round(math.degrees(self.max_target_error_rad), 4),
            "clamped_ticks": self.clamped_ticks,
            "rdt": {"requests": self.rdt_requests, "records": self.rdt_records, "late": self.rdt_late,
                    "skipped": self.rdt_skipped, "malformed_requests": self.rdt_malformed},
        }


class Servo:
    """Joints [rad] following the newest (target, speed reference) received at least ``lag`` ago.

    After the pure delay, each joint's speed is the speed reference (EGM's feed-forward; zero when the answer
    has none, as the gateway's hold sends) plus a position correction ``k·(target - q)``, ``k`` = 2π·bandwidth,
    the correction capped by the speed from which the axis can still stop within the error at its
    acceleration limit; then the speed limit, then the acceleration limit (change of speed per tick). With a
    gain of 1/dt (a dead-beat follower) and no feed-forward, a robot told to hold its own measured position
    would replay its last ``lag`` of motion for ever; the finite gain damps that, as a real position loop does.
    """

    def __init__(self, q0: list[float], v_max: list[float], a_max: list[float], lag_s: float, dt: float,
                 bandwidth_hz: float) -> None:
        self.q = list(q0)
        self.v = [0.0] * len(q0)
        self.ref = list(q0)
        self.v_ref = [0.0] * len(q0)
        self.v_max, self.a_max, self.lag, self.dt = v_max, a_max, lag_s, dt
        self.k = 2.0 * math.pi * bandwidth_hz
        self.targets: deque[tuple[float, list[float], list[float]]] = deque()

    def receive(self, at: float, target: list[float], speed: list[float]) -> None:
        self.targets.append((at, target, speed))

    def step(self, now: float) -> tuple[float, bool]:
        """Advance one tick of dt; (largest |delayed target - joints|, whether a clamp bound)."""
        cutoff = now - self.lag
        while self.targets and self.targets[0][0] <= cutoff:
            _, self.ref, self.v_ref = self.targets.popleft()
        ref, v_ref = self.ref, self.v_ref
        dt, clamped, worst = self.dt, False, 0.0
        for j in range(len(self.q)):
            e = ref[j] - self.q[j]
            corr = self.k * e
            brake = math.sqrt(2.0 * self.a_max[j] * abs(e))
            if abs(corr) > brake:
                corr = math.copysign(brake, corr)
            want = (v_ref[j] if j < len(v_ref) else 0.0) + corr
            if abs(want) > self.v_max[j]:
                want, clamped = math.copysign(self.v_max[j], want), True
            dv = self.a_max[j] * dt
            v = min(max(want, self.v[j] - dv), self.v[j] + dv)
            if v != want:
                clamped = True
            self.v[j] = v
            self.q[j] += v * dt
            worst = max(worst, abs(ref[j] - self.q[j]))
        return worst, clamped


def _robot_packet(seqno: int, tm_ms: int, q_deg: list[float], planned_deg: list[float]) -> bytes:
    msg = egm_pb2.EgmRobot()
    msg.header.seqno = seqno & 0xFFFFFFFF
    msg.header.tm = tm_ms & 0xFFFFFFFF
    msg.header.mtype = egm_pb2.EgmHeader.MSGTYPE_DATA
    msg.feedBack.joints.joints.extend(q_deg)
    msg.feedBack.time.sec = tm_ms // 1000
    msg.feedBack.time.usec = (tm_ms % 1000) * 1000
    msg.planned.joints.joints.extend(planned_deg)
    msg.planned.time.sec = msg.feedBack.time.sec
    msg.planned.time.usec = msg.feedBack.time.usec
    msg.motorState.state = egm_pb2.EgmMotorState.MOTORS_ON
    msg.mciState.state = egm_pb2.EgmMCIState.MCI_RUNNING
    msg.mciConvergenceMet = True
    msg.rapidExecState.state = egm_pb2.EgmRapidCtrlExecState.RAPID_RUNNING
    return msg.SerializeToString()


def _parse_answer(data: bytes, n: int) -> tuple[int, list[float], list[float]] | None:
    """(header tm, joint target [rad], speed reference [rad/s], empty if none) of an EgmSensor, or None if it is
    not a usable one."""
    msg = egm_pb2.EgmSensor()
    try:
        msg.ParseFromString(data)
    except (DecodeError, RuntimeError, ValueError):
        return None
    if not msg.HasField("header") or not msg.HasField("planned") or len(msg.planned.joints.joints) < n:
        return None
    target = [math.radians(a) for a in msg.planned.joints.joints[:n]]
    speed: list[float] = []
    if msg.HasField("speedRef") and len(msg.speedRef.joints.joints) >= n:
        speed = [math.radians(a) for a in msg.speedRef.joints.joints[:n]]
    if not all(math.isfinite(a) for a in target + speed):
        return None
    return int(msg.header.tm), target, speed


def _host_port(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    return host, int(port)


def _realtime(spec: dict) -> str:
    """Raise this process' scheduling class as asked (a controller is a machine of its own); what it got."""
    want = spec.get("sched", "fifo")
    if want == "fifo":
        try:
            prio = int(spec.get("fifo_priority", 50))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
            return f"SCHED_FIFO {prio}"
        except (PermissionError, OSError, AttributeError):
            want = "nice"
    if want == "nice":
        try:
            os.setpriority(os.PRIO_PROCESS, 0, -15)
            return "nice -15"
        except (PermissionError, OSError):
            pass
    return "default (nice 0)"


class Peer:
    def __init__(self, spec: dict) -> None:
        self.spec = spec
        self.period = float(spec.get("period_s", 0.004))
        self.deadline = float(spec.get("deadline_s", 0.002))
        self.miss_s = float(spec.get("miss_ms", 0.5)) * 1e-3
        self.grace = float(spec.get("grace_s", 0.5))
        self.n = len(spec["home_rad"])
        self.servo = Servo(spec["home_rad"], spec["v_max"], spec["a_max"], float(spec["lag_ms"]) * 1e-3, self.period,
                           float(spec.get("bandwidth_hz", 12.0)))
        self.egm = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.egm.bind((spec.get("egm_bind_host", "127.0.0.1"), 0))
        self.egm.setblocking(False)
        self.egm_to = _host_port(spec["egm_target"])
        self.rdt = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rdt.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.rdt.bind(_host_port(spec["rdt_bind"]))
        self.rdt.setblocking(False)
        self.rdt_period = 1.0 / float(spec.get("rdt_rate_hz", 500.0))
        cpf, cpt = float(spec["counts_per_force"]), float(spec["counts_per_torque"])
        self.rdt_scale = [cpf] * 3 + [cpt] * 3
        self.wrench = [float(w) for w in spec["wrench"]]
        self.noise = [float(spec.get("noise_force", 0.3))] * 3 + [float(spec.get("noise_torque", 0.02))] * 3
        self.rng = random.Random(int(spec.get("seed", 0)))
        self.rdt_client: tuple[str, int] | None = None
        self.rdt_left: int | None = None  # records left in the stream (None: infinite)
        self.rdt_seq = 0
        self.ft_seq = 0
        self.rdt_t0 = 0.0
        self.rdt_slot = 0
        self.pending: dict[int, tuple[float, Window]] = {}  # tm [ms] -> (send time, window of the packet)
        self.answered: deque[int] = deque(maxlen=512)  # tm of the latest answered packets (duplicates)
        self.window = Window(0, self.deadline)
        self.closing: list[Window] = []  # cut, waiting out the grace before their report
        self.stdin_buf = b""
        self.running = True

    def out(self, obj: dict) -> None:
        sys.stdout.write(json.dumps(obj) + "\n")
        sys.stdout.flush()

    # ---- EGM --------------------------------------------------------------------------------

    def send_tick(self, k: int, due: float, now: float) -> None:
        w = self.window
        late = now - due
        w.send_late.add(late)
        if late > self.miss_s:
            w.peer_misses += 1
        worst, clamped = self.servo.step(now)
        w.max_target_error_rad = max(w.max_target_error_rad, worst)
        w.clamped_ticks += clamped
        tm = int(round(k * self.period * 1000.0))
        data = _robot_packet(k + 1, tm, [math.degrees(a) for a in self.servo.q],
                             [math.degrees(a) for a in self.servo.ref])
        t_send = time.monotonic()
        try:
            self.egm.sendto(data, self.egm_to)
        except OSError:
            w.send_errors += 1
            return
        w.sent += 1
        self.pending[tm] = (t_send, w)

    def receive_answers(self) -> None:
        while True:
            try:
                data = self.egm.recv(65536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return  # ICMP port unreachable before the gateway listens
            t = time.monotonic()
            parsed = _parse_answer(data, self.n)
            if parsed is None:
                self.window.malformed += 1
                continue
            tm, target, speed = parsed
            key = tm if tm in self.pending else tm + 1
            entry = self.pending.pop(key, None)
            if entry is None:
                if tm in self.answered or tm + 1 in self.answered:
                    self.window.duplicates += 1
                else:
                    self.window.unmatched += 1  # an answer to a packet given up on, or to none sent
                continue
            self.answered.append(key)
            t_send, w = entry
            lat = t - t_send
            w.latency.add(lat)
            if lat <= w.deadline_s:
                w.within_deadline += 1
            if lat > self.period:
                w.over_period += 1
            self.servo.receive(t, target, speed)

    # ---- RDT --------------------------------------------------------------------------------

    def rdt_request(self) -> None:
        while True:
            try:
                data, addr = self.rdt.recvfrom(2048)
            except (BlockingIOError, InterruptedError, OSError):
                return
            w = self.window
            if len(data) < RDT_REQUEST.size:
                w.rdt_malformed += 1
                continue
            header, command, count = RDT_REQUEST.unpack(data[:RDT_REQUEST.size])
            if header != RDT_HEADER:
                w.rdt_malformed += 1
                continue
            w.rdt_requests += 1
            if command in (2, 3):
                self.rdt_client, self.rdt_left = addr, (count or None)
                self.rdt_seq, self.rdt_t0, self.rdt_slot = 0, time.monotonic(), 0
            elif command == 0:
                self.rdt_client = None

    def rdt_due(self) -> float:
        return self.rdt_t0 + self.rdt_slot * self.rdt_period if self.rdt_client is not None else math.inf

    def send_record(self, now: float) -> None:
        w = self.window
        behind = int((now - self.rdt_t0) / self.rdt_period) - self.rdt_slot
        if behind > 25:  # more than 50 ms behind: those samples are gone, as on a box whose buffer overran
            w.rdt_skipped += behind
            self.ft_seq += behind
            self.rdt_slot += behind
        if now - self.rdt_due() > self.rdt_period:
            w.rdt_late += 1
        self.rdt_slot += 1
        self.ft_seq += 1
        self.rdt_seq += 1
        counts = []
        for i in range(6):
            c = round((self.wrench[i] + self.noise[i] * self.rng.gauss(0.0, 1.0)) * self.rdt_scale[i])
            counts.append(min(max(c, INT32[0]), INT32[1]))
        try:
            assert self.rdt_client is not None
            self.rdt.sendto(RDT_RECORD.pack(self.rdt_seq & 0xFFFFFFFF, self.ft_seq & 0xFFFFFFFF, 0, *counts),
                            self.rdt_client)
            w.rdt_records += 1
        except OSError:
            pass
        if self.rdt_left is not None:
            self.rdt_left -= 1
            if self.rdt_left <= 0:
                self.rdt_client = None

    # ---- control ------------------------------------------------------------------------------

    def control(self) -> None:
        try:
            chunk = os.read(sys.stdin.fileno(), 4096)
        except OSError:
            chunk = b""
        if not chunk:
            self.running = False  # the bench went away
            return
        self.stdin_buf += chunk
        while b"\n" in self.stdin_buf:
            line, self.stdin_buf = self.stdin_buf.split(b"\n", 1)
            cmd = line.decode(errors="replace").strip()
            if cmd == "cut":
                self.cut()
            elif cmd == "quit":
                self.running = False

    def cut(self) -> None:
        old = self.window
        old.closed = time.monotonic()
        self.closing.append(old)
        self.window = Window(old.id + 1, self.deadline)

    def flush_closed(self, now: float, force: bool = False) -> None:
        ready = [w for w in self.closing if force or now - (w.closed or now) >= self.grace]
        if not ready:
            return
        for w in ready:
            self.closing.remove(w)
        given_up = [tm for tm, (_, w) in self.pending.items() if w in ready]
        for tm in given_up:
            self.pending.pop(tm)[1].unanswered += 1
        for w in ready:
            self.out(w.report())

    def sweep(self, now: float) -> None:
        """Packets of the open window unanswered after the grace are given up on."""
        old = [tm for tm, (t, w) in self.pending.items() if now - t > self.grace and w is self.window]
        for tm in old:
            self.pending.pop(tm)[1].unanswered += 1

    # ---- the loop ---------------------------------------------------------------------------------

    def run(self) -> None:
        stdin = sys.stdin.fileno()
        fds = [self.egm, self.rdt, stdin]
        t0 = time.monotonic() + 0.02
        k = 0
        next_sweep = t0 + 0.1
        while self.running:
            due = t0 + k * self.period
            wake = min(due, self.rdt_due())
            timeout = wake - time.monotonic()
            readable, _, _ = select.select(fds, [], [], max(0.0, timeout))
            for r in readable:
                if r is self.egm:
                    self.receive_answers()
                elif r is self.rdt:
                    self.rdt_request()
                else:
                    self.control()
            now = time.monotonic()
            if now >= due:
                self.send_tick(k, due, now)
                k += 1
                continue  # a missed tick is followed at once by the next if that is due too
            if now >= self.rdt_due():
                self.send_record(now)
            if now >= next_sweep:
                next_sweep = now + 0.1
                self.sweep(now)
                self.flush_closed(now)
        self.cut()
        self.flush_closed(time.monotonic(), force=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--spec", required=True, help="JSON: egm_target, rdt_bind, home_rad, v_max, a_max, lag_ms, "
                        "wrench, counts_per_force, counts_per_torque [, bandwidth_hz, period_s, deadline_s, miss_ms, "
                        "grace_s, rdt_rate_hz, noise_force, noise_torque, seed, sched, fifo_priority]")
    args = parser.parse_args()
    spec = json.loads(args.spec)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the bench stops it (quit), not the terminal's Ctrl-C
    sched = _realtime(spec)
    peer = Peer(spec)
    gc.freeze()  # nothing in the loop makes reference cycles: no collector pause mid-tick
    gc.disable()
    peer.out({"ready": True, "pid": os.getpid(), "sched": sched, "egm_local": list(peer.egm.getsockname()),
              "rdt_bind": list(peer.rdt.getsockname())})
    peer.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
