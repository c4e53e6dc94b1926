"""The operator page in headless Chromium (Playwright driving the Debian chromium): a job started from the
page changes the state shown; a held jog button sends TeleopInput with the deadman, releasing it stops.

Chromium is installed from Debian (``apt-get install -y chromium``) when missing; the test is skipped,
saying why, only when that is impossible.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
import uvicorn

from services.api.app import create_app
from services.api.link import CellLink
from services.api.settings import Settings
from services.common.bus import Bus
from tests import cellkit
from tests.test_api import FakeProcess, cell_config, endpoint, free_port, wait_until  # noqa: F401
from tests.test_api_routes import FakeFt, FakeMotion

pytestmark = pytest.mark.slow
CHROMIUM_NAMES = ("chromium", "chromium-browser")


def _chromium() -> str | None:
    return next((p for n in CHROMIUM_NAMES if (p := shutil.which(n))), None)


@pytest.fixture(scope="session")
def chromium() -> str:
    """The path of a Chromium, installed from Debian's packages if there is none."""
    found = _chromium()
    if found:
        return found
    if not shutil.which("apt-get"):
        pytest.skip("no chromium on this machine and no apt-get to install it")
    prefix = [] if os.geteuid() == 0 else (["sudo", "-n"] if shutil.which("sudo") else None)
    if prefix is None:
        pytest.skip("no chromium, and installing it needs root (no sudo)")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update"], ["apt-get", "install", "-y", "--no-install-recommends", "chromium"]):
        result = subprocess.run(prefix + cmd, env=env, capture_output=True, text=True, timeout=900)
        if result.returncode != 0:
            pytest.skip(f"could not install chromium ({' '.join(cmd)}): {result.stderr.strip()[-400:]}")
    found = _chromium()
    if not found:
        pytest.skip("chromium was installed but is not on PATH")
    return found


@contextlib.contextmanager
def served(cfg, settings: Settings) -> Iterator[tuple[str, CellLink]]:  # type: ignore[no-untyped-def]
    """The app on uvicorn in a thread, on a free port."""
    with Bus(cfg, "api") as bus:
        link = CellLink(bus, settings)
        bus.declare_alive()
        server = uvicorn.Server(uvicorn.Config(create_app(link, settings, cfg), host="127.0.0.1", port=settings.port,
                                               log_level="warning"))  # fmt: skip
        thread = threading.Thread(target=server.run, daemon=True)
        thread.start()
        try:
            wait_until(lambda: server.started, "uvicorn to start", timeout=10.0)
            yield f"http://127.0.0.1:{settings.port}/", link
        finally:
            server.should_exit = True
            thread.join(timeout=5.0)


def test_operator_page_runs_a_job_and_jogs(endpoint: str, chromium: str) -> None:  # noqa: F811
    """Click Start: the page shows the new state and its PackML name; hold a jog button: TeleopInput samples
    with the deadman held reach motion while it is held; release it: a last sample with the deadman released."""
    from playwright import sync_api  # a dev dependency: missing is a failure (only chromium may be absent)
    cfg = cell_config(endpoint, "apibrowser")
    with tempfile.TemporaryDirectory() as tmp:
        settings = dataclasses.replace(Settings.from_config(cfg, environ={}), port=free_port(),
                                       audit_log=Path(tmp) / "audit.jsonl", record=False)  # fmt: skip
        with served(cfg, settings) as (url, link):
            process, motion, ft = FakeProcess(cfg), FakeMotion(cfg), FakeFt(cfg)
            try:
                wait_until(lambda: {"process", "motion"} <= link.alive, "the fakes' tokens")
                wait_until(lambda: process.publish_state() and link.process_state, "a first process state")
                with sync_api.sync_playwright() as pw:
                    browser = pw.chromium.launch(executable_path=chromium, headless=True, args=["--no-sandbox"])
                    try:
                        page = browser.new_page(viewport={"width": 1024, "height": 1366}, has_touch=True)  # a tablet
                        errors: list[str] = []
                        page.on("pageerror", lambda exc: errors.append(str(exc)))
                        page.goto(url)
                        expect = sync_api.expect
                        expect(page.locator("#link")).to_have_text("live", timeout=10_000)
                        expect(page.locator("#state")).to_have_text("home", timeout=10_000)
                        page.click('button[data-command="start"]')
                        expect(page.locator("#state")).to_have_text("localize", timeout=10_000)
                        expect(page.locator("#packml")).to_have_text("(Execute)")
                        expect(page.locator("#reply")).to_contain_text("start: accepted")
                        assert [c.command.value for c in process.commands] == ["start"]
                        expect(page.locator("#steps")).to_contain_text("localize")

                        jog = page.locator('#jog button[data-axis="2"][data-dir="1"]')
                        jog.hover()
                        page.mouse.down()
                        wait_until(lambda: len(motion.teleop) >= 5, "samples while the button is held", timeout=10.0)
                        page.mouse.up()
                        wait_until(lambda: not motion.teleop[-1].deadman, "the release at motion", timeout=10.0)
                        held = [s for s in motion.teleop if s.deadman]
                        assert len(held) >= 5  # repeated while held (25 Hz), not one per press
                        assert all(s.axes == [0, 0, 1, 0, 0, 0] for s in held)
                        assert motion.teleop[-1].axes == [0.0] * 6
                        seqs = [s.seq for s in motion.teleop]
                        assert seqs == sorted(seqs)

                        # identification moves the robot: refused while the job runs, asks before it moves
                        wait_until(lambda: "ft" in link.alive, "the fake ft's token")
                        page.once("dialog", lambda d: d.accept())
                        page.click("#identify")
                        expect(page.locator("#reply")).to_contain_text("the process is running (localize)", timeout=10_000)
                        assert ft.requests == []
                        page.click('button[data-command="abort"]')
                        wait_until(lambda: link.process_state and link.process_state.packml != "Execute", "aborted")
                        page.once("dialog", lambda d: d.dismiss())  # the operator says the cell is not clear
                        page.click("#identify")
                        page.wait_for_timeout(300)
                        assert ft.requests == []
                        page.once("dialog", lambda d: d.accept())
                        page.click("#identify")
                        expect(page.locator("#reply")).to_have_text("identify: gripper 60.20 kg, residual 0.00 N",
                                                                    timeout=10_000)
                        assert [type(r).__name__ for r in ft.requests] == ["IdentifyRequest"]
                        assert errors == []
                    finally:
                        browser.close()
            finally:
                process.bus.close()
                motion.bus.close()
                ft.bus.close()


