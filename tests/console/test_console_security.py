"""The console's hardening (``console.security``): Origin allow-list, credential and session,
one credential per upgrade, the per-address backoff, the headers, no share tunnel, the refusals
of the CLI; checked with Debian's chromium (Playwright), the ``websockets`` client and the CLI."""

from __future__ import annotations

import http.client
import http.server
import os
import re
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import msgspec.msgpack
import pytest
import viser
import websockets.exceptions
from websockets.sync.client import connect as ws_connect

from bench.browser import CHROMIUM
from console.handshake import SECURITY_HEADERS
from console.security import secure_viser_server
from tests.console.browser_actions import ACTION_TIMEOUT_MS, console_url
from tests.console.console_cli import free_port, run_console, start_console, stop, wait_output

ROOT = Path(__file__).resolve().parents[2]
SUBPROTOCOL = f"viser-v{viser.__version__}"
TOKEN = "s3cret-console-token-of-32-chars"  # 32 URL-safe characters: 192 bits

pytestmark = pytest.mark.skipif(
    not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} missing (apt-get install -y chromium)"
)

HOSTILE_PAGE = """<!doctype html><html><head><title>pending</title></head><body><script>
const ws = new WebSocket("ws://127.0.0.1:{port}", ["{proto}"]);
ws.onopen = () => {{ document.title = "open"; }};
ws.onclose = () => {{ if (document.title !== "open") document.title = "closed"; }};
</script></body></html>"""


@pytest.fixture(scope="module")
def console_port() -> Iterator[int]:
    port = free_port()
    proc = start_console(port)
    yield port
    stop(proc)


def _status_of(url: str, **kwargs: object) -> int:
    """101 if the websocket upgrade succeeded, else the HTTP status of the refusal."""
    try:
        with ws_connect(url, subprotocols=[SUBPROTOCOL], open_timeout=5, **kwargs):
            return 101
    except websockets.exceptions.InvalidStatus as exc:
        return exc.response.status_code


def test_hostile_page_is_refused_own_page_connects(
    console_port: int, open_page: Callable[..., Any]
) -> None:
    page_html = HOSTILE_PAGE.format(port=console_port, proto=SUBPROTOCOL).encode()

    class Hostile(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.end_headers()
            self.wfile.write(page_html)

        def log_message(self, *args: object) -> None:
            pass

    hostile = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Hostile)
    threading.Thread(target=hostile.serve_forever, daemon=True).start()
    try:
        page = open_page()
        page.goto(f"http://127.0.0.1:{hostile.server_address[1]}/")
        page.wait_for_function("document.title !== 'pending'", timeout=ACTION_TIMEOUT_MS)
        assert page.title() == "closed"
        page.goto(console_url(console_port))
        page.get_by_role("button", name="E-STOP").wait_for(timeout=ACTION_TIMEOUT_MS)
        page.close()
    finally:
        hostile.shutdown()


def test_websocket_origin_allow_list(console_port: int) -> None:
    url = f"ws://127.0.0.1:{console_port}"
    assert _status_of(url, origin="http://evil.example:8080") == 403
    assert _status_of(url, origin=f"http://127.0.0.1:{console_port + 1}") == 403
    assert _status_of(url) == 403  # no Origin at all
    assert _status_of(url, origin=f"http://127.0.0.1:{console_port}") == 101
    assert _status_of(url, origin=f"http://localhost:{console_port}") == 101


def test_share_url_request_opens_no_tunnel() -> None:
    server = secure_viser_server("127.0.0.1", free_port(), label="test")
    try:
        policy = server.omnisurf_policy  # type: ignore[attr-defined]
        port = server.get_port()
        with ws_connect(
            f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], origin=f"http://127.0.0.1:{port}"
        ) as ws:
            ws.send(msgspec.msgpack.encode({"type": "ShareUrlRequest"}))
            deadline = time.monotonic() + 5.0
            while policy.share_refusals < 1 and time.monotonic() < deadline:
                time.sleep(0.02)
        assert policy.share_refusals == 1
        assert server._share_tunnel is None
        assert server.request_share_url() is None  # server-side code cannot open one either
        assert server._share_tunnel is None
    finally:
        server.stop()


