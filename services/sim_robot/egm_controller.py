"""The controller side of ABB EGM (joint mode), as the simulated cell speaks it.

The controller sends an ``EgmRobot`` every cycle to the sensor's address and takes the joint
targets of the ``EgmSensor`` answers. Units on the wire are ABB's: degrees and millimetres.
"""

from __future__ import annotations

import math
import socket
from dataclasses import dataclass

import numpy as np
from google.protobuf.message import DecodeError

from services.common.egm_proto import egm_pb2


@dataclass
class SensorAnswer:
    """One decoded EgmSensor answer."""

    seqno: int
    planned_rad: np.ndarray | None  # joint targets [rad]
    speed_rad_s: np.ndarray | None  # speed reference [rad/s]


def build_robot_message(
    seqno: int,
    robot_time_s: float,
    q_rad: np.ndarray,
    q_planned_rad: np.ndarray,
    motors_on: bool,
    rapid_running: bool,
    egm_running: bool,
    convergence_met: bool,
) -> bytes:
    """Serialise an EgmRobot (header, feedback, planned, motor, MCI and RAPID states)."""
    msg = egm_pb2.EgmRobot()
    msg.header.seqno = seqno & 0xFFFFFFFF
    msg.header.tm = int(robot_time_s * 1000.0) & 0xFFFFFFFF
    msg.header.mtype = egm_pb2.EgmHeader.MSGTYPE_DATA
    sec = math.floor(robot_time_s)
    msg.feedBack.joints.joints.extend(np.degrees(q_rad).tolist())
    msg.feedBack.time.sec = int(sec)
    msg.feedBack.time.usec = int(round((robot_time_s - sec) * 1e6))
    msg.planned.joints.joints.extend(np.degrees(q_planned_rad).tolist())
    msg.planned.time.sec = msg.feedBack.time.sec
    msg.planned.time.usec = msg.feedBack.time.usec
    msg.motorState.state = egm_pb2.EgmMotorState.MOTORS_ON if motors_on else egm_pb2.EgmMotorState.MOTORS_OFF
    msg.mciState.state = egm_pb2.EgmMCIState.MCI_RUNNING if egm_running else egm_pb2.EgmMCIState.MCI_STOPPED
    msg.mciConvergenceMet = convergence_met
    msg.rapidExecState.state = (
        egm_pb2.EgmRapidCtrlExecState.RAPID_RUNNING if rapid_running else egm_pb2.EgmRapidCtrlExecState.RAPID_STOPPED
    )
    return msg.SerializeToString()


def parse_sensor_message(data: bytes, n_joints: int = 6) -> SensorAnswer | None:
    """Decode an EgmSensor; None for anything that is not a well-formed joint correction."""
    msg = egm_pb2.EgmSensor()
    try:
        msg.ParseFromString(data)
    except DecodeError:
        return None
    planned = None
    speed = None
    if msg.HasField("planned") and len(msg.planned.joints.joints) >= n_joints:
        planned = np.radians(np.asarray(msg.planned.joints.joints[:n_joints], dtype=float))
        if not np.all(np.isfinite(planned)):
            return None
    if msg.HasField("speedRef") and len(msg.speedRef.joints.joints) >= n_joints:
        speed = np.radians(np.asarray(msg.speedRef.joints.joints[:n_joints], dtype=float))
        if not np.all(np.isfinite(speed)):
            speed = None
    return SensorAnswer(seqno=msg.header.seqno, planned_rad=planned, speed_rad_s=speed)


class EgmControllerSocket:
    """The controller's UDP socket: sends to the sensor address, receives answers from anywhere it sent to."""

    def __init__(self, remote: tuple[str, int], bind: tuple[str, int] = ("127.0.0.1", 0)) -> None:
        self.remote = (socket.gethostbyname(remote[0]), remote[1])
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(bind)
        self.sock.setblocking(False)

    def send(self, payload: bytes) -> None:
        try:
            self.sock.sendto(payload, self.remote)
        except OSError:
            pass  # like a controller: a missing sensor is seen as missing answers, not an error

    def receive_all(self) -> list[bytes]:
        """Every datagram waiting now (non-blocking); answers from other hosts are dropped."""
        out: list[bytes] = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:
                # ICMP port unreachable surfaces here on Linux when no sensor listens.
                continue
            if addr[0] == self.remote[0] or self.remote[0] in ("0.0.0.0", ""):
                out.append(data)

    def fileno(self) -> int:
        return self.sock.fileno()

    def close(self) -> None:
        self.sock.close()
