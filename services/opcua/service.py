"""opcua: the cell for the plant, as an OPC UA server with the PackML model (OPC 30050), on the bus only.

The server (asyncua) runs on this process's event loop; the bus callbacks (Zenoh's threads) only keep the latest
process state and panel records and wake the loop, which writes the PackML variables at most ``publish_hz`` times
a second: a subscribed client is told of a change within one period, and the 4 ms loop never sees the server (it
runs on no service of the loop). PackML's methods become process commands over the bus, the same queries the
api sends, with the same refusals: a refused command is a Bad status (``BadInvalidState`` for the machine,
``BadInvalidArgument`` for a job the cell cannot run, ``BadUserAccessDenied`` for a viewer), its reason text in
the ``LastCommandResult`` variable and in an audit event (``AuditUpdateMethodEventType``, Message the reason),
and every call is appended to the audit log as the api's are.

Security: ``Basic256Sha256`` Sign and SignAndEncrypt with the server's own certificate (made on first start,
kept in ``opcua.data_dir``); user name and password from the environment variables ``opcua.users`` names, with
the api's roles (viewer reads, subscribes and calls the reads; operator also commands). Anonymous access and the None
policy exist only in the development mode, on loopback with no users (as the api's).
"""

from __future__ import annotations

import asyncio
import contextvars
import datetime
import json
import logging
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import msgspec
from asyncua import Server, ua
from asyncua.common.ua_utils import value_to_datavalue
from asyncua.crypto.cert_gen import setup_self_signed_certificate
from asyncua.crypto.permission_rules import PermissionRuleset, UserRole
from asyncua.crypto.permission_rules import User as UaUser
from cryptography.x509.oid import ExtendedKeyUsageOID

import schemas
from schemas import ProcessCommandKind as Cmd
from schemas import keys
from services.common.audit import AuditLog, User
from services.common.bus import Bus, BusError, QueryTimeout
from services.common.config import CellConfig, ConfigError
from services.common.service import Health
from services.common.settings.opcua import OpcuaConfig
from services.opcua import packml

log = logging.getLogger("opcua")
CALLER: contextvars.ContextVar[User | None] = contextvars.ContextVar("caller", default=None)
DEV = User("dev", "admin")
_WRITES = (ua.NodeId(ua.ObjectIds.WriteRequest_Encoding_DefaultBinary),
           ua.NodeId(ua.ObjectIds.HistoryUpdateRequest_Encoding_DefaultBinary),
           *(ua.NodeId(t) for t in (ua.ObjectIds.AddNodesRequest_Encoding_DefaultBinary,
                                    ua.ObjectIds.DeleteNodesRequest_Encoding_DefaultBinary,
                                    ua.ObjectIds.AddReferencesRequest_Encoding_DefaultBinary,
                                    ua.ObjectIds.DeleteReferencesRequest_Encoding_DefaultBinary)))


# ---- who may do what ------------------------------------------------------------------------------------------


class Users:
    """asyncua's user manager: a user name and password from the configured environment variables, or nobody."""

    def __init__(self, users: dict[str, tuple[str, User]], dev: bool) -> None:
        self.users, self.dev = users, dev  # name -> (password, user)

    def get_user(self, iserver: Any, username: str | None = None, password: str | None = None,
                 certificate: Any = None) -> UaUser | None:
        if username is None:
            return UaUser(role=UserRole.User, name=DEV.name) if self.dev else None
        found = self.users.get(username)
        if found is None or password is None or not _same(found[0], password):
            log.warning("refused OPC UA session of user %r: wrong user name or password", username)
            return None
        return UaUser(role=UserRole.User, name=username)


def _same(a: str, b: str) -> bool:
    import hmac

    return hmac.compare_digest(a.encode(), b.encode())


class Roles(PermissionRuleset):
    """Known users read, browse, subscribe and call; nobody writes or changes the address space. Which methods a
    viewer may call (the reads) is the method's own check (:meth:`CellServer._run`): the caller is remembered here
    for the method that runs next in the same task."""

    def __init__(self, users: dict[str, tuple[str, User]], dev: bool) -> None:
        self.users, self.dev = users, dev

    def check_validity(self, user: UaUser | None, action_type_id: ua.NodeId, body: Any) -> bool:
        if user is None:
            return False
        who = DEV if (self.dev and user.name == DEV.name) else self.users.get(user.name or "", ("", None))[1]
        if who is None:
            return False
        CALLER.set(who)
        if action_type_id in _WRITES:
            return False
        return True


