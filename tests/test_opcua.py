"""The opcua service as a plant's client sees it: asyncua's client over Basic256Sha256, the real process logic behind.

The service runs as its own process (``python -m services.opcua``) on a private bus; the process is the real
:class:`Process` on the process tests' fake cell (``tests.test_api_jobs.ProcessOnBus``), so a job started over OPC
UA runs to complete in seconds. Users and passwords come from the environment as on a real cell.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from asyncua import ua
from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256
from asyncua.sync import Client

from services.common.localcell import ROOT, free_port
from services.process import machine as m
from tests import cellkit
from tests.test_api import cell_config, endpoint  # noqa: F401
from tests.test_api_jobs import ProcessOnBus

pytestmark = pytest.mark.slow
PACKML = "http://opcfoundation.org/UA/PackML/"
CELL = "urn:panel-cell"
USERS = [{"user": "olga", "role": "operator", "env": "T_OPCUA_OLGA"},
         {"user": "vera", "role": "viewer", "env": "T_OPCUA_VERA"}]
PASSWORDS = {"olga": "olga-secret-1", "vera": "vera-secret-2"}
JOB = [{"panel": "tip", "nest": "assembly_a", "reference": "nest_a_ref"},
       {"panel": "mid", "nest": "assembly_b", "reference": "tip_3x8"}]


class Cell:
    def __init__(self, url: str, data: Path, process: ProcessOnBus, child: subprocess.Popen[bytes], log: Path,
                 cfg: Any = None) -> None:
        self.url, self.data, self.process, self.child, self.log, self.cfg = url, data, process, child, log, cfg


def server_env(router: str, cell_id: str, port: int, data: Path) -> dict[str, str]:
    """The opcua service's environment on the test bus: users mode, the two users' passwords, its own data folder."""
    return {"CELL__BUS__ROUTER_LISTEN": router, "CELL__BUS__CONNECT": router, "CELL__CELL_ID": cell_id,
            "CELL__OPCUA__PORT": str(port), "CELL__OPCUA__DATA_DIR": str(data), "CELL__OPCUA__AUTH": "users",
            "CELL__OPCUA__USERS": json.dumps(USERS), "T_OPCUA_OLGA": PASSWORDS["olga"],
            "T_OPCUA_VERA": PASSWORDS["vera"]}


def _serve(cfg: Any, env: dict[str, str], log: Path) -> subprocess.Popen[bytes]:
    out = log.open("wb")
    return subprocess.Popen([sys.executable, "-m", "services.opcua"], cwd=ROOT, stdout=out, stderr=subprocess.STDOUT,
                            env=dict(os.environ, PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1", **env))


def _stop(child: subprocess.Popen[bytes]) -> None:
    child.terminate()
    try:
        child.wait(10)
    except subprocess.TimeoutExpired:
        child.kill()


def endpoints(url: str) -> list[Any]:
    """GetEndpoints (no session, no user), its client's thread stopped after."""
    c = Client(url, timeout=2)
    try:
        return list(c.connect_and_get_server_endpoints())
    finally:
        c.tloop.stop()


def _wait_endpoint(url: str, child: subprocess.Popen[bytes], log: Path) -> None:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        assert child.poll() is None, log.read_text()[-3000:]
        try:
            endpoints(url)
            return
        except Exception:  # noqa: BLE001 - not up yet
            time.sleep(0.5)
    raise AssertionError(f"no OPC UA endpoint at {url}: {log.read_text()[-3000:]}")


@pytest.fixture(scope="module")
def cell(endpoint: str, tmp_path_factory) -> Iterator[Cell]:  # noqa: F811
    cfg = cell_config(endpoint, "opcuatest")
    work = tmp_path_factory.mktemp("opcua")
    port = free_port()
    env = server_env(endpoint, cfg.cell_id, port, work / "opcua")
    process = ProcessOnBus(cfg, str(work / "p.db"))
    child = _serve(cfg, env, work / "opcua.log")
    url = f"opc.tcp://127.0.0.1:{port}/panel-cell"
    try:
        _wait_endpoint(url, child, work / "opcua.log")
        cell = Cell(url, work / "opcua", process, child, work / "opcua.log", cfg)
        yield cell
        process = cell.process  # a test may have replaced it
    finally:
        _stop(child)
        process.close()


