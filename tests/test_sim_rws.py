"""The simulated controller's RWS and I/O board, through ABB's own client (abb-robot-client) and raw HTTP."""

from __future__ import annotations

import hashlib
import socket
import time
from collections.abc import Iterator

import httpx
import pytest
import requests
from abb_robot_client.rws import RWS, ABBException

from services.common.cell import ToolSpec
from services.sim_robot.io_board import IoBoard, ReadOnlySignal, UnknownSignal
from services.sim_robot.rws import REALM, RwsServer, parse_digest

USER, PASSWORD = "Default User", "robotics"


@pytest.fixture
def io() -> IoBoard:
    return IoBoard.for_cell(ToolSpec())


@pytest.fixture
def server(io: IoBoard) -> Iterator[RwsServer]:
    with RwsServer(io, "127.0.0.1", 0, USER, PASSWORD) as srv:
        yield srv


@pytest.fixture
def client(server: RwsServer) -> RWS:
    return RWS(base_url=server.url, username=USER, password=PASSWORD)


def _md5(text: str) -> str:
    return hashlib.md5(text.encode()).hexdigest()


def _digest_header(challenge: str, method: str, uri: str, nc: str, password: str = PASSWORD) -> str:
    """An Authorization header computed from RFC 7616 directly (not with the server's code)."""
    c = parse_digest(challenge)
    assert c is not None
    cnonce = "0a4f113b"
    ha1, ha2 = _md5(f"{USER}:{c['realm']}:{password}"), _md5(f"{method}:{uri}")
    response = _md5(f"{ha1}:{c['nonce']}:{nc}:{cnonce}:auth:{ha2}")
    return (
        f'Digest username="{USER}", realm="{c["realm"]}", nonce="{c["nonce"]}", uri="{uri}", response="{response}", '
        f'opaque="{c["opaque"]}", algorithm=MD5, qop=auth, nc={nc}, cnonce="{cnonce}"'
    )


# --- through abb-robot-client


def test_vacuum_enable_is_read_and_set(client: RWS, io: IoBoard) -> None:
    """Setting the vacuum DO over RWS changes the board, fires on_change once per change, and reads back."""
    changes: list[tuple[str, float]] = []
    io.on_change(lambda name, value: changes.append((name, value)))
    assert client.get_digital_io("Vacuum_enable") == 0
    client.set_digital_io("Vacuum_enable", True)
    assert io.get("Vacuum_enable") == 1.0
    assert client.get_digital_io("Vacuum_enable") == 1
    client.set_digital_io("Vacuum_enable", True)  # no change, no event
    client.set_digital_io("Vacuum_enable", False)
    assert client.get_digital_io("Vacuum_enable") == 0
    assert changes == [("Vacuum_enable", 1.0), ("Vacuum_enable", 0.0)]


def test_forced_pressure_input_is_read(client: RWS, io: IoBoard) -> None:
    """A pressure AI the simulator forces is what the client reads [kPa], for each input independently."""
    io.force("Vacuum_pressure_2", 61.25)
    assert client.get_analog_io("Vacuum_pressure_2") == pytest.approx(61.25)
    assert client.get_analog_io("Vacuum_pressure_1") == 0.0
    io.force("Vacuum_pressure_2", 12.5)
    assert client.get_analog_io("Vacuum_pressure_2") == pytest.approx(12.5)


def test_writing_a_pressure_input_is_refused(client: RWS, io: IoBoard) -> None:
    """An input cannot be written over RWS: the client raises the controller's error and the value stays."""
    io.force("Vacuum_pressure_1", 40.0)
    with pytest.raises(ABBException, match="read-only"):
        client.set_analog_io("Vacuum_pressure_1", 80.0)
    assert io.get("Vacuum_pressure_1") == 40.0


def test_unknown_signal_is_a_controller_error(client: RWS) -> None:
    """An unknown signal, or a known one on another device, gives the client's ABBException with a return code."""
    with pytest.raises(ABBException, match="not found") as err:
        client.get_digital_io("Gripper_open")
    assert err.value.code < 0
    with pytest.raises(ABBException, match="not found"):
        client.set_digital_io("Vacuum_enable", 1, network="Local", unit="DRV_2")


