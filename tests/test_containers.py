"""docs/containers.md run on a Docker host: from the images to a completed two-panel job on ``--profile sim``.

The commands are the page's own (its blocks marked ``<!-- step: NAME -->``), run by bash in a copy of the
repository: the stand-in base images where no registry is reached (docker/images.py), ``.env`` with tokens and the
lock-step settings (2 cores), the images, ``up -d``, every container healthy, the gripper's load identified, the
``assembly`` job started, ``motion`` restarted during the first transport and the job recovered as the page's
*Restarts* says, the job complete, ``down -v``. Where no Docker engine runs, the test installs one (root and apt:
docker.io, docker-compose, debootstrap) and starts ``dockerd``, and stops it again at the end; elsewhere it skips,
saying how to enable it. Nothing of the project is left behind: no container, network or volume (the images stay,
Docker's cache for the next run).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import textwrap
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import pytest

from services.common.localcell import free_port
from services.process.machine import CYCLE

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "containers.md"
COPIED = ["compose.yaml", "compose.tls.yaml", "Dockerfile", ".dockerignore", "pyproject.toml", "README.md",
          "schemas", "services", "config", "docker"]
# every wait's bound [s]
INSTALL_S, DOCKERD_S, BUILD_S, HEALTHY_S, READY_S, STEP_S = 900.0, 60.0, 1800.0, 180.0, 180.0, 660.0
JOB_S, RECOVER_S, DOWN_S = 900.0, 240.0, 180.0
ENDS = frozenset({"fault", "stopped", "complete"})  # the process states a job does not leave by itself

pytestmark = [pytest.mark.slow, pytest.mark.timeout(3600)]

_SHELL = """set -euo pipefail
if ! command docker compose version >/dev/null 2>&1; then  # Compose v1.29 (docker-compose) where v2 is not there
  docker() { if [ "$1" = compose ]; then shift; command docker-compose "$@"; else command docker "$@"; fi; }
fi
if [ -f .env ]; then set -a; . ./.env; set +a; fi
"""


def doc_steps(text: str | None = None) -> dict[str, str]:
    """The page's marked blocks: ``<!-- step: NAME -->`` followed by a fenced block, its text dedented."""
    text = DOC.read_text() if text is None else text
    found = re.findall(r"^[ \t]*<!-- step: (\w+) -->\n[ \t]*```sh\n(.*?)^[ \t]*```", text, re.M | re.S)
    return {name: textwrap.dedent(body) for name, body in found}


def test_the_pages_steps_are_there() -> None:
    """Every step the containers test runs is a marked block of docs/containers.md, once."""
    names = re.findall(r"<!-- step: (\w+) -->", DOC.read_text())
    assert sorted(names) == sorted(set(names)), "a step is marked twice"
    assert set(doc_steps()) == {"standins", "env", "lockstep", "rtprio", "build", "up", "health", "identify",
                                "snapshot", "start", "progress", "restart", "recover", "down"}


# ---- the engine ----------------------------------------------------------------------------------------------


def _docker_ok() -> bool:
    try:
        return subprocess.run(["docker", "info"], capture_output=True, timeout=30).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


HOW = ("run the tests as root on Debian (the test installs docker.io, docker-compose and debootstrap with apt and "
       "starts dockerd), or start a Docker engine whose socket this user may use")


@contextmanager
def docker_engine(log: Path) -> Iterator[None]:
    """A Docker engine for the block: the running one, else dockerd started here (installed first with apt, as CI
    does) and stopped at the end."""
    needed = {"docker": "docker.io", "dockerd": "docker.io", "docker-compose": "docker-compose",
              "debootstrap": "debootstrap"}
    missing = sorted({pkg for exe, pkg in needed.items() if shutil.which(exe) is None})
    if _docker_ok() and not missing:
        yield
        return
    if os.geteuid() != 0 or shutil.which("apt-get") is None:
        pytest.skip(f"no Docker engine (or no {', '.join(missing)}) and not root with apt to make one: {HOW}")
    if missing:
        policy = Path("/usr/sbin/policy-rc.d")  # the packages' scripts start no daemon: this test starts its own
        had_policy = policy.exists()
        if not had_policy:
            policy.write_text("#!/bin/sh\nexit 101\n")
            policy.chmod(0o755)
        try:
            env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
            subprocess.run(["apt-get", "update"], check=True, capture_output=True, timeout=INSTALL_S, env=env)
            subprocess.run(["apt-get", "install", "-y", *missing], check=True, capture_output=True, timeout=INSTALL_S,
                           env=env)
        finally:
            if not had_policy:
                policy.unlink()
    if _docker_ok():
        yield
        return
    with open(log, "wb") as out:
        daemon = subprocess.Popen(["dockerd"], stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            deadline = time.monotonic() + DOCKERD_S
            while not _docker_ok():
                if daemon.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"dockerd did not come up within {DOCKERD_S:.0f} s: {log.read_text()[-2000:]}")
                time.sleep(1.0)
            yield
        finally:
            daemon.terminate()
            try:
                daemon.wait(timeout=DOCKERD_S)
            except subprocess.TimeoutExpired:
                daemon.kill()
                daemon.wait(timeout=DOCKERD_S)