def users_of(oc: OpcuaConfig, environ: dict[str, str]) -> tuple[dict[str, tuple[str, User]], bool]:
    """The configured users with their passwords, and whether the server runs in development mode."""
    users: dict[str, tuple[str, User]] = {}
    for i, spec in enumerate(oc.users):
        secret = environ.get(spec.env, "")
        if not secret:
            raise ConfigError(f"key `opcua.users[{i}].env`: environment variable {spec.env} (password of {spec.user}) "
                              "is not set")
        if spec.user in users:
            raise ConfigError(f"key `opcua.users[{i}]`: user {spec.user} is configured twice")
        users[spec.user] = (secret, User(spec.user, spec.role))
    dev = oc.auth == "dev" or (oc.auth == "auto" and not users and oc.host in ("127.0.0.1", "localhost", "::1"))
    if not dev and not users:
        raise ConfigError("key `opcua.users`: no OPC UA user configured and opcua.auth is "
                          + ("'users'" if oc.auth == "users" else f"'auto' with opcua.host {oc.host} not on loopback")
                          + "; configure users (user, role, env) or set opcua.auth = 'dev' on a development machine")
    return users, dev


# ---- the bus side -------------------------------------------------------------------------------------------------


class Link:
    """The latest process state and the current job's records, from the bus; ``wake`` is called on each change."""

    def __init__(self, bus: Bus, cell_id: str) -> None:
        self.bus, self.cid = bus, cell_id
        self.lock = threading.Lock()
        self.state: schemas.ProcessState | None = None
        self.records: dict[int, schemas.PanelRecord] = {}  # of state.job
        self.alive = False
        self.wake: Callable[[], None] = lambda: None
        self.changes = 0
        bus.subscribe(keys.process_state(cell_id), schemas.ProcessState, self._on_state)
        bus.subscribe(keys.process_panels(cell_id), schemas.PanelRecord, self._on_panel)
        bus.watch_alive(self._on_alive)

    def _on_state(self, s: schemas.ProcessState) -> None:
        with self.lock:
            old = self.state
            self.state = s
            if old is not None and old.job != s.job:
                self.records = {}
            changed = old is None or (old.state, old.step_index, old.reason, old.mode, old.job) != (
                s.state, s.step_index, s.reason, s.mode, s.job)
        if changed:
            self.changes += 1
            self.wake()

    def _on_panel(self, r: schemas.PanelRecord) -> None:
        with self.lock:
            if self.state is not None and r.job != self.state.job:
                return
            self.records[r.panel_index] = r
        self.wake()

    def _on_alive(self, service: str, alive: bool) -> None:
        if service == "process":
            self.alive = alive
            self.wake()

    def snapshot(self) -> tuple[schemas.ProcessState | None, list[schemas.PanelRecord], bool]:
        with self.lock:
            return self.state, [self.records[i] for i in sorted(self.records)], self.alive

    def command(self, command: schemas.ProcessCommand, timeout: float) -> schemas.CommandReply:
        return self.bus.query(keys.process_command(self.cid), command, schemas.CommandReply, timeout)

    def jobs(self, request: Any, timeout: float) -> schemas.JobReply:
        return self.bus.query(keys.process_jobs(self.cid), request, schemas.JobReply, timeout)


# ---- the server -----------------------------------------------------------------------------------------------


class Refusal(Exception):
    def __init__(self, code: int, reason: str) -> None:
        super().__init__(reason)
        self.code, self.reason = code, reason


