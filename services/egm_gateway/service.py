"""egm_gateway: where the cell meets the robot controller.

For every EgmRobot packet k from the configured controller:
1. publish the joint state (SI, robot time, seq k, armed or why holding) on ``robot/state``;
2. wait up to ``answer_deadline_s`` for motion's command computed from state k - ``pipeline``
   (k - 1 by default: motion has had a whole cycle for it), else take the freshest earlier command
   (the answer is then counted late);
3. answer with one EgmSensor.

The command stream is *armed* or *holding*. It starts holding; motion arms it with a query whose
first position must be within one cycle's motion of the measured position (no jump), while the
robot is still. While
armed, a command is forwarded only if it is fresh (at most ``watchdog_cycles`` packets old),
finite, inside the joint limits, within reach of the measured position (the servo's lag, ``servo_lag_max_s``), and
within the velocity and acceleration limits relative to the command before it (the stream as sent).
Anything else trips the stream to holding with a fault event saying why; it stays holding until motion
re-arms. A trip of a moving stream (a refused command, a watchdog during a coast) brakes from the last
target sent at its speed, every joint by the same share per cycle so the robot stops on the line it was
moving along, at a constant deceleration within its acceleration limits, and keeps where the brake
ended. Other holds (a controller that stopped or restarted, a stream standing still already) answer the
measured position with zero speed (following the robot while it brakes, then keeping where it stopped).

A late answer with nothing newer than what was sent goes on along the last command at the speed it
carried, for at most ``coast_cycles`` in a row: that is motion's own next target had it kept its speed,
and what its next command continues from. Standing still for one cycle instead is a speed step of the
whole motion (at a place, 15 mm/s stopped in 4 ms: the 95 kg load's 356 N on the F/T sensor, on top of
the 200 N press). Past the coast the stream brakes along the last target sent, as a trip does, taking none
of motion's commands until it stands at the brake's end; the next states say so (``JointState.repeated``):
motion restarts from there at rest. The gateway never invents motion of its own: a coast is the command's
continuation, a brake its stop, a stand or a hold none.

The controller's own state in each packet is obeyed: motors off (an emergency or guard stop), RAPID
stopped or the EGM motion not running trips the stream to holding with that reason and publishes a
protective stop (the process faults on it, motion stops commanding); arming is refused until the
controller runs again, and then starts from the measured position like any arm.

Controller I/O (vacuum, pressures) and controller state go through RWS: an ``io`` query and a
polled ``controller`` publication.
"""

from __future__ import annotations

import gc
import logging
import os
import select
import socket
import struct
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import schemas
from schemas import keys
from services.common import logs
from services.common.braking import brake_at, brake_steps
from services.common.bus import Bus
from services.common.config import CellConfig
from services.common.loop import RateMeter
from services.common.realtime import RealtimeThreads
from services.common.service import Health
from services.egm_gateway.egm import MalformedPacket, RobotPacket, build_sensor, parse_robot
from services.egm_gateway.rws_io import ControllerIo

log = logging.getLogger("egm_gateway")

HOLD_SETTLED_RAD_S = 0.005  # below this joint speed a held robot counts as still [rad/s]
# a sequence number this little behind the newest is a packet overtaken on the way; further back (or back to the
# first few) the controller started its EGM motion again
REORDER_WINDOW = 50
BRAKED = ("watchdog", "refused")  # trips that brake along the last command (the controller's own stops brake by itself)
ACCEL_TOLERANCE = 0.5  # [rad/s^2] added to the acceleration bound (rounding of degrees on the wire)


SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # Linux's value; Python's socket module does not name it
_TIMESTAMP_SPACE = socket.CMSG_SPACE(16)  # one struct timespec


def _kernel_stamp_ns(ancdata: list[tuple[int, int, bytes]]) -> int | None:
    """The kernel's receive time of a datagram (SO_TIMESTAMPNS, CLOCK_REALTIME) [ns], if it gave one."""
    for level, kind, payload in ancdata:
        if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(payload) >= 16:
            sec, nsec = struct.unpack("qq", payload[:16])
            return sec * 1_000_000_000 + nsec
    return None


