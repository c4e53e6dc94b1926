"""ABB's EGM protobuf messages (``egm.proto``: EgmRobot, EgmSensor, EgmHeader), the one place the cell takes them from.

abb-robot-client ships ABB's generated ``egm_pb2`` but names it only in a private module (``_egm_protobuf``); both
ends of the wire (the gateway and the simulated controller), the tests and the benchmarks import it from here, so a
change of the library's layout is one line.
"""

from abb_robot_client._egm_protobuf import egm_pb2

__all__ = ["egm_pb2"]