def test_wrong_password_is_refused(server: RwsServer, io: IoBoard) -> None:
    """Wrong credentials get 401 (the client raises) and write nothing; the configured ones are accepted."""
    intruder = RWS(base_url=server.url, username=USER, password="guess")
    with pytest.raises(Exception, match="401"):
        intruder.set_digital_io("Vacuum_enable", 1)
    assert io.get("Vacuum_enable") == 0.0
    with RwsServer(io, "127.0.0.1", 0, "operator", "s3cret") as other:
        assert RWS(base_url=other.url, username="operator", password="s3cret").get_controller_state() == "motoron"
        with pytest.raises(Exception, match="401"):
            RWS(base_url=other.url).get_controller_state()  # the client's defaults are not accepted there


def test_controller_state_reads_the_board(client: RWS, io: IoBoard) -> None:
    """Controller state, operation mode and RAPID execution state are what the board holds, as it changes."""
    assert (client.get_controller_state(), client.get_operation_mode()) == ("motoron", "AUTO")
    assert tuple(client.get_execution_state()) == ("running", "forever")
    io.motors_on = False
    io.operation_mode = "MANR"
    io.rapid_running = False
    io.rapid_cycle = "once"
    assert (client.get_controller_state(), client.get_operation_mode()) == ("motoroff", "MANR")
    assert tuple(client.get_execution_state()) == ("stopped", "once")
    io.controller_state = "guardstop"
    assert client.get_controller_state() == "guardstop" and not io.motors_on


# --- raw HTTP


def test_no_auth_gets_a_digest_challenge(server: RwsServer, io: IoBoard) -> None:
    """A request without credentials gets 401 with an MD5, qop=auth Digest challenge in the controller's realm."""
    r = httpx.post(f"{server.url}/rw/iosystem/signals/Local/DRV_1/Vacuum_enable?action=set&json=1",
                   data={"lvalue": "1"})
    assert r.status_code == 401
    challenge = parse_digest(r.headers["WWW-Authenticate"])
    assert challenge is not None and challenge["realm"] == REALM == "validusers@robapi.abb"
    assert challenge["qop"] == "auth" and challenge["algorithm"] == "MD5" and len(challenge["nonce"]) >= 16
    assert io.get("Vacuum_enable") == 0.0


def test_digest_answer_is_checked_and_not_replayable(server: RwsServer) -> None:
    """An RFC 7616 answer to the challenge is accepted once; the same nonce count again, or a bad password, is not."""
    uri = "/rw/panel/opmode?json=1"
    with httpx.Client(base_url=server.url) as http:
        challenge = http.get(uri).headers["WWW-Authenticate"]
        good = _digest_header(challenge, "GET", uri, "00000001")
        ok = http.get(uri, headers={"Authorization": good})
        assert ok.status_code == 200 and ok.json()["_embedded"]["_state"][0]["opmode"] == "AUTO"
        assert http.get(uri, headers={"Authorization": good}).status_code == 401  # replayed
        assert http.get(uri,
                        headers={"Authorization": _digest_header(challenge, "GET", uri, "00000002")}).status_code == 200
        wrong = _digest_header(challenge, "GET", uri, "00000003", password="guess")
        assert http.get(uri, headers={"Authorization": wrong}).status_code == 401
        other_uri = _digest_header(challenge, "GET", "/rw/panel/ctrlstate?json=1", "00000004")
        assert http.get(uri, headers={"Authorization": other_uri}).status_code == 401  # answer for another URI