class CellServer:
    """The PackML object kept in step with the process, and its methods sent to it."""

    def __init__(self, server: Server, nodes: packml.CellNodes, link: Link, audit: AuditLog, oc: OpcuaConfig,
                 timeout_s: float) -> None:
        self.server, self.nodes, self.link, self.audit, self.oc = server, nodes, link, audit, oc
        self.timeout_s = timeout_s
        self.loop = asyncio.get_running_loop()
        self.period = 1.0 / oc.publish_hz
        self.last_write = -1e9
        self.pending: asyncio.Handle | None = None
        self.writes = 0
        self.quality = ua.StatusCode(ua.StatusCodes.Good)  # of the values the process gave (see write)
        self.refused = 0
        self.events: Any = None
        self.placed_total = 0  # panels placed in jobs this server saw complete (ProdProcessedCount.AccCount)
        self.defective_total = 0
        self._counted: set[str] = set()

    async def setup(self) -> None:
        for (machine, method), node in self.nodes.methods.items():
            if (machine, method) in packml.COMMANDS:
                self.server.link_method(node, self._method(f"{machine}.{method}", packml.COMMANDS[(machine, method)]))
            elif (machine, method) in packml.UNSUPPORTED:
                self.server.link_method(node, self._unsupported(f"{machine}.{method}"))
        ns = self.nodes.ns
        for name, cmd in packml.VENDOR_COMMANDS.items():
            await self.nodes.root.add_method(ua.NodeId(0, ns), ua.QualifiedName(name, ns), self._method(name, cmd),
                                             [], [])
        text = ua.VariantType.String
        await self.nodes.root.add_method(ua.NodeId(0, ns), ua.QualifiedName("CreateJob", ns), self._create_job,
                                         [_arg("Order", text),
                                          _arg("Panels", text, "JSON list of {panel, nest, reference}")],
                                         [_arg("JobId", text)])
        await self.nodes.root.add_method(ua.NodeId(0, ns), ua.QualifiedName("StartJob", ns), self._start_job,
                                         [_arg("JobId", text)], [])
        await self.nodes.root.add_method(ua.NodeId(0, ns), ua.QualifiedName("CancelJob", ns), self._cancel_job,
                                         [_arg("JobId", text)], [])
        await self.nodes.root.add_method(ua.NodeId(0, ns), ua.QualifiedName("ListJobs", ns), self._list_jobs,
                                         [_arg("State", text, "only jobs in this state; empty for all")],
                                         [_arg("Jobs", text, "JSON: the jobs, newest first, their records left out")])
        await self.nodes.root.add_method(ua.NodeId(0, ns), ua.QualifiedName("GetJob", ns), self._get_job,
                                         [_arg("JobId", text)],
                                         [_arg("Job", text, "JSON: the job with its panel records")])
        self.events = await self.server.get_event_generator(ua.ObjectIds.AuditUpdateMethodEventType, self.nodes.root)
        self.link.wake = self._wake
        await self.write()

    # ---- values ----------------------------------------------------------------------------------------------

    def _wake(self) -> None:
        self.loop.call_soon_threadsafe(self.kick)

    def kick(self) -> None:
        """A change: written now, or at the end of this period (at most ``publish_hz`` writes a second)."""
        if self.pending is not None:
            return
        wait = self.last_write + self.period - time.monotonic()
        if wait <= 0:
            self.pending = self.loop.call_soon(self._due)
        else:
            self.pending = self.loop.call_later(wait, self._due)

    def _due(self) -> None:
        self.pending = None
        self.last_write = time.monotonic()
        self.loop.create_task(self.write())

    async def write(self) -> None:
        state, records, alive = self.link.snapshot()
        v = self.nodes.vendor
        await v["ProcessAlive"].write_value(alive)
        if state is None:
            return
        # while the process is down every value it gave is its last, no longer current: OPC UA's Uncertain quality
        self.quality = ua.StatusCode(ua.StatusCodes.Good if alive else ua.StatusCodes.UncertainLastUsableValue)
        self.writes += 1
        base, machine, execute = packml.STATES.get(state.packml, ("", "", ""))
        for name, current in (("BaseStateMachine", base), ("MachineState", machine), ("ExecuteState", execute)):
            await self._set_state(self.nodes.machines[name], current)
        placed = sum(r.status == "placed" for r in records)
        failed = sum(r.status == "failed" for r in records)
        if state.packml in ("Complete", "Stopped") and state.job and state.job not in self._counted:
            self._counted.add(state.job)
            self.placed_total += placed
            self.defective_total += failed
        acc = self.placed_total + (0 if state.job in self._counted else placed)
        acc_bad = self.defective_total + (0 if state.job in self._counted else failed)
        await self._admin("ProdProcessedCount",
                          [ua.PackMLCountDataType(ID=1, Name="panels placed", Unit=PIECE, Count=placed,
                                                                       AccCount=acc)])
        await self._admin("ProdDefectiveCount",
                          [ua.PackMLCountDataType(ID=1, Name="panels failed", Unit=PIECE, Count=failed,
                                                                       AccCount=acc_bad)])
        now = datetime.datetime.now(datetime.UTC)
        stop = state.reason if state.packml in ("Held", "Aborted", "Stopped", "Suspended") else ""
        await self._admin("StopReason", [ua.PackMLAlarmDataType(ID=1 if stop else 0, Value=0, Message=stop, Category=0,
                                                                DateTime=now, AckDateTime=now,
                                                                Trigger=bool(stop))])
        status = self.nodes.status
        if "UnitModeCurrent" in status:
            await self._put(status["UnitModeCurrent"], ua.Variant(packml.UNIT_MODE_PRODUCE, ua.VariantType.Int32))
        for name, value in (("ProcessState", state.state), ("CurrentStep", state.step), ("JobId", state.job),
                            ("Reason", state.reason), ("Mode", state.mode)):
            await self._put(v[name], value)
        await self._put(v["StepIndex"], ua.Variant(state.step_index, ua.VariantType.Int32))
        await self._put(v["StepCount"], ua.Variant(state.step_count, ua.VariantType.Int32))
        await self._put(v["JobProgress"], float(state.percent))
        await self._put(v["PanelRecords"], json.dumps(msgspec.to_builtins(records)))

    async def _put(self, node: Any, value: Any) -> None:
        """Write ``value`` with the quality of the process's values now (Good, or Uncertain while it is down)."""
        dv = value_to_datavalue(value)
        await node.write_value(ua.DataValue(dv.Value, StatusCode=self.quality, SourceTimestamp=dv.SourceTimestamp))

    async def _admin(self, name: str, value: Any) -> None:
        node = self.nodes.admin.get(name)
        if node is not None:
            await self._put(node, value)

    async def _set_state(self, m: packml.StateMachine, name: str) -> None:
        state_id, number = m.states.get(name, (ua.NodeId(), 0))
        await self._put(m.current, ua.LocalizedText(name, "en"))
        await self._put(m.current_id, state_id)
        await self._put(m.current_number, ua.Variant(number, ua.VariantType.UInt32))

    # ---- methods ---------------------------------------------------------------------------------------------

    def _method(self, label: str, cmd: Cmd) -> Callable[..., Any]:
        async def call(parent: ua.NodeId, *args: Any) -> Any:
            return await self._run(label, {},
                                   lambda user: self._command(schemas.ProcessCommand(command=cmd, user=user.name)))
        return call

    def _unsupported(self, label: str) -> Callable[..., Any]:
        async def call(parent: ua.NodeId, *args: Any) -> Any:
            def refuse(_user: User) -> list[ua.Variant]:
                raise Refusal(ua.StatusCodes.BadNotSupported, f"{label}: the cell's job completes by itself")
            return await self._run(label, {}, refuse)
        return call

    async def _create_job(self, parent: ua.NodeId, order: ua.Variant, panels: ua.Variant) -> Any:
        def create(user: User) -> list[ua.Variant]:
            try:
                spec = msgspec.json.decode(str(panels.Value or "[]").encode(), type=list[schemas.JobPanel])
                req = schemas.JobCreate(panels=spec, order=str(order.Value or ""), user=user.name)
            except (msgspec.ValidationError, msgspec.DecodeError) as exc:
                raise Refusal(ua.StatusCodes.BadInvalidArgument, f"Panels: {exc}") from None
            reply = self._jobs(req)
            assert reply.job is not None
            return [ua.Variant(reply.job.id, ua.VariantType.String)]
        return await self._run("CreateJob", {"order": order.Value, "panels": panels.Value}, create)

    async def _start_job(self, parent: ua.NodeId, job_id: ua.Variant) -> Any:
        def start(user: User) -> list[ua.Variant]:
            self._jobs(schemas.JobGet(id=str(job_id.Value or "")))  # an unknown job is BadNotFound, not a state
            return self._command(schemas.ProcessCommand(command=Cmd.START, job_id=str(job_id.Value or ""),
                                                        user=user.name))
        return await self._run("StartJob", {"job": job_id.Value}, start)

    async def _cancel_job(self, parent: ua.NodeId, job_id: ua.Variant) -> Any:
        def cancel(user: User) -> list[ua.Variant]:
            self._jobs(schemas.JobCancel(id=str(job_id.Value or ""), user=user.name))
            return []
        return await self._run("CancelJob", {"job": job_id.Value}, cancel)

    async def _list_jobs(self, parent: ua.NodeId, state: ua.Variant) -> Any:
        def list_(user: User) -> list[ua.Variant]:
            reply = self._jobs(schemas.JobList(state=str(state.Value or "")))
            return [ua.Variant(msgspec.json.encode(reply.jobs).decode(), ua.VariantType.String)]
        return await self._read("ListJobs", list_)

    async def _get_job(self, parent: ua.NodeId, job_id: ua.Variant) -> Any:
        def get(user: User) -> list[ua.Variant]:
            reply = self._jobs(schemas.JobGet(id=str(job_id.Value or "")))
            return [ua.Variant(msgspec.json.encode(reply.job).decode(), ua.VariantType.String)]
        return await self._read("GetJob", get)

    async def _read(self, label: str, act: Callable[[User], list[ua.Variant]]) -> Any:
        """A read for any user: not audited (as the api audits commands only); a failure is its Bad status."""
        user = CALLER.get() or DEV
        try:
            return await self.loop.run_in_executor(None, act, user)
        except Refusal as exc:
            await self._outcome(user, label, {}, False, f"refused: {exc.reason}", audited=False)
            return ua.StatusCode(exc.code)

    def _command(self, command: schemas.ProcessCommand) -> list[ua.Variant]:
        reply = self._ask(lambda: self.link.command(command, self.timeout_s))
        if not reply.accepted:
            raise Refusal(ua.StatusCodes.BadInvalidState,
                          reply.reason or f"{command.command.value} refused in {reply.state}")
        return []

    def _jobs(self, request: Any) -> schemas.JobReply:
        reply = self._ask(lambda: self.link.jobs(request, self.timeout_s))
        if not reply.ok:
            code = {"invalid": ua.StatusCodes.BadInvalidArgument, "not_found": ua.StatusCodes.BadNotFound,
                    "conflict": ua.StatusCodes.BadInvalidState}.get(reply.error, ua.StatusCodes.BadUnexpectedError)
            raise Refusal(code, reply.reason)
        return reply

    def _ask(self, query: Callable[[], Any]) -> Any:
        if not self.link.alive:
            raise Refusal(ua.StatusCodes.BadCommunicationError, "the process service is not running")
        try:
            return query()
        except QueryTimeout as exc:
            raise Refusal(ua.StatusCodes.BadTimeout, f"the process did not answer: {exc}") from None
        except BusError as exc:
            raise Refusal(ua.StatusCodes.BadCommunicationError, f"the process could not be asked: {exc}") from None

    async def _run(self, label: str, request: dict[str, Any], act: Callable[[User], list[ua.Variant]],
                   command: bool = True) -> Any:
        """``act`` for the caller, audited; a command needs an operator (or admin)."""
        user = CALLER.get() or DEV
        if command and user.role not in ("operator", "admin"):
            self.refused += 1
            await self._outcome(user, label, request, False, f"refused: {user.name} is a {user.role}; commands need an "
                                                             "operator")
            return ua.StatusCode(ua.StatusCodes.BadUserAccessDenied)
        try:
            out = await self.loop.run_in_executor(None, act, user)  # a bus query blocks: off the server's loop
        except Refusal as exc:
            self.refused += 1
            await self._outcome(user, label, request, False, f"refused: {exc.reason}")
            return ua.StatusCode(exc.code)
        await self._outcome(user, label, request, True, "accepted")
        return out

    async def _outcome(self, user: User, label: str, request: dict[str, Any], ok: bool, text: str,
                       audited: bool = True) -> None:
        if audited:
            self.audit.write(user, f"opcua.{label}", request, text)
        await self.nodes.vendor["LastCommandResult"].write_value(f"{label}: {text}")
        if self.events is not None:
            self.events.event.Message = ua.LocalizedText(f"{label} by {user.name}: {text}")
            self.events.event.Severity = 100 if ok else 500
            self.events.event.Status = ok
            self.events.event.ClientUserId = user.name
            await self.events.trigger()


