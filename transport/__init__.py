"""omnisurf transport: what crosses a process boundary, and the applications built on it.

- ``transport.wire``: the messages (``msg/*.msg``, package ``omnisurf_msgs``), their one CDR
  codec, validation, every Zenoh key expression and ROS 2 topic name, per-stream QoS, sessions.
  It imports nothing else of the project.
- ``transport.service``: the headless controller service (the control loop behind Zenoh).
- ``transport.ros_gateway``: the real robot as a ``controller.robot_io.Robot``, over the keys of
  zenoh-bridge-ros2dds.
- ``transport.recording``: sessions as MCAP files (writer, reader, export, repair, metadata).
- ``transport.replay``: a recording republished on the live keys, and its remote control.

Every error raised here derives from ``TransportError``. docs/protocol.md lists every key.
"""

from transport.wire.errors import TransportError

__all__ = ["TransportError"]
