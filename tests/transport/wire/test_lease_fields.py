"""The lease's fields on the wire: every command carries ``lease_token``, E-stop, reset and
acquire a ``console_secret``; the reply to an acquire carries the token, the lease's public id and
the controller's stamp; the status the holder's name and the lease id. A bad token or secret is
refused naming its length, never its characters."""

from __future__ import annotations

from typing import Any

import pytest

from transport.wire import codec, controller_messages, operator_messages
from transport.wire import msgtypes as t
from transport.wire.geometry import seconds

TOKEN = "5e" * 16  # fixed: a test id shows it, and parallel workers must collect the same ids
SECRET = "c0" * 16


def _through(msg: Any) -> Any:
    decoded, reason = codec.decode_safe(codec.encode(msg), msg.__msgtype__)
    assert decoded is not None, reason
    return decoded


def _commands(token: str, secret: str = "") -> list[Any]:
    return [
        operator_messages.operator_command_to_msg(
            (0.0, 0.0), (0.0, 0.0, 0.0), stamp=1.0, seq=1, console_id="c", lease_token=token
        ),
        operator_messages.mode_request_to_msg(
            "estop", stamp=1.0, seq=2, console_id="c", lease_token=token, console_secret=secret
        ),
        operator_messages.parameter_change_to_msg(
            {"force_setpoint": 20.0}, stamp=1.0, seq=3, console_id="c", lease_token=token
        ),
        operator_messages.trajectory_request_msg(
            "spiral",
            0.03,
            stamp=1.0,
            seq=4,
            console_id="c",
            lease_token=token,
            pitch=0.02,
            outer_radius=0.1,
            direction="ccw",
        ),
        operator_messages.lease_request_to_msg(
            "acquire", stamp=1.0, seq=5, console_id="c", lease_token=token, console_secret=secret
        ),
    ]


def test_every_command_carries_its_token_and_the_stops_a_secret() -> None:
    for msg in _commands(TOKEN, SECRET):
        decoded = _through(msg)
        assert decoded.lease_token == TOKEN, msg.__msgtype__
        if hasattr(decoded, "console_secret"):
            assert decoded.console_secret == SECRET
    for msg in _commands(""):  # a first acquire, or a console without the lease
        assert _through(msg).lease_token == ""


def test_the_acquire_reply_and_the_status_carry_the_lease() -> None:
    reply = _through(
        operator_messages.lease_reply(
            True, holder="op", lease_token=TOKEN, lease_id="0123abcd", stamp=12.5
        )
    )
    assert (reply.holder, reply.lease_token, reply.lease_id) == ("op", TOKEN, "0123abcd")
    assert seconds(reply.stamp) == 12.5
    status = _through(
        controller_messages.status_msg(
            stamp=1.0,
            controller_id="x",
            robot="sim",
            target="sim",
            lease_holder="op",
            lease_id="0123abcd",
        )
    )
    assert (status.lease_holder, status.lease_id) == ("op", "0123abcd")


@pytest.mark.parametrize(
    ("token", "secret", "words"),
    [
        ("a" * 65, "", "lease_token of 65 characters (not shown)"),
        ("tok\u00e9n" * 4, "", "lease_token of 20 characters (not shown)"),
        ("tok\nen", "", "lease_token of 6 characters"),
        (TOKEN, "short", "console_secret of 5 characters (not shown): allowed empty or 16-64"),
        (TOKEN, "s" * 65, "console_secret of 65 characters"),
    ],
)
def test_bad_tokens_and_secrets_are_refused_without_being_shown(
    token: str, secret: str, words: str
) -> None:
    for msg in _commands(token, secret):
        has_secret = hasattr(msg, "console_secret")
        if "console_secret" in words and not has_secret:
            continue
        decoded, reason = codec.decode_safe(codec.encode(msg), msg.__msgtype__)
        assert decoded is None and words in reason, (msg.__msgtype__, reason)
        assert (token not in reason) and (not secret or secret not in reason)


def test_a_lease_reply_with_an_absurd_token_is_refused() -> None:
    data = codec.encode(operator_messages.lease_reply(True, lease_token="x" * 65))
    decoded, reason = codec.decode_safe(data, t.LEASE_REPLY)
    assert decoded is None and "lease_token of 65 characters" in reason
