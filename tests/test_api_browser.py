"""The operator page in headless Chromium (Playwright driving the Debian chromium): a job started from the
page changes the state shown; a held jog button sends TeleopInput with the deadman, releasing it stops; the 3D
view draws the robot where its joints say (WebGL on SwiftShader).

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

import cv2
import numpy as np
import pytest
import uvicorn

import schemas
from schemas import keys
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


def open_live(browser, url: str):  # type: ignore[no-untyped-def]
    """A 1280 x 1600 page on ``url`` once its WebSocket says live, and the list its JS errors go to."""
    from playwright import sync_api

    page = browser.new_page(viewport={"width": 1280, "height": 1600})
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(url)
    sync_api.expect(page.locator("#link")).to_have_text("live", timeout=10_000)
    return page, errors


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
                        expect(page.locator("#reply")).to_contain_text("the process is running (localize)",
                                                                       timeout=10_000)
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


def test_operator_page_creates_starts_and_shows_a_jobs_records(
        endpoint: str, chromium: str, tmp_path) -> None:  # noqa: F811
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
                    page, errors = open_live(browser, url)
                    expect = sync_api.expect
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
                        assert box["x"] < dot["x"] < box["x"] + box["width"] \
                            and box["y"] < dot["y"] < box["y"] + box["height"]
                    page.locator("#jobs-section").screenshot(path=str(tmp_path / "jobs.png"))
                    assert errors == []
                finally:
                    browser.close()
        finally:
            process.close()


ORANGE_BGR = (0, 110, 255)  # the robot's links, rgba (1.0, 0.43, 0.0) in services/common/scene3d


def _robot_pixels(png: Path) -> tuple[np.ndarray, np.ndarray]:
    """The screenshot (BGR) and the mask of its orange pixels:
    the robot's lit and shaded faces alike (hue, not value)."""
    img = cv2.imread(str(png))
    b, g, r = (img[..., i].astype(float) for i in range(3))
    return img, (r > 100) & (g > 0.3 * r) & (g < 0.6 * r) & (b < 0.15 * r)


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    """The fraction of pixels that differ between two screenshots by more than anti-aliasing does."""
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 30).mean())


