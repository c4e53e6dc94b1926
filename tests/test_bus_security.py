"""The bus on Zenoh's TLS with mutual authentication and access control by certificate (services/common/bus_security):
who may connect at all, and what a connected identity may publish, answer and ask."""

from __future__ import annotations

import json
import stat
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh
from cryptography import x509

import schemas
from schemas import keys
from services.common import bus_security
from services.common.bus import Bus, QueryFailed, QueryTimeout, zenoh_config
from services.common.config import CellConfig
from services.common.localcell import tls_env
from services.launcher import main as cell_main
from tests import cellkit


@pytest.fixture(scope="module")
def certs(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("certs")
    assert cell_main(["certs", str(out), "--host", "zenoh"]) == 0  # the documented command
    return out


@pytest.fixture
def cell(certs: Path) -> Iterator[CellConfig]:
    cfg = cellkit.load(tls_env(cellkit.cell_env("sec"), certs))
    with cellkit.router(cfg):
        yield cfg


def test_the_certificates_command_issues_one_per_identity(certs: Path, tmp_path: Path) -> None:
    """``cell certs`` makes a CA and, for every identity, a certificate it signed with the identity as its common
    name, keys readable by their owner only; run again it keeps the CA; a name not of the cell is refused."""
    ca = x509.load_pem_x509_certificate((certs / "ca.pem").read_bytes())
    for name in bus_security.IDENTITIES:
        cert = x509.load_pem_x509_certificate((certs / f"{name}.pem").read_bytes())
        assert cert.subject.get_attributes_for_oid(x509.oid.NameOID.COMMON_NAME)[0].value == name
        assert cert.issuer == ca.subject
        cert.verify_directly_issued_by(ca)
        assert stat.S_IMODE((certs / f"{name}.key").stat().st_mode) == 0o600
    assert stat.S_IMODE((certs / "ca.key").stat().st_mode) == 0o600
    router = json.loads((certs / "zenoh-router.json5").read_text())
    assert router["access_control"]["enabled"] and router["transport"]["link"]["tls"]["enable_mtls"]
    zenoh.Config.from_file(str(certs / "zenoh-router.json5"))  # the router image reads it
    again = tmp_path / "again"
    bus_security.issue(again, names=["motion"])
    first = (again / "ca.pem").read_bytes()
    bus_security.issue(again, names=["vision"])
    assert (again / "ca.pem").read_bytes() == first
    with pytest.raises(bus_security.SecurityError, match="no identity intruder"):
        bus_security.issue(again, names=["intruder"])


def _raw_client(cfg: CellConfig, tls: dict[str, object]) -> zenoh.Session:
    conf = zenoh.Config()
    for path, value in {"mode": "client", "connect/endpoints": cfg.bus.connect, "scouting/multicast/enabled": False,
                        "connect/timeout_ms": 2000, "transport/link/tls": tls}.items():
        conf.insert_json5(path, json.dumps(value))
    return zenoh.open(conf)


def test_no_link_without_a_certificate_of_the_cells_ca(cell: CellConfig, certs: Path, tmp_path: Path) -> None:
    """A session that shows no certificate, or one of another CA, opens no link to the router; the cell's own
    certificate does. A session of the cell on a plaintext endpoint is refused before it opens."""
    with pytest.raises(zenoh.ZError):
        _raw_client(cell, {"root_ca_certificate": str(certs / "ca.pem"), "verify_name_on_connect": False})
    foreign = tmp_path / "foreign"
    bus_security.issue(foreign, names=["vision"])  # the same name, from a CA the cell does not know
    with pytest.raises(zenoh.ZError):
        _raw_client(cell,
                    bus_security.tls_block(str(foreign), "vision") | {"root_ca_certificate": str(certs / "ca.pem")})
    _raw_client(cell, bus_security.tls_block(str(certs), "tools")).close()
    plain = cellkit.load(cellkit.cell_env("sec") | {"CELL__BUS__TLS_DIR": str(certs)})
    with pytest.raises(bus_security.SecurityError, match="every endpoint must be tls/"):
        zenoh_config(plain.bus, identity="motion")
    with pytest.raises(bus_security.SecurityError, match="no intruder.pem"):
        zenoh_config(cell.bus, identity="intruder")


def test_only_motion_commands_the_robot(cell: CellConfig) -> None:
    """The gateway (a peer, as in the cell) gets motion's JointCommand; vision's, on the same key, is dropped where it
    arrives, whether over the router or on a direct peer link."""
    got: list[schemas.JointCommand] = []
    seen = threading.Event()
    key = keys.robot_command(cell.cell_id)

    def on_command(c: schemas.JointCommand) -> None:
        got.append(c)
        seen.set()

    with Bus(cell, "egm_gateway") as gw, Bus(cell, "vision") as vision, Bus(cell, "motion") as motion:
        gw.subscribe(key, schemas.JointCommand, on_command)
        time.sleep(1.0)  # the peers' links and the subscription's declaration
        for seq in range(5):
            vision.publisher(key).put(schemas.JointCommand(stamp=0.0, state_seq=seq, position=[0.1] * 6))
        time.sleep(0.5)
        motion.publisher(key).put(schemas.JointCommand(stamp=0.0, state_seq=99, position=[0.0] * 6))
        assert seen.wait(5), "motion's command never arrived"
        time.sleep(0.5)
    assert [c.state_seq for c in got] == [99]


def test_only_the_owner_answers_and_only_the_allowed_ask(cell: CellConfig) -> None:
    """Vision's queryable on the gateway's io key is never asked (the gateway's answers); the process's motion goal
    is answered and vision's is not asked at all; vision's liveliness token in motion's name is not seen."""
    cid = cell.cell_id
    asked: list[str] = []

    def io(req: schemas.IoRequest) -> schemas.IoReply:
        asked.append("vision")
        return schemas.IoReply(ok=True, signal=req.signal, value=1.0)

    def goal(req: schemas.MoveJoints) -> schemas.GoalReply:
        return schemas.GoalReply(accepted=True, goal_id="g1")

    with Bus(cell, "vision") as vision, Bus(cell, "process") as process, Bus(cell, "motion") as motion, \
            Bus(cell, "api") as api:
        vision.queryable(keys.io_query(cid), schemas.IoRequest, io)
        motion.queryable(keys.motion_goal(cid), schemas.MoveJoints, goal)
        time.sleep(1.0)
        with pytest.raises((QueryTimeout, QueryFailed)):
            process.query(keys.io_query(cid), schemas.IoRequest(signal="Vacuum_enable"), schemas.IoReply, 2.0)
        assert asked == []
        cellkit.wait_served(process, keys.motion_goal(cid))
        reply = process.query(keys.motion_goal(cid), schemas.MoveJoints(target=[0.0] * 6), schemas.GoalReply, 5.0)
        assert reply.accepted
        with pytest.raises((QueryTimeout, QueryFailed)):
            vision.query(keys.motion_goal(cid), schemas.MoveJoints(target=[0.0] * 6), schemas.GoalReply, 2.0)
        vision.session.liveliness().declare_token(keys.alive(cid, "motion"))
        api.declare_alive()
        time.sleep(1.0)
        assert "api" in process.alive_services() and "motion" not in process.alive_services()
