"""Jobs: which panels go where, and the plan of steps that does it.

A job is a list of :class:`schemas.JobPanel` (panel type, target nest, reference board). Its plan
is each panel's cycle (:data:`machine.CYCLE`: home, localize, ... retreat) and a last ``home``.
The ``skeleton`` job of the walking skeleton is kept: home → above the pick-up nest → home,
plain joint moves.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from typing import Any

import msgspec

import schemas
from services.common.cell import Cell, CellError
from services.common.settings.process import ProcessConfig
from services.process.machine import CYCLE, STEP_STATES


@dataclass(frozen=True)
class PlanStep:
    name: str  # a step state of the machine
    panel: int = -1  # index of the job's panel it works on; -1 for none
    joint_pose: str = ""  # a plain joint move to this named pose (the skeleton's steps)


class JobError(ValueError):
    """A job that cannot run in this cell (the text says why)."""


@dataclass
class Job:
    id: str
    name: str
    panels: list[schemas.JobPanel]
    plan: list[PlanStep]

    def spec(self) -> dict[str, Any]:
        return {"name": self.name, "panels": [msgspec.to_builtins(p) for p in self.panels],
                "plan": [[s.name, s.panel, s.joint_pose] for s in self.plan]}

    @classmethod
    def from_spec(cls, job_id: str, spec: dict[str, Any]) -> Job:
        panels = [msgspec.convert(p, schemas.JobPanel) for p in spec["panels"]]
        return cls(job_id, spec["name"], panels, [PlanStep(n, i, j) for n, i, j in spec["plan"]])

    @property
    def steps(self) -> list[str]:
        return [s.name for s in self.plan]

    @property
    def needs(self) -> tuple[str, ...]:
        """Services the job cannot run without."""
        return ("motion", "egm_gateway") if self.name == "skeleton" else ("motion", "egm_gateway", "vision", "ft")


SKELETON = [PlanStep("home", joint_pose="home"), PlanStep("approach", joint_pose="above_pickup"),
            PlanStep("home", joint_pose="home")]


def build(name: str, panels: list[schemas.JobPanel], config: ProcessConfig, cell: Cell) -> Job:
    """The job ``name`` (with ``panels``, or the configured ones), checked against the cell;
    :class:`JobError` if not."""
    name = name or config.job
    if name == "skeleton" and not panels:
        return Job(_new_id(name), name, [], list(SKELETON))
    if name not in ("assembly", "skeleton"):
        raise JobError(f"unknown job {name!r}; known: ['assembly', 'skeleton'] (or give panels)")
    name = "assembly"
    if not panels:
        try:
            panels = [schemas.JobPanel(panel=p[0], nest=p[1],
                                       reference=p[2] if len(p) > 2 else "") for p in config.panels]
        except IndexError:
            raise JobError(f"process.panels needs [panel, nest, reference] triples: {config.panels}") from None
    if not panels:
        raise JobError("a job needs at least one panel")
    boards_seen: set[str] = set()
    for i, jp in enumerate(panels):
        try:
            spec = cell.panel(jp.panel)
            nest = cell.nest(jp.nest)
        except CellError as exc:
            raise JobError(f"panel {i}: {exc}") from None
        if nest.kind != "assembly":
            raise JobError(f"panel {i}: nest {jp.nest!r} is a {nest.kind} nest, not an assembly nest")
        known = {b.name for b in nest.boards} | boards_seen
        if jp.reference and jp.reference not in known:
            raise JobError(f"panel {i}: reference {jp.reference!r} is neither a board of {jp.nest} nor of a panel "
                           f"placed before it; known: {sorted(known)}")
        boards_seen |= {b.name for b in spec.boards}
    plan = [PlanStep(step, i) for i in range(len(panels)) for step in CYCLE] + [PlanStep("home", len(panels) - 1)]
    assert all(s.name in STEP_STATES for s in plan)
    return Job(_new_id(name), name, list(panels), plan)


def _new_id(name: str) -> str:
    return f"{name}-{uuid.uuid4().hex[:8]}"
