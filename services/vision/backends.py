"""Camera backends: one small base class, the bus (the simulator, or any camera driver publishing CameraFrame),
OpenCV's VideoCapture, and a GenICam camera through ``harvesters`` (optional, imported only when used).

A backend delivers its stream to a callback (from its own thread; the callback must only queue the frame) and
gives a fresh frame on demand, taken after the call, within a deadline.
"""

from __future__ import annotations

import logging
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np
import zenoh

import schemas
from schemas import keys
from services.common.bus import Bus, BusError
from services.vision.decode import RawFrame
from services.vision.errors import CameraTimeout, CameraUnavailable

log = logging.getLogger("vision.backends")
OnFrame = Callable[[RawFrame], None]
RETRY_S = 0.1  # between trigger queries that found no camera to answer


class CameraBackend(ABC):
    """One camera's frames."""

    def __init__(self, name: str) -> None:
        self.name = name

    @abstractmethod
    def start(self, on_frame: OnFrame) -> None:
        """Deliver every frame of the stream to ``on_frame`` (called from the backend's thread: queue, don't work)."""

    @abstractmethod
    def grab(self, timeout: float) -> schemas.CameraFrame:
        """A frame taken after this call; :class:`CameraTimeout` after ``timeout`` [s]."""

    def close(self) -> None:  # noqa: B027 - optional: not every backend holds a device
        """Stop the stream and release the device (idempotent)."""


class BusCamera(CameraBackend):
    """Frames on ``camera/<name>/image``; fresh ones by the ``camera/<name>/trigger`` query."""

    def __init__(self, bus: Bus, name: str) -> None:
        super().__init__(name)
        self.bus = bus
        self._subscriber: Any = None

    def start(self, on_frame: OnFrame) -> None:
        def on_sample(sample: zenoh.Sample) -> None:
            on_frame(sample.payload.to_bytes())  # decoded by the worker, not on Zenoh's thread

        self._subscriber = self.bus.session.declare_subscriber(keys.camera_image(self.bus.cell_id, self.name),
                                                               on_sample)

    def grab(self, timeout: float) -> schemas.CameraFrame:
        """Trigger the camera; while nobody serves the trigger yet (a camera starting), ask again until the deadline."""
        key = keys.camera_trigger(self.bus.cell_id, self.name)
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            try:
                return self.bus.query(key, schemas.CameraTrigger(publish=False), schemas.CameraFrame,
                                      max(remaining, 1e-3))
            except BusError as exc:
                if deadline - time.monotonic() < RETRY_S:
                    raise CameraTimeout(f"camera {self.name!r}: no frame from {key} within {timeout:.1f} s "
                                        f"({exc})") from None
            time.sleep(RETRY_S)

    def close(self) -> None:
        if self._subscriber is not None:
            try:
                self._subscriber.undeclare()
            except Exception:  # noqa: BLE001 - the session may be closed already
                pass
            self._subscriber = None


