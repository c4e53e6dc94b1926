"""The simulated controller's Robot Web Services: RWS 1.0 (IRC5, RobotWare 6) for I/O and controller state.

The subset ``abb_robot_client.rws.RWS`` speaks for signals and state, behind HTTP Digest
authentication (RFC 7616: MD5, qop=auth) as on a controller:

- ``GET  /rw/iosystem/signals/{network}/{device}/{signal}`` (and ``/rw/iosystem/signals/{signal}``)
- ``POST /rw/iosystem/signals/{network}/{device}/{signal}?action=set`` with the form field ``lvalue``
  (and ``mode=value``, the only write mode simulated); 204 when written
- ``GET  /rw/panel/ctrlstate``, ``GET /rw/panel/opmode``, ``GET /rw/rapid/execution``

With ``?json=1`` answers are JSON, resources in ``_embedded._state[...]`` and errors in
``_embedded.status {code, msg}``; without it they are XHTML, as the controller gives them. Errors
use the HTTP status the RWS manual lists (400 for a bad or unknown signal, a refused write, a
bad value; 404 for an unknown resource) with a RobotWare-style return code. The numeric codes are
in the controller's SYS_CTRL_E range but not verified case by case against a controller: clients
should key on the HTTP status.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import logging
import re
import secrets
import socket
import threading
import time
from dataclasses import dataclass, field
from html import escape
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Literal
from urllib.parse import parse_qs, unquote, urlsplit

from services.sim_robot.io_board import IoBoard, ReadOnlySignal, Signal, UnknownSignal

log = logging.getLogger("sim_robot.rws")

REALM = "validusers@robapi.abb"
DEFAULT_USER = "Default User"
DEFAULT_PASSWORD = "robotics"

RC_BAD_PARAMETER = -1073445879  # 0xC0048409: a controller's answer to a missing/invalid data parameter
RC_UNSPECIFIED = -1073445885  # 0xC0048403
RC_NOT_ALLOWED = -1073445882  # 0xC0048406

SIGNALS = "/rw/iosystem/signals/"
MAX_BODY_BYTES = 64 * 1024

Verdict = Literal["ok", "denied", "stale"]


class RwsError(Exception):
    """A request the controller refuses: HTTP status, RobotWare return code and message."""

    def __init__(self, status: int, code: int, msg: str) -> None:
        super().__init__(f"{status} ({code}): {msg}")
        self.status = status
        self.code = code
        self.msg = msg


# --- HTTP Digest, the server side


def _md5(text: str) -> str:
    return hashlib.md5(text.encode()).hexdigest()


_AUTH_PARAM = re.compile(r'(\w+)\s*=\s*(?:"((?:[^"\\]|\\.)*)"|([^\s,]+))')


def parse_digest(header: str) -> dict[str, str] | None:
    """The parameters of a ``Digest ...`` Authorization header (keys lower case); None for another scheme."""
    scheme, _, rest = header.strip().partition(" ")
    if scheme.lower() != "digest":
        return None
    return {m[1].lower(): m[2] if m[2] is not None else m[3] for m in _AUTH_PARAM.finditer(rest)}


@dataclass
class _Nonce:
    issued_s: float  # monotonic time it was issued [s]
    seen_nc: set[str] = field(default_factory=set)  # nonce counts already used (replays are refused)


class DigestAuth:
    """Digest challenges and their verification (MD5, qop=auth); nonces expire after ``nonce_lifetime_s``."""

    def __init__(self, user: str, password: str, realm: str = REALM, nonce_lifetime_s: float = 300.0) -> None:
        self.user = user
        self.realm = realm
        self.nonce_lifetime_s = nonce_lifetime_s
        self._ha1 = _md5(f"{user}:{realm}:{password}")
        self._opaque = secrets.token_hex(16)
        self._nonces: dict[str, _Nonce] = {}
        self._lock = threading.Lock()

    def challenge(self, stale: bool = False) -> str:
        """A fresh ``WWW-Authenticate`` value."""
        nonce = secrets.token_hex(16)
        now = time.monotonic()
        with self._lock:
            # forget nonces long expired, so the table stays bounded by the request rate
            for old in [n for n, entry in self._nonces.items() if now - entry.issued_s > 2 * self.nonce_lifetime_s]:
                del self._nonces[old]
            self._nonces[nonce] = _Nonce(now)
        header = f'Digest realm="{self.realm}", qop="auth", algorithm=MD5, nonce="{nonce}", opaque="{self._opaque}"'
        return header + ", stale=true" if stale else header

    def verify(self, method: str, uri: str, header: str | None) -> Verdict:
        """``ok``; ``stale`` for a right answer to an expired nonce; ``denied`` for anything else."""
        p = parse_digest(header) if header else None
        if p is None or not all(p.get(k) for k in ("username", "nonce", "uri", "response", "nc", "cnonce")):
            return "denied"
        if (
            p["username"] != self.user
            or p.get("realm") != self.realm
            or p["uri"] != uri
            or p.get("qop") != "auth"
            or p.get("algorithm", "MD5").upper() != "MD5"
            or p.get("opaque", self._opaque) != self._opaque
        ):
            return "denied"
        ha2 = _md5(f"{method}:{uri}")
        expected = _md5(f"{self._ha1}:{p['nonce']}:{p['nc']}:{p['cnonce']}:auth:{ha2}")
        if not hmac.compare_digest(expected, p["response"].lower()):
            return "denied"
        with self._lock:
            entry = self._nonces.get(p["nonce"])
            if entry is None:
                return "denied"
            if time.monotonic() - entry.issued_s > self.nonce_lifetime_s:
                return "stale"
            if p["nc"] in entry.seen_nc:
                return "denied"
            entry.seen_nc.add(p["nc"])
        return "ok"


# --- resources


@dataclass
class Reply:
    """What one request answers: resources (under a base URL) or an error, or nothing (204)."""

    status: int
    base: str = ""  # path of the service the resources belong to, e.g. /rw/iosystem/
    items: list[dict[str, object]] = field(default_factory=list)
    error: RwsError | None = None


def _item(type_: str, title: str, **fields: object) -> dict[str, object]:
    return {"_type": type_, "_title": title, **fields}


def _lvalue(signal: Signal) -> str:
    return str(int(signal.value)) if signal.digital else f"{signal.value:.9g}"


def _signal_item(signal: Signal) -> dict[str, object]:
    path = f"{signal.network}/{signal.device}/{signal.name}"
    value = _lvalue(signal)
    return {
        "_links": {"self": {"href": f"signals/{path}"}},
        "_type": "ios-signal",
        "_title": path,
        "name": signal.name,
        "type": signal.kind,
        "category": "",
        "lvalue": value,
        "lstate": "not simulated",
        "unitnm": signal.device,
        "phstate": "valid",
        "pvalue": value,
        "quality": "1",
    }


def _json_body(reply: Reply, host: str) -> bytes:
    doc: dict[str, object] = {"_links": {"base": {"href": f"http://{host}{reply.base}"}}}
    if reply.error is not None:
        doc["_embedded"] = {"status": {"code": reply.error.code, "msg": reply.error.msg}}
    else:
        doc["_embedded"] = {"_state": reply.items}
    return json.dumps(doc).encode()


def _xhtml_body(reply: Reply, host: str) -> bytes:
    if reply.error is not None:
        div = (
            f'<div class="status"><span class="code">{reply.error.code}</span>'
            f'<span class="msg">{escape(reply.error.msg)}</span></div>'
        )
    else:
        lis = []
        for item in reply.items:
            spans = "".join(
                f'<span class="{escape(k)}">{escape(str(v))}</span>' for k, v in item.items() if not k.startswith("_")
            )
            lis.append(f'<li class="{escape(str(item["_type"]))}" title="{escape(str(item["_title"]))}">{spans}</li>')
        div = f'<div class="state"><ul>{"".join(lis)}</ul></div>'
    title = reply.base.strip("/").rpartition("/")[2] or "rw"
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<html xmlns="http://www.w3.org/1999/xhtml">'
        f'<head><title>{escape(title)}</title><base href="http://{escape(host)}{escape(reply.base)}"/></head>'
        f"<body>{div}</body></html>"
    ).encode()


class RwsServer:
    """RWS over HTTP in a background thread, answering from an :class:`IoBoard` (port 0: any free port)."""

    def __init__(
        self,
        io: IoBoard,
        host: str = "127.0.0.1",
        port: int = 0,
        user: str = DEFAULT_USER,
        password: str = DEFAULT_PASSWORD,
    ) -> None:
        self.io = io
        self.host = host
        self.auth = DigestAuth(user, password)
        self._requested_port = port
        self._httpd: _HttpServer | None = None
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        """The port it listens on (the one asked for until started)."""
        return self._httpd.server_address[1] if self._httpd else self._requested_port

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}"

    def start(self) -> None:
        if self._httpd is not None:
            raise RuntimeError("the RWS server is already running")
        self._httpd = _HttpServer((self.host, self._requested_port), self)
        self._thread = threading.Thread(
            target=self._httpd.serve_forever, kwargs={"poll_interval": 0.05}, name="sim-rws", daemon=True
        )
        self._thread.start()
        log.info("RWS listening on %s", self.url)

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop serving and drop open connections; waits up to ``timeout_s`` for the server thread."""
        httpd, thread = self._httpd, self._thread
        if httpd is None or thread is None:
            return
        httpd.shutdown()
        httpd.close_connections()
        httpd.server_close()
        thread.join(timeout_s)
        self._httpd = self._thread = None

    def __enter__(self) -> RwsServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # --- the resources

    def handle(self, method: str, path: str, query: dict[str, list[str]], form: dict[str, list[str]]) -> Reply:
        """Answer one authenticated request; refusals raise RwsError."""
        path = path.rstrip("/")
        action = query.get("action", [""])[0]
        if path.startswith(SIGNALS):
            signal = self._find_signal(path[len(SIGNALS) :])
            if method == "GET":
                return Reply(200, "/rw/iosystem/", [_signal_item(signal)])
            if method == "POST" and action == "set":
                self._write_signal(signal, form)
                return Reply(204)
        elif method == "GET" and path == "/rw/panel/ctrlstate":
            return Reply(200, "/rw/panel/", [_item("pnl-ctrlstate", "ctrlstate", ctrlstate=self.io.controller_state)])
        elif method == "GET" and path == "/rw/panel/opmode":
            return Reply(200, "/rw/panel/", [_item("pnl-opmode", "opmode", opmode=self.io.operation_mode)])
        elif method == "GET" and path == "/rw/rapid/execution":
            state = "running" if self.io.rapid_running else "stopped"
            return Reply(200, "/rw/rapid/",
                         [_item("rap-execution", "execution", ctrlexecstate=state, cycle=self.io.rapid_cycle)])
        what = f"{method} {path}" + (f"?action={action}" if action else "")
        raise RwsError(404, RC_UNSPECIFIED, f"{what}: no such resource or action on this (simulated) controller")

    def _find_signal(self, rest: str) -> Signal:
        parts = [unquote(p) for p in rest.split("/")]
        if len(parts) not in (1, 3) or not all(parts):
            raise RwsError(400, RC_BAD_PARAMETER, f"signal path {rest!r} is neither <signal> nor "
                                                  "<network>/<device>/<signal>")
        try:
            signal = self.io.signal(parts[-1])
        except UnknownSignal as e:
            log.debug("RWS: %s", e)
            raise RwsError(400, RC_UNSPECIFIED, f"signal {rest!r} not found") from None
        if len(parts) == 3 and (parts[0], parts[1]) != (signal.network, signal.device):
            log.debug("RWS: %s is on %s/%s, not %s/%s", signal.name, signal.network, signal.device, parts[0], parts[1])
            raise RwsError(400, RC_UNSPECIFIED, f"signal {rest!r} not found")
        return signal

    def _write_signal(self, signal: Signal, form: dict[str, list[str]]) -> None:
        mode = form.get("mode", ["value"])[0]
        if mode != "value":
            raise RwsError(400, RC_BAD_PARAMETER, f"write mode {mode!r} is not simulated; only 'value'")
        if "lvalue" not in form:
            raise RwsError(400, RC_BAD_PARAMETER, "Data parameter is required: lvalue")
        text = form["lvalue"][0]
        try:
            self.io.set(signal.name, float(text))
        except ReadOnlySignal as e:
            raise RwsError(400, RC_NOT_ALLOWED, f"{e}: write refused") from None
        except ValueError as e:
            raise RwsError(400, RC_BAD_PARAMETER, f"lvalue {text!r}: {e}") from None


