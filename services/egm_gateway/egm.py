"""The sensor side of ABB EGM (joint mode): EgmRobot in, EgmSensor out, units converted here.

On the wire EGM speaks degrees and millimetres; everything this module returns is SI.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from google.protobuf.message import DecodeError

import schemas
from services.common.egm_proto import egm_pb2

_MCI = {
    egm_pb2.EgmMCIState.MCI_UNDEFINED: schemas.EgmState.UNDEFINED,
    egm_pb2.EgmMCIState.MCI_ERROR: schemas.EgmState.ERROR,
    egm_pb2.EgmMCIState.MCI_STOPPED: schemas.EgmState.STOPPED,
    egm_pb2.EgmMCIState.MCI_RUNNING: schemas.EgmState.RUNNING,
}


class MalformedPacket(ValueError):
    """A datagram that is not a usable EgmRobot."""


@dataclass
class RobotPacket:
    """The parts of one EgmRobot the cell uses, in SI units."""

    seqno: int
    robot_time: float  # [s] from feedBack.time, else header.tm
    q: np.ndarray  # [rad]
    planned: np.ndarray  # [rad], may be empty
    motors_on: bool
    rapid_running: bool
    egm_state: schemas.EgmState
    measured_force: list[float] = field(default_factory=list)


def parse_robot(data: bytes, n_joints: int = 6) -> RobotPacket:
    """Decode one EgmRobot; raises :class:`MalformedPacket` with the reason."""
    msg = egm_pb2.EgmRobot()
    try:
        msg.ParseFromString(data)
    except (DecodeError, RuntimeError) as exc:
        raise MalformedPacket(f"not an EgmRobot protobuf: {exc}") from None
    if not msg.HasField("header") or not msg.HasField("feedBack"):
        raise MalformedPacket("EgmRobot without header or feedback")
    joints = msg.feedBack.joints.joints
    if len(joints) < n_joints:
        raise MalformedPacket(f"feedback has {len(joints)} joints, need {n_joints}")
    q = np.radians(np.array(joints[:n_joints], dtype=float))
    if not np.isfinite(q).all():
        raise MalformedPacket("feedback joints are not finite")
    if msg.feedBack.HasField("time"):
        robot_time = msg.feedBack.time.sec + msg.feedBack.time.usec * 1e-6
    else:
        robot_time = msg.header.tm * 1e-3
    planned = np.empty(0)
    if msg.HasField("planned"):
        planned = np.radians(np.asarray(msg.planned.joints.joints[:n_joints], dtype=float))
    force: list[float] = []
    if msg.HasField("measuredForce") and (not msg.measuredForce.HasField("fcActive") or msg.measuredForce.fcActive):
        force = list(msg.measuredForce.force)
    return RobotPacket(
        seqno=msg.header.seqno,
        robot_time=robot_time,
        q=q,
        planned=planned,
        motors_on=msg.motorState.state == egm_pb2.EgmMotorState.MOTORS_ON,
        rapid_running=msg.rapidExecState.state == egm_pb2.EgmRapidCtrlExecState.RAPID_RUNNING,
        egm_state=_MCI.get(msg.mciState.state, schemas.EgmState.UNDEFINED),
        measured_force=force,
    )


def build_sensor(seqno: int, tm_ms: int, q_rad: np.ndarray, speed_rad_s: np.ndarray | None) -> bytes:
    """Serialise an EgmSensor correction: planned joints [deg] and, when given, the speed reference [deg/s]."""
    msg = egm_pb2.EgmSensor()
    msg.header.seqno = seqno & 0xFFFFFFFF
    msg.header.tm = tm_ms & 0xFFFFFFFF
    msg.header.mtype = egm_pb2.EgmHeader.MSGTYPE_CORRECTION
    msg.planned.joints.joints.extend(np.degrees(q_rad).tolist())
    if speed_rad_s is not None and len(speed_rad_s):
        msg.speedRef.joints.joints.extend(np.degrees(speed_rad_s).tolist())
    return msg.SerializeToString()
