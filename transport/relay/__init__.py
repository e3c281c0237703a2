"""The safety relay (``omnisurf relay``): on the robot's computer beside zenoh-bridge-ros2dds, the
only publisher of the arm's and the base's command topics. It forwards the controller's commands
(``omnisurf/<robot>/relay/arm``, ``relay/base``) clamped to the robot profile's limits, and
zeroes both when they stop, turn bad, or the controller's liveliness token goes away (the rules:
``transport.relay.relay``). It imports only the wire.

API: ``Relay`` (start, close, state, stats), ``RelayConfig``, ``RelayError``, ``RelayStats``,
``State``; ``realtime_priority`` (SCHED_FIFO for the process's threads); the command readers
``read_arm`` / ``read_base`` with their ``Accepted`` / ``Refused`` results; ``PERIOD`` (the
zeros' period) and ``ZERO_FOR`` (how long zeros are sent).
"""

from transport.relay.commands import Accepted, Refused, read_arm, read_base
from transport.relay.config import PERIOD, ZERO_FOR, RelayConfig, RelayError, RelayStats, State
from transport.relay.relay import Relay, realtime_priority

__all__ = [
    "PERIOD",
    "ZERO_FOR",
    "Accepted",
    "Refused",
    "Relay",
    "RelayConfig",
    "RelayError",
    "RelayStats",
    "State",
    "read_arm",
    "read_base",
    "realtime_priority",
]