class CommandSlot:
    """The freshest joint command from motion, and a way to wait for the one answering a packet."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self.latest: schemas.JointCommand | None = None

    def put(self, cmd: schemas.JointCommand) -> None:
        with self._cond:
            if self.latest is None or cmd.state_seq >= self.latest.state_seq \
                    or cmd.state_seq < self.latest.state_seq - 1000:
                self.latest = cmd
                self._cond.notify_all()

    def wait_for(self, seq: int, timeout: float) -> tuple[schemas.JointCommand | None, bool]:
        """(freshest command, whether it answers ``seq``) after waiting at most ``timeout`` [s]."""
        with self._cond:
            on_time = self._cond.wait_for(lambda: self.latest is not None and self.latest.state_seq >= seq, timeout)
            return self.latest, bool(on_time)


class Gateway:
    """The EGM loop, the arming of the command stream and its statistics (the bus is wired in main)."""

    def __init__(
        self,
        config: CellConfig,
        publish_state: Callable[[schemas.JointState], None],
        publish_event: Callable[[schemas.DeviceEvent], None] = lambda _e: None,
        publish_stop: Callable[[schemas.ProtectiveStop], None] = lambda _s: None,
    ) -> None:
        self.config = config
        egm = config.egm
        cell = config.cell()
        kin = cell.kinematics
        self.q_lower, self.q_upper, self.v_max = kin.q_lower, kin.q_upper, kin.v_max
        self.a_max = cell.acceleration_limits
        self.dt = config.description.robot.egm_cycle_s
        self.publish_state, self.publish_event, self.publish_stop = publish_state, publish_event, publish_stop
        self.publish_decimated: Callable[[schemas.JointState], None] = lambda _js: None
        self.lead_s = egm.servo_lag_max_s + 4 * self.dt  # [s] of full speed a command may lead the measured position
        # the per-packet bounds, computed once (the checks run at 250 Hz)
        self._lead_max = self.v_max * self.lead_s
        self._v_bound = self.v_max * egm.velocity_margin
        self._a_bound = self.a_max * egm.acceleration_margin + ACCEL_TOLERANCE
        self.commands = CommandSlot()
        self.controller_ip = socket.gethostbyname(egm.controller_host)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((egm.bind_host, egm.port))
        self.sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)  # the kernel stamps each arrival
        self.port = self.sock.getsockname()[1]
        self.lock = threading.Lock()  # the arming state, between the EGM thread and arm queries
        self.armed = False
        self.hold_reason = "not armed yet"
        self.hold_q: np.ndarray | None = None
        # the brake (services/common/braking.py): (robot time of the packet it began at [s], the target it began from
        # [rad], the speed it began at [rad/s]), and the steps answered on it so far
        self.brake: tuple[float, np.ndarray, np.ndarray] | None = None
        self.brake_k = 0
        self.brake_n = 0  # the steps the brake takes to stand still (its last one at rest)
        self.braked = False  # the hold keeps where a brake of its own ended
        self.forwarded: tuple[float, np.ndarray, np.ndarray] | None = None  # (stamp [s], position, velocity)
        # the last command of motion's own forwarded (``forwarded`` moves on with each coast): the command after a coast
        # is checked against it, over the time since, as motion's own stream (the coast held its speed a cycle while
        # motion, accelerating at its limit, did not: against the coast it read as three times its acceleration)
        self.own: tuple[float, np.ndarray, np.ndarray] | None = None
        self.chain: int | None = None  # motion's stream last taken (JointCommand.chain; None: any, after an arm)
        self.unused = 0  # answers in a row with nothing newer than what was sent
        self.seqno = 0
        self.prev: RobotPacket | None = None
        self.prev_velocity: np.ndarray | None = None  # measured joint velocity at the last packet [rad/s]
        self.sent: tuple[int, np.ndarray] | None = None  # (state_seq of the command sent last, its target [rad])
        self.sent_speed: np.ndarray | None = None  # the speed the last command sent carried [rad/s] (None: none)
        self.coasted = 0  # late answers in a row sent as the last command's continuation
        self.decimated: schemas.JointState | None = None  # this packet's state, for robot/state/decimated
        self.repeated = False  # the last answer sent the target before it again (late, nothing newer)
        self.standing = False  # the stream stands still since a repeat (``forwarded`` says from when)
        self.sent_packet = -1  # the packet ``sent`` was sent in answer to (-1: the arm position, not sent yet)
        self.last_packet_at = -np.inf
        self.rate = RateMeter()
        self.latencies: deque[float] = deque(maxlen=2500)
        self.stats = {"packets": 0, "answers": 0, "late": 0, "malformed": 0, "foreign": 0,
                      "watchdog_trips": 0, "refused": 0, "restarts": 0, "arms": 0, "coasts": 0, "brakes": 0,
                      "controller_stops": 0, "out_of_order": 0}

    def _event(self, stamp: float, kind: str, text: str, fault: bool) -> None:
        (log.warning if fault else log.info)("%s", text)
        self.publish_event(schemas.DeviceEvent(stamp=stamp, source="egm_gateway", kind=kind, text=text, fault=fault))

    # ---- one packet ----------------------------------------------------------------------------

    def handle(self, data: bytes, addr: tuple[str, int], received_at: float) -> bytes | None:
        """Process one datagram; returns the answer to send, or None to send nothing."""
        if addr[0] != self.controller_ip:
            self.stats["foreign"] += 1
            return None
        try:
            pkt = parse_robot(data)
        except MalformedPacket as exc:
            self.stats["malformed"] += 1
            if self.stats["malformed"] == 1:
                log.warning("dropping malformed EGM packet: %s (further ones are only counted)", exc)
            return None
        if self.prev is not None and pkt.seqno <= self.prev.seqno and self.prev.seqno - pkt.seqno < 2**31:
            if self.prev.seqno - pkt.seqno < REORDER_WINDOW and pkt.seqno > REORDER_WINDOW:
                # a packet overtaken on the way (the fault campaign's delays reorder them): older than one answered
                # already, so its answer would take the robot back; dropped and counted, not a restart
                self.stats["out_of_order"] += 1
                return None
            self.stats["restarts"] += 1
            self.prev = None
            with self.lock:
                self._trip(pkt, f"controller restarted: sequence went back to {pkt.seqno}", "restart")
        self.stats["packets"] += 1
        self.rate.tick()
        velocity = np.zeros(6)
        if self.prev is not None and pkt.robot_time > self.prev.robot_time:
            velocity = (pkt.q - self.prev.q) / (pkt.robot_time - self.prev.robot_time)
        if self.prev is not None and self.prev.egm_state != pkt.egm_state:
            self._event(pkt.robot_time, "session", f"controller EGM state {self.prev.egm_state} -> {pkt.egm_state}",
                        False)
        self.prev, self.prev_velocity = pkt, velocity
        self.last_packet_at = received_at
        stopped = controller_stop(pkt)
        with self.lock:
            if stopped:
                self._stopped_by_controller(pkt, stopped)
            armed, reason = self.armed, self.hold_reason
            repeated, sent = self.repeated, self.sent
        state = schemas.JointState(
            stamp=pkt.robot_time, seq=pkt.seqno, position=pkt.q.tolist(), velocity=velocity.tolist(),
            planned=pkt.planned.tolist(), motors_on=pkt.motors_on, rapid_running=pkt.rapid_running,
            egm_state=pkt.egm_state, measured_force=pkt.measured_force, received_at=received_at,
            armed=armed, hold_reason=reason,
            repeated=repeated, sent_position=sent[1].tolist() if repeated and sent is not None else [],
            still_since=self.forwarded[0] if repeated and self.forwarded is not None else 0.0,
        )
        self.publish_state(state)
        wanted = pkt.seqno - self.config.egm.pipeline  # the state whose command answers this packet
        cmd, on_time = self.commands.wait_for(wanted, self.config.egm.answer_deadline_s if armed else 0.0)
        if armed and not on_time and not (cmd is not None and cmd.source == "arm"):
            self.stats["late"] += 1  # (the arm position stands in for motion's first command: the robot is at rest)
        with self.lock:
            q_out, v_out = self._choose(pkt, velocity, cmd, on_time)
        if pkt.seqno % self.config.egm.decimate == 0:
            self.decimated = state  # published once the answer is sent: the 4 ms loop first
        self.seqno += 1
        self.stats["answers"] += 1
        return build_sensor(self.seqno, int(pkt.robot_time * 1000), q_out, v_out)

    def _choose(
        self, pkt: RobotPacket, velocity: np.ndarray, cmd: schemas.JointCommand | None, on_time: bool = True
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The joint target to send (lock held): the command if armed and it passes, else the hold."""
        self.repeated = False
        if self.armed:
            if cmd is None or pkt.seqno - cmd.state_seq > self.config.egm.watchdog_cycles:
                self.stats["watchdog_trips"] += 1
                age = "no command" if cmd is None else f"newest command from packet {cmd.state_seq}"
                self._trip(pkt, f"watchdog: {age}, now packet {pkt.seqno}", "watchdog")
            elif self.brake is not None:
                # braking past the coast: nothing motion sends is taken before the stream stands at the brake's end
                # (motion's commands continue a stream the robot left; it restarts from the stand-still at rest)
                return self._brake_past_coast(pkt)
            elif self.sent is not None and self.forwarded is not None and self.sent_packet >= 0 and (
                    cmd.state_seq == self.sent[0] or cmd.stamp <= self.forwarded[0]
                    or (self.standing and cmd.restart_of != self.forwarded[0])
                    or (not self.standing and self.chain is not None and cmd.chain != self.chain)):
                # nothing newer than what was sent: late, or a command computed from a state no later than the one a
                # coast or a stand-still stood in for, which does not know of it (on time or not: it would take the
                # stream back to where motion's clock had run on), or, while standing, one not of a stream restarted
                # from this stand-still, or one of another of motion's streams than the one taken. The last command's
                # continuation, or the same target again, so the stream stands still there from this packet on; the next
                # command is checked against that, and motion restarts from it at rest (JointState.repeated) instead of
                # jumping to where its clock ran on
                q_last = self.sent[1]
                self.unused += 1
                # fresh commands, none continuing what was sent, for twice the watchdog (a stand-still and motion's
                # restart from it take a few cycles more than the stall itself): a motion that never restarts
                if self.unused > 2 * self.config.egm.watchdog_cycles:
                    self.stats["watchdog_trips"] += 1
                    self._trip(pkt,
                               f"watchdog: no command continuing the stream for {self.unused} packets (newest from "
                                    f"packet {cmd.state_seq}, stream {cmd.chain})", "watchdog")
                    self.unused = 0
                    return self._choose(pkt, velocity, None, on_time)
                if on_time and cmd.source != "arm" and self.sent_speed is not None:
                    # on time by the deadline, but nothing newer: the robot stands all the same (not counted while the
                    # stream still stands at the arm position: the command of the arm's own state changes nothing)
                    self.stats["late"] += 1
                coast = self._coast()
                if coast is not None:
                    return coast
                if not self.standing and self.sent_speed is not None and self.sent_speed.any():
                    # past the coast at speed: brake along the last command (standing at once asked the drives for
                    # the whole speed in one cycle: 392.7 rad/s^2 on joint 1 from full speed)
                    self._start_brake(pkt, q_last, self.sent_speed)
                    self.stats["brakes"] += 1
                    return self._brake_past_coast(pkt)
                if not self.standing:
                    self.forwarded, self.standing = (pkt.robot_time, q_last, np.zeros(6)), True
                self.repeated = True
                return q_last, np.zeros(6)
            else:
                refusal = self._validate(pkt, cmd)
                if refusal:
                    self.stats["refused"] += 1
                    self._trip(pkt, f"command refused: {refusal}", "refused")
                else:
                    q_cmd = np.asarray(cmd.position, dtype=float)
                    self.sent, self.standing, self.sent_packet = (cmd.state_seq, q_cmd), False, pkt.seqno
                    self.brake = None
                    speed = np.asarray(cmd.velocity, dtype=float) if len(cmd.velocity) == 6 else None
                    self.sent_speed, self.coasted, self.chain, self.unused = speed, 0, cmd.chain, 0
                    return q_cmd, speed
        if self.brake is not None:
            q, v = self._brake_step(pkt)
            if self.brake_k >= self.brake_n:
                self.brake, self.hold_q, self.braked = None, q, True  # stood still: keep where it ended
            return q, v
        if self.hold_q is None or (not self.braked and np.abs(velocity).max() > HOLD_SETTLED_RAD_S):
            # While the robot still brakes, follow it (target = where it is, zero speed) so it
            # stops without being pulled back; once still, keep that position. (After a brake of our
            # own its end is kept: the lagging robot comes to rest there.)
            self.hold_q = pkt.q.copy()
        return self.hold_q, np.zeros(6)

    def _start_brake(self, pkt: RobotPacket, q0: np.ndarray, v0: np.ndarray) -> None:
        """Brake from target ``q0`` at speed ``v0``, step 1 answering this packet (lock held)."""
        self.brake, self.brake_k = (pkt.robot_time, q0.copy(), v0.copy()), 0
        self.brake_n = brake_steps(v0, self.a_max, self.dt)

    def _brake_step(self, pkt: RobotPacket) -> tuple[np.ndarray, np.ndarray]:
        """The brake's next target and speed (lock held): the stop along the line the robot was commanded on, every
        joint at the same share of its speed, standing at its end (services/common/braking.py)."""
        assert self.brake is not None
        t0, q0, v0 = self.brake
        # by the robot's clock (a packet lost on the way is a step all the same): step 1 answers the packet at t0
        self.brake_k = round((pkt.robot_time - t0) / self.dt) + 1
        q, v = brake_at(q0, v0, self.a_max, self.dt, self.brake_k)
        q = np.clip(q, self.q_lower, self.q_upper)  # motion's joint barrier brakes within range: a last guard
        if self.sent is not None:
            self.sent = (self.sent[0], q)
        return q, v

    def _brake_past_coast(self, pkt: RobotPacket) -> tuple[np.ndarray, np.ndarray]:
        """The next step of a brake past the coast (lock held, armed); at its end the stream stands there, and the
        next state says so (``JointState.repeated``): motion restarts from the brake's end at rest."""
        assert self.brake is not None
        q, v = self._brake_step(pkt)
        if self.brake_k >= self.brake_n:
            self.brake, self.unused = None, 0
            self.forwarded, self.standing, self.repeated = (pkt.robot_time, q, np.zeros(6)), True, True
        return q, v

    def _coast(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The last command's continuation at its speed, standing in for the next state's command (lock held), or
        None: coasted ``coast_cycles`` already, standing still, no speed sent, or it would leave the joint range."""
        assert self.sent is not None and self.forwarded is not None
        speed = self.sent_speed
        if self.standing or self.coasted >= self.config.egm.coast_cycles or speed is None or not speed.any():
            return None
        q = self.sent[1] + speed * self.dt
        if ((q < self.q_lower) | (q > self.q_upper)).any():
            return None
        self.coasted += 1
        self.stats["coasts"] += 1
        # checked from here on as the command of the state after the one last sent: the late one, when it comes,
        # is no newer than this (it is this, had motion kept its speed) and the one after continues from it
        self.sent = (self.sent[0] + 1, q)
        self.forwarded = (self.forwarded[0] + self.dt, q, speed)
        return q, speed

    def _stopped_by_controller(self, pkt: RobotPacket, reason: str) -> None:
        """The controller cannot follow (lock held): hold, and on the packet that says so first, a protective stop,
        so motion stops commanding and the process faults with the reason."""
        if self.armed:
            self.stats["controller_stops"] += 1
            self._trip(pkt, reason, "controller")
            self.publish_stop(schemas.ProtectiveStop(stamp=pkt.robot_time, source="egm_gateway", kind="controller",
                                                     reason=reason, seq=pkt.seqno))
        self.hold_reason = reason

    def _trip(self, pkt: RobotPacket, reason: str, kind: str) -> None:
        if self.armed:
            self.armed = False
            self.hold_q, self.braked = None, False
            speed = self.sent_speed
            if kind not in BRAKED:
                self.brake = None  # the controller stopped or restarted: it brakes by itself
            if (self.brake is None and kind in BRAKED and not self.standing and self.sent is not None
                    and speed is not None and speed.any()):
                # the stream tripped while it moved (a command that cannot be sent, or none fresh while coasting):
                # brake from the last target sent, at its speed, instead of a target at the measured position (a
                # stop in one cycle from full speed). A stream standing still already (past the coast) has none left
                self._start_brake(pkt, self.sent[1], speed)
            how = "braking along the last command" if self.brake is not None else "holding the measured position"
            self._event(pkt.robot_time, kind, f"{reason}: {how}", True)
        self.hold_reason = reason

    def _validate(self, pkt: RobotPacket, cmd: schemas.JointCommand) -> str:
        """Why a command must not be forwarded, or ''."""
        q = np.asarray(cmd.position, dtype=float)
        if not np.isfinite(q).all() or (cmd.velocity and not np.isfinite(cmd.velocity).all()):
            return "not finite"
        outside = np.flatnonzero((q < self.q_lower) | (q > self.q_upper))
        if outside.size:
            return f"joint {outside[0] + 1} at {np.degrees(q[outside[0]]):.2f} deg is outside its limits"
        lead = np.abs(q - pkt.q) - self._lead_max
        if (lead > 0).any():
            j = int(np.argmax(lead))
            return f"joint {j + 1} jumps {np.degrees(abs(q[j] - pkt.q[j])):.2f} deg from the measured position"
        assert self.forwarded is not None
        t0, q0, v0 = self.own if self.coasted and not self.standing and self.own is not None else self.forwarded
        elapsed = cmd.stamp - t0  # robot time between the states the two commands were computed from
        if elapsed <= 0:
            return ""  # the same command again
        v = (q - q0) / elapsed
        over_v = np.abs(v) - self._v_bound
        if (over_v > 0).any():
            j = int(np.argmax(over_v))
            return f"joint {j + 1} speed {np.degrees(abs(v[j])):.1f} deg/s is over its limit"
        a = (v - v0) / elapsed
        over_a = np.abs(a) - self._a_bound
        if (over_a > 0).any():
            j = int(np.argmax(over_a))
            return f"joint {j + 1} acceleration {abs(a[j]):.1f} rad/s^2 is over its limit"
        # the next command is checked against the speed motion says this one has: the same as the difference above
        # while the stream runs, and the right one after a coast or a stand-still, where the difference is an average
        # over the gap (a restarted stream accelerating from rest read as twice its acceleration against it)
        claimed = np.asarray(cmd.velocity, dtype=float) if len(cmd.velocity) == 6 else v
        self.forwarded = self.own = (cmd.stamp, q, claimed)
        return ""

    # ---- arming (query thread) -------------------------------------------------------------------

    def arm(self, req: schemas.ArmRequest) -> schemas.ArmReply:
        """Forward commands again, starting at ``req.position`` if that is where the robot is."""
        with self.lock:
            pkt = self.prev
            if pkt is None:
                return schemas.ArmReply(armed=False, reason="no robot state from the controller")
            stopped = controller_stop(pkt)
            if stopped:
                return schemas.ArmReply(armed=False, reason=f"{stopped}: arm once the controller runs again")
            q = np.asarray(req.position, dtype=float)
            if not np.all(np.isfinite(q)) or np.any(q < self.q_lower) or np.any(q > self.q_upper):
                return schemas.ArmReply(armed=False, reason="arm position not finite or outside the joint limits")
            if self.prev_velocity is not None and np.max(np.abs(self.prev_velocity)) > HOLD_SETTLED_RAD_S:
                return schemas.ArmReply(armed=False, reason="the robot is still braking: arm once it is still")
            gap = np.abs(q - pkt.q) - self.v_max * self.dt
            if np.any(gap > 0):
                j = int(np.argmax(gap))
                return schemas.ArmReply(
                    armed=False,
                    reason=f"arm position is {np.degrees(abs(q[j] - pkt.q[j])):.3f} deg from joint {j + 1}'s "
                           f"measured position; at most one cycle's motion "
                           f"({np.degrees(self.v_max[j] * self.dt):.3f} deg)",
                )
            if pkt.seqno - req.state_seq > self.config.egm.watchdog_cycles:
                return schemas.ArmReply(armed=False,
                                        reason=f"arm request from packet {req.state_seq} is stale (now {pkt.seqno})")
            self.armed, self.hold_reason, self.hold_q, self.brake, self.braked = True, "", None, None, False
            self.brake_k = 0
            self.forwarded = self.own = (req.stamp, q, np.zeros(6))
            self.sent, self.repeated, self.standing, self.sent_packet = (req.state_seq, q), False, False, -1
            self.sent_speed, self.coasted, self.chain, self.unused = None, 0, None, 0
            self.stats["arms"] += 1
        self.commands.put(schemas.JointCommand(stamp=req.stamp, state_seq=req.state_seq, position=q.tolist(),
                                               source="arm"))
        self._event(pkt.robot_time, "armed", f"commands forwarded from packet {req.state_seq}", False)
        return schemas.ArmReply(armed=True)

    # ---- statistics ----------------------------------------------------------------------------

    def figures(self) -> schemas.EgmStats:
        lat = np.asarray(self.latencies) * 1e3
        median, p99, worst = (float(np.median(lat)), float(np.percentile(lat, 99)),
                              float(lat.max())) if lat.size else (0.0,) * 3
        s = self.stats
        return schemas.EgmStats(
            stamp=time.monotonic(), packet_rate_hz=self.rate.rate_hz, latency_median_ms=median, latency_p99_ms=p99,
            latency_max_ms=worst, packets=s["packets"], late=s["late"], malformed=s["malformed"], foreign=s["foreign"],
            watchdog_trips=s["watchdog_trips"], refused=s["refused"], restarts=s["restarts"], armed=self.armed,
            hold_reason=self.hold_reason,
        )

    # ---- loop --------------------------------------------------------------------------------

    def run(self, stop: threading.Event) -> None:
        while not stop.is_set():
            readable, _, _ = select.select([self.sock], [], [], 0.1)
            if not readable:
                continue
            try:
                data, ancdata, _flags, addr = self.sock.recvmsg(65536, _TIMESTAMP_SPACE)
            except OSError:
                continue
            t_recv = time.perf_counter()
            arrived_ns = _kernel_stamp_ns(ancdata)  # when the datagram reached the socket, not when we woke
            answer = self.handle(data, addr, t_recv)
            if answer is not None:
                try:
                    self.sock.sendto(answer, addr)
                except OSError as exc:
                    log.warning("could not answer the controller: %s", exc)
                done = time.perf_counter() - t_recv
                if arrived_ns is not None:
                    done = max(done, (time.time_ns() - arrived_ns) * 1e-9)
                self.latencies.append(done)
            self.flush_decimated()

    def flush_decimated(self) -> None:
        """Publish the state kept for the decimated stream, if the last packet kept one."""
        if self.decimated is not None:
            state, self.decimated = self.decimated, None
            self.publish_decimated(state)

    def close(self) -> None:
        self.sock.close()


def controller_stop(pkt: RobotPacket) -> str:
    """Why the controller, by its own packet, does not follow commands now ('' when it does): its motors are off
    (an emergency or guard stop, or switched off), its RAPID program stopped, or the EGM motion not running."""
    if not pkt.motors_on:
        return "robot motors off (emergency stop, guard stop or motors switched off on the controller)"
    if not pkt.rapid_running:
        return "RAPID program stopped on the controller"
    if pkt.egm_state != schemas.EgmState.RUNNING:
        return f"EGM motion not running on the controller (state {pkt.egm_state})"
    return ""


def controller_io(config: CellConfig) -> ControllerIo:
    """The RWS client, with the credentials from the environment variables the configuration names."""
    egm = config.egm
    user, password = os.environ.get(egm.rws_user_env), os.environ.get(egm.rws_password_env)
    logs.secret(password)
    if user is None or password is None:
        log.info("no RWS credentials in %s/%s: using the controller's default account", egm.rws_user_env,
                 egm.rws_password_env)
    return ControllerIo(egm.rws_url, user, password, egm.io_timeout_s)


def main(config: CellConfig, stop: threading.Event) -> None:
    sys.setswitchinterval(5e-4)  # the EGM thread must not wait out a 5 ms GIL slice behind the RWS or bus threads
    cid = config.cell_id
    realtime = RealtimeThreads(config.egm.realtime, "egm_gateway")
    io = controller_io(config)
    with Bus(config, "egm_gateway") as bus, ThreadPoolExecutor(1, thread_name_prefix="rws") as rws_worker:
        state_pub = bus.publisher(keys.robot_state(cid), express=True)
        event_pub = bus.publisher(keys.device_events(cid, "egm_gateway"))
        stats_pub = bus.publisher(keys.egm_stats(cid))
        controller_pub = bus.publisher(keys.controller_state(cid))
        decimated_pub = bus.publisher(keys.robot_state_decimated(cid))
        stop_pub = bus.publisher(keys.protective_stop(cid, "egm_gateway"), express=True, drop=False)
        gw = Gateway(config, state_pub.put, event_pub.put, stop_pub.put)
        gw.publish_decimated = decimated_pub.put
        gc.collect()
        gc.freeze()  # what is built by now stays: no full collection over it inside a packet's answer
        bus.subscribe(keys.robot_command(cid), schemas.JointCommand, gw.commands.put, direct=True)
        bus.queryable(keys.egm_arm(cid), schemas.ArmRequest, gw.arm)
        bus.queryable(keys.io_query(cid), schemas.IoRequest, io.handle, executor=rws_worker)
        controller = {"state": schemas.ControllerState(stamp=0.0, reachable=False, error="not polled yet")}

        def poll_controller() -> None:
            while not stop.wait(config.egm.poll_period_s):
                state = rws_worker.submit(io.poll).result()
                if state.reachable != controller["state"].reachable:
                    log.log(logging.INFO if state.reachable else logging.WARNING, "RWS %s",
                            "reachable" if state.reachable else f"unreachable: {state.error}")
                controller["state"] = state
                controller_pub.put(state)

        poller = threading.Thread(target=poll_controller, name="rws-poll", daemon=True)

        def probe() -> dict[str, object]:
            figures = gw.figures()
            stats_pub.put(figures)
            alive = time.perf_counter() - gw.last_packet_at < config.egm.session_timeout_s
            detail = "" if alive else "no EGM packets from the controller"
            if not controller["state"].reachable:
                detail = "; ".join(filter(None, [detail, f"RWS: {controller['state'].error}"]))
            policy = realtime.apply()  # Zenoh starts threads as links come up
            return {"ok": alive, "detail": detail, "loop_hz": gw.rate.rate_hz,
                    "counters": {k: float(v) for k, v in gw.stats.items()} | {"realtime_fifo": float(policy == "fifo"),
                        "latency_median_ms": figures.latency_median_ms, "latency_p99_ms": figures.latency_p99_ms,
                        "latency_max_ms": figures.latency_max_ms, "armed": float(figures.armed)}}

        try:
            poller.start()
            realtime.apply()
            with Health(bus, probe):
                log.info("EGM sensor listening on %s:%d for controller %s; RWS at %s", config.egm.bind_host, gw.port,
                         gw.controller_ip, config.egm.rws_url)
                gw.run(stop)
        finally:
            stop.set()
            poller.join(timeout=config.egm.io_timeout_s * 4)
            gw.close()