class _ThreadedCamera(CameraBackend):
    """A backend whose device is read by a thread of its own: the newest frame is kept for :meth:`grab`."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self._on_frame: OnFrame | None = None
        self._latest: schemas.CameraFrame | None = None
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._seq = 0
        self._thread = threading.Thread(target=self._run, name=f"camera-{name}", daemon=True)
        self.error = ""

    def _begin(self) -> None:
        self._thread.start()

    @abstractmethod
    def _read(self) -> np.ndarray | None:
        """One image from the device (mono8 or bgr8), or None at the end of the stream."""

    def _release(self) -> None:
        pass

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                image = self._read()
                if image is None:
                    self.error = f"camera {self.name!r}: the stream ended"
                    log.warning("%s", self.error)
                    break
                self._seq += 1
                frame = frame_of(self.name, image, self._seq)
                with self._cond:
                    self._latest = frame
                    self._cond.notify_all()
                if self._on_frame is not None:
                    self._on_frame(frame)
        except Exception as exc:  # noqa: BLE001 - reported through grab and health
            self.error = f"camera {self.name!r}: {type(exc).__name__}: {exc}"
            log.exception("camera %s reader failed", self.name)
        finally:
            self._release()
            with self._cond:
                self._cond.notify_all()

    def start(self, on_frame: OnFrame) -> None:
        self._on_frame = on_frame

    def grab(self, timeout: float) -> schemas.CameraFrame:
        deadline = time.monotonic() + timeout
        with self._cond:
            seen = self._latest.seq if self._latest is not None else 0
            while self._latest is None or self._latest.seq <= seen:
                if self.error:
                    raise CameraUnavailable(self.error)
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise CameraTimeout(f"camera {self.name!r}: no new frame within {timeout:.1f} s")
                self._cond.wait(remaining)
            return self._latest

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)


class OpenCvCamera(_ThreadedCamera):
    """A camera (or video file) through ``cv2.VideoCapture``; frames are stamped with the monotonic clock."""

    def __init__(self, name: str, source: int | str, size: tuple[int, int] | None = None) -> None:
        super().__init__(name)
        self.capture = cv2.VideoCapture(source)
        if not self.capture.isOpened():
            raise CameraUnavailable(f"camera {name!r}: cv2.VideoCapture({source!r}) did not open")
        if size is not None:
            self.capture.set(cv2.CAP_PROP_FRAME_WIDTH, size[0])
            self.capture.set(cv2.CAP_PROP_FRAME_HEIGHT, size[1])
        self._begin()

    def _read(self) -> np.ndarray | None:
        ok, image = self.capture.read()
        return image if ok else None

    def _release(self) -> None:
        self.capture.release()


class HarvesterCamera(_ThreadedCamera):
    """A GenICam camera through ``harvesters`` and a GenTL producer (``.cti``); needs ``pip install harvesters``.

    ``harvesters`` is imported here only, so the service runs without it when no camera uses this backend.
    """

    def __init__(self, name: str, cti_file: str, selector: dict[str, str] | None = None,
                 fetch_timeout_s: float = 1.0) -> None:
        super().__init__(name)
        try:
            from harvesters.core import Harvester  # type: ignore[import-not-found]
        except ImportError as exc:
            raise CameraUnavailable(f"camera {name!r}: the harvesters backend needs `pip install harvesters` "
                                    f"({exc})") from None
        self._harvester = Harvester()
        self._harvester.add_file(cti_file)
        self._harvester.update()
        try:
            self._acquirer = self._harvester.create(selector or 0)
        except Exception as exc:  # noqa: BLE001 - harvesters raises several kinds
            self._harvester.reset()
            raise CameraUnavailable(f"camera {name!r}: no GenICam device {selector or 0} via {cti_file}: "
                                    f"{exc}") from None
        self._fetch_timeout = fetch_timeout_s
        self._acquirer.start()
        self._begin()

    def _read(self) -> np.ndarray | None:
        while not self._stop.is_set():
            try:
                with self._acquirer.fetch(timeout=self._fetch_timeout) as buffer:
                    c = buffer.payload.components[0]
                    return np.asarray(c.data, dtype=np.uint8).reshape(c.height, c.width, -1).copy()
            except Exception as exc:  # noqa: BLE001 - a fetch timeout: try again until stopped
                if type(exc).__name__ != "TimeoutException":
                    raise
        return None

    def _release(self) -> None:
        self._acquirer.stop()
        self._acquirer.destroy()
        self._harvester.reset()


def frame_of(camera: str, image: np.ndarray, seq: int, stamp: float | None = None) -> schemas.CameraFrame:
    """A CameraFrame (mono8) of an image (mono8, or bgr8 turned grey)."""
    if image.ndim == 3:
        image = image[:, :, 0] if image.shape[2] == 1 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    image = np.ascontiguousarray(image, dtype=np.uint8)
    return schemas.CameraFrame(
        stamp=time.monotonic() if stamp is None else stamp,
        camera=camera,
        width=image.shape[1],
        height=image.shape[0],
        encoding="mono8",
        data=image.tobytes(),
        seq=seq,
    )
