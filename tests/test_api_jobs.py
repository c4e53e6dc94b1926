"""``/api/v1/jobs`` against the real process service's logic (its Process on a cell of fakes), over a real bus.

The process answers ``process/jobs`` and ``process/command`` as in production; its own queries to motion, vision,
ft and the gateway go to the fake cell of the process tests, so a job started here runs to complete in seconds.
"""

from __future__ import annotations

import csv
import io
import json
import threading
from collections.abc import Iterator
from typing import Any

import msgspec
import pytest
from fastapi.testclient import TestClient

import schemas
from schemas import keys
from services.api.settings import User
from services.common import config
from services.common.bus import Bus
from services.process import machine as m
from services.process.service import Process, publish
from tests import cellkit
from tests.test_api import Api, api_on, assert_problem, cell_config, endpoint, wait_until  # noqa: F401
from tests.test_process_fakes import FakeCell

OPERATOR, VIEWER = {"Authorization": "Bearer op-token"}, {"Authorization": "Bearer view-token"}
TOKENS = {"op-token": User("olga", "operator"), "view-token": User("vera", "viewer")}
JOB = {"order": "WO-7", "panels": [{"panel": "tip", "nest": "assembly_a", "reference": "nest_a_ref"},
                                   {"panel": "mid", "nest": "assembly_b", "reference": "tip_3x8"}]}


class ProcessOnBus:
    """The real Process answering on the bus; the cell around it is the process tests' fake."""

    def __init__(self, cfg: config.CellConfig, db: str) -> None:
        pcfg = config.load(environ={"CELL__PROCESS__DB": db, "CELL__PROCESS__GOAL_TIMEOUT_S": "10",
                                    "CELL__PROCESS__SERVICE_TIMEOUT_S": "10", "CELL__PROCESS__VACUUM_WAIT_S": "0.3",
                                    "CELL__CELL_ID": cfg.cell_id})
        self.fake = FakeCell(pcfg)
        self.proc = Process(pcfg, self.fake)
        self.fake.attach(self.proc)
        self.bus = Bus(cfg, "process")
        self.bus.queryable(keys.process_jobs(cfg.cell_id), schemas.JobRequest, self.proc.jobs_request)
        self.bus.queryable(keys.process_command(cfg.cell_id), msgspec.Raw, self.proc.command_bytes)
        self.stop = threading.Event()
        pubs = [self.bus.publisher(k(cfg.cell_id), drop=False).put
                for k in (keys.process_state, keys.process_events, keys.process_panels)]
        self.pump = threading.Thread(target=publish, args=(self.proc, self.stop, *pubs), daemon=True)
        self.pump.start()
        self.bus.declare_alive()

    def close(self) -> None:
        self.stop.set()
        self.proc.changed.set()
        self.pump.join(timeout=2.0)
        self.bus.close()


@pytest.fixture(scope="module")
def api(endpoint: str, tmp_path_factory) -> Iterator[tuple[Api, ProcessOnBus]]:  # noqa: F811
    cfg = cell_config(endpoint, "apijobs")
    with api_on(cfg, dev_mode=False, tokens=TOKENS) as api:
        process = ProcessOnBus(cfg, str(tmp_path_factory.mktemp("jobs") / "p.db"))
        try:
            wait_until(lambda: "process" in api.link.alive, "the process's liveliness token")
            yield api, process
        finally:
            process.close()


@pytest.fixture
def client(api) -> TestClient:
    return api[0].client


def create(client: TestClient, body: dict[str, Any] = JOB) -> dict[str, Any]:
    r = client.post("/api/v1/jobs", json=body, headers=OPERATOR)
    assert r.status_code == 201, r.text
    return r.json()


def test_create_get_list_and_cancel(client: TestClient) -> None:
    """A created job is listed and fetched with its pending records; cancel ends it; a second cancel is 409."""
    job = create(client)
    assert job["state"] == "created" and job["order"] == "WO-7" and job["created_by"] == "olga"
    assert [r["status"] for r in job["records"]] == ["pending", "pending"] and job["recordings"] == []
    listed = client.get("/api/v1/jobs", params={"state": "created"}, headers=VIEWER).json()
    assert job["id"] in [j["id"] for j in listed["data"]] and listed["count"] == len(listed["data"])
    got = client.get(f"/api/v1/jobs/{job['id']}", headers=VIEWER).json()
    assert got["panels"] == JOB["panels"]
    r = client.post(f"/api/v1/jobs/{job['id']}/cancel", headers=OPERATOR)
    assert r.status_code == 200 and r.json()["state"] == "cancelled"
    body = assert_problem(client.post(f"/api/v1/jobs/{job['id']}/cancel", headers=OPERATOR), 409)
    assert "cancelled" in body["detail"]
    assert_problem(client.post(f"/api/v1/jobs/{job['id']}/start", headers=OPERATOR), 409)


