"""The process state machine of ARCHITECTURE §5, declared as one table and validated when imported.

:data:`TRANSITIONS` is the whole machine: ``(source states, trigger, target)`` rows, where a
trigger is an operator command (:class:`schemas.ProcessCommandKind`) or an event the process
raises itself (a step done, a fault, the service restarted). Two targets are resolved from the
job rather than named: ``NEXT`` (the job's next step; the assembly cycle is :data:`CYCLE`) and
``RESUMED`` (the step that was interrupted). :data:`PACKML` maps every state to its PackML name.

Why a table and not python-statemachine: the machine is data the docs generator, the tests and
the refusal messages iterate directly; a restart has to come back in an arbitrary stored state
(a table lookup, not a library's start-value protocol); and it costs no dependency.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from schemas import ProcessCommandKind as Cmd

# ---- states --------------------------------------------------------------------------------------

IDLE, HELD, TELEOP, REWINDING, FAULT, STOPPED, COMPLETE = ("idle", "held", "teleop", "rewinding", "fault", "stopped",
                                                          "complete")

#: One panel's cycle, in order (the last ``retreat`` leads to ``home``, then the next panel's ``localize``).
CYCLE: tuple[str, ...] = ("home", "localize", "approach", "contact", "grip", "lift", "transport", "pre_place", "place",
                          "release", "retreat")
STEP_STATES: frozenset[str] = frozenset(CYCLE)  # the states that run a step (services/process/steps.py: STEP_FUNCTIONS)

STATES: tuple[str, ...] = (IDLE, *CYCLE, HELD, TELEOP, REWINDING, FAULT, STOPPED, COMPLETE)

# ---- events the process raises itself ------------------------------------------------------------

DONE = "done"  # a step finished and the job has another
FINISHED = "finished"  # the job's last step finished
STEPPED = "stepped"  # a step finished in step mode
FAULTED = "fault"  # a fault: protective stop, service lost, panel not found, grip failure, deadline, ...
ARRIVED = "arrived"  # rewind reached the recorded start pose
RESTARTED = "restarted"  # the process service came back after it stopped (or was killed) mid-job

EVENTS: tuple[str, ...] = (DONE, FINISHED, STEPPED, FAULTED, ARRIVED, RESTARTED)
COMMANDS: tuple[str, ...] = tuple(c.value for c in Cmd)

# ---- targets resolved from the job ---------------------------------------------------------------

NEXT = "<next step>"
RESUMED = "<interrupted step>"


@dataclass(frozen=True)
class Transition:
    sources: tuple[str, ...]
    trigger: str
    target: str
    note: str = ""


def _t(sources: str | Iterable[str], trigger: str | Cmd, target: str, note: str = "") -> Transition:
    src = (sources,) if isinstance(sources, str) else tuple(sources)
    return Transition(src, trigger.value if isinstance(trigger, Cmd) else trigger, target, note)


_IN_STEP = CYCLE  # every step state shares the same rows

TRANSITIONS: tuple[Transition, ...] = (
    _t((IDLE, STOPPED, COMPLETE), Cmd.START, "home", "a new job, autonomous"),
    _t((IDLE, STOPPED, COMPLETE), Cmd.STEP, "home", "a new job, one step then held"),
    _t((STOPPED, COMPLETE), Cmd.RESET, IDLE),
    _t(_IN_STEP, DONE, NEXT, "the job's next step"),
    _t(_IN_STEP, FINISHED, COMPLETE, "the job's last step is done"),
    _t(_IN_STEP, STEPPED, HELD, "step mode: held after each step"),
    _t(_IN_STEP, Cmd.PAUSE, HELD, "motion halts; the step is remembered"),
    _t(_IN_STEP, Cmd.TELEOP, TELEOP, "motion jogs; the operator drives"),
    _t(_IN_STEP, Cmd.ABORT, STOPPED, "motion halts; the job ends"),
    _t(_IN_STEP, FAULTED, FAULT, "motion halts; step, pose and reason kept"),
    _t(_IN_STEP, RESTARTED, HELD, "the service came back mid-step"),
    _t(HELD, Cmd.RESUME, RESUMED, "re-plans the step from the current pose"),
    _t(HELD, Cmd.STEP, RESUMED, "re-plans the step, then held"),
    _t(HELD, Cmd.REWIND, REWINDING, "to the start pose of this step, or of the previous one"),
    _t(HELD, Cmd.TELEOP, TELEOP),
    _t(HELD, Cmd.ABORT, STOPPED),
    _t(REWINDING, ARRIVED, HELD, "at the step's start pose"),
    _t(REWINDING, Cmd.PAUSE, HELD),
    _t(REWINDING, Cmd.TELEOP, TELEOP),
    _t(REWINDING, Cmd.ABORT, STOPPED),
    _t(REWINDING, FAULTED, FAULT),
    _t(REWINDING, RESTARTED, HELD),
    _t(TELEOP, Cmd.RESUME, RESUMED, "back to automatic: re-plans the step from where the operator left the robot"),
    _t(TELEOP, Cmd.PAUSE, HELD, "back to automatic, held"),
    _t(TELEOP, Cmd.ABORT, STOPPED),
    _t(TELEOP, FAULTED, FAULT),
    _t(TELEOP, RESTARTED, HELD),
    _t(FAULT, Cmd.CLEAR, HELD, "the fault is acknowledged; step and pose kept"),
    _t(FAULT, Cmd.TELEOP, TELEOP, "drive the robot out of the fault"),
    _t(FAULT, Cmd.ABORT, STOPPED),
)

#: The same states in PackML terms (ISA-TR88.00.02). Teleop is Suspended: the job waits on the operator.
PACKML: dict[str, str] = {
    IDLE: "Idle",
    **{s: "Execute" for s in CYCLE},
    HELD: "Held",
    TELEOP: "Suspended",
    REWINDING: "Execute",
    FAULT: "Aborted",
    STOPPED: "Stopped",
    COMPLETE: "Complete",
}


class MachineError(ValueError):
    """The declared machine is inconsistent (raised at import, naming what is wrong)."""


class Refused(Exception):
    """A trigger that is not allowed in the current state (the text names the state and what is allowed)."""


def _table(rows: tuple[Transition, ...]) -> dict[tuple[str, str], str]:
    table: dict[tuple[str, str], str] = {}
    for row in rows:
        for src in row.sources:
            if (src, row.trigger) in table:
                raise MachineError(f"({src}, {row.trigger}) is declared twice")
            table[(src, row.trigger)] = row.target
    return table


TABLE: dict[tuple[str, str], str] = _table(TRANSITIONS)


def successors(state: str, target: str) -> set[str]:
    """The states ``target`` (possibly NEXT or RESUMED) can stand for, from ``state``."""
    if target == NEXT:
        return {CYCLE[(CYCLE.index(state) + 1) % len(CYCLE)]}
    if target == RESUMED:
        return set(STEP_STATES)
    return {target}


def validate(table: dict[tuple[str, str], str] = TABLE, packml: dict[str, str] = PACKML) -> None:
    """Raise :class:`MachineError` unless every state is known, named in PackML, reachable and has a way out."""
    known = set(STATES)
    triggers = set(COMMANDS) | set(EVENTS)
    for (src, trig), dst in table.items():
        if src not in known:
            raise MachineError(f"unknown source state {src!r} (trigger {trig})")
        if trig not in triggers:
            raise MachineError(f"unknown trigger {trig!r} from {src}")
        if dst not in known and dst not in (NEXT, RESUMED):
            raise MachineError(f"unknown target {dst!r} of ({src}, {trig})")
        if dst == NEXT and src not in STEP_STATES:
            raise MachineError(f"NEXT from {src}, which is not a step")
    if set(packml) != known:
        raise MachineError(f"PackML table: missing {sorted(known - set(packml))}, extra {sorted(set(packml) - known)}")
    reached, frontier = {IDLE}, [IDLE]
    while frontier:
        here = frontier.pop()
        for (src, _), dst in table.items():
            if src == here:
                for nxt in successors(src, dst) - reached:
                    reached.add(nxt)
                    frontier.append(nxt)
    if unreachable := known - reached:
        raise MachineError(f"unreachable from {IDLE}: {sorted(unreachable)}")
    if stuck := {s for s in known if not any(src == s for src, _ in table)}:
        raise MachineError(f"no way out of {sorted(stuck)}")
    for step in STEP_STATES:  # a running step can always be paused, aborted and faulted
        for trig in (Cmd.PAUSE.value, Cmd.ABORT.value, FAULTED):
            if (step, trig) not in table:
                raise MachineError(f"step {step} has no {trig} transition")


validate()


def allowed(state: str) -> list[str]:
    """The commands legal in ``state``, sorted."""
    return sorted(t for (s, t) in TABLE if s == state and t in COMMANDS)


def target(state: str, trigger: str) -> str:
    """The target of ``trigger`` in ``state`` (possibly NEXT or RESUMED); :class:`Refused` if none."""
    dst = TABLE.get((state, trigger))
    if dst is None:
        if trigger in COMMANDS:
            raise Refused(f"'{trigger}' is not allowed in '{state}'; allowed: {allowed(state)}")
        raise Refused(f"event '{trigger}' does not apply in '{state}'")
    return dst