def client(cell: Cell, user: str | None, password: str | None = None,
           mode: ua.MessageSecurityMode = ua.MessageSecurityMode.SignAndEncrypt) -> Client:
    """A session over Basic256Sha256 with a client certificate made for the test, as ``user``."""
    c = Client(cell.url, timeout=10)
    certs = cell.data.parent / "client-pki"
    cert, key = certs / "cert.der", certs / "key.pem"
    if not cert.exists():
        from asyncua.crypto.cert_gen import setup_self_signed_certificate
        from asyncua.sync import syncfunc  # noqa: F401 - the sync wrapper's loop runs the coroutine
        from cryptography.x509.oid import ExtendedKeyUsageOID

        certs.mkdir(parents=True, exist_ok=True)
        import asyncio

        asyncio.run(setup_self_signed_certificate(key, cert, "urn:panel-cell:test-client", "localhost",
                                                  [ExtendedKeyUsageOID.CLIENT_AUTH], {"commonName": "test client"}))
    c.application_uri = "urn:panel-cell:test-client"
    c.set_security(SecurityPolicyBasic256Sha256, str(cert), str(key), mode=mode)
    if user is not None:
        c.set_user(user)
        c.set_password(password if password is not None else PASSWORDS[user])
    return c


def nodes(c: Client) -> dict[str, Any]:
    pns, ns = c.get_namespace_index(PACKML), c.get_namespace_index(CELL)
    root = c.nodes.objects.get_child([f"{ns}:PanelCell"])
    base = root.get_child([f"{pns}:BaseStateMachine"])
    machine = base.get_child([f"{pns}:MachineState"])
    execute = machine.get_child([f"{pns}:ExecuteState"])
    admin = root.get_child([f"{pns}:Admin"])
    return {"root": root, "ns": ns, "pns": pns, "base": base, "machine": machine, "execute": execute, "admin": admin}


def test_only_signed_endpoints_with_users(cell: Cell) -> None:
    """Basic256Sha256 Sign and SignAndEncrypt with user name tokens; no None policy, no anonymous token."""
    found = endpoints(cell.url)
    got = {(e.SecurityPolicyUri.rsplit("#", 1)[1], e.SecurityMode.name) for e in found}
    assert got == {("Basic256Sha256", "Sign"), ("Basic256Sha256", "SignAndEncrypt")}
    tokens = {t.TokenType.name for e in found for t in e.UserIdentityTokens}
    assert tokens == {"UserName"}


def test_wrong_credentials_and_anonymous_are_refused(cell: Cell) -> None:
    for c in (client(cell, "olga", "wrong"), client(cell, "mallory", "x"), client(cell, None)):
        with pytest.raises(Exception):  # noqa: B017 - BadUserAccessDenied / BadIdentityTokenInvalid, by client version
            c.connect()
        c.disconnect()


def test_the_packml_objects_browse_and_read(cell: Cell) -> None:
    """PanelCell is a PackMLBaseObjectType with its state machines; at rest it is Cleared / Running / Idle."""
    with client(cell, "vera") as c:
        n = nodes(c)
        assert n["root"].read_type_definition() == ua.NodeId(6, n["pns"])
        assert n["base"].get_child(["0:CurrentState"]).read_value().Text == "Cleared"
        assert n["machine"].get_child(["0:CurrentState"]).read_value().Text == "Running"
        assert n["execute"].get_child(["0:CurrentState"]).read_value().Text in ("Idle", "Complete")
        number = n["execute"].get_child(["0:CurrentState", "0:Number"]).read_value()
        assert number in (4, 17)  # PackML's Idle, Complete
        methods = {x.read_browse_name().Name for x in n["execute"].get_children(refs=ua.ObjectIds.HasComponent,
                                                                                  nodeclassmask=ua.NodeClass.Method)}
        assert {"Start", "Hold", "Unhold", "Suspend", "Unsuspend", "Reset"} <= methods
        vendor = {x.read_browse_name().Name for x in n["root"].get_children()}
        assert {"Step", "Rewind", "CreateJob", "StartJob", "CancelJob", "ListJobs", "GetJob", "CurrentStep",
                "JobProgress", "PanelRecords"} <= vendor