# ---- the cell ------------------------------------------------------------------------------------------------


class Cell:
    """A copy of the repository on the Docker host and the page's steps run in it."""

    def __init__(self, where: Path) -> None:
        self.dir = where
        self.steps = doc_steps()
        self.project = where.name
        # the host ports are the shell's to move (compose.yaml); the bus and EGM ports stay fixed
        self.env = dict(os.environ, COMPOSE_PROJECT_NAME=self.project, CELL_API_PORT=str(free_port()),
                        CELL_OPCUA_PORT=str(free_port()), CELL_VIZ_PORT=str(free_port()))
        self.base = f"http://127.0.0.1:{self.env['CELL_API_PORT']}/api/v1"
        self.timings: dict[str, float] = {}
        self.tokens: dict[str, str] = {}

    def step(self, name: str, timeout: float) -> str:
        """Run the page's step ``name``; its output (it must succeed)."""
        t0 = time.monotonic()
        proc = subprocess.run(["bash", "-c", _SHELL + self.steps[name]], cwd=self.dir, env=self.env,
                              capture_output=True,
                              text=True, timeout=timeout)
        self.timings[name] = round(time.monotonic() - t0, 1)
        assert proc.returncode == 0, f"step {name} exited {proc.returncode}:\n{(proc.stdout + proc.stderr)[-4000:]}"
        if name == "env":
            self.tokens = dict(line.split("=", 1) for line in (self.dir / ".env").read_text().split())
        return proc.stdout

    def compose(self, *args: str, timeout: float = 120.0) -> str:
        proc = subprocess.run(["bash", "-c", _SHELL + 'docker compose --profile sim "$@"', "compose", *args],
                              cwd=self.dir,
                              env=self.env, capture_output=True, text=True, timeout=timeout)
        assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
        return proc.stdout

    def health(self) -> dict[str, str]:
        """Each container's service and its Docker health (``healthy``, ``starting``, ...; ``running`` without one)."""
        out: dict[str, str] = {}
        for cid in self.compose("ps", "-q").split():
            proc = subprocess.run(["docker", "inspect", "--format", "{{json .}}", cid], capture_output=True, text=True,
                                  timeout=60)
            if proc.returncode != 0:
                continue  # removed meanwhile
            info = json.loads(proc.stdout)
            name = info["Config"]["Labels"].get("com.docker.compose.service", cid)
            out[name] = (info["State"].get("Health") or {}).get("Status") or info["State"]["Status"]
        return out

    def wait_healthy(self, timeout: float, services: int) -> None:
        deadline = time.monotonic() + timeout
        seen: dict[str, str] = {}
        while time.monotonic() < deadline:
            seen = self.health()
            if len(seen) == services and all(v == "healthy" for v in seen.values()):
                return
            time.sleep(2.0)
        raise AssertionError(f"not every container healthy within {timeout:.0f} s: {seen}")

    def get(self, path: str) -> Any:
        r = httpx.get(self.base + path, headers={"Authorization": f"Bearer {self.tokens['CELL_API_VIEWER_TOKEN']}"},
                      timeout=10.0)
        r.raise_for_status()
        return r.json()

    def wait_ready(self, timeout: float) -> None:
        """Until every service says it is ready (GET /health: ok), the robot streaming and armed."""
        deadline = time.monotonic() + timeout
        seen: Any = None
        while time.monotonic() < deadline:
            try:
                seen = self.get("/health")
                services = seen.get("services", seen)
                if services and all(s.get("ok") for s in (services.values() if isinstance(services, dict)
                                                          else services)):
                    return
            except httpx.HTTPError as exc:
                seen = repr(exc)
            time.sleep(1.0)
        raise AssertionError(f"the cell is not ready within {timeout:.0f} s: {seen}")

    def wait_state(self, wanted: set[str], timeout: float, ends: frozenset[str] = ENDS) -> dict[str, Any]:
        """Until the process's state is one of ``wanted``; one of ``ends`` fails."""
        deadline = time.monotonic() + timeout
        st: dict[str, Any] = {}
        while time.monotonic() < deadline:
            st = json.loads(self.step("progress", 30.0))
            if st["state"] in wanted:
                return st
            if st["state"] in ends - wanted:
                raise AssertionError(f"the job ended {st['state']} while waiting for {wanted}: {st}")
            time.sleep(1.0)
        raise AssertionError(f"not {wanted} within {timeout:.0f} s: {st}")

    def leftovers(self) -> dict[str, list[str]]:
        label = f"label=com.docker.compose.project={self.project}"
        out = {}
        for kind, argv in (("containers", ["docker", "ps", "-aq"]), ("networks", ["docker", "network", "ls", "-q"]),
                           ("volumes", ["docker", "volume", "ls", "-q"])):
            out[kind] = subprocess.run([*argv, "--filter", label], capture_output=True, text=True,
                                       timeout=60).stdout.split()
        return out

    def remove_leftovers(self) -> None:
        """What ``down -v`` did not take (after a failure): every container, network and volume of the project."""
        left = self.leftovers()
        for kind, rm in (("containers", ["docker", "rm", "-f"]), ("networks", ["docker", "network", "rm"]),
                         ("volumes", ["docker", "volume", "rm", "-f"])):
            if left[kind]:
                subprocess.run([*rm, *left[kind]], capture_output=True, timeout=120)


