"""The collision model motion keeps the robot out of trouble with (coal, placed by pinocchio).

Moving bodies: the robot's links (their URDF collision primitives, but the base plate and the
column standing on it, which never move relative to the floor), the gripper's box, and the held
panel when one is attached. Obstacles: the cell description's boxes (walls, floor, posts), the
nests, and whatever the scene adds (placed panels). For each moving body and obstacle the
distance, the witness points and the normal come from coal; the distance's gradient follows from
the witness point's Jacobian (pinocchio): with ``n`` the unit normal from the body to the
obstacle, ``ḋ = −nᵀ J_p q̇``.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from services.common.cell import Cell
from services.common.frames import skew

STATIC_LINKS = ("base_link", "link_1")  # never move relative to the floor they stand on


class CollisionError(ValueError):
    """A scene change that cannot be made (unknown obstacle, bad size)."""


@dataclass(frozen=True)
class Body:
    """A moving body: a coal shape fixed to a pinocchio joint at ``T_joint_body``."""

    name: str
    shape: coal.ShapeBase
    joint: int
    T_joint_body: np.ndarray
    radius: float  # of its bounding sphere about its origin [m] (broad phase)
    corners: np.ndarray | None = None  # a box's eight vertices in its own frame [m]


@dataclass(frozen=True)
class Obstacle:
    name: str
    shape: coal.ShapeBase
    T_world_obstacle: np.ndarray
    radius: float  # bounding sphere [m]
    kind: str  # 'cell' (walls, floor, posts), 'nest', 'scene'
    half: np.ndarray  # the box's half sizes [m]


@dataclass(slots=True)
class Proximity:
    """One body-obstacle pair's distance and its gradient."""

    body: str
    obstacle: str
    distance: float  # [m], negative when they overlap
    gradient: np.ndarray  # ∂d/∂q [m/rad], shape (6,)
    p_body: np.ndarray  # witness point on the body, world [m]
    p_obstacle: np.ndarray  # witness point on the obstacle, world [m]

    @property
    def pair(self) -> str:
        return f"{self.body} - {self.obstacle}"


def _box(size: list[float] | np.ndarray) -> tuple[coal.Box, float]:
    size = np.asarray(size, dtype=float)
    if size.shape != (3,) or not np.all(size > 0):
        raise CollisionError(f"a box needs three positive sizes [m], got {size.tolist()}")
    return coal.Box(*size), float(np.linalg.norm(size) / 2)


