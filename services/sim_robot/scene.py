"""The simulated cell's geometry in pybullet: the robot, its gripper, the panels, nests and cage.

pybullet holds the world's collision geometry; the robot is kinematic (its joints are set from
the servo model) and panels are placed where the contact model says they are. From it comes the
truth's clearance: the smallest distance between the moving things (robot links, gripper, a
held panel) and the fixed obstacles (walls, floor, posts).
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from services.common.cell import CellDescription
from services.common.frames import matrix_to_pose

CLEARANCE_RANGE_M = 2.0  # distances beyond this are reported as this


def _quat_xyzw(T: np.ndarray) -> list[float]:
    _, (w, x, y, z) = matrix_to_pose(T)
    return [x, y, z, w]


class Scene:
    """One pybullet world (DIRECT, or GUI when asked)."""

    def __init__(self, description: CellDescription, nests: dict[str, np.ndarray], gui: bool = False) -> None:
        self.c = pb.connect(pb.GUI if gui else pb.DIRECT)
        self.robot = pb.loadURDF(str(description.robot.urdf_path()), useFixedBase=True, physicsClientId=self.c)
        n_joints = pb.getNumJoints(self.robot, physicsClientId=self.c)
        info = [pb.getJointInfo(self.robot, i, physicsClientId=self.c) for i in range(n_joints)]
        by_name = {j[1].decode(): j[0] for j in info}
        self.joint_ids = [by_name[f"joint_{k}"] for k in range(1, 7)]
        # every link but the base plate and the column standing on it counts for clearance
        self.robot_links = {j[12].decode(): j[0] for j in info if j[12].decode() != "link_1"}
        self.tool = description.tool
        self.T_flange_tool = description.tool.T_flange_tool.matrix()
        bx, by, bz = description.tool.box_size
        self.T_tool_gripper = np.eye(4)
        self.T_tool_gripper[2, 3] = -bz / 2  # the box lies behind the cup lips
        self.gripper = self._box([bx, by, bz], np.eye(4))
        self.obstacles = {box.name: self._box(box.size, box.T_world_box.matrix()) for box in description.obstacles}
        for name, T in nests.items():
            spec = next(n for n in description.nests if n.name == name)
            T_base = T.copy()
            T_base[:3, 3] -= T[:3, 2] * 0.025
            self._box([*spec.size, 0.05], T_base)
        self.panels: dict[str, int] = {}

    def _box(self, size: list[float], T: np.ndarray) -> int:
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[s / 2 for s in size], physicsClientId=self.c)
        return pb.createMultiBody(0, shape, basePosition=T[:3, 3].tolist(), baseOrientation=_quat_xyzw(T),
                                  physicsClientId=self.c)

    def add_panel(self, pid: str, size: list[float], thickness: float, T: np.ndarray) -> None:
        self.panels[pid] = self._box([size[0], size[1], thickness], T)

    def place(self, body: int, T: np.ndarray) -> None:
        pb.resetBasePositionAndOrientation(body, T[:3, 3].tolist(), _quat_xyzw(T), physicsClientId=self.c)

    def update(self, q: np.ndarray, T_world_tool: np.ndarray, panels: dict[str, np.ndarray]) -> None:
        for jid, qi in zip(self.joint_ids, q, strict=True):
            pb.resetJointState(self.robot, jid, float(qi), physicsClientId=self.c)
        self.place(self.gripper, T_world_tool @ self.T_tool_gripper)
        for pid, T in panels.items():
            self.place(self.panels[pid], T)

    def clearance(self, held: str | None) -> tuple[float, str]:
        """Smallest distance [m] from the robot, gripper or held panel to an obstacle, and the pair."""
        best, pair = CLEARANCE_RANGE_M, ""
        movers: list[tuple[str, int, int]] = [(name, self.robot, i) for name, i in self.robot_links.items()]
        movers.append(("gripper", self.gripper, -1))
        if held is not None:
            movers.append((held, self.panels[held], -1))
        for obstacle, body in self.obstacles.items():
            for name, mover, link in movers:
                points = pb.getClosestPoints(mover, body, CLEARANCE_RANGE_M, linkIndexA=link, physicsClientId=self.c)
                for p in points:
                    if p[8] < best:
                        best, pair = p[8], f"{name} - {obstacle}"
        return best, pair

    # ---- fault injection (sim/fault): obstacles the cell description does not have -----------------

    def add_obstacle(self, name: str, size: list[float], T_world_box: np.ndarray) -> None:
        """Put a box into the world (or move it, by name); it counts for the clearance like the walls."""
        if name in self.obstacles:
            self.remove_obstacle(name)
        self.obstacles[name] = self._box(size, T_world_box)

    def remove_obstacle(self, name: str) -> None:
        pb.removeBody(self.obstacles.pop(name), physicsClientId=self.c)

    def close(self) -> None:
        try:
            pb.disconnect(physicsClientId=self.c)
        except pb.error:
            pass
