"""Contact, vacuum, panel flexibility and the F/T sensor's wrench of the simulated cell.

A lumped model, stepped with the controller's 4 ms tick, chosen over pybullet's contact solver
because every figure it produces follows from a named parameter (cup stiffness, mode frequency
and damping, vacuum level) and it is deterministic and cheap:

- **Suction cups** are springs along the panel normal: a cup lip at signed distance ``d`` below
  the panel's top face pushes with ``k·δ + c·δ̇`` (δ = −d, only where the lip is over the panel),
  and bottoms out stiffly after its travel. So contact force builds over millimetres.
- **Vacuum**: with ``Vacuum_enable`` on, each cup pair's vacuum rises (first order, τ) when both
  its cups are sealed (compressed at least ``seal_compression``) or the panel is held, and falls
  otherwise. All three pairs above the grip threshold attach the panel; vacuum off below the
  release threshold lets it go, to rest on the nest or the floor below it. Injected faults (a leak
  per pair that lowers the level the pump reaches, a pair lost at once) make a held panel fall
  when the pairs' mean vacuum drops below ``hold_kpa``: the accident the process's watch prevents.
- **Flexible mode**: a held panel has one modal coordinate ``u`` (edge deflection along its
  normal [m]) with ``ü + 2ζω u̇ + ω² u = −a_n``, ``a_n`` the tool's acceleration along the panel
  normal: a compliant joint inside the panel. Its modal mass ``m_eff`` pushes on the gripper with
  ``k u + c u̇`` acting at ``mode_lever`` from the panel centre, so the sensor's force and torque
  see the swing.
- **Placing**: a held panel pressed onto a nest compresses the cups in series: the force is the
  cups' total stiffness times the penetration of the panel's underside below the nest's top.
- **The F/T sensor** (frame ``ft_sensor`` on the flange) measures gravity and inertia of the
  gripper and the held panel, the modal force and the contact forces, in its own frame; bias
  and noise are added by the sensor model (``sample_wrench``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from services.common.cell import CellDescription, NestSpec, PanelSpec
from services.common.frames import inverse

G_WORLD = np.array([0.0, 0.0, -9.81])
K_BOTTOMED = 2.0e6  # [N/m] stiffness of a cup past its travel (the gripper's frame)


@dataclass
class Panel:
    """One panel in the cell and what it is doing."""

    pid: str
    spec: PanelSpec
    T_world_panel: np.ndarray
    held: bool = False
    T_tool_panel: np.ndarray | None = None
    on: str = ""  # nest it rests on ("" while held; "floor" when dropped)
    u: float = 0.0  # modal edge deflection [m]
    u_dot: float = 0.0
    penetration: float = 0.0  # of a held panel's underside into a nest [m]
    cup_delta: np.ndarray = field(default_factory=lambda: np.zeros(0))  # previous cup compressions [m]


@dataclass
class VacuumParams:
    level_kpa: float = 60.0
    tau_s: float = 0.15
    seal_compression: float = 0.002  # [m]
    grip_threshold_kpa: float = 45.0
    release_threshold_kpa: float = 10.0
    hold_kpa: float = 20.0  # a held panel falls off the cups when their pairs' mean vacuum is below this


def _in_extent(p_local: np.ndarray, size: list[float], margin: float = 0.0) -> bool:
    return abs(p_local[0]) <= size[0] / 2 + margin and abs(p_local[1]) <= size[1] / 2 + margin


class ContactModel:
    """Steps cups, vacuum, panel mode and contact; gives the true wrench on the F/T sensor."""

    def __init__(self, description: CellDescription, nests: dict[str, np.ndarray], vacuum: VacuumParams) -> None:
        tool = description.tool
        self.cups = np.array([c.xyz for c in tool.cups], dtype=float).reshape(-1, 3)  # in the tool frame
        self.k_cup = np.array([c.stiffness for c in tool.cups], dtype=float)
        self.travel = np.array([c.travel for c in tool.cups], dtype=float)
        self.c_cup = 2.0 * 0.7 * np.sqrt(self.k_cup * 5.0)  # well damped about a few kg each [N s/m]
        self.pairs = [(i, i + 1) for i in range(0, len(self.cups) - 1, 2)]
        self.gripper_mass = tool.mass
        self.com_in_ft = np.asarray(tool.com_in_ft, dtype=float)
        self.T_tool_ft = inverse(tool.T_flange_tool.matrix()) @ tool.T_flange_ft.matrix()
        self.nest_specs: dict[str, NestSpec] = {n.name: n for n in description.nests}
        self.T_world_nest = nests
        self.vacuum = vacuum
        self.pressure = np.zeros(len(self.pairs))  # [kPa] of vacuum per cup pair
        # injected faults per pair: a leak [kPa/s] lowers the level the pump reaches by what it has leaked so
        # far; a lost pair (a cup torn off, a hose cut) reaches nothing
        self.leak = np.zeros(len(self.pairs))
        self.leaked = np.zeros(len(self.pairs))  # [kPa]
        self.lost = np.zeros(len(self.pairs), dtype=bool)
        self.panels: list[Panel] = []
        self.contact_force = np.zeros(3)  # on the gripper, world frame [N]
        self.contact_torque_at_ft = np.zeros(3)
        self.events: list[str] = []
        self._p_hist: list[np.ndarray] = []
        self.a_tool = np.zeros(3)
        self.wrench_world = np.zeros(6)

    # ---- panels -----------------------------------------------------------------------------------

    def add_panel(self, panel: Panel) -> None:
        panel.cup_delta = np.zeros(len(self.cups))
        self.panels.append(panel)

    @property
    def held(self) -> Panel | None:
        return next((p for p in self.panels if p.held), None)

    def panel_pose(self, panel: Panel, T_world_tool: np.ndarray, raw: bool = False) -> np.ndarray:
        """True pose of a panel: a held one follows the tool, stopped by a nest it presses on
        (``raw``: where the tool would put it, penetration included)."""
        if not panel.held or panel.T_tool_panel is None:
            return panel.T_world_panel
        T = T_world_tool @ panel.T_tool_panel
        if not raw and panel.penetration > 0:
            T = T.copy()
            T[2, 3] += panel.penetration
        return T

    # ---- one tick ---------------------------------------------------------------------------------

    def step(self, T_world_tool: np.ndarray, vacuum_on: bool, dt: float) -> None:
        self._track_acceleration(T_world_tool[:3, 3], dt)
        forces: list[tuple[np.ndarray, np.ndarray]] = []  # (point in world, force on gripper in world)
        sealed = np.zeros(len(self.cups), dtype=bool)
        held = self.held
        if held is None:
            for panel in self.panels:
                f_cups, seal = self._cup_contact(panel, T_world_tool, dt)
                forces += f_cups
                sealed |= seal
        else:
            forces += self._placing_contact(held, T_world_tool, dt)
            self._step_mode(held, T_world_tool, dt)
        self._step_vacuum(vacuum_on, sealed, held is not None, dt)
        self._grip_or_release(T_world_tool, vacuum_on)
        self._sum_wrench(T_world_tool, forces)

    def _track_acceleration(self, p: np.ndarray, dt: float) -> None:
        self._p_hist = (self._p_hist + [p.copy()])[-3:]
        if len(self._p_hist) == 3:
            self.a_tool = (self._p_hist[2] - 2 * self._p_hist[1] + self._p_hist[0]) / dt**2

    def _cup_depths(self, panel: Panel, T_world_tool: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each cup lip's compression against a panel lying free [m], the lips in world, the panel normal."""
        T = panel.T_world_panel
        n = T[:3, 2]
        p_top = T[:3, 3] + n * panel.spec.thickness / 2
        lips = (T_world_tool[:3, :3] @ self.cups.T).T + T_world_tool[:3, 3]
        T_panel_world = inverse(T)
        delta = np.zeros(len(self.cups))
        for i, c in enumerate(lips):
            local = T_panel_world[:3, :3] @ c + T_panel_world[:3, 3]
            depth = -float(n @ (c - p_top))
            if depth > 0 and _in_extent(local, panel.spec.size) and depth < 0.1:
                delta[i] = depth
        return delta, lips, n

    def _cup_contact(self, panel: Panel, T_world_tool: np.ndarray, dt: float):
        delta, lips, n = self._cup_depths(panel, T_world_tool)
        delta_dot = (delta - panel.cup_delta) / dt
        panel.cup_delta = delta
        forces = []
        for i in (int(j) for j in np.flatnonzero(delta > 0)):
            f = self.k_cup[i] * delta[i] + self.c_cup[i] * delta_dot[i] \
                + K_BOTTOMED * max(0.0, delta[i] - self.travel[i])
            forces.append((lips[i], n * max(0.0, f)))
        return forces, delta >= self.vacuum.seal_compression

    def _placing_contact(self, panel: Panel, T_world_tool: np.ndarray, dt: float):
        """A held panel pressed onto a nest: the cups compress in series."""
        T = self.panel_pose(panel, T_world_tool, raw=True)
        sx, sy = panel.spec.size[0] / 2, panel.spec.size[1] / 2
        bottom = [T @ np.array([x, y, -panel.spec.thickness / 2, 1.0]) for x in (-sx, sx) for y in (-sy, sy)]
        bottom.append(T @ np.array([0.0, 0.0, -panel.spec.thickness / 2, 1.0]))
        best, where, n_best = 0.0, np.zeros(3), np.zeros(3)
        for name, Tn in self.T_world_nest.items():
            n = Tn[:3, 2]
            Tnw = inverse(Tn)
            for b in bottom:
                local = Tnw[:3, :3] @ b[:3] + Tnw[:3, 3]
                pen = -float(local[2])
                if pen > best and _in_extent(local, self.nest_specs[name].size):
                    best, where, n_best = pen, b[:3], n
        previous, panel.penetration = panel.penetration, best
        if best <= 0.0:
            panel.penetration = 0.0
            return []
        k_total, c_total = float(self.k_cup.sum()), float(self.c_cup.sum())
        f = k_total * best + c_total * (best - previous) / dt
        return [(where, n_best * max(0.0, f))]

    def _step_mode(self, panel: Panel, T_world_tool: np.ndarray, dt: float) -> None:
        """ü + 2ζω u̇ + ω² u = −a_n (semi-implicit Euler; ωdt ≈ 0.06 at 4 ms)."""
        w = 2 * np.pi * panel.spec.mode_hz
        n = self.panel_pose(panel, T_world_tool)[:3, 2]
        u_ddot = -2 * panel.spec.mode_damping * w * panel.u_dot - w * w * panel.u - float(n @ self.a_tool)
        panel.u_dot += u_ddot * dt
        panel.u += panel.u_dot * dt

    def leak_problem(self, leak: list[float], lost: list[int]) -> str:
        """Why these vacuum faults (see :class:`schemas.SimFault`) cannot be injected; '' when they can."""
        n = len(self.pairs)
        if leak and (len(leak) != n or not all(np.isfinite(v) and v >= 0 for v in leak)):
            return f"vacuum_leak takes {n} finite leaks >= 0 [kPa/s], one per cup pair"
        bad = [j for j in lost if not 0 <= j < n]
        return f"vacuum_lost: no cup pair {bad[0]}; cup pairs are 0..{n - 1}" if bad else ""

    def set_leak(self, leak: list[float], lost: list[int]) -> None:
        """Inject vacuum faults: a leak of 0 mends its pair, lost pairs lose it all (ValueError: see leak_problem)."""
        problem = self.leak_problem(leak, lost)
        if problem:
            raise ValueError(problem)
        if leak:
            self.leak = np.asarray(leak, dtype=float)
            mended = self.leak == 0
            self.leaked[mended], self.lost[mended] = 0.0, False
        self.lost[list(lost)] = True

    def faults(self) -> list[float]:
        return [-1.0 if lost else float(v) for v, lost in zip(self.leak, self.lost, strict=True)]

    def _step_vacuum(self, vacuum_on: bool, sealed: np.ndarray, holding: bool, dt: float) -> None:
        alpha = min(1.0, dt / self.vacuum.tau_s)
        self.leaked += self.leak * dt
        for j, (a, b) in enumerate(self.pairs):
            level = 0.0 if self.lost[j] else max(0.0, self.vacuum.level_kpa - self.leaked[j])
            target = level if vacuum_on and (holding or (sealed[a] and sealed[b])) else 0.0
            self.pressure[j] += alpha * (target - self.pressure[j])

    def _grip_or_release(self, T_world_tool: np.ndarray, vacuum_on: bool) -> None:
        held = self.held
        if held is None and vacuum_on and np.all(self.pressure >= self.vacuum.grip_threshold_kpa):
            touching = [p for p in self.panels if np.all(p.cup_delta >= self.vacuum.seal_compression)]
            if touching:
                panel = touching[0]
                panel.held, panel.on = True, ""
                panel.T_tool_panel = inverse(T_world_tool) @ panel.T_world_panel
                panel.u = panel.u_dot = 0.0
                self.events.append(f"{panel.pid} gripped")
        elif held is not None and (np.max(self.pressure) < self.vacuum.release_threshold_kpa
                                   or np.mean(self.pressure) < self.vacuum.hold_kpa):
            self._release(held, T_world_tool)

    def _release(self, panel: Panel, T_world_tool: np.ndarray) -> None:
        T = self.panel_pose(panel, T_world_tool)
        panel.held, panel.T_tool_panel, panel.u, panel.u_dot = False, None, 0.0, 0.0
        for name, Tn in self.T_world_nest.items():
            local = inverse(Tn) @ T
            bottom = local[2, 3] - panel.spec.thickness / 2
            if _in_extent(local[:3, 3], self.nest_specs[name].size) and -0.01 <= bottom <= 0.01:
                local[2, 3] = panel.spec.thickness / 2  # rests on the nest's top
                panel.T_world_panel, panel.on = Tn @ local, name
                # the cups are as compressed as they were while holding: no jump for their damping to see
                panel.cup_delta = self._cup_depths(panel, T_world_tool)[0]
                self.events.append(f"{panel.pid} released on {name}")
                return
        T = T.copy()
        T[2, 3] = panel.spec.thickness / 2
        panel.T_world_panel, panel.on = T, "floor"
        self.events.append(f"{panel.pid} dropped")

    def _sum_wrench(self, T_world_tool: np.ndarray, forces: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """Total force [N] and torque about the sensor origin [N m] on the sensor, world frame."""
        T_world_ft = T_world_tool @ self.T_tool_ft
        o = T_world_ft[:3, 3]
        R = T_world_ft[:3, :3]
        F = np.zeros(3)
        tau = np.zeros(3)

        def add(point: np.ndarray, force: np.ndarray) -> None:
            nonlocal F, tau
            F = F + force
            tau = tau + np.cross(point - o, force)

        add(o + R @ self.com_in_ft, self.gripper_mass * (G_WORLD - self.a_tool))
        contact = np.zeros(3)
        for point, force in forces:
            add(point, force)
            contact += force
        held = self.held
        if held is not None:
            # the panel's rigid load, and its mode: F = m (g − a) + n (k u + c u̇ + m_eff a_n)
            T = self.panel_pose(held, T_world_tool)
            n = T[:3, 2]
            m_eff = held.spec.mode_mass_fraction * held.spec.mass
            w = 2 * np.pi * held.spec.mode_hz
            k, c = m_eff * w * w, 2 * held.spec.mode_damping * w * m_eff
            add(T[:3, 3], held.spec.mass * (G_WORLD - self.a_tool))
            add(T[:3, 3] + T[:3, 1] * held.spec.mode_lever,
                n * (k * held.u + c * held.u_dot + m_eff * float(n @ self.a_tool)))
        self.contact_force = contact
        self.wrench_world = np.concatenate([F, tau])

    def wrench_in_sensor(self, T_world_tool: np.ndarray) -> np.ndarray:
        """The true wrench [Fx Fy Fz Tx Ty Tz] in the sensor frame (what the sensor's body feels)."""
        R = (T_world_tool @ self.T_tool_ft)[:3, :3]
        return np.concatenate([R.T @ self.wrench_world[:3], R.T @ self.wrench_world[3:]])