def test_operator_page_draws_the_cell_in_3d(endpoint: str, chromium: str, tmp_path: Path) -> None:  # noqa: F811
    """The 3D view poses every link from the joint state and draws the held, placed and located panels; the screenshot
    is not blank and shows the robot's orange; turning joint 1 by 60° moves the orange; waypoints added on the page
    and their plan are drawn (a marker each, a line through the plan's tool path); no JS error on the way."""
    from playwright import sync_api

    cfg = cell_config(endpoint, "apibrowser3d")
    cell = cfg.cell_id
    settings = dataclasses.replace(Settings.from_config(cfg, environ={}), port=free_port(),
                                   audit_log=tmp_path / "audit.jsonl", record=False)  # fmt: skip
    with served(cfg, settings) as (url, link), Bus(cfg, "egm_gateway") as peer:
        motion = FakeMotion(cfg)
        try:
            joints = peer.publisher(keys.robot_state_decimated(cell), drop=False)
            scene = peer.publisher(keys.motion_scene_state(cell), drop=False)
            located = peer.publisher(keys.panel_pose(cell), drop=False)
            wait_until(lambda: "motion" in link.alive, "the fake motion's token")
            with sync_api.sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=chromium, headless=True,
                                             args=["--no-sandbox", "--enable-unsafe-swiftshader"])  # fmt: skip
                try:
                    page, errors = open_live(browser, url)
                    expect = sync_api.expect
                    status, canvas = page.locator("#view3d-status"), page.locator("#view3d")
                    expect(status).to_have_attribute("data-webgl", "ok", timeout=10_000)

                    def show(stamp: float, q: list[float], what: str) -> Path:
                        """Publish joints ``q`` until the page has drawn them (the API decimates), then a screenshot."""
                        js = schemas.JointState(stamp=stamp, seq=int(stamp), position=q, velocity=[0.0] * 6)
                        wait_until(lambda: joints.put(js) or status.get_attribute("data-drawn") == f"{stamp:g}", what,
                                   timeout=10.0)  # fmt: skip
                        png = tmp_path / f"{what.replace(' ', '_')}.png"
                        canvas.screenshot(path=str(png))
                        return png

                    q = [0.0, 0.2, 0.3, 0.0, 0.6, 0.0]
                    show(1.0, q, "the first joints")
                    assert int(status.get_attribute("data-links-posed") or 0) >= 8
                    page.click("#wp-here")  # a waypoint where the tool is
                    grasp = schemas.Pose(parent="tool", child="panel", p=[0.0, 0.0, 0.0], q=[1.0, 0.0, 0.0, 0.0])
                    placed = schemas.SceneObject(name="panel:tip-1", size=[2.0, 2.0, 0.012], pose=schemas.Pose(
                        parent="world", child="box", p=[-1.1, 1.75, 0.506], q=[1.0, 0.0, 0.0, 0.0]))  # fmt: skip
                    state = schemas.SceneState(stamp=1.0, obstacles=[placed], attached="tip", T_tool_panel=grasp)
                    wait_until(lambda: scene.put(state) or link.scene()["scene"] == state, "the scene at the API")
                    expect(status).to_have_attribute("data-held", "tip", timeout=10_000)
                    expect(status).to_have_attribute("data-placed", "1")
                    on_pickup = schemas.Pose(parent="world", child="panel", p=[0.9, -1.45, 0.512],
                                             q=[0.0, 0.0, 0.0, 1.0])
                    seen = schemas.PanelPose(stamp=1.0, panel="tip", T_world_panel=on_pickup, T_world_grasp=on_pickup,
                                             confidence=1.0)  # fmt: skip
                    wait_until(lambda: located.put(seen) or link.scene()["located"] == seen,
                               "the located panel at the API")
                    expect(status).to_have_attribute("data-located", "tip", timeout=10_000)
                    before = show(2.0, q, "the robot before")

                    img, robot = _robot_pixels(before)
                    background = np.array(list(bytes.fromhex(canvas.get_attribute("data-background")[1:]))[::-1])  # BGR
                    drawn = (np.abs(img.astype(int) - background).max(axis=2) > 12).mean()
                    assert drawn > 0.1, f"only {drawn:.1%} of the view differs from the background"
                    near = (np.abs(img.astype(int) - ORANGE_BGR).max(axis=2) < 40).sum()
                    assert robot.sum() > 2000 and near > 200, (robot.sum(), near)

                    turned = [q[0] + float(np.radians(60.0)), *q[1:]]
                    after = show(3.0, turned, "the robot turned")
                    img2, robot2 = _robot_pixels(after)
                    moved = np.hypot(*(np.argwhere(robot2).mean(axis=0) - np.argwhere(robot).mean(axis=0)))
                    assert robot2.sum() > 2000 and moved > 20, f"the orange moved {moved:.1f} px"
                    changed = _changed(img2, img)
                    # the arm and what it holds, not the view
                    assert 0.0 < changed < 0.15, f"{changed:.1%} of the view changed"

                    page.click("#wp-here")
                    expect(status).to_have_attribute("data-waypoints", "2", timeout=10_000)
                    page.click("#wp-plan")
                    # the fake's path: the waypoints
                    expect(status).to_have_attribute("data-path-points", "2", timeout=10_000)
                    canvas.hover()
                    box = canvas.bounding_box()
                    assert box is not None
                    page.mouse.down()
                    page.mouse.move(box["x"] + box["width"] / 2 + 150, box["y"] + box["height"] / 2 + 40, steps=5)
                    page.mouse.up()
                    # orbited and zoomed out: most of the view changes, with nothing new from the cell
                    page.mouse.wheel(0, 300)

                    def orbited() -> bool:
                        canvas.screenshot(path=str(tmp_path / "orbited.png"))
                        return _changed(cv2.imread(str(tmp_path / "orbited.png")), img2) > 0.3

                    wait_until(orbited, "the orbited view", timeout=5.0)
                    assert errors == []
                finally:
                    browser.close()
        finally:
            motion.bus.close()