def _copy(dst: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "var", ".env")
    for name in COPIED:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dst / name, ignore=ignore)
        else:
            shutil.copy2(src, dst / name)


# opt-in (CELL_TEST_CONTAINERS=1): 9-9.5 min on 2 cores, cached or not, where the whole suite must stay within 20 min
@pytest.mark.skipif(not os.environ.get("CELL_TEST_CONTAINERS"),
                    reason="opt-in: CELL_TEST_CONTAINERS=1 make test (9-9.5 min on 2 cores; installs Docker as root)")
def test_the_documented_cell_runs_a_job_through_a_restart(tmp_path: Path) -> None:
    """The page's steps bring a simulated cell up (every container healthy), identify the gripper's load, run the
    two-panel job to complete through a restart of motion in its first transport, as *Restarts* documents (the step
    faults, and clear then resume carry it on), and ``down -v`` leaves no container, network or volume behind."""
    where = tmp_path / f"celltest{uuid.uuid4().hex[:8]}"
    where.mkdir()
    _copy(where)
    cell = Cell(where)
    with docker_engine(tmp_path / "dockerd.log"):
        try:
            print(cell.step("standins", BUILD_S), end="")  # what was built, and how long it took
            cell.step("env", 30.0)
            cell.step("lockstep", 30.0)
            cell.step("rtprio", 30.0)
            print(cell.step("build", BUILD_S), end="")
            t0 = time.monotonic()
            cell.step("up", HEALTHY_S)
            services = len(cell.compose("config", "--services").split())
            cell.wait_healthy(HEALTHY_S, services)
            cell.wait_ready(READY_S)
            cell.timings["up to healthy"] = round(time.monotonic() - t0, 1)
            assert json.loads(cell.step("identify", STEP_S))["ok"]
            cell.step("snapshot", STEP_S)
            assert (cell.dir / "overhead.jpg").read_bytes()[:2] == b"\xff\xd8", "the snapshot is no JPEG"
            t0 = time.monotonic()
            started = json.loads(cell.step("start", 30.0))
            assert started["accepted"], started
            cell.wait_state({"transport"}, JOB_S)
            t1 = time.monotonic()
            cell.step("restart", STEP_S)
            after = cell.wait_state({"fault"}, RECOVER_S)  # the page: the step faults, naming the service it lost
            assert after["step"] == "transport" and "motion" in after["reason"], after
            cell.wait_healthy(HEALTHY_S, services)
            cell.wait_ready(READY_S)
            cell.step("recover", 60.0)
            cell.wait_state(set(CYCLE), RECOVER_S, ends=frozenset({"stopped", "complete"}))  # a step runs again
            cell.timings["restart-recovery"] = round(time.monotonic() - t1, 1)
            done = cell.wait_state({"complete"}, JOB_S)
            cell.timings["job"] = round(time.monotonic() - t0, 1)
            job = cell.get(f"/jobs/{done['job']}")
            assert job["state"] == "complete" and [r["status"] for r in job["records"]] == ["placed", "placed"], job
        finally:
            t0 = time.monotonic()
            try:
                cell.step("down", DOWN_S)
            finally:
                cell.timings["teardown"] = round(time.monotonic() - t0, 1)
                left = cell.leftovers()
                cell.remove_leftovers()
                print(f"containers test timings [s]: {json.dumps(cell.timings)}")
        assert not any(left.values()), f"down -v left these behind: {left}"
