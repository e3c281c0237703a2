"""The rules behind the console's hardening, without a browser: the credential's bound
(``console.credential``), the backoff window (``console.backoff``), session expiry
(``console.sessions``, and a live websocket closed when its session ends), the bind refusals
(``console.security.check_bind``)."""

from __future__ import annotations

import http.client
import time

import pytest
import viser
import websockets.exceptions
from websockets.sync.client import connect as ws_connect

from console.backoff import FailureBackoff, address_key
from console.credential import MIN_BITS, check_credential, credential_bits, new_credential
from console.security import check_bind, secure_viser_server
from console.sessions import SessionStore
from transport.wire.session import free_tcp_endpoint

SUBPROTOCOL = f"viser-v{viser.__version__}"
TOKEN = "Zq" * 11  # 22 URL-safe characters: 132 bits


def test_a_credential_needs_128_bits_22_url_safe_characters_or_32_hex_digits() -> None:
    assert credential_bits("Zq" * 11) == pytest.approx(132.0)
    assert credential_bits("ab" * 16) == pytest.approx(128.0)  # hex digits count 4 bits each
    check_credential("Zq" * 11)
    check_credential("ab" * 16)
    with pytest.raises(ValueError, match="126 bits, at least 128 are needed"):
        check_credential("Zq" * 10 + "Z")
    with pytest.raises(ValueError, match="88 bits, at least 128"):
        check_credential("A" * 22)  # all hex digits: 22 of them are only 88 bits
    with pytest.raises(ValueError, match="124 bits"):
        check_credential("ab" * 15 + "a")
    with pytest.raises(ValueError, match="outside A-Z a-z 0-9 - _"):
        check_credential("Zq" * 11 + "&x")
    generated = [new_credential() for _ in range(50)]
    assert len(set(generated)) == 50
    assert all(len(c) == 32 and credential_bits(c) >= MIN_BITS for c in generated)


def test_bind_refusals_name_how_to_fix_them() -> None:
    check_bind("127.0.0.1", None, tls=False)  # loopback: plain HTTP, no credential
    check_bind("::1", TOKEN, tls=False)
    with pytest.raises(ValueError, match="without TLS.*--tls-cert PEM --tls-key PEM"):
        check_bind("0.0.0.0", TOKEN, tls=False)
    check_bind("0.0.0.0", TOKEN, tls=False, insecure=True)  # a warning, no refusal
    check_bind("192.168.1.10", TOKEN, tls=True)
    with pytest.raises(ValueError, match="needs a credential"):
        check_bind("192.168.1.10", None, tls=True)
    with pytest.raises(ValueError, match="at least 128"):
        check_bind("127.0.0.1", "short", tls=False)  # the bound holds on loopback too


def test_backoff_refuses_after_20_distinct_failures_until_the_minute_clears() -> None:
    b = FailureBackoff()
    for n in range(20):
        assert b.retry_after("10.0.0.1", 100.0 + n) == 0.0
        b.fail("10.0.0.1", f"guess-{n}", 100.0 + n)
    # The 21st attempt, at 120 s: refused until the first failure (at 100 s) is a minute old.
    assert b.retry_after("10.0.0.1", 120.0) == pytest.approx(40.0)
    assert b.retry_after("10.0.0.2", 120.0) == 0.0  # another address
    assert b.retry_after("10.0.0.1", 159.9) > 0.0
    assert b.retry_after("10.0.0.1", 160.0) == 0.0  # one guess more, then refused again
    b.fail("10.0.0.1", "guess-20", 160.0)
    assert b.retry_after("10.0.0.1", 160.5) == pytest.approx(0.5)
    assert b.retry_after("10.0.0.1", 300.0) == 0.0
    assert b.addresses() == 0  # forgotten once the window cleared


def test_backoff_counts_a_repeated_value_once_and_no_value_never() -> None:
    b = FailureBackoff()
    for n in range(100):  # a tab left open with a stale cookie, retrying every second
        b.fail("10.0.0.1", "stale-session", float(n) * 0.5)
    assert b.retry_after("10.0.0.1", 50.0) == 0.0
    assert b.fail("10.0.0.1", "another", 50.0) == 2


def test_backoff_memory_is_bounded_and_ipv6_counts_per_64() -> None:
    b = FailureBackoff(max_addresses=100)
    for n in range(1000):
        b.fail(f"10.0.{n // 256}.{n % 256}", "x", float(n) * 0.001)
    assert b.addresses() == 100
    for n in range(25):  # every address of one /64 is one address to the backoff
        b.fail(f"2001:db8::{n:x}", f"guess-{n}", 10.0)
    assert b.retry_after("2001:db8::ffff:1", 10.0) > 0.0
    assert b.retry_after("2001:db8:0:1::1", 10.0) == 0.0
    assert address_key("::ffff:10.1.2.3") == "10.1.2.3"
    assert address_key("2001:db8::7") == "2001:db8::/64"


def test_sessions_expire_on_the_server_and_are_bounded() -> None:
    store = SessionStore(lifetime=10.0, max_sessions=3)
    first = store.issue(0.0)
    assert store.remaining(first, 4.0) == pytest.approx(6.0)
    assert store.remaining(first, 10.0) == 0.0  # expired: forgotten
    assert store.remaining(first, 5.0) == 0.0
    ids = [store.issue(20.0 + n) for n in range(4)]
    assert len(store) == 3 and store.remaining(ids[0], 24.0) == 0.0  # the oldest went
    assert all(store.remaining(i, 24.0) > 0.0 for i in ids[1:])
    assert store.remaining("made-up", 24.0) == 0.0


def test_a_websocket_of_a_session_is_closed_when_the_session_expires() -> None:
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    server = secure_viser_server("127.0.0.1", port, TOKEN, session_lifetime=3.0, label="test")
    try:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        conn.request("GET", f"/?token={TOKEN}")
        response = conn.getresponse()
        cookie = response.getheader("Set-Cookie", "")
        assert response.status == 303 and "Max-Age=3;" in cookie
        options = {
            "subprotocols": [SUBPROTOCOL],
            "origin": f"http://127.0.0.1:{port}",
            "additional_headers": {"Cookie": cookie.split(";")[0]},
        }
        opened = time.monotonic()
        ws = ws_connect(f"ws://127.0.0.1:{port}", **options)  # type: ignore[arg-type]
        with ws, pytest.raises(websockets.exceptions.ConnectionClosed) as closed:
            while time.monotonic() - opened < 30.0:  # viser's messages, then the close
                ws.recv(timeout=30.0)
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 1008
        assert 2.0 < time.monotonic() - opened < 30.0
        with pytest.raises(websockets.exceptions.InvalidStatus) as refused:
            ws_connect(f"ws://127.0.0.1:{port}", **options).close()  # type: ignore[arg-type]
        assert refused.value.response.status_code == 401
    finally:
        server.stop()


def test_the_redirect_drops_only_the_token_and_stays_on_this_host() -> None:
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    server = secure_viser_server("127.0.0.1", port, TOKEN, label="test")
    try:
        for path, location in (
            (f"/?token={TOKEN}", "/"),
            (f"/?a=1&token={TOKEN}&b=", "/?a=1&b="),
            (f"//evil.example/?token={TOKEN}", "/"),  # never a URL of another host
        ):
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
            conn.request("GET", path)
            response = conn.getresponse()
            assert response.status == 303, path
            assert response.getheader("Location") == location, path
            assert response.getheader("Cache-Control") == "no-store"
            conn.close()
    finally:
        server.stop()
