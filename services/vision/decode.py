"""Camera frames to grey images, checked against the camera's calibration: a bad frame raises :class:`BadFrame`."""

from __future__ import annotations

import cv2
import numpy as np

import schemas
from services.vision.calibration_file import CameraCalibration
from services.vision.errors import BadFrame

RawFrame = bytes | schemas.CameraFrame  # msgpack bytes off the bus, or a frame a backend built


def to_frame(raw: RawFrame) -> schemas.CameraFrame:
    if isinstance(raw, schemas.CameraFrame):
        return raw
    try:
        return schemas.decode(raw, schemas.CameraFrame)
    except schemas.DecodeError as exc:
        raise BadFrame(f"undecodable CameraFrame ({len(raw)} bytes): {exc}") from None


def to_image(frame: schemas.CameraFrame, calib: CameraCalibration) -> np.ndarray:
    """The frame's pixels as a mono8 (height, width) array; its size must be the calibration's."""
    w, h = frame.width, frame.height
    if (w, h) != (calib.width, calib.height):
        raise BadFrame(
            f"frame {frame.seq} of {frame.camera!r} is {w}x{h} px, the calibration of {calib.camera!r} is "
            f"{calib.width}x{calib.height} px"
        )
    data = frame.data
    if frame.encoding in ("mono8", "bgr8"):
        channels = 1 if frame.encoding == "mono8" else 3
        if len(data) != w * h * channels:
            raise BadFrame(
                f"frame {frame.seq} of {frame.camera!r}: {len(data)} bytes, {frame.encoding} {w}x{h} needs "
                f"{w * h * channels} (truncated or mislabelled)"
            )
        image = np.frombuffer(data, np.uint8).reshape(h, w, channels)
        return image[:, :, 0] if channels == 1 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if frame.encoding in ("jpeg", "png"):
        decoded = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE) if data else None
        if decoded is None:
            raise BadFrame(f"frame {frame.seq} of {frame.camera!r}: {len(data)} bytes do not decode as "
                           f"{frame.encoding}")
        if decoded.shape != (h, w):
            raise BadFrame(
                f"frame {frame.seq} of {frame.camera!r}: the {frame.encoding} is {decoded.shape[1]}x"
                f"{decoded.shape[0]} px, the frame says {w}x{h}"
            )
        return decoded
    raise BadFrame(f"frame {frame.seq} of {frame.camera!r}: unsupported encoding {frame.encoding!r}")