def _unece(code: str) -> int:
    """An EUInformation UnitId from its UN/CEFACT common code (OPC UA Part 8: the code's characters, one byte each)."""
    return sum(ord(ch) << (8 * i) for i, ch in enumerate(reversed(code)))


PIECE = ua.EUInformation(NamespaceUri="http://www.opcfoundation.org/UA/units/un/cefact", UnitId=_unece("H87"),
                         DisplayName=ua.LocalizedText("panel"), Description=ua.LocalizedText("piece (UN/CEFACT H87)"))


def _arg(name: str, kind: ua.VariantType, text: str = "") -> ua.Argument:
    arg = ua.Argument()
    arg.Name, arg.DataType, arg.ValueRank = name, ua.NodeId(kind.value), -1
    arg.Description = ua.LocalizedText(text or name)
    return arg


async def certificate(directory: Path, host: str) -> tuple[Path, Path]:
    """The server's certificate and key, made on first start and kept."""
    directory.mkdir(parents=True, exist_ok=True)
    key, cert = directory / "server_key.pem", directory / "server_cert.der"
    if not (key.is_file() and cert.is_file()):
        log.info("making the server's certificate in %s", directory)
        await setup_self_signed_certificate(key, cert, f"{packml.CELL_URI}:opcua", host,
                                            [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH],
                                            {"commonName": "panel-cell opcua", "organizationName": "panel-cell"})
        key.chmod(0o600)
    return cert, key