def test_a_viewer_cannot_command(cell: Cell) -> None:
    with client(cell, "vera") as c:
        n = nodes(c)
        with pytest.raises(ua.UaStatusCodeError) as err:
            n["execute"].call_method(f"{n['pns']}:Hold")
        assert err.value.code == ua.StatusCodes.BadUserAccessDenied
        with pytest.raises(ua.UaStatusCodeError):
            n["root"].get_child([f"{n['ns']}:JobId"]).write_value("forged")


class Seen:
    def __init__(self) -> None:
        self.values: list[tuple[float, Any]] = []

    def datachange_notification(self, node: Any, val: Any, data: Any) -> None:
        self.values.append((time.monotonic(), val))


def test_an_operator_runs_a_job_and_subscribers_see_it_complete(cell: Cell) -> None:
    """CreateJob and StartJob over OPC UA run the job on the process; a subscription on ExecuteState's current state
    sees Execute then Complete, ProdProcessedCount counts both panels, PanelRecords holds both placed; a command the
    machine refuses is BadInvalidState with its reason in LastCommandResult and the audit log."""
    with client(cell, "olga") as c:
        n = nodes(c)
        seen = Seen()
        sub = c.create_subscription(100, seen)
        sub.subscribe_data_change(n["execute"].get_child(["0:CurrentState"]))
        job_id = n["root"].call_method(f"{n['ns']}:CreateJob", ua.Variant("WO-ua", ua.VariantType.String),
                                       ua.Variant(json.dumps(JOB), ua.VariantType.String))
        assert job_id.startswith("assembly-")
        with pytest.raises(ua.UaStatusCodeError) as err:
            n["root"].call_method(f"{n['ns']}:StartJob", ua.Variant("assembly-00000000", ua.VariantType.String))
        assert err.value.code == ua.StatusCodes.BadNotFound
        n["root"].call_method(f"{n['ns']}:StartJob", ua.Variant(job_id, ua.VariantType.String))
        cellkit.wait_until(lambda: cell.process.proc.state_name == m.COMPLETE, 30, what="the job complete")
        cellkit.wait_until(lambda: seen.values and seen.values[-1][1].Text == "Complete", 10,
                           what="Complete at the client")
        texts = [v.Text for _, v in seen.values]
        assert "Execute" in texts and texts.index("Execute") < texts.index("Complete")
        c.load_data_type_definitions()  # PackML's structures, from the server's own type dictionary
        counted = n["admin"].get_child([f"{n['pns']}:ProdProcessedCount"]).read_value()
        assert counted[0].Count == 2 and counted[0].Name == "panels placed"
        records = json.loads(n["root"].get_child([f"{n['ns']}:PanelRecords"]).read_value())
        assert [r["status"] for r in records] == ["placed", "placed"] and records[0]["job"] == job_id
        assert n["root"].get_child([f"{n['ns']}:JobId"]).read_value() == job_id

        with pytest.raises(ua.UaStatusCodeError) as err:
            n["execute"].call_method(f"{n['pns']}:Hold")
        assert err.value.code == ua.StatusCodes.BadInvalidState
        result = n["root"].get_child([f"{n['ns']}:LastCommandResult"]).read_value()
        assert result.startswith("ExecuteState.Hold: refused:") and "complete" in result
        with pytest.raises(ua.UaStatusCodeError) as err:
            n["root"].call_method(f"{n['ns']}:CreateJob", "", json.dumps([{"panel": "door", "nest": "assembly_a"}]))
        assert err.value.code == ua.StatusCodes.BadInvalidArgument
        sub.delete()
    audit = [json.loads(line) for line in (cell.data / "audit.jsonl").read_text().splitlines()]
    actions = [(a["user"], a["action"], a["outcome"].split(":")[0]) for a in audit]
    assert ("olga", "opcua.StartJob", "accepted") in actions \
        and ("olga", "opcua.ExecuteState.Hold", "refused") in actions
    assert ("vera", "opcua.ExecuteState.Hold", "refused") in actions  # the viewer's attempt, refused and audited


