"""The simulated Net F/T box in a child process of the simulator: it streams whatever the tick loop does.

A real box samples and streams on hardware of its own; a thread of the simulator shares its interpreter
with the tick loop, and a tick that holds the GIL (contact, clearance queries) stopped the stream for
14–25 ms, past ft's 20 ms staleness guard, in 3 of 5 real-time jobs. Here the tick loop only writes the
true sensor-frame wrench into shared memory each tick; the child adds the sensor's bias and noise and
serves RDT (:class:`services.sim_robot.rdt.RdtServer`) at its own rate.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
from typing import Any

import numpy as np

from services.common import logs
from services.common.config import CellConfig
from services.common.realtime import fifo_this_thread
from services.common.service import name_process
from services.sim_robot.camera_process import stop_child

log = logging.getLogger("sim_robot.ft_box")
_CTX = mp.get_context("spawn")  # never fork a process that runs Zenoh's threads
STATS = ("requests", "malformed", "records_sent", "missed", "max_gap_us")
START_TIMEOUT_S = 20.0  # the child binds its socket within this [s]


class FtBoxProcess:
    """The parent's handle: the box's port, the true wrench to write each tick, its counters, stop."""

    def __init__(self, config: CellConfig, host: str, port: int, fifo_priority: int = 0) -> None:
        # the true wrench in the sensor frame, written each tick, behind a sequence count (no lock: a tick loop
        # preempted while holding one would stop the stream, a priority inversion)
        self._wrench: Any = _CTX.RawArray("d", 7)
        self._stats: Any = _CTX.Array("q", len(STATS))
        self._stop = _CTX.Event()
        ready_recv, ready_send = _CTX.Pipe(duplex=False)
        self._proc = _CTX.Process(target=_run, name="sim-ft-box", daemon=True,
                                  args=(config, host, port, fifo_priority, self._wrench, self._stats, self._stop,
                                        ready_send))
        self._proc.start()
        ready_send.close()
        if not ready_recv.poll(START_TIMEOUT_S):
            self.close()
            raise RuntimeError(f"the simulated F/T box did not bind {host}:{port} within {START_TIMEOUT_S:.0f} s")
        bound = ready_recv.recv()
        if isinstance(bound, str):
            self.close()
            raise OSError(f"the simulated F/T box could not bind {host}:{port}: {bound}")
        self.port: int = bound

    @property
    def alive(self) -> bool:
        return self._proc.is_alive()

    def write(self, wrench: np.ndarray) -> None:
        """The true wrench [Fx Fy Fz Tx Ty Tz] in the sensor frame for the samples from now on."""
        shared = self._wrench
        seq = shared[6]
        shared[6] = seq + 1  # odd: being written
        shared[:6] = wrench.tolist()
        shared[6] = seq + 2

    @property
    def stats(self) -> dict[str, int]:
        return dict(zip(STATS, self._stats[:], strict=True))

    def close(self) -> None:
        stop_child(self._proc, self._stop)


def sensor_model(config: CellConfig, truth: Any) -> Any:
    """The box's sample function over the shared true wrench: plus a fixed bias (seeded) and white noise."""
    sim = config.sim
    bias_rng = np.random.default_rng(sim.seed + 1)
    bias = np.concatenate([bias_rng.uniform(-sim.ft_bias_force, sim.ft_bias_force, 3),
                           bias_rng.uniform(-sim.ft_bias_torque, sim.ft_bias_torque, 3)])
    sigma = np.array([sim.ft_noise_force] * 3 + [sim.ft_noise_torque] * 3)
    noise_rng = np.random.default_rng(sim.seed + 2)
    last = np.zeros(6)

    def sample() -> tuple[np.ndarray, int]:
        nonlocal last
        for _ in range(3):  # a consistent copy (the same even count before and after), else the last one
            seq = truth[6]
            values = truth[:6]
            if seq % 2 == 0 and truth[6] == seq:
                last = np.array(values)
                break
        return last + bias + sigma * noise_rng.standard_normal(6), 0

    return sample


def _run(config: CellConfig, host: str, port: int, fifo_priority: int, truth: Any, stats: Any, stop: Any,
         ready: Any) -> None:
    from services.sim_robot.rdt import RdtServer

    logs.setup("sim_robot", config.log.level, config.log.json)
    name_process("sim-ftbox")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    try:
        server = RdtServer(sensor_model(config, truth), host, port, rate_hz=config.sim.rdt_rate_hz)
    except OSError as exc:
        ready.send(str(exc))
        return
    server.fifo_priority = fifo_priority
    if fifo_priority:
        # this thread takes the GIL every 0.1 s: left to the ordinary scheduler on a loaded machine, it could hold the
        # stream's thread waiting for the GIL for tens of ms (a priority inversion), so it runs under FIFO as well
        fifo_this_thread(fifo_priority)
    parent = mp.parent_process()
    try:
        with server:
            ready.send(server.port)
            while not stop.wait(0.1) and (parent is None or parent.is_alive()):  # never outlive the simulator
                stats[:] = [server.stats[name] for name in STATS]
    except KeyboardInterrupt:
        pass  # Ctrl-C reaches the whole process group: the parent stops us