async def client_validator(directory: Path) -> Callable[..., Any] | None:
    """The plant's client certificates in ``directory`` pinned (only those open a secure channel); None when it
    holds none: every well-formed certificate is accepted, and the user's password is what admits a session."""
    from asyncua.crypto.truststore import TrustStore
    from asyncua.crypto.validator import CertificateValidator
    from asyncua.crypto.validator import CertificateValidatorOptions as Check

    found = [p for p in directory.glob("*") if p.suffix in (".der", ".pem", ".crt")] if directory.is_dir() else []
    if not found:
        return None
    store = TrustStore([directory], [])
    await store.load()
    return CertificateValidator(Check.TIME_RANGE | Check.URI | Check.TRUSTED | Check.PEER_CLIENT, store).validate


async def serve(config: CellConfig, link: Link, stop: threading.Event, ready: Callable[[CellServer], None],
                environ: dict[str, str]) -> None:
    oc = config.opcua
    users, dev = users_of(oc, environ)
    server = Server(user_manager=Users(users, dev))
    await server.init()
    url = f"opc.tcp://{oc.host}:{oc.port}{oc.endpoint_path}"
    server.set_endpoint(url)
    server.set_server_name("panel-cell")
    await server.set_application_uri(f"{packml.CELL_URI}:opcua")
    policies = [ua.SecurityPolicyType.Basic256Sha256_Sign, ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt]
    if dev:
        policies.insert(0, ua.SecurityPolicyType.NoSecurity)
    server.set_security_policy(policies, permission_ruleset=Roles(users, dev))
    server.set_security_IDs(["Anonymous", "Username"] if dev else ["Username"])
    # the name clients reach the server by goes in the certificate: this host's, when it listens on every address
    name = "localhost" if dev else (socket.gethostname() if oc.host in ("0.0.0.0", "::") else oc.host)
    cert, key = await certificate(Path(oc.path("data_dir")) / "pki", name)
    await server.load_certificate(str(cert))
    await server.load_private_key(str(key))
    trusted = Path(oc.path("data_dir")) / "pki" / "trusted"
    validator = await client_validator(trusted)
    if validator is not None:
        server.set_certificate_validator(validator)
        log.info("client certificates pinned: only those in %s", trusted)
    else:
        log.warning("client certificates are not pinned: put the plant's clients' certificates in %s", trusted)
    nodes = await packml.build(server)
    audit = AuditLog(Path(oc.path("data_dir")) / "audit.jsonl")
    async with server:
        cell = CellServer(server, nodes, link, audit, oc, config.process.service_timeout_s + 5.0)
        await cell.setup()
        if dev:
            log.warning("DEVELOPMENT MODE: anonymous sessions and the None policy are on (opcua.auth=%r, host %s)",
                        oc.auth, oc.host)
        log.info("serving PackML on %s (%d users)", url, len(users))
        ready(cell)
        while not stop.is_set():
            await asyncio.sleep(0.2)


def main(config: CellConfig, stop: threading.Event) -> None:
    import os

    logging.getLogger("asyncua").setLevel(logging.WARNING)  # a line per request at INFO would drown the cell's log

    holder: dict[str, CellServer] = {}
    with Bus(config, "opcua") as bus:
        link = Link(bus, config.cell_id)

        def probe() -> dict[str, object]:
            cell = holder.get("cell")
            if cell is None:
                return {"ok": False, "detail": "the OPC UA server is starting"}
            return {"counters": {"writes": float(cell.writes), "refused": float(cell.refused),
                                 "process_changes": float(link.changes)}}

        with Health(bus, probe):
            asyncio.run(serve(config, link, stop, lambda c: holder.__setitem__("cell", c), dict(os.environ)))
