"""The simulated controller's I/O signals and state, as its RWS server and the simulator share them.

Signals are named like on an IRC5: digital (DO, DI: 0 or 1) and analog (AO, AI: a float in the
signal's unit). An outside client (RWS) may write only writable signals, outputs by default; the
simulator drives inputs with :meth:`IoBoard.force`. Every method takes the board's lock, and the
``on_change`` hooks run after it is released, so a hook may read the board.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Literal

from services.common.cell import ToolSpec

log = logging.getLogger("sim_robot.io")

SignalKind = Literal["DO", "DI", "AO", "AI"]
SIGNAL_KINDS: tuple[str, ...] = ("DO", "DI", "AO", "AI")
# As RWS reports them (/rw/panel/ctrlstate, /rw/panel/opmode, /rw/rapid/execution).
CONTROLLER_STATES = ("init", "motoron", "motoroff", "guardstop", "emergencystop", "emergencystopreset", "sysfail")
OPERATION_MODES = ("AUTO", "MANR", "MANF")
RAPID_CYCLES = ("forever", "asis", "once", "oncedone")

ChangeHook = Callable[[str, float], None]


class UnknownSignal(KeyError):
    """No signal of that name is defined; carries the name and the names that exist."""

    def __init__(self, name: str, known: list[str]) -> None:
        super().__init__(name)
        self.name = name
        self.known = known

    def __str__(self) -> str:
        return f"no signal {self.name!r}; known: {self.known}"


class ReadOnlySignal(PermissionError):
    """An outside client tried to write a signal it may only read (an input)."""

    def __init__(self, name: str, kind: str) -> None:
        super().__init__(f"signal {name!r} is a {kind} and read-only from outside the controller")
        self.name = name
        self.kind = kind


@dataclass(frozen=True)
class Signal:
    """One signal as defined on the board (a snapshot: changing it changes nothing)."""

    name: str
    kind: SignalKind
    value: float  # 0 or 1 for digital signals; the signal's unit for analog ones
    writable: bool  # by outside clients (RWS); the simulator can always force
    network: str = "Local"  # where RWS finds it: /rw/iosystem/signals/<network>/<device>/<name>
    device: str = "DRV_1"

    @property
    def digital(self) -> bool:
        return self.kind in ("DO", "DI")


def _checked(signal: Signal, value: float) -> float:
    value = float(value)
    if signal.digital and value not in (0.0, 1.0):
        raise ValueError(f"digital signal {signal.name!r} takes 0 or 1, not {value}")
    if not math.isfinite(value):
        raise ValueError(f"signal {signal.name!r} takes a finite value, not {value}")
    return value


def _one_of(what: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ValueError(f"{what} {value!r} is not one of {list(allowed)}")
    return value


class IoBoard:
    """Signals by name plus the controller state RWS reports; thread-safe."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._signals: dict[str, Signal] = {}
        self._hooks: list[ChangeHook] = []
        # The simulated cell boots into its production state: motors on, the EGM program running, in auto.
        self._controller_state = "motoron"
        self._operation_mode = "AUTO"
        self._rapid_running = True
        self._rapid_cycle = "forever"

    @classmethod
    def for_cell(cls, tool: ToolSpec) -> IoBoard:
        """The gripper's signals: the vacuum DO (writable) and the pressure AIs [kPa of vacuum] (read-only)."""
        board = cls()
        board.define(tool.vacuum_output, "DO")
        for name in tool.pressure_inputs:
            board.define(name, "AI")
        return board

    # --- signals

    def define(
        self,
        name: str,
        kind: SignalKind,
        value: float = 0.0,
        writable: bool | None = None,
        network: str = "Local",
        device: str = "DRV_1",
    ) -> None:
        """Add a signal; ``writable`` defaults to True for outputs, False for inputs."""
        if kind not in SIGNAL_KINDS:
            raise ValueError(f"signal kind {kind!r} is not one of {list(SIGNAL_KINDS)}")
        if writable is None:
            writable = kind in ("DO", "AO")
        signal = Signal(name, kind, 0.0, writable, network, device)
        signal = replace(signal, value=_checked(signal, value))
        with self._lock:
            if name in self._signals:
                raise ValueError(f"signal {name!r} is already defined")
            self._signals[name] = signal

    def names(self) -> list[str]:
        with self._lock:
            return sorted(self._signals)

    def signal(self, name: str) -> Signal:
        """A snapshot of the signal (kind, value, where it lives); UnknownSignal if there is none."""
        with self._lock:
            return self._get(name)

    def get(self, name: str) -> float:
        return self.signal(name).value

    def set(self, name: str, value: float) -> None:
        """Write a signal as an outside client would: inputs (read-only signals) raise ReadOnlySignal."""
        self._write(name, value, outside=True)

    def force(self, name: str, value: float) -> None:
        """Drive any signal from inside the controller (the simulator setting its inputs)."""
        self._write(name, value, outside=False)

    def on_change(self, hook: ChangeHook) -> Callable[[], None]:
        """Call ``hook(name, value)`` after every change of a signal's value; returns the unsubscriber."""
        with self._lock:
            self._hooks.append(hook)

        def remove() -> None:
            with self._lock:
                if hook in self._hooks:
                    self._hooks.remove(hook)

        return remove

    def _get(self, name: str) -> Signal:
        try:
            return self._signals[name]
        except KeyError:
            raise UnknownSignal(name, sorted(self._signals)) from None

    def _write(self, name: str, value: float, outside: bool) -> None:
        with self._lock:
            signal = self._get(name)
            if outside and not signal.writable:
                raise ReadOnlySignal(name, signal.kind)
            value = _checked(signal, value)
            if value == signal.value:
                return
            self._signals[name] = replace(signal, value=value)
            hooks = list(self._hooks)
        for hook in hooks:
            try:
                hook(name, value)
            except Exception:  # a faulty observer must not fail the write that already happened
                log.exception("on_change hook %r failed for %s=%s", hook, name, value)

    # --- controller state

    @property
    def controller_state(self) -> str:
        """``init``, ``motoron``, ``motoroff``, ``guardstop``, ``emergencystop``,
        ``emergencystopreset``, ``sysfail``."""
        with self._lock:
            return self._controller_state

    @controller_state.setter
    def controller_state(self, state: str) -> None:
        with self._lock:
            self._controller_state = _one_of("controller state", state, CONTROLLER_STATES)

    @property
    def motors_on(self) -> bool:
        return self.controller_state == "motoron"

    @motors_on.setter
    def motors_on(self, on: bool) -> None:
        self.controller_state = "motoron" if on else "motoroff"

    @property
    def operation_mode(self) -> str:
        """``AUTO``, ``MANR`` (manual reduced speed) or ``MANF`` (manual full speed)."""
        with self._lock:
            return self._operation_mode

    @operation_mode.setter
    def operation_mode(self, mode: str) -> None:
        with self._lock:
            self._operation_mode = _one_of("operation mode", mode, OPERATION_MODES)

    @property
    def rapid_running(self) -> bool:
        with self._lock:
            return self._rapid_running

    @rapid_running.setter
    def rapid_running(self, running: bool) -> None:
        with self._lock:
            self._rapid_running = bool(running)

    @property
    def rapid_cycle(self) -> str:
        """The RAPID run mode RWS reports with the execution state: ``forever``, ``asis``, ``once``, ``oncedone``."""
        with self._lock:
            return self._rapid_cycle

    @rapid_cycle.setter
    def rapid_cycle(self, cycle: str) -> None:
        with self._lock:
            self._rapid_cycle = _one_of("RAPID cycle", cycle, RAPID_CYCLES)
