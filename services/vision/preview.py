"""A few small JPEG frames per second of what vision processed, on ``camera/<name>/preview``, for people to look at.

The camera's own stream (tens of MB/s) is vision's to read; the 3D views and the recordings take these instead.
Frames are handed over in a one-slot box and encoded on a thread of this class: detection never waits for JPEG.
"""

from __future__ import annotations

import logging
import threading
import time

import cv2
import numpy as np

import schemas
from services.common.bus import Publisher

log = logging.getLogger("vision.preview")


class Preview:
    """Offer every processed image with :meth:`offer`; at most ``rate_hz`` of them are scaled and published."""

    def __init__(self, publisher: Publisher, camera: str, rate_hz: float, width_px: int, quality: int = 70) -> None:
        self.publisher = publisher
        self.camera = camera
        self.period = 1.0 / rate_hz if rate_hz > 0 else float("inf")
        self.width_px = width_px
        self.quality = quality
        self.published = 0
        self._last = -float("inf")
        self._box: tuple[float, int, np.ndarray] | None = None
        self._ready = threading.Condition()
        self._stop = False
        self._thread = threading.Thread(target=self._run, name=f"preview-{camera}", daemon=True)
        self._thread.start()

    def offer(self, stamp: float, seq: int, image: np.ndarray) -> None:
        """Keep ``image`` (mono8) for publishing if a preview is due; otherwise nothing."""
        now = time.monotonic()
        if now - self._last < self.period:
            return
        self._last = now
        with self._ready:
            self._box = (stamp, seq, image)
            self._ready.notify()

    def close(self) -> None:
        with self._ready:
            self._stop = True
            self._ready.notify()
        self._thread.join(timeout=2.0)

    def encode(self, stamp: float, seq: int, image: np.ndarray) -> schemas.CameraFrame:
        h, w = image.shape[:2]
        scale = min(1.0, self.width_px / w)
        small = cv2.resize(image, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA)
        ok, jpeg = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, self.quality])
        if not ok:
            raise ValueError(f"camera {self.camera}: JPEG encoding failed")
        return schemas.CameraFrame(stamp=stamp, camera=self.camera, width=small.shape[1], height=small.shape[0],
                                   encoding="jpeg", data=jpeg.tobytes(), seq=seq)

    def _run(self) -> None:
        while True:
            with self._ready:
                while self._box is None and not self._stop:
                    self._ready.wait()
                if self._stop:
                    return
                item, self._box = self._box, None
            assert item is not None
            try:
                self.publisher.put(self.encode(*item))
                self.published += 1
            except Exception:  # noqa: BLE001 - a preview lost is not worth the camera's worker
                log.exception("camera %s: preview failed", self.camera)
