"""The safe controller: one QP per robot state (seed §3.1, eq. 1–2), the same for the loop and the planner.

:class:`SafeController` holds the robot model, the collision model and the tuned limits and
barriers; :meth:`SafeController.context` evaluates the robot at a configuration (Jacobian,
distances, manipulability) and :meth:`SafeController.solve` returns the joint velocity that best
does a task without crossing a constraint. No I/O; one instance per thread.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from services.common.cell import Cell
from services.common.settings.motion import MotionConfig
from services.motion.collision import CollisionModel
from services.motion.control import (
    AccelerationLimit,
    CollisionBarrier,
    Context,
    DampingTask,
    JointPositionBarrier,
    JointVelocityTask,
    ManipulabilityBarrier,
    QpError,
    Solution,
    TwistTask,
    VelocityLimit,
    build,
)
from services.motion.control.barriers import Clearance
from services.motion.control.problem import Problem, Solver, Task

WRIST_JOINT = 6  # manipulability is taken at joint 6's origin: where the frame is does not move a singularity
# The commands' acceleration bound, a share of the drives' limits: the servo needs the rest to correct
# its lag (docs/design.md, Motion: "Commands within 0.9 of the drives' acceleration")
COMMAND_ACCELERATION_SHARE = 0.9


@dataclass
class Step:
    """What one cycle of the controller decided."""

    dq: np.ndarray  # joint velocity command [rad/s]
    alpha: float  # min(α_r, α_p): 1 when the task went through unhindered
    binding: str  # the constraint that binds most
    clearance: float  # the closest pair's distance [m] (inf when none within range)
    clearance_pair: str
    slack: float = 0.0  # how far the barriers were not met (the robot came in faster than it can brake)


class SafeController:
    """Tasks, limits and barriers tuned for the cell; solve one cycle at a time."""

    def __init__(self, cell: Cell, config: MotionConfig, dt: float, acceleration_scale: float = 1.0,
                 distance_full_every: int = 1) -> None:
        self.cell = cell
        self.config = config
        self.dt = dt
        kin = cell.kinematics
        self.model = kin.model
        self.data = self.model.createData()
        self.tool_frame = self.model.getFrameId("tool")
        self.collision = CollisionModel(cell)
        self.v_max = np.asarray(kin.v_max, dtype=float)
        self.a_max = cell.acceleration_limits * COMMAND_ACCELERATION_SHARE * acceleration_scale  # [rad/s²]
        self.q_lower, self.q_upper = kin.q_lower, kin.q_upper
        self.clearances = {
            "cell": Clearance(config.influence_distance, config.security_distance),
            "nest": Clearance(config.nest_influence_distance, config.nest_security_distance),
            "scene": Clearance(config.nest_influence_distance, config.nest_security_distance),
        }
        self.collision.full_every = distance_full_every
        # a pair is computed afresh every cycle from a little outside its barrier's influence on
        self.collision.near = {kind: c.influence + 0.1 for kind, c in self.clearances.items()}
        self.range_within = max(config.barrier_reach, *(c.influence for c in self.clearances.values()))
        self.joint_barrier = JointPositionBarrier(self.q_lower, self.q_upper, self.a_max, config.joint_barrier_gain,
                                                  config.joint_margin)
        self.accel = AccelerationLimit(self.a_max)
        self.manip = ManipulabilityBarrier(config.manipulability_min, config.manipulability_gain)
        self.damping = DampingTask(config.damping)
        self.solver = Solver()
        self.last_problem: Problem | None = None

    # ---- evaluation --------------------------------------------------------------------------

    def context(self, q: np.ndarray, dq_prev: np.ndarray, ignore: frozenset[str] = frozenset(),
                dt: float | None = None) -> Context:
        q = np.asarray(q, dtype=float)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        J_tool = pin.getFrameJacobian(self.model, self.data, self.tool_frame, pin.LOCAL_WORLD_ALIGNED).copy()
        T_world_tool = self.data.oMf[self.tool_frame].homogeneous.copy()
        # far from a singularity the barrier cannot bind: skip its gradient (six Jacobians)
        w = self._w(q)
        grad = np.zeros(6)
        if w < 4.0 * self.config.manipulability_min:
            w, grad = self.manipulability(q)
        near = self.collision.proximities(q, self.range_within, ignore)
        return Context(q=q, dq_prev=np.asarray(dq_prev, dtype=float), dt=self.dt if dt is None else dt, J_tool=J_tool,
                       T_world_tool=T_world_tool, proximities=near, manipulability=w, manipulability_gradient=grad)

    def manipulability(self, q: np.ndarray, h: float = 1e-6) -> tuple[float, np.ndarray]:
        """w(q) = |det J_wrist| and ∂w/∂q (forward differences; six Jacobians cost ~30 µs)."""
        w = self._w(q)
        grad = np.empty(6)
        for k in range(6):
            qk = q.copy()
            qk[k] += h
            grad[k] = (self._w(qk) - w) / h
        return w, grad

    def _w(self, q: np.ndarray) -> float:
        J = pin.computeJointJacobian(self.model, self.data, q, WRIST_JOINT)
        return float(abs(np.linalg.det(J)))

    # ---- one cycle ---------------------------------------------------------------------------

    def problem(self, ctx: Context, task: TwistTask | JointVelocityTask, speed_scale: float = 1.0,
                escape: bool = True) -> Problem:
        """The QP of this cycle (built, not solved: a test can inspect it). ``escape``: inside a buffer, ask
        to move out; else only not to come closer."""
        collision = CollisionBarrier(self.clearances, self.config.approach_speed,
                                     {n: o.kind for n, o in self.collision.obstacles.items()},
                                     self.config.approach_deceleration, self.config.barrier_reach, a_max=self.a_max,
                                     **({} if escape else {"escape_speed": 0.0}))
        equalities = [JointVelocityTask.equality()] if isinstance(task, JointVelocityTask) else []
        # damping and the singularity barrier are for tool tasks: a joint task passes a singular
        # configuration without any velocity spike
        tasks: list[Task] = [task] if isinstance(task, JointVelocityTask) else [task, self.damping]
        return build(ctx, tasks,
                     [self.joint_barrier, VelocityLimit(self.v_max * speed_scale), self.accel],
                     [collision, self.manip] if isinstance(task, TwistTask) else [collision], equalities)

    def solve(self, ctx: Context, task: TwistTask | JointVelocityTask, speed_scale: float = 1.0,
              escape: bool = True) -> Step:
        """The joint velocity of this cycle. Raises QpError when the QP has no solution."""
        problem = self.problem(ctx, task, speed_scale, escape)
        self.last_problem = problem
        sol: Solution = self.solver.solve(problem)
        dq = sol.dq
        if not np.all(np.isfinite(dq)):
            raise QpError("non-finite solution", problem)
        closest = min(ctx.proximities, key=lambda p: p.distance, default=None)
        return Step(dq=dq.copy(), alpha=min(sol.alpha_r, sol.alpha_p), binding=sol.binding,
                    clearance=closest.distance if closest else float("inf"),
                    clearance_pair=closest.pair if closest else "", slack=sol.slack)

    def stop_step(self, dq_prev: np.ndarray, dt: float | None = None) -> np.ndarray:
        """The fallback when the QP fails: decelerate each joint within its acceleration limit."""
        step = self.a_max * (self.dt if dt is None else dt)
        return np.sign(dq_prev) * np.maximum(np.abs(dq_prev) - step, 0.0)