def test_beyond_loopback_without_tls_refuses_to_start() -> None:
    done = run_console("--host", "0.0.0.0", "--credential", TOKEN)
    assert done.returncode == 2, done.stderr
    assert "beyond loopback without TLS" in done.stderr
    assert "--tls-cert PEM --tls-key PEM" in done.stderr and "--insecure" in done.stderr
    done = run_console("--host", "0.0.0.0")  # no credential either: TLS is named all the same
    assert done.returncode == 2 and "--tls-cert" in done.stderr


def test_tls_options_refused_with_the_reason() -> None:
    done = run_console("--tls-cert", "README.md")
    assert done.returncode == 2 and "TLS needs both --tls-cert and --tls-key" in done.stderr
    done = run_console("--tls-cert", "README.md", "--tls-key", "README.md")
    assert done.returncode == 2, done.stderr
    assert "TLS certificate README.md with key README.md not loaded" in done.stderr


def test_a_credential_under_128_bits_refuses_to_start() -> None:
    done = run_console("--credential", "Zq" * 10 + "Z")  # 21 URL-safe characters: 126 bits
    assert done.returncode == 2, done.stderr
    assert "126 bits, at least 128 are needed" in done.stderr
    assert "22 or more characters" in done.stderr and "32 or more hex digits" in done.stderr
    done = run_console("--credential", "ab12" * 7 + "abc")  # 31 hex digits: 124 bits
    assert done.returncode == 2 and "124 bits, at least 128" in done.stderr


def test_insecure_beyond_loopback_warns_and_prints_a_generated_credential_once() -> None:
    port, output = free_port(), []
    proc = start_console(port, "--host", "0.0.0.0", "--insecure", output=output)
    try:
        text = wait_output(output, "?token=")
        assert "--insecure: the console on 0.0.0.0 speaks plain HTTP" in text, text
        found = re.search(rf"open http://0\.0\.0\.0:{port}/\?token=([A-Za-z0-9_-]+) once", text)
        assert found is not None, text
        token = found.group(1)
        assert len(token) >= 22 and text.count(token) == 1
        url, origin = f"ws://127.0.0.1:{port}", f"http://127.0.0.1:{port}"
        assert _status_of(f"{url}/?token={token}", origin=origin) == 101
    finally:
        stop(proc)


def test_credential_is_required_on_the_websocket(open_page: Callable[..., Any]) -> None:
    port = free_port()
    env = {**os.environ, "OMNISURF_CONSOLE_TOKEN": TOKEN}
    proc = start_console(port, "--host", "0.0.0.0", "--insecure", env=env)
    try:
        url, origin = f"ws://127.0.0.1:{port}", f"http://127.0.0.1:{port}"
        assert _status_of(url, origin=origin) == 401
        assert _status_of(f"{url}/?token=wrong", origin=origin) == 401
        assert _status_of(f"{url}/?token={TOKEN}", origin="http://evil.example") == 403
        assert _status_of(f"{url}/?token={TOKEN}", origin=origin) == 101
        # The credential is no cookie any more: only a session id the page exchange gave.
        raw = {"Cookie": f"omnisurf_session_{port}={TOKEN}"}
        assert _status_of(url, origin=origin, additional_headers=raw) == 401
        session = _exchange(port, TOKEN)
        assert _status_of(url, origin=origin, additional_headers={"Cookie": session}) == 101

        page = open_page()
        page.goto(console_url(port))  # no token: the GUI never arrives
        page.wait_for_timeout(1500)
        assert page.get_by_role("button", name="E-STOP").count() == 0
        page.goto(f"http://127.0.0.1:{port}/?token={TOKEN}")  # the session cookie, a redirect
        page.get_by_role("button", name="E-STOP").wait_for(timeout=ACTION_TIMEOUT_MS)
        assert page.url == f"http://127.0.0.1:{port}/"
        page.close()
    finally:
        stop(proc)


def _exchange(port: int, token: str, host: str = "127.0.0.1") -> str:
    """Opens ``/?token=``; returns the session cookie (``name=value``) of the 303 answer."""
    conn = http.client.HTTPConnection(host, port, timeout=10)
    conn.request("GET", f"/?token={token}")
    response = conn.getresponse()
    response.read()
    conn.close()
    assert response.status == 303, response.status
    assert response.getheader("Location") == "/"
    return response.getheader("Set-Cookie", "").split(";")[0]


