"""No token reaches a log: the api service as it runs (uvicorn and all), at DEBUG, probed with good and bad tokens."""

from __future__ import annotations

import asyncio
import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
import websockets

from services.common import logs
from tests import cellkit

TOKENS = {"CELL_API_TOKEN_VIEW": "viewertoken123", "CELL_API_TOKEN_OP": "operatortoken456"}
WRONG = "wrongtoken789"


@pytest.mark.slow
def test_no_token_reaches_the_log_at_any_level(tmp_path: Path) -> None:
    """REST with Bearer headers, WebSocket handshakes with ?token= (good, wrong, and in the header), a 401: the
    service's whole output at DEBUG (uvicorn's handshake lines included) holds none of the tokens."""
    env = cellkit.cell_env() | TOKENS | {
        "CELL__LOG__LEVEL": "DEBUG",
        "CELL__API__TOKENS": json.dumps([{"user": "vic", "role": "viewer", "env": "CELL_API_TOKEN_VIEW"},
                                         {"user": "ana", "role": "operator", "env": "CELL_API_TOKEN_OP"}]),
        "CELL__API__RECORDINGS_DIR": str(tmp_path / "rec"), "CELL__API__AUDIT_LOG": str(tmp_path / "audit.jsonl"),
    }
    cfg = cellkit.load(env)
    base = f"http://127.0.0.1:{cfg.api.port}/api/v1"
    out = tmp_path / "api.log"
    with cellkit.router(cfg), open(out, "wb") as sink:
        proc = subprocess.Popen([sys.executable, "-m", "services.api"], cwd=cellkit.ROOT, stdout=sink,
                                stderr=subprocess.STDOUT, env=dict(os.environ, PYTHONPATH=str(cellkit.ROOT), **env))
        try:
            cellkit.wait_until(lambda: _up(base), 60, 0.2, "the api answering")
            view = {"Authorization": f"Bearer {TOKENS['CELL_API_TOKEN_VIEW']}"}
            assert httpx.get(f"{base}/process", headers=view).status_code in (200, 503)
            assert httpx.get(f"{base}/process", headers={"Authorization": f"Bearer {WRONG}"}).status_code == 401
            ws = f"ws://127.0.0.1:{cfg.api.port}/api/v1/ws"
            asyncio.run(_handshakes(ws))
            time.sleep(0.5)
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=20)
    text = out.read_text()
    assert "WebSocket /api/v1/ws" in text  # uvicorn's handshake lines are there, masked
    for token in [*TOKENS.values(), WRONG]:
        assert token not in text, [line for line in text.splitlines() if token in line]


def _up(base: str) -> bool:
    try:
        return httpx.get(f"{base}/health", timeout=1.0).status_code in (200, 401, 503)
    except httpx.HTTPError:
        return False


async def _handshakes(url: str) -> None:
    for query in (f"?token={TOKENS['CELL_API_TOKEN_OP']}", f"?token={WRONG}", ""):
        headers = {} if query else {"Authorization": f"Bearer {TOKENS['CELL_API_TOKEN_VIEW']}"}
        async with websockets.connect(url + query, additional_headers=headers) as ws:
            await asyncio.wait_for(ws.recv(), 10)


def test_the_formatter_masks_credentials_by_form_and_registered_value(caplog: pytest.LogCaptureFixture) -> None:
    """Whatever logger writes it: a token in a query string, a Bearer or Basic header, a URL's password, and any
    registered secret come out of the cell's formatter as ***."""
    logs.secret("s3cr3t-value")
    formatter = logs._Text("api")
    for message in ("GET /x?token=abc123&y=1", "Authorization: Bearer abc.def", "Basic dXNlcjpwYXNz",
                    "http://admin:hunter22@10.0.0.1/rw", "the value is s3cr3t-value, see"):
        record = logging.LogRecord("uvicorn.error", logging.INFO, __file__, 1, message, None, None)
        line = formatter.format(record)
        for leaked in ("abc123", "abc.def", "dXNlcjpwYXNz", "hunter22", "s3cr3t-value"):
            assert leaked not in line, line
        assert "***" in line
