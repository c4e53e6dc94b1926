"""What the cell looks like in 3D: the robot's link shapes and frames from its URDF, the tool, nests, walls, cameras.

One description for every 3D view of the cell: the Foxglove bridge (``services/viz``) and the recordings turn it
into Foxglove's schemas, the operator page into three.js meshes. Shapes are boxes and cylinders in a named frame;
frames form a tree rooted at ``world`` (the robot's base frame: the cell puts the robot at the world origin).
Poses are ``(p, q)`` with ``q`` as (w, x, y, z), the bus's convention (schemas/messages.py).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Literal

import coal
import numpy as np
import pinocchio as pin

from services.common.cell import Cell

ROOT = "world"
ORANGE = (1.0, 0.43, 0.0, 1.0)
NEST_RGBA = (0.35, 0.55, 0.75, 0.9)
WALL_RGBA = (0.6, 0.6, 0.6, 0.25)
FLOOR_RGBA = (0.5, 0.5, 0.5, 0.15)
TOOL_RGBA = (0.25, 0.25, 0.3, 0.9)
PANEL_RGBA = (0.9, 0.85, 0.6, 0.95)


@dataclass(frozen=True)
class Shape:
    """A box (``size``: extents x, y, z [m]) or a cylinder along its z (``size``: diameter, diameter, length [m])."""

    name: str
    frame: str
    kind: Literal["box", "cylinder"]
    size: tuple[float, float, float]
    p: tuple[float, float, float]  # centre in ``frame`` [m]
    q: tuple[float, float, float, float]  # orientation in ``frame`` (w, x, y, z)
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class Transform:
    """The pose of frame ``child`` in frame ``parent``."""

    parent: str
    child: str
    p: tuple[float, float, float]
    q: tuple[float, float, float, float]  # (w, x, y, z)


def pose_of(T: np.ndarray) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """``(p, q)`` of a 4x4 rigid transform, q as (w, x, y, z)."""
    quat = pin.Quaternion(np.asarray(T[:3, :3], dtype=float))
    quat.normalize()
    p = T[:3, 3]
    return (float(p[0]), float(p[1]), float(p[2])), (float(quat.w), float(quat.x), float(quat.y), float(quat.z))


def _matrix(p: list[float] | tuple[float, ...], q: list[float] | tuple[float, ...]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = pin.Quaternion(float(q[0]), float(q[1]), float(q[2]), float(q[3])).normalized().toRotationMatrix()
    T[:3, 3] = p
    return T


def box(name: str, frame: str, size: list[float] | tuple[float, ...], T: np.ndarray,
        rgba: tuple[float, float, float, float]) -> Shape:
    p, q = pose_of(T)
    return Shape(name, frame, "box", (float(size[0]), float(size[1]), float(size[2])), p, q, rgba)


class CellScene:
    """The cell's shapes and its frame tree; :meth:`transforms` poses the robot's links at a joint configuration."""

    def __init__(self, cell: Cell) -> None:
        self.cell = cell
        kin = cell.kinematics
        self._model: pin.Model = kin.model
        self._data = self._model.createData()
        self._fk_lock = threading.Lock()  # one Data buffer; the api poses links on a bus thread and in its recorder
        self.joint_names: list[str] = list(kin.joint_names)
        # the bodies (URDF links) and the extra frames on the flange, each with its parent body
        frames = self._model.frames
        self._bodies: list[tuple[int, str]] = []  # (frame id, parent frame name)
        for fid, frame in enumerate(frames):
            if frame.type != pin.FrameType.BODY and frame.name not in ("tool", "ft_sensor"):
                continue
            parent = frames[frame.parentFrame]
            while parent.type != pin.FrameType.BODY and parent.name != "universe":
                parent = frames[parent.parentFrame]
            self._bodies.append((fid, ROOT if parent.name == "universe" else parent.name))
        self.link_names: list[str] = [frames[fid].name for fid, _ in self._bodies]
        self._robot_shapes = self._link_shapes(cell)

    def _link_shapes(self, cell: Cell) -> list[Shape]:
        geometry = pin.buildGeomFromUrdf(self._model, str(cell.description.robot.urdf_path()), pin.GeometryType.VISUAL)
        shapes = []
        for obj in geometry.geometryObjects:
            link = self._model.frames[obj.parentFrame]
            T_link_geom = (link.placement.inverse() * obj.placement).homogeneous
            rgba = tuple(float(c) for c in obj.meshColor)
            g = obj.geometry
            if isinstance(g, coal.Box):
                size = tuple(float(2 * h) for h in g.halfSide)
                shapes.append(Shape(obj.name, link.name, "box",
                                    size, *pose_of(T_link_geom), rgba))  # type: ignore[arg-type]
            elif isinstance(g, coal.Cylinder):
                d, length = 2 * float(g.radius), 2 * float(g.halfLength)
                shapes.append(Shape(obj.name, link.name, "cylinder", (d, d, length),
                                    *pose_of(T_link_geom), rgba))  # type: ignore[arg-type]
        return shapes

    # ---- what does not move --------------------------------------------------------------

    def robot_shapes(self) -> list[Shape]:
        """The robot's links (in their link frames) and the gripper box (in ``tool``)."""
        tool = self.cell.description.tool
        T_tool_box = np.eye(4)
        T_tool_box[2, 3] = -tool.box_size[2] / 2  # the box hangs above the tool point, where the cups are
        return [*self._robot_shapes, box("gripper", "tool", tool.box_size, T_tool_box, TOOL_RGBA)]

    def cell_shapes(self) -> list[Shape]:
        """Nests (a thin slab under the nest frame) and the fixed obstacles, all in ``world``."""
        d = self.cell.description
        shapes = []
        for nest in d.nests:
            T = nest.T_world_nest.matrix() @ _matrix((0.0, 0.0, -0.01), (1.0, 0.0, 0.0, 0.0))
            shapes.append(box(f"nest:{nest.name}", ROOT, [*nest.size, 0.02], T, NEST_RGBA))
        for obstacle in d.obstacles:
            rgba = FLOOR_RGBA if obstacle.name == "floor" else WALL_RGBA
            shapes.append(box(f"obstacle:{obstacle.name}", ROOT, obstacle.size, obstacle.T_world_box.matrix(), rgba))
        return shapes

    def static_transforms(self) -> list[Transform]:
        """The cameras' frames: ``camera:<name>`` in ``world`` or ``tool`` as mounted."""
        out = []
        for cam in self.cell.description.cameras:
            parent = ROOT if cam.mount == "world" else "tool"
            out.append(Transform(parent, f"camera:{cam.name}", *pose_of(cam.T_mount_camera.matrix())))
        return out

    # ---- what moves ------------------------------------------------------------------------

    def transforms(self, q: list[float] | np.ndarray) -> list[Transform]:
        """Each link's (and the flange frames') pose in its parent at joint positions ``q`` [rad]."""
        with self._fk_lock:
            pin.framesForwardKinematics(self._model, self._data, np.asarray(q, dtype=float))
            world = {self._model.frames[fid].name: pin.SE3(self._data.oMf[fid]) for fid, _ in self._bodies}
        out = []
        for fid, parent in self._bodies:
            name = self._model.frames[fid].name
            T = world[name] if parent == ROOT else world[parent].inverse() * world[name]
            out.append(Transform(parent, name, *pose_of(T.homogeneous)))
        return out

    def panel_shape(self, panel: str, frame: str, p: list[float], q: list[float], name: str = "") -> Shape:
        """Panel type ``panel`` as a box whose centre frame is at ``(p, q)`` in ``frame`` (z out of its top face)."""
        spec = self.cell.panel(panel)
        T = _matrix(p, q) @ _matrix((0.0, 0.0, -spec.thickness / 2), (1.0, 0.0, 0.0, 0.0))
        return box(name or f"panel:{panel}", frame, [*spec.size, spec.thickness], T, PANEL_RGBA)

    def obstacle_shape(self, name: str, size: list[float], p: list[float], q: list[float]) -> Shape:
        """A bus obstacle (``schemas.SceneObject``: a placed panel, a fixture) in ``world``."""
        rgba = PANEL_RGBA if name.startswith(("panel:", "panel-")) else WALL_RGBA  # the process: panel-<job>-<i>
        return box(f"obstacle:{name}", ROOT, size, _matrix(p, q), rgba)