@pytest.mark.parametrize(("panels", "words"), [
    ([{"panel": "door", "nest": "assembly_a"}], "door"),
    ([{"panel": "tip", "nest": "assembly_q"}], "assembly_q"),
    ([{"panel": "mid", "nest": "assembly_b", "reference": "tip_3x8"}], "tip_3x8"),
])
def test_an_impossible_job_is_422_with_the_reason(client: TestClient, panels: list[dict[str, str]], words: str) -> None:
    body = assert_problem(client.post("/api/v1/jobs", json={"panels": panels}, headers=OPERATOR), 422)
    assert words in body["detail"] and body["type"] == "urn:cell:problem:job-invalid"


def test_malformed_bodies_and_roles(client: TestClient) -> None:
    """No panels, unknown fields, a viewer creating or starting: refused before the process is asked."""
    assert_problem(client.post("/api/v1/jobs", json={"panels": []}, headers=OPERATOR), 422)
    assert_problem(client.post("/api/v1/jobs", json={**JOB, "colour": "red"}, headers=OPERATOR), 422)
    assert_problem(client.post("/api/v1/jobs", json=JOB, headers=VIEWER), 403)
    assert_problem(client.post("/api/v1/jobs", json=JOB), 401)
    assert_problem(client.get("/api/v1/jobs/assembly-00000000", headers=VIEWER), 404)
    assert_problem(client.get("/api/v1/jobs/..%2Fetc", headers=VIEWER), 404)
    job = create(client)
    assert_problem(client.post(f"/api/v1/jobs/{job['id']}/start", headers=VIEWER), 403)


def test_a_started_job_completes_with_records_in_json_and_csv(api, client: TestClient) -> None:
    """start by id runs it (audited); at complete, GET /jobs/{id}, its records JSON and CSV and the store agree."""
    _api, process = api
    job = create(client)
    r = client.post(f"/api/v1/jobs/{job['id']}/start", headers=OPERATOR)
    assert r.status_code == 200 and r.json()["accepted"], r.text
    cellkit.wait_until(lambda: process.proc.state_name == m.COMPLETE, 30, what="the job complete")
    got = client.get(f"/api/v1/jobs/{job['id']}", headers=VIEWER).json()
    assert got["state"] == "complete" and got["ended"] >= got["started"]
    assert [r["status"] for r in got["records"]] == ["placed", "placed"]
    records = client.get(f"/api/v1/jobs/{job['id']}/records", headers=VIEWER).json()
    for rec, stored_i in zip(records, range(2), strict=True):
        stored = process.proc.store.panel(job["id"], stored_i)
        assert {k: rec[k] for k in stored if k != "context"} == {k: v for k, v in stored.items() if k != "context"}
        assert rec["placement_error_mm"] == [round(x * 1000, 4) for x in stored["placement_error"]]
    text = client.get(f"/api/v1/jobs/{job['id']}/records", params={"format": "csv"}, headers=VIEWER)
    assert text.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(text.text)))
    assert [r["status"] for r in rows] == ["placed", "placed"] and rows[1]["reference"] == "tip_3x8"
    assert float(rows[0]["settled_force.place"]) == records[0]["settled_force"]["place"]
    assert client.get(f"/api/v1/jobs/{job['id']}/records.csv", headers=VIEWER).text == text.text
    audit = [json.loads(line) for line in _api.settings.audit_log.read_text().splitlines()]
    assert {"jobs.create", "jobs.start"} <= {a["action"] for a in audit}
    # a started job cannot start again, nor be cancelled
    assert_problem(client.post(f"/api/v1/jobs/{job['id']}/start", headers=OPERATOR), 409)
    assert_problem(client.post(f"/api/v1/jobs/{job['id']}/cancel", headers=OPERATOR), 409)


def test_process_down_is_503(endpoint: str) -> None:  # noqa: F811
    with api_on(cell_config(endpoint, "apijobs_down")) as api:
        assert_problem(api.client.get("/api/v1/jobs"), 503)
