"""The controller service: the fixed-rate control loop of one robot behind Zenoh. It takes the
operator's commands (under a lease), publishes state, status and events, and records the session.

The target it drives is any ``controller.robot_io.Robot``: the MuJoCo world
(``sim.service_target``) or the real robot (``transport.ros_gateway``).
"""

from transport.service.controller_service import ControllerService
from transport.service.lease import Lease
from transport.service.operator_gate import OperatorGate
from transport.service.recording import ServiceRecording, recording_path
from transport.service.robot_health import FaultReport, HealthSource, RobotFault, RobotHealth
from transport.service.status import StatusReporter

__all__ = [
    "ControllerService",
    "FaultReport",
    "HealthSource",
    "Lease",
    "OperatorGate",
    "RobotFault",
    "RobotHealth",
    "ServiceRecording",
    "StatusReporter",
    "recording_path",
]
