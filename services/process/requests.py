"""What the process asks of ft and motion, built once: the steps send these, and recovery sends them again when a
service comes back empty (a restarted ft has no guard and no payload, a restarted motion no scene)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

import schemas
from services.common.frames import matrix_to_pose
from services.common.settings.process import ProcessConfig


def guard_request(pc: ProcessConfig, step: str, armed: bool = True) -> schemas.GuardSet:
    """ft's contact guard as a step arms it (or, ``armed`` False, lifts it)."""
    return schemas.GuardSet(armed=armed, force_limit=list(pc.guard_force_n), torque_limit=list(pc.guard_torque_nm),
                            stale_s=pc.guard_stale_s, step=step)


def select_held_payload(
    pc: ProcessConfig, panel: str, select: Callable[[str], schemas.IdentifyReply]
) -> tuple[str, schemas.IdentifyReply, schemas.IdentifyReply | None]:
    """The held panel's identified load selected and tared with ``select(name)``; without one, the empty gripper's
    tared with the panel held, so the panel's weight goes into the bias. (the held load's name, its reply, the
    fallback's reply or None when none was needed)."""
    held = pc.payload_held.format(panel=panel)
    reply = select(held)
    return held, reply, None if reply.ok else select(pc.payload_gripper)


def panel_obstacle_name(job_id: str, panel_index: int) -> str:
    """motion's name for a placed panel of a job: the steps add it, recovery adds it again, retreat ignores it."""
    return f"panel-{job_id}-{panel_index}"


def placed_panel_obstacle(name: str, spec: Any, T_world_panel: np.ndarray) -> schemas.SceneObject:
    """A placed panel as motion's obstacle: its box, whose centre lies half the thickness below the panel frame (on
    its top face)."""
    T_box = np.array(T_world_panel, dtype=float)
    T_box[:3, 3] -= T_box[:3, 2] * spec.thickness / 2
    p, q = matrix_to_pose(T_box)
    return schemas.SceneObject(name=name, size=[spec.size[0], spec.size[1], spec.thickness],
                               pose=schemas.Pose(parent="world", child="box", p=[float(x) for x in p],
                                                 q=[float(x) for x in q]))


def held_panel_pose(spec: Any) -> schemas.Pose:
    """Where the held panel sits on the tool (the inverse of its grasp), as motion attaches it."""
    p, q = matrix_to_pose(np.linalg.inv(spec.T_panel_grasp.matrix()))
    return schemas.Pose(parent="tool", child="panel", p=[float(x) for x in p], q=[float(x) for x in q])
