"""A recording republished on the live keys at its recorded timing (never on a command key),
the robot description it serves, and its remote control (play, pause, speed, seek). A console's
side is ``transport.replay.client``, which imports only the wire."""

from transport.replay.client import ControlReply, ReplayControlClient
from transport.replay.clock import ReplayClock, ReplayClockError
from transport.replay.control import ReplayControlServer
from transport.replay.description import (
    DescriptionServer,
    RecordedDescription,
    recorded_description,
)
from transport.replay.player import Replayer, replay
from transport.replay.routes import ReplayError

__all__ = [
    "ControlReply",
    "DescriptionServer",
    "RecordedDescription",
    "ReplayClock",
    "ReplayClockError",
    "ReplayControlClient",
    "ReplayControlServer",
    "ReplayError",
    "Replayer",
    "recorded_description",
    "replay",
]
