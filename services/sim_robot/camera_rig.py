"""The simulated cell's cameras: true models (nominal plus calibration error) and what each sees.

Vision is told the nominal camera of the cell description; the simulator renders with a true
camera that differs from it by ``sim.calibration_error`` (seeded), so accuracy figures include
a calibration error as a real cell's do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from services.common.cell import BoardSpec, CameraSpec
from services.common.config import CellConfig
from services.common.frames import inverse
from services.sim_robot.cameras import CameraModel, render, warm
from services.sim_robot.snapshot import perturb

if TYPE_CHECKING:
    from services.sim_robot.snapshot import Snapshot


@dataclass(frozen=True)
class RigCamera:
    name: str
    spec: CameraSpec  # nominal, as vision knows it
    model: CameraModel  # true intrinsics
    T_mount_camera: np.ndarray  # true mounting


class CameraRig:
    def __init__(self, config: CellConfig, nests: dict[str, np.ndarray], rng: np.random.Generator) -> None:
        err = config.sim.calibration_error
        d = config.description
        self.cameras: list[RigCamera] = []
        for spec in d.cameras:
            K = spec.K()
            K[0, 0] *= 1 + rng.normal(0, err.focal_rel)
            K[1, 1] *= 1 + rng.normal(0, err.focal_rel)
            K[:2, 2] += rng.normal(0, err.principal_px, 2)
            model = CameraModel(K, np.asarray(spec.distortion, dtype=float), spec.width, spec.height)
            T = perturb(spec.T_mount_camera.matrix(), rng, err.position_m, err.rotation_deg)
            self.cameras.append(RigCamera(spec.name, spec, model, T))
        self.panel_boards = {p.name: [(b, b.T_carrier_board.matrix()) for b in p.boards] for p in d.panels}
        self.panel_specs = {p.name: p for p in d.panels}
        self.nest_boards: list[tuple[BoardSpec, np.ndarray]] = [
            (b, nests[n.name] @ b.T_carrier_board.matrix()) for n in d.nests for b in n.boards
        ]
        bx, by, bz = d.tool.box_size
        hx, hy = bx / 2, by / 2  # the gripper box's top face (tool z = -box height), in the tool frame
        self.gripper_top = np.array([[x, y, -bz, 1.0] for x, y in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))])
        self.rng = rng

    def warm(self) -> None:
        """Every camera's caches built, so that no first frame pays for them."""
        for cam in self.cameras:
            warm(cam.model)

    def render(self, cam: RigCamera, snap: Snapshot) -> np.ndarray:
        T_world_camera = (snap.T_world_tool if cam.spec.mount == "tool" else np.eye(4)) @ cam.T_mount_camera
        boards = list(self.nest_boards)
        occluders = [(snap.T_world_tool @ self.gripper_top.T).T[:, :3]]
        for _pid, ptype, T in snap.panels:
            spec = self.panel_specs[ptype]
            sx, sy, h = spec.size[0] / 2, spec.size[1] / 2, spec.thickness / 2
            corners = np.array([[-sx, -sy, h, 1], [sx, -sy, h, 1], [sx, sy, h, 1], [-sx, sy, h, 1]])
            occluders.append((T @ corners.T).T[:, :3])
            boards += [(b, T @ T_pb) for b, T_pb in self.panel_boards[ptype]]
        return render(cam.model, inverse(T_world_camera), boards, occluders, self.rng)

