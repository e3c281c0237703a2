"""omnisurf transport: the messages, keys, QoS and sessions over which the controller, the
browser console and the real robot's zenoh-bridge-ros2dds talk (docs/protocol.md).

Modules: ``msg/*.msg`` (the omnisurf_msgs definitions), ``msgtypes`` (the type store),
``codec`` (encode / decode / decode_safe, and every converter re-exported), ``validate`` (size
limits and content checks), ``geometry``, ``commands``, ``state``, ``ros`` (converters),
``keys`` (every key expression), ``qos`` (per-stream QoS), ``session`` (opening Zenoh),
``errors`` (``TransportError`` and its kinds).
"""
