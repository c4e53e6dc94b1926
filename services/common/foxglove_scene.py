"""The cell in Foxglove's own schemas (``foxglove.FrameTransforms``, ``SceneUpdate``, ``CompressedImage``, ...).

One translation for the live bridge (``services/viz``) and the job recordings (``services/api/recorder.py``), so a
recording replays in the layout the live view uses (``docs/foxglove/panel-cell.json``). Topics are named here once.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from typing import Any

import foxglove.messages as fm
import msgspec

import schemas
from services.common.cell import CameraSpec
from services.common.scene3d import ROOT, CellScene, Shape, Transform

TF_TOPIC = "/tf"
ROBOT_TOPIC = "/scene/robot"
CELL_TOPIC = "/scene/cell"
PARTS_TOPIC = "/scene/parts"  # panels held, located and placed, and the obstacles motion was given
PATH_TOPIC = "/scene/path"
WRENCH_SCENE_TOPIC = "/scene/wrench"
JOINTS_TOPIC = "/robot/joints"


def image_topic(camera: str) -> str:
    return f"/camera/{camera}/image"


def calibration_topic(camera: str) -> str:
    return f"/camera/{camera}/calibration"


PATH_RGBA = (0.1, 0.8, 0.3, 1.0)
WAYPOINT_RGBA = (0.9, 0.2, 0.7, 1.0)
FORCE_RGBA = (0.9, 0.1, 0.1, 0.9)
FORCE_M_PER_N = 0.002  # length of the force arrow [m/N]: 500 N shows as 1 m


def json_schema(struct: type) -> bytes:
    """The JSON schema of ``struct`` with every ``$ref`` inlined (Foxglove reads self-contained schemas)."""
    doc = msgspec.json.schema(struct)
    defs = doc.pop("$defs", {})

    def inline(node: Any) -> Any:
        if isinstance(node, dict):
            ref = node.get("$ref")
            if isinstance(ref, str) and ref.startswith("#/$defs/"):
                rest = {k: v for k, v in node.items() if k != "$ref"}
                return {**inline(defs[ref.removeprefix("#/$defs/")]), **inline(rest)}
            return {k: inline(v) for k, v in node.items()}
        if isinstance(node, list):
            return [inline(v) for v in node]
        return node

    out = inline(doc)
    out["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return json.dumps(out).encode()


# the bus's own messages, as JSON with their schema (Foxglove shows them field by field and plots them)
JSON_TOPICS: dict[str, type] = {"/process/state": schemas.ProcessState, "/motion/status": schemas.MotionStatus,
                                "/ft/wrench": schemas.Wrench}


def stamp(t_ns: int) -> fm.Timestamp:
    return fm.Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)


def _pose(p: Sequence[float], q: Sequence[float]) -> fm.Pose:
    """A Foxglove pose from ``p`` and ``q`` as (w, x, y, z) (Foxglove's quaternion is x, y, z, w)."""
    return fm.Pose(position=fm.Vector3(x=p[0], y=p[1], z=p[2]),
                   orientation=fm.Quaternion(x=q[1], y=q[2], z=q[3], w=q[0]))


def _color(rgba: Sequence[float]) -> fm.Color:
    return fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def transforms(items: Iterable[Transform], t_ns: int) -> fm.FrameTransforms:
    ts = stamp(t_ns)
    return fm.FrameTransforms(transforms=[
        fm.FrameTransform(timestamp=ts, parent_frame_id=t.parent, child_frame_id=t.child,
                          translation=fm.Vector3(x=t.p[0], y=t.p[1], z=t.p[2]),
                          rotation=fm.Quaternion(x=t.q[1], y=t.q[2], z=t.q[3], w=t.q[0]))
        for t in items
    ])


def entity(shape: Shape, t_ns: int) -> fm.SceneEntity:
    """One shape as a frame-locked entity of its frame (it moves with the frame's transforms)."""
    size = fm.Vector3(x=shape.size[0], y=shape.size[1], z=shape.size[2])
    pose, color = _pose(shape.p, shape.q), _color(shape.rgba)
    if shape.kind == "box":
        return fm.SceneEntity(timestamp=stamp(t_ns), frame_id=shape.frame, id=shape.name, frame_locked=True,
                              cubes=[fm.CubePrimitive(pose=pose, size=size, color=color)])
    return fm.SceneEntity(timestamp=stamp(t_ns), frame_id=shape.frame, id=shape.name, frame_locked=True,
                          cylinders=[fm.CylinderPrimitive(pose=pose, size=size, bottom_scale=1.0, top_scale=1.0,
                                                          color=color)])


def scene(shapes: Iterable[Shape], t_ns: int, *, replace: bool = False) -> fm.SceneUpdate:
    """The shapes as entities; ``replace`` first deletes every entity of the topic (a set that shrank)."""
    deletions = [fm.SceneEntityDeletion(timestamp=stamp(t_ns), type=fm.SceneEntityDeletionType.All)] if replace else []
    return fm.SceneUpdate(deletions=deletions, entities=[entity(s, t_ns) for s in shapes])


def parts(view: CellScene, state: schemas.SceneState, located: schemas.PanelPose | None, t_ns: int) -> fm.SceneUpdate:
    """The held panel (in ``tool``), the panel vision located last, and the obstacles motion holds."""
    shapes = [view.obstacle_shape(o.name, o.size, o.pose.p, o.pose.q) for o in state.obstacles]
    if state.attached and state.T_tool_panel is not None:
        shapes.append(view.panel_shape(state.attached, "tool", state.T_tool_panel.p, state.T_tool_panel.q, "held"))
    if located is not None and located.panel in {p.name for p in view.cell.description.panels}:
        T = located.T_world_panel
        shapes.append(view.panel_shape(located.panel, T.parent or ROOT, T.p, T.q, "located"))
    return scene(shapes, t_ns, replace=True)


def path(plan: schemas.PlanReply, t_ns: int) -> fm.SceneUpdate:
    """The tool positions of the last planned path, and a sphere at each of its ends."""
    points = [fm.Point3(x=p[0], y=p[1], z=p[2]) for p in plan.tool_path]
    if not points:
        return fm.SceneUpdate(deletions=[fm.SceneEntityDeletion(timestamp=stamp(t_ns),
                                                                type=fm.SceneEntityDeletionType.All)])
    identity = _pose((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    ends = [fm.SpherePrimitive(pose=_pose(p, (1.0, 0.0, 0.0, 0.0)), size=fm.Vector3(x=0.06, y=0.06, z=0.06),
                               color=_color(WAYPOINT_RGBA)) for p in (plan.tool_path[0], plan.tool_path[-1])]
    line = fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, pose=identity, thickness=0.02, points=points,
                            color=_color(PATH_RGBA))
    return fm.SceneUpdate(entities=[fm.SceneEntity(timestamp=stamp(t_ns), frame_id=ROOT, id=f"path:{plan.path_id}",
                                                   lines=[line], spheres=ends)],
                          deletions=[fm.SceneEntityDeletion(timestamp=stamp(t_ns),
                                                            type=fm.SceneEntityDeletionType.All)])


def wrench_arrow(wrench: schemas.Wrench, t_ns: int) -> fm.SceneUpdate:
    """The force as an arrow at the wrench frame's origin, FORCE_M_PER_N long per newton."""
    f = wrench.force
    norm = (f[0] ** 2 + f[1] ** 2 + f[2] ** 2) ** 0.5
    arrows = []
    if norm > 1e-6:
        # the arrow points along its pose's x: rotate x onto f (half-way quaternion between x and f/|f|)
        ux, uy, uz = f[0] / norm, f[1] / norm, f[2] / norm
        w, x, y, z = 1.0 + ux, 0.0, -uz, uy
        n = (w * w + y * y + z * z) ** 0.5
        q = (w / n, x, y / n, z / n) if n > 1e-9 else (0.0, 0.0, 0.0, 1.0)  # f along -x: half a turn about z
        length = norm * FORCE_M_PER_N
        arrows.append(fm.ArrowPrimitive(pose=_pose((0.0, 0.0, 0.0), q), shaft_length=0.8 * length, shaft_diameter=0.02,
                                        head_length=0.2 * length, head_diameter=0.05, color=_color(FORCE_RGBA)))
    return fm.SceneUpdate(entities=[fm.SceneEntity(timestamp=stamp(t_ns), frame_id=wrench.frame or "ft_sensor",
                                                   id="force", frame_locked=True, arrows=arrows)])


def joints(names: Sequence[str], js: schemas.JointState, t_ns: int) -> fm.JointStates:
    return fm.JointStates(timestamp=stamp(t_ns), joints=[
        fm.JointState(name=n, position=float(p), velocity=float(v))
        for n, p, v in zip(names, js.position, js.velocity or [0.0] * len(names), strict=False)
    ])


def image(frame: schemas.CameraFrame, t_ns: int) -> fm.CompressedImage:
    """A JPEG or PNG camera frame (vision's previews) in its camera's frame."""
    return fm.CompressedImage(timestamp=stamp(t_ns), frame_id=f"camera:{frame.camera}", data=frame.data,
                              format=frame.encoding)


def calibration(spec: CameraSpec, width: int, height: int, t_ns: int) -> fm.CameraCalibration:
    """The camera's pinhole model scaled to an image of ``width`` x ``height`` px (a preview of the full frame)."""
    sx, sy = width / spec.width, height / spec.height
    fx, fy, cx, cy = spec.fx * sx, spec.fy * sy, spec.cx * sx, spec.cy * sy
    return fm.CameraCalibration(timestamp=stamp(t_ns), frame_id=f"camera:{spec.name}", width=width, height=height,
                                distortion_model="plumb_bob", D=list(spec.distortion),
                                K=[fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0], R=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0],
                                P=[fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0])


FoxgloveMessage = Any  # a message class of foxglove.messages (each has encode() and get_schema())


class Recording:
    """What a job's recording carries in Foxglove's schemas beside the bus's own messages.

    :meth:`opening` gives the fixed scene when a recording opens; :meth:`derive` the Foxglove messages one bus
    message stands for (a joint state: the links' transforms; a scene state: the parts; a preview: the image).
    """

    def __init__(self, view: CellScene) -> None:
        self.view = view
        self._scene = schemas.SceneState(stamp=0.0)
        self._located: schemas.PanelPose | None = None
        self._static = view.static_transforms()

    def opening(self, t_ns: int) -> list[tuple[str, FoxgloveMessage]]:
        return [(ROBOT_TOPIC, scene(self.view.robot_shapes(), t_ns)),
                (CELL_TOPIC, scene(self.view.cell_shapes(), t_ns)),
                (PARTS_TOPIC, parts(self.view, self._scene, self._located, t_ns))]

    def derive(self, msg: Any, t_ns: int) -> list[tuple[str, FoxgloveMessage]]:
        if isinstance(msg, schemas.JointState):
            return [(TF_TOPIC, transforms([*self.view.transforms(msg.position), *self._static], t_ns)),
                    (JOINTS_TOPIC, joints(self.view.joint_names, msg, t_ns))]
        if isinstance(msg, schemas.Wrench):
            return [(WRENCH_SCENE_TOPIC, wrench_arrow(msg, t_ns))]
        if isinstance(msg, schemas.SceneState):
            self._scene = msg
            return [(PARTS_TOPIC, parts(self.view, msg, self._located, t_ns))]
        if isinstance(msg, schemas.PanelPose):
            self._located = msg
            return [(PARTS_TOPIC, parts(self.view, self._scene, msg, t_ns))]
        if isinstance(msg, schemas.PlanReply):
            return [(PATH_TOPIC, path(msg, t_ns))]
        if isinstance(msg, schemas.CameraFrame) and msg.encoding in ("jpeg", "png"):
            spec = self.view.cell.camera(msg.camera)
            return [(image_topic(msg.camera), image(msg, t_ns)),
                    (calibration_topic(msg.camera), calibration(spec, msg.width, msg.height, t_ns))]
        return []