@pytest.fixture
def guarded() -> Iterator[tuple[int, Any]]:
    """A console server on loopback with the credential ``TOKEN``: (port, its policy)."""
    server = secure_viser_server("127.0.0.1", free_port(), TOKEN, label="test")
    try:
        yield server.get_port(), server.omnisurf_policy  # type: ignore[attr-defined]
    finally:
        server.stop()


def test_two_credentials_in_one_upgrade_are_refused_one_right(guarded: tuple[int, Any]) -> None:
    port, _ = guarded
    url, origin = f"ws://127.0.0.1:{port}", f"http://127.0.0.1:{port}"
    assert _status_of(f"{url}/?token=wrong&token={TOKEN}", origin=origin) == 401
    assert _status_of(f"{url}/?token={TOKEN}&token=wrong", origin=origin) == 401
    assert _status_of(f"{url}/?token={TOKEN}&token={TOKEN}", origin=origin) == 401
    session = _exchange(port, TOKEN)
    both = {"Cookie": session}
    assert _status_of(f"{url}/?token={TOKEN}", origin=origin, additional_headers=both) == 401
    twice = {"Cookie": f"{session}; {session}"}
    assert _status_of(url, origin=origin, additional_headers=twice) == 401
    assert _status_of(url, origin=origin, additional_headers=both) == 101  # each alone: accepted
    assert _status_of(f"{url}/?token={TOKEN}", origin=origin) == 101
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)  # and on the page exchange
    conn.request("GET", f"/?token=wrong&token={TOKEN}")
    assert conn.getresponse().status == 401


def test_the_21st_failed_upgrade_from_one_address_in_a_minute_gets_429(
    guarded: tuple[int, Any],
) -> None:
    port, policy = guarded
    url, origin = f"ws://127.0.0.1:{port}", f"http://127.0.0.1:{port}"
    for _ in range(5):  # one wrong value, again and again, is one guess
        assert _status_of(f"{url}/?token=wrong-0", origin=origin) == 401
    for n in range(1, 20):
        assert _status_of(f"{url}/?token=wrong-{n}", origin=origin) == 401, n
    assert policy.backoff.retry_after("127.0.0.1", time.monotonic()) > 0.0
    try:  # the 21st: refused before any check, the right credential too
        with ws_connect(f"{url}/?token={TOKEN}", subprotocols=[SUBPROTOCOL], origin=origin):
            pytest.fail("the 21st upgrade was accepted")
    except websockets.exceptions.InvalidStatus as exc:
        assert exc.response.status_code == 429
        assert 1 <= int(exc.response.headers["Retry-After"]) <= 61
    assert _status_of(f"{url}/?token=wrong-21", origin=origin) == 429
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)  # the page exchange too
    conn.request("GET", f"/?token={TOKEN}")
    assert conn.getresponse().status == 429
    # Another address is not held back (the loopback network is all of 127.0.0.0/8).
    other = {"source_address": ("127.0.0.2", 0)}
    assert _status_of(f"{url}/?token={TOKEN}", origin=origin, **other) == 101


def test_every_response_forbids_framing(guarded: tuple[int, Any]) -> None:
    port, _ = guarded
    for path, status in (("/", 200), (f"/?token={TOKEN}", 303), ("/?token=wrong", 401)):
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        conn.request("GET", path)
        response = conn.getresponse()
        response.read()
        assert response.status == status, path
        assert response.getheader("X-Frame-Options") == "DENY", path
        assert response.getheader("Content-Security-Policy") == "frame-ancestors 'none'", path
        for name, value in SECURITY_HEADERS.items():
            assert response.getheader(name) == value, (path, name)
    try:  # a refused upgrade's answer too
        with ws_connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], origin="http://x"):
            pytest.fail("accepted")
    except websockets.exceptions.InvalidStatus as exc:
        assert exc.response.status_code == 403
        assert exc.response.headers["X-Frame-Options"] == "DENY"


def test_a_busy_port_is_refused_instead_of_moving_to_the_next() -> None:
    import socket

    blocker = socket.create_server(("127.0.0.1", 0))
    port = blocker.getsockname()[1]
    try:
        with pytest.raises(OSError, match=f"port {port} on 127.0.0.1 is busy"):
            secure_viser_server("127.0.0.1", port, label="test")
        done = subprocess.run(
            [sys.executable, "-m", "omnisurf_cli.main", "console", "--port", str(port)],
            cwd=ROOT, capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert done.returncode == 2 and f"port {port} on 127.0.0.1 is busy" in done.stderr
    finally:
        blocker.close()
