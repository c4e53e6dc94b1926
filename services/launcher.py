"""``cell up``: the whole cell as local processes, the same commands compose.yaml runs.

Starts the local Zenoh router (in this process), then every service as a child process with
its output prefixed by its name; waits until each has declared its liveliness token; with
``--run-job`` starts the job and prints its progress. Ctrl-C (or SIGTERM) stops every service
cleanly (SIGTERM, then SIGKILL after a grace period). A service that dies is started again, as
compose's ``restart: unless-stopped`` does: after a backoff that doubles with each crash in a row
(:data:`BACKOFF_S` up to :data:`BACKOFF_MAX_S`; a service that ran :data:`STABLE_S` counts as
recovered), each restart logged; the rest of the cell keeps running.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import zenoh

import schemas
from schemas import keys
from services.common import bus_security
from services.common import config as config_mod
from services.common.bus import Bus, BusError, zenoh_config
from services.common.localcell import LOCKSTEP

ROOT = Path(__file__).resolve().parents[1]
T = TypeVar("T")

# The cell's services and their commands (compose.yaml runs the same; a test checks it).
SERVICES: dict[str, list[str]] = {
    "egm_gateway": ["python", "-m", "services.egm_gateway"],
    "motion": ["python", "-m", "services.motion"],
    "vision": ["python", "-m", "services.vision"],
    "ft": ["python", "-m", "services.ft"],
    "process": ["python", "-m", "services.process"],
    "api": ["python", "-m", "services.api"],
    "opcua": ["python", "-m", "services.opcua"],
    "viz": ["python", "-m", "services.viz"],
    "sim_robot": ["python", "-m", "services.sim_robot"],
}
SIM_SERVICES = {"sim_robot"}
# Scheduling priority (nice) of each service: the EGM loop's three ahead of the rest on a small machine.
# Raising priority needs the right (root or CAP_SYS_NICE); without it they run at the default.
NICE: dict[str, int] = {"egm_gateway": -10, "motion": -10, "sim_robot": -5, "vision": 5, "api": 5, "opcua": 5,
                        "viz": 10}
GRACE_S = 5.0
BACKOFF_S = 0.5  # first restart after this [s]; doubles with each crash in a row
BACKOFF_MAX_S = 30.0
STABLE_S = 30.0  # a service that ran this long before dying starts again from the first backoff
_COLORS = ["36", "33", "35", "32", "34", "31", "96"]


class Launcher:
    def __init__(self, services: list[str], env: dict[str, str], stream=sys.stdout,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.services = services
        self.env = env
        self.stream = stream
        self.clock = clock  # what runs and backoffs are measured on [s]
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.out_lock = threading.Lock()
        self.started_at: dict[str, float] = {}
        self.crashes: dict[str, int] = {}  # crashes in a row, by service
        self.due: dict[str, float] = {}  # when an exited service is started again (on self.clock [s])
        self.restarts: dict[str, int] = {}
        self.color = stream.isatty() if hasattr(stream, "isatty") else False

    def say(self, name: str, line: str) -> None:
        width = max(len(s) for s in self.services + ["cell"])
        tag = f"{name:<{width}} |"
        if self.color:
            idx = (self.services.index(name) if name in self.services else -1) % len(_COLORS)
            tag = f"\033[{_COLORS[idx]}m{tag}\033[0m"
        with self.out_lock:
            self.stream.write(f"{tag} {line}\n")
            self.stream.flush()

    def start(self) -> None:
        for name in self.services:
            self._spawn(name)

    def _spawn(self, name: str) -> None:
        argv = [sys.executable if a == "python" else a for a in SERVICES[name]]
        proc = subprocess.Popen(argv, cwd=ROOT, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                start_new_session=True)
        _set_priority(proc.pid, NICE.get(name, 0))
        self.procs[name] = proc
        self.started_at[name] = self.clock()
        threading.Thread(target=self._pump, args=(name, proc), daemon=True).start()

    def _pump(self, name: str, proc: subprocess.Popen[bytes]) -> None:
        assert proc.stdout is not None
        for raw in proc.stdout:
            self.say(name, raw.decode(errors="replace").rstrip())

    def supervise(self) -> None:
        """Start again every service that has exited, once its backoff has passed (call it every few 100 ms)."""
        now = self.clock()
        for name, proc in list(self.procs.items()):
            if proc.poll() is None:
                continue
            if name not in self.due:
                ran = now - self.started_at[name]
                self.crashes[name] = 1 if ran >= STABLE_S else self.crashes.get(name, 0) + 1
                delay = backoff(self.crashes[name])
                self.due[name] = now + delay
                self.say("cell", f"{name} exited with code {proc.returncode} after {ran:.1f} s: restarting it in "
                                 f"{delay:.1f} s (crash {self.crashes[name]} in a row)")
            elif now >= self.due[name]:
                del self.due[name]
                self._spawn(name)
                self.restarts[name] = self.restarts.get(name, 0) + 1
                self.say("cell", f"{name} restarted (pid {self.procs[name].pid}, restart {self.restarts[name]})")

    def stop(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + GRACE_S
        for name, proc in self.procs.items():
            try:
                proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                self.say("cell", f"{name} did not stop within {GRACE_S:.0f} s: killing it")
                proc.kill()
                proc.wait()


def backoff(crashes: int) -> float:
    """Seconds to wait before starting a service again after its ``crashes``-th crash in a row."""
    return min(BACKOFF_S * 2.0 ** max(crashes - 1, 0), BACKOFF_MAX_S)


def _set_priority(pid: int, nice: int) -> None:
    if nice:
        try:
            os.setpriority(os.PRIO_PROCESS, pid, nice)
        except PermissionError:
            pass  # not allowed to raise priority here: it runs at the default


def _wait_alive(bus: Bus, wanted: set[str], launcher: Launcher, timeout: float, stop: threading.Event) -> set[str]:
    """Until every service has declared its liveliness token, ``timeout`` [s] passed, or a stop request."""
    deadline = time.monotonic() + timeout
    alive: set[str] = set()
    while time.monotonic() < deadline and not stop.is_set():
        alive = bus.alive_services(timeout=0.3)
        if wanted <= alive:
            break
        launcher.supervise()
        stop.wait(0.2)
    return alive


READINESS_REPEAT_S = 15.0  # while a service waits (for the robot, the F/T box), the launcher says so again this often
FIRST_HEALTH_S = 3.0  # the first report waits this long for every service's first health (published each second)


class Readiness:
    """Each service's latest health, and what the launcher last said of it. A real cell is started before the robot
    is: a service waiting for it is alive and not ready, and the launcher says which wait for what, says it again
    every READINESS_REPEAT_S while they wait, says each one that becomes ready (or stops being), and all ready once."""

    def __init__(self, bus: Bus, cell_id: str, wanted: list[str]) -> None:
        self.wanted = wanted
        self.latest: dict[str, schemas.ServiceHealth] = {}
        self.said: dict[str, str] | None = None  # service -> "" (said ready) or the reason said; None: nothing yet
        self.said_at = -float("inf")
        self.all_said = False
        self.since = time.monotonic()
        bus.subscribe(keys.health_all(cell_id), schemas.ServiceHealth, lambda h: self.latest.__setitem__(h.service, h))

    def not_ready(self) -> dict[str, str]:
        """The services not ready, with why (their health's detail)."""
        latest = dict(self.latest)
        return {n: (latest[n].detail or "not ok") if n in latest else "no health yet" for n in self.wanted
                if n not in latest or not latest[n].ok}

    def report(self, launcher: Launcher) -> dict[str, str]:
        """Say what changed since the last report; the services not ready."""
        waiting = self.not_ready()
        now = time.monotonic()
        if self.said is None and any(n not in self.latest for n in self.wanted) and now - self.since < FIRST_HEALTH_S:
            return waiting  # their first health is on its way
        if self.said is not None:
            for name in self.wanted:
                why, before = waiting.get(name, ""), self.said.get(name, "")
                if bool(why) != bool(before):
                    launcher.say("cell", f"{name} not ready: {why}" if why else f"{name} ready")
        if waiting and (self.said is None or now - self.said_at >= READINESS_REPEAT_S):
            launcher.say("cell", "waiting for: " + "; ".join(f"{k}: {v}" for k, v in sorted(waiting.items())))
            self.said_at = now
        self.said = {n: waiting.get(n, "") for n in self.wanted}
        if not waiting and not self.all_said:
            launcher.say("cell", f"all {len(self.wanted)} services ready")
        self.all_said = not waiting
        return waiting

    def wait(self, launcher: Launcher, stop: threading.Event, timeout: float) -> dict[str, str]:
        """Until every service is ready, ``timeout`` [s] passed, or a stop request, reporting as it goes; the
        services still not ready."""
        deadline = time.monotonic() + timeout
        waiting = self.report(launcher)
        while waiting and time.monotonic() < deadline and not stop.is_set():
            launcher.supervise()
            stop.wait(0.1)
            waiting = self.report(launcher)
        return waiting


IDENTIFY_TIMEOUT_S = 180.0  # the whole identification: the robot visits ft.identify_poses_deg and comes back
PROCESS_STATE_WAIT_S = 5.0  # the process publishes its state at least every 0.5 s


def _unless_stopped(stop: threading.Event | None, call: Callable[[], T]) -> T | None:
    """``call()`` in a thread of its own, waited for until it returns (its value, or its exception raised here) or
    a stop request comes (None: the call is left to its own deadline)."""
    if stop is None:
        return call()
    out: list[T] = []
    err: list[BaseException] = []

    def run() -> None:
        try:
            out.append(call())
        except BaseException as exc:  # noqa: BLE001 - raised again in the caller's thread
            err.append(exc)

    worker = threading.Thread(target=run, name="launcher-query", daemon=True)
    worker.start()
    while worker.is_alive() and not stop.is_set():
        worker.join(0.1)
    if err:
        raise err[0]
    return out[0] if out else None


def _ensure_gripper_load(bus: Bus, cfg: config_mod.CellConfig, launcher: Launcher,
                         stop: threading.Event | None = None) -> bool:
    """The empty gripper's load, which the assembly job compensates at every press, known to ft: selected when it
    has been identified (a saved one), else identified now, which moves the robot through ft's identification
    poses. True when ft uses it."""
    payload, cid = cfg.process.payload_gripper, cfg.cell_id
    try:
        known = bus.query(keys.ft_payload(cid), schemas.PayloadSelect(payload=payload), schemas.IdentifyReply, 5.0)
    except BusError as exc:
        launcher.say("cell", f"could not ask ft for the {payload!r} load: {exc}")
        return False
    if known.ok:
        launcher.say("cell", f"ft has the {payload!r} load: {known.load.mass if known.load else float('nan'):.2f} kg")
        return True
    launcher.say("cell", f"ft cannot compensate the empty gripper: {known.reason}. Identifying {payload!r} now: the "
                         f"robot visits {len(cfg.ft.identify_poses_deg)} poses and comes back")
    try:
        reply = _unless_stopped(stop, lambda: bus.query(
            keys.ft_identify(cid), schemas.IdentifyRequest(payload=payload, timeout_s=IDENTIFY_TIMEOUT_S),
            schemas.IdentifyReply, IDENTIFY_TIMEOUT_S + 10.0))
    except BusError as exc:
        launcher.say("cell", f"the identification of {payload!r} did not answer: {exc}")
        return False
    if reply is None:
        launcher.say("cell", f"stopped while {payload!r} was identified: the robot stops with the cell")
        return False
    if not reply.ok or reply.load is None:
        launcher.say("cell", f"the identification of {payload!r} failed: {reply.reason}")
        return False
    launcher.say("cell", f"{payload!r} identified: {reply.load.mass:.2f} kg, residual "
                         f"{reply.load.residual_force_rms:.2f} N")
    return True


NEW_JOB_STATES = ("idle", "stopped", "complete")  # the process states a new job starts from


def _restored_job(state: str) -> str:
    return (f"the process carries on from where it was stopped (an earlier job, now '{state}'): finish, clear or "
            "abort it on the operator page first")


def _run_job(bus: Bus, cfg: config_mod.CellConfig, job: str, launcher: Launcher, stop: threading.Event,
             identify: bool = False) -> bool:
    """Start the job (with ``identify``, once the gripper's load is known: :func:`_ensure_gripper_load`) and print
    its progress; True when it completes. Nothing is asked of ft while the process holds an earlier job: a panel
    may hang on the gripper, and ft compensates for it."""
    cell_id = cfg.cell_id
    states: list[schemas.ProcessState] = []
    seen = threading.Event()

    def on_state(st: schemas.ProcessState) -> None:
        states.append(st)
        seen.set()

    bus.subscribe(keys.process_state(cell_id), schemas.ProcessState, on_state)
    bus.subscribe(keys.process_events(cell_id), schemas.ProcessEvent,
                  lambda ev: launcher.say("cell", f"process {ev.kind}: {ev.text}"))
    if not seen.wait(PROCESS_STATE_WAIT_S):
        launcher.say("cell", f"no process state within {PROCESS_STATE_WAIT_S:.0f} s: the job is not started")
        return False
    if states[-1].state not in NEW_JOB_STATES:
        launcher.say("cell", _restored_job(states[-1].state))
        return False
    earlier_job = states[-1].job  # its last state (complete, say) is not the new job's
    if identify and states[-1].state == "stopped":
        launcher.say("cell", "the process is stopped (an aborted job: a panel may still hang on the gripper): the "
                             "gripper's load is identified from idle or complete only; reset the process first")
        return False
    if identify and not _ensure_gripper_load(bus, cfg, launcher, stop):
        return False
    try:
        reply = bus.query(keys.process_command(cell_id),
                          schemas.ProcessCommand(command=schemas.ProcessCommandKind.START,
                                                                                 job=job, user="launcher"),
                          schemas.CommandReply, 5.0)
    except BusError as exc:
        launcher.say("cell", f"could not start the job: {exc}")
        return False
    if not reply.accepted:
        launcher.say("cell", f"the job was refused: {reply.reason}")
        if reply.state not in NEW_JOB_STATES:
            launcher.say("cell", _restored_job(reply.state))
        return False
    launcher.say("cell", f"job {job} started")
    last = ""
    while not stop.is_set():
        launcher.supervise()
        seen.wait(0.5)
        seen.clear()
        if not states or states[-1].job == earlier_job:
            continue
        st = states[-1]
        text = f"{st.state} [{st.packml}] step {min(st.step_index + 1, st.step_count)}/{st.step_count} {st.step}"
        if text != last:
            launcher.say("cell", f"process: {text}" + (f" — {st.reason}" if st.reason else ""))
            last = text
        if st.state == "complete":
            return True
        if st.state in ("fault", "stopped"):
            return False
    return False


def _certs(out: Path, hosts: list[str], days: int, owner: int | None = None) -> int:
    try:
        written = bus_security.issue(out, hosts, days)
        if owner is not None:  # the containers' user reads its key; the CA's key stays with whoever made it
            for key in out.glob("*.key"):
                if key.name != bus_security.CA_KEY_FILE:
                    os.chown(key, owner, -1)
    except (bus_security.SecurityError, OSError) as exc:
        print(f"cell certs: {exc}", file=sys.stderr)
        return 2
    print(f"cell certs: the CA and {len(written) - 2} certificates in {out} ({', '.join(bus_security.IDENTITIES)}), "
          f"and zenoh-router.json5 for the router image; keys readable by their owner only")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cell", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    up = sub.add_parser("up", help="start the cell")
    up.add_argument("--no-sim", action="store_true", help="do not start the simulated cell (real robot)")
    up.add_argument("--lockstep", action="store_true",
                    help="the simulated controller waits for each answer, with the deadlines that go with it "
                         "(services.common.localcell.LOCKSTEP): robot time runs as fast as the slowest service")
    up.add_argument("--run-job", action="store_true", help="start the job once the cell is up and print its progress")
    up.add_argument("--job", default="", help="job to run (default: process.job of the configuration)")
    up.add_argument("--identify", action="store_true",
                    help="before the job: identify the empty gripper's load if ft has none saved (moves the robot)")
    up.add_argument("--exit-when-done", action="store_true",
                    help="stop the cell when the job ends (exit 0 if it completed)")
    up.add_argument("--startup-timeout", type=float, default=60.0, help="seconds to wait for every service to be alive")
    certs = sub.add_parser("certs", help="make the bus's CA and a certificate per identity (TLS and access control)")
    certs.add_argument("dir", type=Path, help="where: then set CELL__BUS__TLS_DIR to it (compose mounts it as secrets)")
    certs.add_argument("--host", action="append", default=[],
                       help="a name or address the certificates also carry (repeatable); names are not checked")
    certs.add_argument("--days", type=int, default=825, help="validity of each certificate (the CA's: 10 years)")
    certs.add_argument("--owner", type=int, default=None,
                       help="give the keys to this user id (the image's: 10001), who alone reads them (needs root)")
    args = parser.parse_args(argv)
    if args.command == "certs":
        return _certs(args.dir, args.host, args.days, args.owner)

    env = dict(os.environ, PYTHONUNBUFFERED="1")
    if args.lockstep:
        if args.no_sim:
            print("cell: --lockstep is the simulated controller's mode: not with --no-sim", file=sys.stderr)
            return 2
        env |= LOCKSTEP
    try:
        cfg = config_mod.load(environ=env)
    except config_mod.ConfigError as exc:
        print(f"cell: configuration error: {exc}", file=sys.stderr)
        return 2
    services = [s for s in SERVICES if not (args.no_sim and s in SIM_SERVICES)]
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH", "")]))
    launcher = Launcher(services, env)
    stop = threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    try:
        router = zenoh.open(zenoh_config(cfg.bus, router=True))
    except zenoh.ZError as exc:
        launcher.say("cell", f"cannot open the cell's Zenoh router on {', '.join(cfg.bus.router_listen)} (another cell "
                             f"running? CELL__BUS__ROUTER_LISTEN and CELL__BUS__CONNECT move it): {exc}")
        return 1
    launcher.say("cell", f"router on {', '.join(cfg.bus.router_listen)}; starting {', '.join(services)}")
    try:
        with Bus(cfg, "launcher") as bus:
            launcher.start()
            readiness = Readiness(bus, cfg.cell_id, services)
            alive = _wait_alive(bus, set(services), launcher, args.startup_timeout, stop)
            if stop.is_set():
                return 0
            missing = set(services) - alive
            if missing:
                launcher.say("cell", f"not alive after {args.startup_timeout:.0f} s: {', '.join(sorted(missing))}")
                return 1
            api = cfg.api
            launcher.say("cell", f"all {len(services)} services alive; operator page http://{api.host}:{api.port}/")
            if args.run_job:
                not_ready = readiness.wait(launcher, stop, args.startup_timeout)
                if stop.is_set():
                    return 0
                if not_ready:
                    launcher.say("cell", f"not ready after {args.startup_timeout:.0f} s: the job is not started")
                    return 1
                ok = _run_job(bus, cfg, args.job or cfg.process.job, launcher, stop, identify=args.identify)
                if stop.is_set():
                    return 0
                launcher.say("cell", "job complete" if ok else "job did not complete")
                if args.exit_when_done:
                    return 0 if ok else 1
            while not stop.is_set():
                launcher.supervise()
                readiness.report(launcher)
                stop.wait(0.2)
    finally:
        launcher.say("cell", "stopping")
        launcher.stop()
        router.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
