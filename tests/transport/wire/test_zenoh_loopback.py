"""A real Zenoh round trip on loopback: two sessions in this process, one listening."""

from __future__ import annotations

import queue
import time
from collections.abc import Callable

import pytest
import zenoh

from tests.waits import holds_within
from transport.service import operator_requests
from transport.wire import codec, keys, operator_messages, qos
from transport.wire import msgtypes as t
from transport.wire.errors import SessionError
from transport.wire.session import free_tcp_endpoint, open_session, session_config

ROBOT = "loopback"


def _pair() -> tuple[zenoh.Session, zenoh.Session]:
    endpoint = free_tcp_endpoint()
    controller = open_session(listen=[endpoint])
    try:
        console = open_session(connect=[endpoint])
    except BaseException:
        controller.close()
        raise
    return controller, console


def _wait(predicate: Callable[[], bool], timeout: float = 5.0) -> bool:
    return holds_within(predicate, timeout, 0.01)


def test_operator_command_over_zenoh() -> None:
    controller, console = _pair()
    received: queue.Queue = queue.Queue()
    try:
        # The callback runs on a Zenoh thread: decode there, hand the result over.
        sub = controller.declare_subscriber(
            keys.operator(ROBOT),
            lambda sample: received.put(codec.decode_sample(sample, t.OPERATOR_COMMAND)),
        )
        pub = console.declare_publisher(
            keys.operator(ROBOT),
            encoding=codec.encoding_of(t.OPERATOR_COMMAND),
            **qos.OPERATOR.publisher_options(),
        )
        assert _wait(lambda: pub.matching_status.matching)
        msg = operator_messages.operator_command_to_msg(
            (0.05, 0.01), (0.2, 0.0, 0.1), stamp=time.monotonic(), seq=1, console_id="c1"
        )
        pub.put(codec.encode(msg))
        decoded, reason = received.get(timeout=5.0)
        assert reason == ""
        op = operator_requests.msg_to_operator_input(decoded)
        assert op.seq == 1
        assert tuple(op.tool_velocity) == (0.05, 0.01)
        assert decoded.console_id == "c1"
        sub.undeclare()
        pub.undeclare()
    finally:
        console.close()
        controller.close()


def test_mode_request_is_acknowledged_through_a_query() -> None:
    controller, console = _pair()
    try:

        def on_query(query: zenoh.Query) -> None:
            request, reason = codec.decode_safe(query.payload, t.MODE_REQUEST, query.encoding)
            reply = operator_messages.mode_reply(
                request.seq if request else 0, request is not None, reason, "idle"
            )
            query.reply(
                query.key_expr,
                codec.encode(reply),
                encoding=codec.encoding_of(t.MODE_REPLY),
                **qos.MODE.reply_options(),
            )

        queryable = controller.declare_queryable(keys.mode(ROBOT), on_query)
        replies = []
        for attempt in range(50):  # the queryable's declaration reaches the console first
            request = operator_messages.mode_request_to_msg(
                "estop", stamp=1.0, seq=attempt, console_id="c1"
            )
            replies = list(
                console.get(
                    keys.mode(ROBOT),
                    payload=codec.encode(request),
                    encoding=codec.encoding_of(t.MODE_REQUEST),
                    timeout=2.0,
                    **qos.MODE.put_options(),
                )
            )
            if replies:
                break
            time.sleep(0.02)
        assert len(replies) == 1
        reply, reason = codec.decode_sample(replies[0].ok, t.MODE_REPLY)
        assert reason == ""
        assert reply.accepted and reply.mode == "idle"
        queryable.undeclare()
    finally:
        console.close()
        controller.close()


def test_listening_twice_names_the_endpoint() -> None:
    endpoint = free_tcp_endpoint()
    first = open_session(listen=[endpoint])
    try:
        with pytest.raises(SessionError, match=f"cannot listen on {endpoint}"):
            open_session(listen=[endpoint]).close()
    finally:
        first.close()


def test_session_config_defaults_turn_scouting_off() -> None:
    config = session_config(listen=["tcp/127.0.0.1:0"])
    assert config.get_json("scouting/multicast/enabled") == "false"
    assert config.get_json("scouting/gossip/enabled") == "false"
    assert config.get_json("mode") == '"peer"'
    with pytest.raises(SessionError, match="tcp/127.0.0.1:7447"):
        session_config(listen=["127.0.0.1:7447"])
    with pytest.raises(SessionError, match="not a string"):
        session_config(listen="tcp/127.0.0.1:7447")  # type: ignore[arg-type]
    with pytest.raises(SessionError, match="client needs"):
        session_config(mode="client")