def test_jobs_read_over_opc_ua(cell: Cell) -> None:
    """ListJobs and GetJob (for a viewer too): the jobs of the process's store and one with its records, as JSON;
    an unknown id is BadNotFound."""
    with client(cell, "olga") as c:
        n = nodes(c)
        job_id = n["root"].call_method(f"{n['ns']}:CreateJob", "WO-read", json.dumps(JOB[:1]))
    with client(cell, "vera") as c:
        n = nodes(c)
        listed = json.loads(n["root"].call_method(f"{n['ns']}:ListJobs", "created"))
        assert job_id in [j["id"] for j in listed] and all(j["state"] == "created" for j in listed)
        got = json.loads(n["root"].call_method(f"{n['ns']}:GetJob", job_id))
        assert got["order"] == "WO-read" and [r["status"] for r in got["records"]] == ["pending"]
        with pytest.raises(ua.UaStatusCodeError) as err:
            n["root"].call_method(f"{n['ns']}:GetJob", "assembly-00000000")
        assert err.value.code == ua.StatusCodes.BadNotFound


def test_the_certificate_is_kept(cell: Cell) -> None:
    """The server's certificate was made on first start in the data directory, its key readable by the owner only."""
    key = cell.data / "pki" / "server_key.pem"
    assert (cell.data / "pki" / "server_cert.der").is_file() and key.stat().st_mode & 0o077 == 0


def test_pinned_client_certificates(endpoint: str, tmp_path: Path) -> None:  # noqa: F811
    """With certificates in ``pki/trusted``, only those clients open a secure channel: the pinned one connects, one
    with another certificate (the same user and password) is refused."""
    import asyncio

    from asyncua.crypto.cert_gen import setup_self_signed_certificate
    from cryptography.x509.oid import ExtendedKeyUsageOID

    data, port = tmp_path / "opcua", free_port()
    certs = {}
    for name in ("pinned", "stranger"):
        d = tmp_path / name
        d.mkdir()
        asyncio.run(setup_self_signed_certificate(d / "key.pem", d / "cert.der", f"urn:panel-cell:{name}", "localhost",
                                                  [ExtendedKeyUsageOID.CLIENT_AUTH], {"commonName": name}))
        certs[name] = d
    (data / "pki" / "trusted").mkdir(parents=True)
    (data / "pki" / "trusted" / "pinned.der").write_bytes((certs["pinned"] / "cert.der").read_bytes())
    cfg = cell_config(endpoint, "opcuapin")
    env = server_env(endpoint, cfg.cell_id, port, data)
    child = _serve(cfg, env, tmp_path / "opcua.log")
    url = f"opc.tcp://127.0.0.1:{port}/panel-cell"
    try:
        _wait_endpoint(url, child, tmp_path / "opcua.log")
        for name, ok in (("pinned", True), ("stranger", False)):
            c = Client(url, timeout=10)
            c.application_uri = f"urn:panel-cell:{name}"
            c.set_security(SecurityPolicyBasic256Sha256, str(certs[name] / "cert.der"), str(certs[name] / "key.pem"),
                           mode=ua.MessageSecurityMode.SignAndEncrypt)
            c.set_user("vera")
            c.set_password(PASSWORDS["vera"])
            if ok:
                with c:
                    assert nodes(c)["root"].read_browse_name().Name == "PanelCell"
            else:
                with pytest.raises(Exception):  # noqa: B017 - BadCertificateUntrusted, as the client reports it
                    c.connect()
                c.disconnect()
    finally:
        _stop(child)