def _corners(size: list[float] | np.ndarray) -> np.ndarray:
    half = np.asarray(size, dtype=float) / 2
    return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors or (n, 3) rows (numpy's cross is ten times slower on small arrays)."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def _points_to_box(points: np.ndarray, obs: Obstacle) -> tuple[np.ndarray, np.ndarray]:
    """Distances from points (n, 3) to a box obstacle [m] and the unit normals from the box to them (world)."""
    T = obs.T_world_obstacle
    local = (points - T[:3, 3]) @ T[:3, :3]
    half = obs.half
    delta = local - np.minimum(np.maximum(local, -half), half)
    d = np.sqrt((delta * delta).sum(axis=1))
    outside = d > 1e-12
    if outside.all():  # the usual case, in fewer numpy calls
        return d, (delta / d[:, None]) @ T[:3, :3].T
    n_local = np.zeros_like(local)
    n_local[outside] = delta[outside] / d[outside, None]
    if not np.all(outside):  # inside: out through the nearest face
        depth = half - np.abs(local[~outside])
        k = np.argmin(depth, axis=1)
        rows = np.flatnonzero(~outside)
        n_local[rows, k] = np.where(local[rows, k] >= 0, 1.0, -1.0)
        d[rows] = -depth[np.arange(rows.size), k]
    return d, n_local @ T[:3, :3].T


def _transform(T: np.ndarray) -> coal.Transform3s:
    return coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


class CollisionModel:
    """Distances from the robot's moving bodies to the obstacles; holds the scene's changes.

    Not thread safe: one instance per thread (the control loop, the planner).
    """

    def __init__(self, cell: Cell) -> None:
        desc = cell.description
        self.model = cell.kinematics.model  # read only; the data buffer is this instance's own
        self.data = self.model.createData()
        geom = pin.buildGeomFromUrdf(self.model, str(desc.robot.urdf_path()), pin.COLLISION)
        self.robot_bodies: list[Body] = []
        for obj in geom.geometryObjects:
            link = obj.name.rsplit("_", 1)[0]
            if link in STATIC_LINKS:
                continue
            shape = obj.geometry
            shape.computeLocalAABB()
            radius = float(np.linalg.norm(obj.placement.translation)) + float(shape.aabb_radius)
            self.robot_bodies.append(Body(link, shape, obj.parentJoint, obj.placement.homogeneous.copy(), radius))
        self.tool_joint = self.model.frames[self.model.getFrameId("tool")].parentJoint
        self.T_joint_tool = self.model.frames[self.model.getFrameId("tool")].placement.homogeneous.copy()
        bx, by, bz = desc.tool.box_size
        T_tool_gripper = np.eye(4)
        T_tool_gripper[2, 3] = -bz / 2  # the box lies behind the cup lips (as in the simulator's scene)
        shape, r = _box([bx, by, bz])
        T = self.T_joint_tool @ T_tool_gripper
        self.gripper = Body("gripper", shape, self.tool_joint, T, r + float(np.linalg.norm(T[:3, 3])),
                            _corners([bx, by, bz]))
        self.attached: Body | None = None
        self.attached_panel = ""
        self.obstacles: dict[str, Obstacle] = {}
        self._version, self._obs_version = 0, -1
        self._functors: dict[tuple[int, int], coal.ComputeDistance] = {}
        self.full_every = 1  # every call computes everything; the control loop sets more (see proximities)
        self.near = {"cell": 0.6, "nest": 0.25, "scene": 0.25}  # [m] by kind: closer pairs computed on every call
        self._calls = 0
        self._cache: dict[tuple[int, int], tuple[list[Proximity], np.ndarray]] | None = None
        self._cache_key: tuple[float, frozenset[str]] | None = None
        for box in desc.obstacles:
            self._add_obstacle(box.name, box.size, box.T_world_box.matrix(), "cell")
        for nest in desc.nests:
            T = nest.T_world_nest.matrix().copy()
            T[:3, 3] -= T[:3, 2] * 0.025  # a 5 cm slab whose top is the nest's surface
            self._add_obstacle(nest.name, [*nest.size, 0.05], T, "nest")
        self.cell = cell
        self.request = coal.DistanceRequest()
        self.result = coal.DistanceResult()

    # ---- the scene ---------------------------------------------------------------------------

    def _add_obstacle(self, name: str, size: list[float], T_world_obstacle: np.ndarray, kind: str) -> None:
        shape, r = _box(size)
        self.obstacles[name] = Obstacle(name, shape, np.asarray(T_world_obstacle, dtype=float), r, kind,
                                        np.asarray(size, dtype=float) / 2)
        self._version += 1

    def add_box(self, name: str, size: list[float], T_world_box: np.ndarray) -> None:
        """Add (or move) a scene obstacle, e.g. a placed panel."""
        existing = self.obstacles.get(name)
        if existing is not None and existing.kind != "scene":
            raise CollisionError(f"{name!r} is part of the cell description ({existing.kind}); scene names must differ")
        self._add_obstacle(name, size, T_world_box, "scene")

    def remove(self, name: str) -> None:
        existing = self.obstacles.get(name)
        if existing is None:
            raise CollisionError(f"no obstacle {name!r}; known: {sorted(self.obstacles)}")
        if existing.kind != "scene":
            raise CollisionError(f"{name!r} is part of the cell description and cannot be removed")
        del self.obstacles[name]
        self._version += 1

    def attach(self, panel: str, T_tool_panel: np.ndarray) -> None:
        """The gripper holds a panel of this type, at ``T_tool_panel``."""
        spec = self.cell.panel(panel)
        size = [spec.size[0], spec.size[1], spec.thickness]
        shape, r = _box(size)
        T = self.T_joint_tool @ np.asarray(T_tool_panel, dtype=float)
        self.attached = Body("panel", shape, self.tool_joint, T, r + float(np.linalg.norm(T[:3, 3])), _corners(size))
        self.attached_panel = panel
        self._version += 1

    def detach(self) -> None:
        self.attached, self.attached_panel = None, ""
        self._version += 1

    @property
    def bodies(self) -> list[Body]:
        extra = [self.gripper] + ([self.attached] if self.attached is not None else [])
        return self.robot_bodies + extra

    # ---- distances ---------------------------------------------------------------------------

    def _obstacle_arrays(self) -> None:
        """World AABBs of the obstacles (for the broad phase) and their coal transforms, cached."""
        obs = list(self.obstacles.values())
        lo, hi = [], []
        for o in obs:
            half = o.half
            extent = np.abs(o.T_world_obstacle[:3, :3]) @ half
            lo.append(o.T_world_obstacle[:3, 3] - extent)
            hi.append(o.T_world_obstacle[:3, 3] + extent)
        self._obs = obs
        self._obs_lo = np.array(lo).reshape(-1, 3)
        self._obs_hi = np.array(hi).reshape(-1, 3)
        self._obs_tf = [_transform(o.T_world_obstacle) for o in obs]
        self._obs_version = self._version
        self._functors = {}

    def proximities(self, q: np.ndarray, within: float, ignore: frozenset[str] = frozenset()) -> list[Proximity]:
        """Every body-obstacle pair closer than ``within`` [m] at ``q``, with ∂d/∂q.

        With ``full_every`` > 1 (the control loop), a pair farther than ``near`` is computed on
        every ``full_every``-th call only (the pairs take turns, so each call costs about the
        same); in between its distance is carried forward to first order (d + ∂d/∂q·Δq), exact
        to well under a millimetre over a few 4 ms cycles. Near pairs, and pairs new to the broad
        phase, are computed on every call.
        """
        q = np.asarray(q, dtype=float)
        if self._obs_version != self._version:
            self._obstacle_arrays()
            self._cache = None  # obstacle indices changed
        key = (within, ignore)
        self._calls += 1
        if self._cache is None or self._cache_key != key:
            self._cache, self._cache_key = {}, key
        pin.computeJointJacobians(self.model, self.data, q)
        self._joint_J: dict[int, np.ndarray] = {}  # this call's joint Jacobians, as the pairs ask for them
        self._body_tf: dict[int, coal.Transform3s] = {}  # and the bodies' placements, as coal takes them
        bodies = self.bodies
        T_world_bodies = [self.data.oMi[b.joint].homogeneous @ b.T_joint_body for b in bodies]
        centres = np.array([T[:3, 3] for T in T_world_bodies])
        radii = np.array([b.radius for b in bodies])
        # broad phase: each body's bounding sphere against each obstacle's world AABB
        below = self._obs_lo[None, :, :] - centres[:, None, :]
        above = centres[:, None, :] - self._obs_hi[None, :, :]
        gap = np.linalg.norm(np.maximum(np.maximum(below, above), 0.0), axis=2) - radii[:, None]
        cache: dict[tuple[int, int], tuple[list[Proximity], np.ndarray]] = {}
        out: list[Proximity] = []
        n_obs = len(self._obs)
        for i, k in zip(*np.nonzero(gap <= within), strict=True):
            ik = (int(i), int(k))
            if self._obs[k].name in ignore:
                continue
            old = self._cache.get(ik)
            # a far pair is computed on its turn only (the pairs' turns spread over full_every calls)
            turn = (ik[0] * n_obs + ik[1] + self._calls) % self.full_every == 0
            far = old is not None and (not old[0] or min(p.distance for p in old[0]) >= self.near[self._obs[k].kind])
            if far and not turn:
                assert old is not None
                rows, q_at = old
                dq = q - q_at
                out += [Proximity(p.body, p.obstacle, p.distance + float(p.gradient @ dq), p.gradient, p.p_body,
                                  p.p_obstacle) for p in rows]
                cache[ik] = old
                continue
            rows = self._pair_proximities(ik, bodies, T_world_bodies, within)
            cache[ik] = (rows, q.copy())
            out += rows
        self._cache = cache
        return out

    def _pair_proximities(self, ik: tuple[int, int], bodies: list[Body], T_world_bodies: list[np.ndarray],
                          within: float) -> list[Proximity]:
        """The distance rows of one body-obstacle pair (the nearest points, and a box body's corners)."""
        i, k = ik
        body, obs = bodies[i], self._obs[k]
        self.result.clear()
        tf = self._body_tf.get(i)
        if tf is None:
            tf = self._body_tf[i] = _transform(T_world_bodies[i])
        d = self._pair(body, obs)(tf, self._obs_tf[k], self.request, self.result)
        if d > within:
            return []
        p1 = self.result.getNearestPoint1()
        n = self.result.normal  # from the body towards the obstacle
        nn = float(np.sqrt(n @ n))
        if not nn > 0:
            return []
        J = self._joint_J.get(body.joint)
        if J is None:
            J = self._joint_J[body.joint] = pin.getJointJacobian(self.model, self.data, body.joint,
                                                                 pin.LOCAL_WORLD_ALIGNED)
        o = self.data.oMi[body.joint].translation
        # ḋ = −nᵀ (v_o + ω × r) = −nᵀ (J_v − [r]× J_ω) q̇: the witness point's own Jacobian
        gradient = -(n @ (J[:3] - skew(p1 - o) @ J[3:])) / nn
        out = [Proximity(body.name, obs.name, float(d), gradient, p1.copy(), self.result.getNearestPoint2().copy())]
        if body.corners is not None:
            # a big flat box facing a flat obstacle has its nearest point jump from corner to corner: a row
            # per corner, at any distance, brakes every corner in time, not just this cycle's nearest
            # (docs/design.md, Motion: "A row per corner")
            T_wb = T_world_bodies[i]
            pcs = body.corners @ T_wb[:3, :3].T + T_wb[:3, 3]
            dcs, ncs = _points_to_box(pcs, obs)
            apart = pcs - p1
            keep = np.flatnonzero((dcs <= within) & ((apart * apart).sum(axis=1) > 1e-12))
            if keep.size:
                n_k = ncs[keep]  # from the obstacle to each corner
                grads = n_k @ J[:3] + _cross(pcs[keep] - o, n_k) @ J[3:]
                for j, idx in enumerate(keep):
                    out.append(Proximity(f"{body.name}.corner{idx}", obs.name, float(dcs[idx]), grads[j], pcs[idx],
                                         pcs[idx] - dcs[idx] * n_k[j]))
        return out

    def _pair(self, body: Body, obs: Obstacle) -> coal.ComputeDistance:
        """coal's distance functor of a body-obstacle pair (cached: it keeps the pair's solver state)."""
        key = (id(body.shape), id(obs.shape))
        fn = self._functors.get(key)
        if fn is None:
            fn = self._functors[key] = coal.ComputeDistance(body.shape, obs.shape)
        return fn

    def clearance(self, q: np.ndarray, ignore: frozenset[str] = frozenset(), within: float = 5.0) -> Proximity | None:
        """The closest pair at ``q`` (None when nothing is within ``within``)."""
        near = self.proximities(q, within, ignore)
        return min(near, key=lambda p: p.distance) if near else None


