"""The api service: the bus link, the recorder, the FastAPI app, served by uvicorn until ``stop`` is set."""

from __future__ import annotations

import logging
import threading

import uvicorn

from services.api.app import create_app
from services.api.limits import WS_MAX_BYTES
from services.api.link import CellLink
from services.api.recorder import Recorder
from services.api.settings import Settings
from services.common.bus import Bus
from services.common.config import CellConfig
from services.common.foxglove_scene import Recording
from services.common.scene3d import CellScene
from services.common.service import Health

log = logging.getLogger("api")


def recorder_of(settings: Settings, view: CellScene | None = None) -> Recorder | None:
    """The job recorder as the settings say; with ``view``, recordings carry the 3D scene in Foxglove's schemas."""
    if not settings.record:
        return None
    periods = {"/robot/state": 1.0 / settings.record_joints_hz, "/ft/wrench": 1.0 / settings.record_wrench_hz}
    if view is not None:
        periods |= {f"/camera/{c.name}/preview": 1.0 / settings.record_images_hz for c in view.cell.description.cameras}
    return Recorder(settings.recordings_dir, queue_size=settings.record_queue, periods=periods,
                    foxglove=Recording(view) if view is not None else None)


def main(config: CellConfig, stop: threading.Event) -> None:
    settings = Settings.from_config(config)
    if settings.dev_mode:
        log.warning(
            "DEVELOPMENT MODE: no bearer token needed, every request acts as admin (api.auth=%r, host %s); "
            "configure api.tokens for anything but a development machine",
            config.api.auth,
            settings.host,
        )
    else:
        log.info("bearer tokens required: %d users configured", len(settings.tokens))
    view = CellScene(config.cell())
    recorder = recorder_of(settings, view)
    cameras = [c.name for c in config.description.cameras]
    try:
        with Bus(config, "api") as bus:
            link = CellLink(bus, settings, recorder=recorder, cameras=cameras, view=view)
            server = uvicorn.Server(
                uvicorn.Config(
                    create_app(link, settings, config),
                    host=settings.host,
                    port=settings.port,
                    log_config=None,  # keep the cell's log format (services.common.logs)
                    access_log=False,  # one line per poll would drown the cell's log, and a WebSocket's ?token= with it
                    timeout_graceful_shutdown=2,
                    ws_max_size=WS_MAX_BYTES,  # a longer client message closes the socket (1009)
                )
            )
            done = threading.Event()
            watcher = threading.Thread(target=_exit_on, args=(stop, done, server), name="api-stop", daemon=True)
            with Health(bus, link.probe):
                watcher.start()
                log.info(
                    "serving on http://%s:%d (audit log %s, recordings in %s)",
                    settings.host,
                    settings.port,
                    settings.audit_log,
                    settings.recordings_dir if recorder else "off",
                )
                try:
                    server.run()
                finally:
                    done.set()
                    watcher.join(timeout=1.0)
    finally:
        if recorder is not None:
            recorder.close()
    if not stop.is_set():
        raise RuntimeError("the HTTP server stopped by itself")


def _exit_on(stop: threading.Event, done: threading.Event, server: uvicorn.Server) -> None:
    """Ask ``server`` to exit once ``stop`` is set (until it is ``done``)."""
    while not stop.wait(0.1):
        if done.is_set():
            return
    server.should_exit = True