# ---- a second implementation: node-opcua --------------------------------------------------------------------

NODE_OPCUA = ["node-opcua-client@2.182.2"]


@pytest.fixture(scope="module")
def node_opcua() -> Path:
    """node-opcua's client from the npm registry (cached); nodejs from Debian when missing."""
    return cellkit.npm_packages("node-opcua-client-2.182.2", NODE_OPCUA)


def node_client(modules: Path, cell: Cell, user: str, password: str, method: str = "") -> dict[str, Any]:
    script = Path(__file__).resolve().parent / "node" / "opcua_client.js"
    r = subprocess.run(["node", str(script), cell.url, user, password, method], capture_output=True, text=True,
                       timeout=120,
                       env=dict(os.environ, NODE_PATH=str(modules)), cwd=modules.parent)
    assert r.returncode == 0, r.stderr[-2000:]
    out: dict[str, Any] = json.loads(r.stdout.strip().splitlines()[-1])
    return out


def test_node_opcua_browses_subscribes_and_is_refused_as_it_should(cell: Cell, node_opcua: Path) -> None:
    """node-opcua over Basic256Sha256 SignAndEncrypt: the operator browses the PackML state machines, reads PackML's
    state number, gets a first notification from a subscription, and a Hold the machine refuses comes back
    BadInvalidState with the reason; the viewer's call is BadUserAccessDenied; a wrong password gets no session."""
    op = node_client(node_opcua, cell, "olga", PASSWORDS["olga"], "Hold")
    assert op["ok"], json.dumps(op)
    assert set(op["endpoints"]) == {"Basic256Sha256/Sign", "Basic256Sha256/SignAndEncrypt"}
    assert (op["base"], op["machine"]) == ("Cleared", "Running") and op["execute"] in ("Idle", "Complete")
    assert op["number"] == {"Idle": 4, "Complete": 17}[op["execute"]] and op["notified"] == op["execute"]
    assert op["call"] == "BadInvalidState" and op["result"].startswith("ExecuteState.Hold: refused:")
    viewer = node_client(node_opcua, cell, "vera", PASSWORDS["vera"], "Step")
    assert viewer["ok"] and viewer["call"] == "BadUserAccessDenied", json.dumps(viewer)
    wrong = node_client(node_opcua, cell, "olga", "not-the-password")
    assert "session_error" in wrong, wrong


def test_values_are_uncertain_while_the_process_is_down(cell: Cell) -> None:
    """With the process gone its last values stay readable but Uncertain (UncertainLastUsableValue), ProcessAlive
    False; a process back on the bus makes them Good again. Runs last: it replaces the module's process."""
    db = str(cell.data.parent / "p.db")
    with client(cell, "vera") as c:
        n = nodes(c)
        current = n["execute"].get_child(["0:CurrentState"])
        alive = n["root"].get_child([f"{n['ns']}:ProcessAlive"])
        step = n["root"].get_child([f"{n['ns']}:ProcessState"])
        assert current.read_data_value().StatusCode.is_good() and alive.read_value() is True
        before = current.read_value().Text
        cell.process.close()
        cellkit.wait_until(lambda: alive.read_value() is False, 15, 0.1, "ProcessAlive false")
        for node in (current, step):
            dv = node.read_data_value(raise_on_bad_status=False)
            assert dv.StatusCode.value == ua.StatusCodes.UncertainLastUsableValue, dv
        assert current.read_data_value(raise_on_bad_status=False).Value.Value.Text == before
        cell.process = ProcessOnBus(cell.cfg, db)
        cellkit.wait_until(lambda: alive.read_value() is True, 15, 0.1, "ProcessAlive true")
        cellkit.wait_until(lambda: current.read_data_value(raise_on_bad_status=False).StatusCode.is_good(), 5, 0.1,
                           "Good again")