def test_json_and_xhtml_shapes(server: RwsServer, io: IoBoard) -> None:
    """?json=1 gives application/json with the signal in _embedded._state; without it the answer is XHTML."""
    io.force("Vacuum_pressure_3", 55.5)
    with requests.Session() as http:
        http.auth = requests.auth.HTTPDigestAuth(USER, PASSWORD)
        r = http.get(f"{server.url}/rw/iosystem/signals/Vacuum_pressure_3?json=1")
        assert r.status_code == 200 and r.headers["Content-Type"] == "application/json"
        state = r.json()["_embedded"]["_state"][0]
        assert state["_type"] == "ios-signal" and state["_title"] == "Local/DRV_1/Vacuum_pressure_3"
        assert (state["type"], state["lvalue"]) == ("AI", "55.5")
        x = http.get(f"{server.url}/rw/iosystem/signals/Local/DRV_1/Vacuum_pressure_3")
        assert x.headers["Content-Type"].startswith("application/xhtml+xml")
        assert '<li class="ios-signal" title="Local/DRV_1/Vacuum_pressure_3">' in x.text
        assert '<span class="lvalue">55.5</span>' in x.text


def test_bad_writes_are_400_with_a_status(server: RwsServer, io: IoBoard) -> None:
    """A DO written with 2, a missing lvalue or an unknown resource: 4xx with a JSON status, nothing written."""
    url = f"{server.url}/rw/iosystem/signals/Local/DRV_1/Vacuum_enable?action=set&json=1"
    with requests.Session() as http:
        http.auth = requests.auth.HTTPDigestAuth(USER, PASSWORD)
        for form in ({"lvalue": "2"}, {}, {"lvalue": "on"}):
            r = http.post(url, data=form)
            assert r.status_code == 400, form
            assert r.json()["_embedded"]["status"]["code"] < 0
        assert http.get(f"{server.url}/rw/panel/nothing?json=1").status_code == 404
    assert io.get("Vacuum_enable") == 0.0


def test_stop_closes_the_port(io: IoBoard) -> None:
    """After stop() nothing listens on the port any more, even with a keep-alive connection open."""
    srv = RwsServer(io)
    srv.start()
    port = srv.port
    assert port != 0
    RWS(base_url=srv.url).get_controller_state()
    srv.stop()
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.5):
        pass


# --- the board itself


def test_board_names_unknown_signals_and_guards_inputs(io: IoBoard) -> None:
    """Unknown names raise KeyError listing the known ones; outside writes to inputs raise PermissionError."""
    with pytest.raises(KeyError) as err:
        io.get("Vacuum_pressure_4")
    assert isinstance(err.value, UnknownSignal)
    assert "Vacuum_enable" in str(err.value) and "Vacuum_pressure_1" in str(err.value)
    with pytest.raises(PermissionError) as denied:
        io.set("Vacuum_pressure_1", 1.0)
    assert isinstance(denied.value, ReadOnlySignal)
    io.force("Vacuum_pressure_1", 1.0)  # the simulator may
    assert io.get("Vacuum_pressure_1") == 1.0
    with pytest.raises(ValueError):
        io.set("Vacuum_enable", 0.5)
    with pytest.raises(ValueError):
        io.operation_mode = "TEACH"


def test_expired_nonce_is_stale_and_the_client_recovers(server: RwsServer, client: RWS) -> None:
    """A right answer to an expired nonce gets 401 stale=true (a wrong one plain 401); the client re-authenticates."""
    server.auth.nonce_lifetime_s = 0.1
    uri = "/rw/panel/ctrlstate?json=1"
    with httpx.Client(base_url=server.url) as http:
        challenge = http.get(uri).headers["WWW-Authenticate"]
        assert "stale" not in challenge
        assert client.get_controller_state() == "motoron"
        time.sleep(0.15)
        r = http.get(uri, headers={"Authorization": _digest_header(challenge, "GET", uri, "00000001")})
        assert r.status_code == 401 and (parse_digest(r.headers["WWW-Authenticate"]) or {}).get("stale") == "true"
        r = http.get(uri,
                     headers={"Authorization": _digest_header(challenge, "GET", uri, "00000002", password="guess")})
        assert r.status_code == 401 and "stale" not in r.headers["WWW-Authenticate"]
    assert client.get_controller_state() == "motoron"  # its nonce expired too: it answers the new challenge
