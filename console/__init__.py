"""omnisurf's operator console: a viser web page joined over Zenoh to a controller (or a replay).

It speaks only the transport's messages (``transport.wire``, and ``transport.replay.client`` for
a replay's controls) and imports nothing of the controller or the simulator.
"""

from console.app import ConsoleApp
from console.link import ControllerLink

__all__ = ["ConsoleApp", "ControllerLink"]