def test_operator_page_creates_starts_and_shows_a_jobs_records(endpoint: str, chromium: str, tmp_path) -> None:  # noqa: F811
    """New job on the page (panels as JSON, a work order): created, listed; Start runs it on the real process logic (a
    cell of fakes); the panel table shows both panels placed with their PBVS residual, and the plot a point per panel
    inside the tolerance circle. A job the cell cannot run is refused on the page with the process's reason."""
    from playwright import sync_api

    from tests.test_api_jobs import ProcessOnBus

    cfg = cell_config(endpoint, "apibrowserjobs")
    settings = dataclasses.replace(Settings.from_config(cfg, environ={}), port=free_port(),
                                   audit_log=tmp_path / "audit.jsonl", record=False)  # fmt: skip
    with served(cfg, settings) as (url, link):
        process = ProcessOnBus(cfg, str(tmp_path / "p.db"))
        try:
            wait_until(lambda: "process" in link.alive, "the process's token")
            with sync_api.sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=chromium, headless=True, args=["--no-sandbox"])
                try:
                    page = browser.new_page(viewport={"width": 1280, "height": 1600})
                    errors: list[str] = []
                    page.on("pageerror", lambda exc: errors.append(str(exc)))
                    page.goto(url)
                    expect = sync_api.expect
                    expect(page.locator("#link")).to_have_text("live", timeout=10_000)
                    page.click("#job-new summary")
                    page.fill("#job-panels", '[{"panel": "tip", "nest": "assembly_q"}]')
                    page.click("#job-create")
                    expect(page.locator("#reply")).to_contain_text("assembly_q", timeout=10_000)
                    page.fill("#job-order", "WO-page")
                    page.fill("#job-panels", '[{"panel": "tip", "nest": "assembly_a", "reference": "nest_a_ref"}, '
                                             '{"panel": "mid", "nest": "assembly_b", "reference": "tip_3x8"}]')
                    page.click("#job-create")
                    expect(page.locator("#jobs")).to_contain_text("WO-page", timeout=10_000)
                    expect(page.locator("#jobs")).to_contain_text("created")
                    page.locator("#jobs button", has_text="Start").first.click()
                    cellkit.wait_until(lambda: process.proc.state_name == "complete", 30, what="the job complete")
                    page.evaluate("loadJobs()")  # the fake cell publishes no process state: the page is told
                    rows = page.locator("#records tr")
                    expect(rows).to_have_count(2, timeout=10_000)
                    for i in range(2):
                        expect(rows.nth(i)).to_contain_text("placed")
                        expect(rows.nth(i).locator(".pbvs")).to_contain_text("mm")
                    expect(page.locator("#job-title")).to_contain_text("WO-page · complete")
                    expect(page.locator("#placement-plot circle.estimate")).to_have_count(2)
                    box = page.locator("#placement-plot circle.tolerance").bounding_box()
                    for i in range(2):  # the fake's residual is 0.12, -0.08 mm: inside the 0.2 mm circle
                        dot = page.locator("#placement-plot circle.estimate").nth(i).bounding_box()
                        assert box["x"] < dot["x"] < box["x"] + box["width"] and box["y"] < dot["y"] < box["y"] + box["height"]
                    page.locator("#jobs-section").screenshot(path=str(tmp_path / "jobs.png"))
                    assert errors == []
                finally:
                    browser.close()
        finally:
            process.close()
