"""The one module that encodes and decodes every message: CDR over Zenoh.

Convention (every key of ``transport.wire.keys``):

- payload: ROS 2 CDR, little-endian, starting with the 4-byte encapsulation header
  ``00 01 00 00`` -- the same bytes DDS and zenoh-bridge-ros2dds carry, so a ROS 2 node, a
  recorder (MCAP, profile ``ros2``, message encoding ``cdr``) and the console read them alike;
- Zenoh encoding: ``application/cdr;<type name>``, e.g.
  ``application/cdr;omnisurf_msgs/msg/OperatorCommand``, so any subscriber knows the type
  (zenoh-bridge-ros2dds does not set one: a payload without a schema is decoded as the type its
  key carries).

``decode`` is for payloads whose integrity is known; ``decode_safe`` is for anything that came
over the network: it never raises and refuses with a reason instead.

Builders of the messages from plain values are ``transport.wire.operator_messages`` (console ->
controller), ``transport.wire.controller_messages`` (controller -> console) and
``transport.wire.ros_messages`` (the robot's standard ROS 2 messages); converters to and from the
controller's objects live with the applications that need them (``transport.service``).
"""

from __future__ import annotations

from typing import Any

from transport.wire.errors import CodecError
from transport.wire.msgtypes import is_known, msg_class, schema_text, type_hash, typestore
from transport.wire.validate import check, max_size

CDR_LE_HEADER = b"\x00\x01\x00\x00"
CDR_BE_HEADER = b"\x00\x00\x00\x00"
CDR_PREFIX = "application/cdr"
_UNTYPED = ("", "zenoh/bytes", CDR_PREFIX)


def encoding_of(type_name: str) -> str:
    """The Zenoh encoding string of a message type: ``application/cdr;<type_name>``.

    Raises:
        CodecError: the type is unknown.
    """
    msg_class(type_name)
    return f"{CDR_PREFIX};{type_name}"


def type_of_encoding(encoding: object) -> str | None:
    """The type named by a Zenoh encoding (a string or ``zenoh.Encoding``), or None when the
    encoding names no type (empty, ``zenoh/bytes``, bare ``application/cdr``).

    Raises:
        CodecError: the encoding is not CDR, or names an unknown type.
    """
    text = str(encoding) if encoding is not None else ""
    if text in _UNTYPED:
        return None
    prefix, sep, type_name = text.partition(";")
    if prefix != CDR_PREFIX or not sep:
        raise CodecError(f"encoding {text[:120]!r}: allowed '{CDR_PREFIX};<package/msg/Type>'")
    if not is_known(type_name):
        raise CodecError(f"encoding {text[:120]!r} names an unknown message type")
    return type_name


def encode(obj: Any) -> bytes:
    """CDR bytes (little-endian, with the ``00 01 00 00`` header) of a message object.

    Raises:
        CodecError: ``obj`` is not a message of the store, or a field has the wrong type or is
            out of its integer range.
    """
    type_name = getattr(obj, "__msgtype__", None)
    if not isinstance(type_name, str) or not is_known(type_name):
        raise CodecError(
            f"cannot encode a {type(obj).__name__}: allowed message objects of the type store "
            "(transport.wire.msgtypes.msg_class(name)(...) or the builders of transport.wire.codec)"
        )
    try:
        return bytes(typestore().serialize_cdr(obj, type_name, little_endian=True))
    except Exception as exc:  # struct.error, TypeError, AttributeError from generated code
        raise CodecError(f"cannot encode {type_name}: a field has the wrong type ({exc})") from exc


def decode(data: bytes | bytearray | memoryview, type_name: str) -> Any:
    """The message of type ``type_name`` in CDR bytes (structure only; see ``decode_safe``).

    Raises:
        CodecError: unknown type, payload over the type's size limit, bad encapsulation header,
            truncated, trailing bytes, or bytes that are not this type.
    """
    msg_class(type_name)
    limit = max_size(type_name)
    n = len(data)
    if n > limit:
        raise CodecError(f"{type_name}: payload of {n} bytes, allowed at most {limit} bytes")
    head = bytes(data[:4])
    if head not in (CDR_LE_HEADER, CDR_BE_HEADER):
        raise CodecError(
            f"{type_name}: payload starts {head.hex(' ') or 'empty'}, allowed the CDR "
            "encapsulation header 00 01 00 00 (little-endian) or 00 00 00 00"
        )
    try:
        return typestore().deserialize_cdr(
            bytes(data) if isinstance(data, bytearray) else data, type_name
        )
    except Exception as exc:  # SerdeError and anything the generated code raises on junk
        raise CodecError(f"{type_name}: {n} bytes do not decode as this type ({exc})") from exc


def decode_checked(
    data: bytes | bytearray | memoryview, type_name: str, encoding: object = None
) -> Any:
    """``decode`` plus the type's content checks (``transport.wire.validate``) and, when given, the
    sample's encoding against ``type_name``.

    Raises:
        CodecError: any reason ``decode_safe`` gives.
    """
    named = type_of_encoding(encoding)
    if named is not None and named != type_name:
        raise CodecError(f"wrong type: the payload is {named} (its encoding), expected {type_name}")
    msg = decode(data, type_name)
    if reason := check(msg, type_name):
        raise CodecError(f"{type_name}: {reason}")
    return msg


def decode_safe(data: object, type_name: str, encoding: object = None) -> tuple[Any | None, str]:
    """Decodes untrusted bytes without ever raising.

    Args:
        data: the payload (bytes, bytearray, memoryview or anything with ``to_bytes()``, such as
            a ``zenoh.ZBytes``).
        type_name: the type expected on this key.
        encoding: the sample's Zenoh encoding, if known; a named type must be ``type_name``.

    Returns:
        (message, "") when it decoded and passed its checks, else (None, reason).
    """
    try:
        raw = _as_bytes(data)
        return decode_checked(raw, type_name, encoding), ""
    except CodecError as exc:
        return None, str(exc)
    except Exception as exc:  # never let a bad payload escape into a Zenoh callback
        return None, f"{type_name}: cannot decode ({type(exc).__name__}: {exc})"


def decode_sample(sample: Any, type_name: str) -> tuple[Any | None, str]:
    """``decode_safe`` of a ``zenoh.Sample`` (or ``zenoh.Reply.ok``): payload and encoding."""
    try:
        payload, encoding = sample.payload, sample.encoding
    except AttributeError:
        return None, f"{type(sample).__name__} is not a Zenoh sample: no payload or encoding"
    return decode_safe(payload, type_name, encoding)


def _as_bytes(data: object) -> bytes | bytearray | memoryview:
    if isinstance(data, bytes | bytearray | memoryview):
        return data
    to_bytes = getattr(data, "to_bytes", None)
    if callable(to_bytes):
        raw = to_bytes()
        if isinstance(raw, bytes | bytearray | memoryview):
            return raw
    raise CodecError(f"payload of type {type(data).__name__}: allowed bytes or zenoh.ZBytes")


__all__ = [
    "CDR_LE_HEADER",
    "decode",
    "decode_checked",
    "decode_safe",
    "decode_sample",
    "encode",
    "encoding_of",
    "msg_class",
    "schema_text",
    "type_hash",
    "type_of_encoding",
]
