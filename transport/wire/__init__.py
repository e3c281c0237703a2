"""The wire: message definitions and their one codec, validation, keys, QoS, sessions and topic
names. Everything a process needs to speak to another, and nothing else of the project: the
converters between messages and the controller's objects live with the applications.

Modules: ``msgtypes`` (the type store), ``codec`` (encode, decode, decode_safe), ``validate``
(size limits and content checks), ``geometry`` (stamps and geometry messages to and from numpy),
``operator_messages`` (console -> controller), ``controller_messages`` (controller -> console),
``ros_messages`` (the robot's standard ROS 2 messages), ``params_toml``, ``cdr_template``,
``keys`` (every key expression), ``topics`` (every ROS 2 topic name), ``qos``, ``session``,
``errors``.
"""

from transport.wire.codec import decode, decode_checked, decode_safe, decode_sample, encode
from transport.wire.errors import CodecError, KeyExprError, SessionError, TransportError
from transport.wire.keys import RosTopics
from transport.wire.msgtypes import msg_class
from transport.wire.qos import StreamQos
from transport.wire.session import free_tcp_endpoint, open_session

__all__ = [
    "CodecError",
    "KeyExprError",
    "RosTopics",
    "SessionError",
    "StreamQos",
    "TransportError",
    "decode",
    "decode_checked",
    "decode_safe",
    "decode_sample",
    "encode",
    "free_tcp_endpoint",
    "msg_class",
    "open_session",
]
