"""Quality of service per stream: Zenoh priority, congestion control, express (no batching),
reliability, and whether subscribers keep only the newest sample.

- Operator commands: ``REAL_TIME``, express, ``DROP``: a newer sample supersedes an old one, and
  a stale one is worse than none (the controller's deadman ramps to zero without input).
- Mode changes and E-stop: ``REAL_TIME``, express, ``BLOCK`` (never dropped), sent as a query so
  the controller acknowledges each one (``ModeReply``).
- Trajectory, parameters, lease: ``INTERACTIVE_HIGH``, ``BLOCK``; parameters and lease queried.
- Controller state: ``DATA_HIGH``, ``DROP``; subscribers keep the newest (``RingChannel(1)``).
- Status, events: ``DATA``; events ``BLOCK`` (a fault report must arrive).
- Replay control (query) ``INTERACTIVE_HIGH``, ``BLOCK``; replay status ``DATA``, ``DROP``.
- Robot bridge: arm and base commands ``REAL_TIME``/express/``DROP``; feedback is published by
  the bridge with its own QoS, so only the keep-newest subscriber side applies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import zenoh


@dataclass(frozen=True, slots=True)
class StreamQos:
    """How one stream is sent and received.

    Attributes:
        priority: Zenoh priority (``REAL_TIME`` highest ... ``BACKGROUND`` lowest).
        congestion_control: ``DROP`` (drop when the transmission queue is full) or ``BLOCK``.
        express: send at once, without batching (lower latency, lower throughput).
        reliable: Zenoh reliability (matters on lossy links such as UDP; TCP is reliable).
        keep_newest: subscribers use ``zenoh.handlers.RingChannel(1)``: a slow reader sees the
            latest sample instead of a backlog.
    """

    priority: zenoh.Priority
    congestion_control: zenoh.CongestionControl
    express: bool
    reliable: bool
    keep_newest: bool = False

    def publisher_options(self) -> dict[str, Any]:
        """Keyword arguments of ``Session.declare_publisher``."""
        return {
            "priority": self.priority,
            "congestion_control": self.congestion_control,
            "express": self.express,
            "reliability": (
                zenoh.Reliability.RELIABLE if self.reliable else zenoh.Reliability.BEST_EFFORT
            ),
        }

    def put_options(self) -> dict[str, Any]:
        """Keyword arguments of ``Session.put`` and ``Session.get``."""
        return {
            "priority": self.priority,
            "congestion_control": self.congestion_control,
            "express": self.express,
        }

    def reply_options(self) -> dict[str, Any]:
        """Keyword arguments of ``Query.reply`` (a reply travels with its query's priority and
        congestion control; Zenoh 1.10 ignores and deprecates setting them there)."""
        return {"express": self.express}

    def handler(self) -> Any:
        """The subscriber's handler: ``RingChannel(1)`` when keep-newest, else a FIFO channel."""
        return (
            zenoh.handlers.RingChannel(1) if self.keep_newest else zenoh.handlers.FifoChannel(256)
        )


_P, _C = zenoh.Priority, zenoh.CongestionControl

OPERATOR = StreamQos(_P.REAL_TIME, _C.DROP, express=True, reliable=False, keep_newest=True)
MODE = StreamQos(_P.REAL_TIME, _C.BLOCK, express=True, reliable=True)
TRAJECTORY = StreamQos(_P.INTERACTIVE_HIGH, _C.BLOCK, express=True, reliable=True)
PARAMS = StreamQos(_P.INTERACTIVE_HIGH, _C.BLOCK, express=True, reliable=True)
LEASE = StreamQos(_P.INTERACTIVE_HIGH, _C.BLOCK, express=True, reliable=True)
STATE = StreamQos(_P.DATA_HIGH, _C.DROP, express=False, reliable=False, keep_newest=True)
STATUS = StreamQos(_P.DATA, _C.DROP, express=False, reliable=True, keep_newest=True)
EVENTS = StreamQos(_P.DATA, _C.BLOCK, express=False, reliable=True)
DESCRIPTION = StreamQos(_P.DATA_LOW, _C.BLOCK, express=False, reliable=True)
REPLAY_CONTROL = StreamQos(_P.INTERACTIVE_HIGH, _C.BLOCK, express=True, reliable=True)
REPLAY_STATUS = StreamQos(_P.DATA, _C.DROP, express=False, reliable=True, keep_newest=True)

ROBOT_COMMAND = StreamQos(_P.REAL_TIME, _C.DROP, express=True, reliable=False)
ROBOT_FEEDBACK = StreamQos(_P.REAL_TIME, _C.DROP, express=True, reliable=False, keep_newest=True)
ROBOT_SERVICE = StreamQos(_P.INTERACTIVE_HIGH, _C.BLOCK, express=True, reliable=True)

# Per key-function name of ``transport.wire.keys`` (project) and per ``RosTopics`` field (bridge).
PROJECT = {
    "operator": OPERATOR,
    "mode": MODE,
    "trajectory": TRAJECTORY,
    "params": PARAMS,
    "lease": LEASE,
    "state": STATE,
    "status": STATUS,
    "events": EVENTS,
    "description": DESCRIPTION,
    "replay_control": REPLAY_CONTROL,
    "replay_status": REPLAY_STATUS,
}
BRIDGE = {
    "arm_command": ROBOT_COMMAND,
    "base_command": ROBOT_COMMAND,
    "joint_states": ROBOT_FEEDBACK,
    "wrench": ROBOT_FEEDBACK,
    "odometry": ROBOT_FEEDBACK,
    "speed_scaling": ROBOT_FEEDBACK,
    "robot_mode": StreamQos(_P.DATA_HIGH, _C.BLOCK, express=False, reliable=True),
    "safety_mode": StreamQos(_P.DATA_HIGH, _C.BLOCK, express=False, reliable=True),
    "program_running": StreamQos(_P.DATA_HIGH, _C.BLOCK, express=False, reliable=True),
    "zero_ftsensor": ROBOT_SERVICE,
}
