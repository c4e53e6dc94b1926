"""The cell's ArUco boards as OpenCV objects, shared by the vision service and the simulator (OpenCV only).

The board frame is OpenCV's GridBoard frame (OpenCV >= 4.7, as ``board.getObjPoints()`` gives it and as
``solvePnP`` on ``board.matchImagePoints`` returns it): the origin is the outer corner of marker
``first_id``, which ``generateImage`` draws at the top left; x runs along the columns and y along the
rows (down the print), so z = x × y points *into* the board: the printed face is seen from the board's
−z side. (OpenCV < 4.7 had the origin at the bottom left, y up and z out of the face.)
"""

from __future__ import annotations

import cv2
import numpy as np

from services.common.cell import BoardSpec, CellError


def dictionary(name: str) -> cv2.aruco.Dictionary:
    """OpenCV's predefined ArUco dictionary of that name, e.g. ``DICT_ARUCO_ORIGINAL``."""
    code = getattr(cv2.aruco, name, None) if name.startswith("DICT_") else None
    if not isinstance(code, int):
        known = sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_"))
        raise CellError(f"no ArUco dictionary {name!r}; known: {known}")
    return cv2.aruco.getPredefinedDictionary(code)


def board_object(spec: BoardSpec) -> cv2.aruco.GridBoard:
    """The OpenCV grid board of a spec: (cols, rows) markers of marker_length [m], gap [m] apart,
    ids first_id.. row by row."""
    markers = dictionary(spec.dictionary)
    count = spec.cols * spec.rows
    size = markers.bytesList.shape[0]
    if spec.first_id < 0 or spec.first_id + count > size:
        last = spec.first_id + count - 1
        raise CellError(f"board {spec.name!r}: ids {spec.first_id}..{last} are not all in {spec.dictionary} "
                        f"(0..{size - 1})")
    ids = np.arange(spec.first_id, spec.first_id + count, dtype=np.int32)
    return cv2.aruco.GridBoard((spec.cols, spec.rows), spec.marker_length, spec.gap, markers, ids)
