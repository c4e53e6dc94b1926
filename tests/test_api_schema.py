"""Schemathesis over the API's OpenAPI document: generated requests to every operation, zero server errors,
and responses that match the documented schemas, status codes and content types.

The cell has the API and the fake peers of ``test_api_routes`` (process, motion, ft, a camera with vision's
detections), so requests reach something that answers; a bounded number of examples per operation keeps it
lean. The API runs with tokens (an admin's for the generated requests), so schemathesis also checks that
invalid credentials are refused.
"""

from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from fastapi import FastAPI
from hypothesis import HealthCheck, given, settings
from schemathesis.specs.openapi.checks import positive_data_acceptance

import schemas
from schemas import keys
from services.api.app import create_app
from services.api.link import CellLink
from services.api.settings import Settings, User
from services.common.bus import Bus
from tests.test_api import FakeProcess, cell_config, endpoint, wait_until  # noqa: F401
from tests.test_api_routes import FakeCamera, FakeFt, FakeMotion

MAX_EXAMPLES = 12
TOKEN = "schemathesis-admin-token"
# rejections the document cannot express (422): a quaternion of length zero is schema-valid but no rotation; a job's
# panel types, nests and references are checked against the cell description
EXCLUDED: dict[str, list[Any]] = {"post_waypoint": [positive_data_acceptance], "post_job": [positive_data_acceptance]}


@pytest.fixture(scope="module")
def app(endpoint: str) -> Iterator[FastAPI]:  # noqa: F811
    cfg = cell_config(endpoint, "apischema")
    with tempfile.TemporaryDirectory() as tmp, Bus(cfg, "api") as bus:
        s = dataclasses.replace(Settings.from_config(cfg, environ={}), audit_log=Path(tmp) / "audit.jsonl",
                                recordings_dir=Path(tmp) / "rec", query_timeout_s=1.0, command_timeout_s=1.0,
                                dev_mode=False, tokens={TOKEN: User("fuzz", "admin")})  # fmt: skip
        link = CellLink(bus, s, cameras=[c.name for c in cfg.description.cameras])
        bus.declare_alive()
        fakes = [FakeProcess(cfg), FakeMotion(cfg), FakeFt(cfg), FakeCamera(cfg)]
        try:
            process, motion, ft, _camera = fakes
            wait_until(lambda: {"process", "motion", "ft", "sim_robot"} <= link.alive, "the fakes' tokens")
            wait_until(lambda: process.publish_state() and link.process_state, "a process state")
            status = schemas.MotionStatus(stamp=0.0, goal_id="g", state=schemas.GoalState.IDLE, mode="hold")
            wait_until(lambda: motion.status.put(status) or link.motion_status, "a motion status")
            wrench = schemas.Wrench(stamp=0.0, frame="tool", force=[0.0] * 3, torque=[0.0] * 3)
            wait_until(lambda: ft.wrench.put(wrench) or link.wrench, "a wrench")
            # the API hears itself: joints for "here"
            put = bus.publisher(keys.robot_state_decimated(cfg.cell_id), drop=False).put
            js = schemas.JointState(stamp=0.0, seq=1, position=[0.0, 0.0, 0.0, 0.0, 1.57, 0.0], velocity=[0.0] * 6)
            wait_until(lambda: put(js) or link.joints, "a joint state")
            yield create_app(link, s, cfg)
        finally:
            for fake in fakes:
                fake.bus.close()


@pytest.fixture(scope="module")
def api_schema(app: FastAPI) -> Any:
    return schemathesis.openapi.from_asgi("/api/v1/openapi.json", app)


def _operations() -> list[tuple[str, str, str]]:
    """(operation id, path, method) of every operation, from the document alone (building it needs no bus)."""

    class _NoLink:
        recorder = None
        view = None

    doc = create_app(_NoLink(), Settings(cell_id="x", dev_mode=True)).openapi()  # type: ignore[arg-type]
    return [(op["operationId"], path, method) for path, item in doc["paths"].items() for method, op in item.items()]


@pytest.mark.parametrize(("operation_id", "path", "method"), _operations())
def test_no_server_errors(api_schema: Any, operation_id: str, path: str, method: str) -> None:
    """No generated request to the operation makes a server error, and every response conforms to the document."""
    operation = api_schema[path][method.upper()]

    @given(case=operation.as_strategy())
    @settings(max_examples=MAX_EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), database=None)
    def run(case: Any) -> None:
        case.call_and_validate(headers={"Authorization": f"Bearer {TOKEN}"},
                               excluded_checks=EXCLUDED.get(operation_id, []))

    run()