# --- HTTP


class _HttpServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, address: tuple[str, int], rws: RwsServer) -> None:
        self.rws = rws
        self.connections: set[socket.socket] = set()
        self.connections_lock = threading.Lock()
        super().__init__(address, _Handler)

    def close_connections(self) -> None:
        """Unblock handler threads waiting on idle keep-alive connections."""
        with self.connections_lock:
            for conn in self.connections:
                try:
                    conn.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass


class _Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"  # keep-alive, as requests' sessions use it
    timeout = 30.0  # an idle connection is closed after this long [s]
    disable_nagle_algorithm = True  # headers and body leave in separate writes: no 40 ms delayed-ACK stalls
    server: _HttpServer

    def setup(self) -> None:
        super().setup()
        with self.server.connections_lock:
            self.server.connections.add(self.connection)

    def finish(self) -> None:
        with self.server.connections_lock:
            self.server.connections.discard(self.connection)
        super().finish()

    def do_GET(self) -> None:
        self._serve("GET")

    def do_POST(self) -> None:
        self._serve("POST")

    def log_message(self, format: str, *args: object) -> None:
        log.debug("RWS %s " + format, self.address_string(), *args)

    def _serve(self, method: str) -> None:
        try:
            length = int(self.headers.get("Content-Length") or 0)
        except ValueError:
            length = -1
        if not 0 <= length <= MAX_BODY_BYTES:
            self.close_connection = True
            self._send(400, b"bad or too large Content-Length\n", "text/plain")
            return
        body = self.rfile.read(length) if length else b""
        rws = self.server.rws
        verdict = rws.auth.verify(method, self.path, self.headers.get("Authorization"))
        if verdict != "ok":
            challenge = rws.auth.challenge(stale=verdict == "stale")
            self._send(401, b"401 Unauthorized\n", "text/plain", {"WWW-Authenticate": challenge})
            return
        url = urlsplit(self.path)
        query = parse_qs(url.query)
        try:
            form = parse_qs(body.decode("utf-8"), keep_blank_values=True)
            reply = rws.handle(method, url.path, query, form)
        except RwsError as e:
            reply = Reply(e.status, error=e)
        except UnicodeDecodeError:
            reply = Reply(400, error=RwsError(400, RC_BAD_PARAMETER, "form data is not UTF-8"))
        except Exception:  # a bug here must answer 500, not drop the connection
            log.exception("RWS %s %s failed", method, self.path)
            reply = Reply(500, error=RwsError(500, RC_UNSPECIFIED, "internal error of the simulated controller"))
        if reply.status == 204:
            self._send(204, b"", None)
            return
        host = self.headers.get("Host") or f"{rws.host}:{rws.port}"
        if query.get("json", [""])[0] == "1":
            self._send(reply.status, _json_body(reply, host), "application/json")
        else:
            self._send(reply.status, _xhtml_body(reply, host), "application/xhtml+xml")

    def _send(self, status: int, body: bytes, content_type: str | None, headers: dict[str, str] | None = None) -> None:
        try:
            self._write(status, body, content_type, headers)
        except (BrokenPipeError, ConnectionResetError):  # the client gave up waiting: nothing to answer
            self.close_connection = True

    def _write(self, status: int, body: bytes, content_type: str | None, headers: dict[str, str] | None) -> None:
        self.send_response(status)
        if content_type:
            self.send_header("Content-Type", content_type)
        for key, value in (headers or {}).items():
            self.send_header(key, value)
        if status != 204:  # a 204 has no body, and no Content-Length (RFC 9110)
            self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        if body:
            self.wfile.write(body)
