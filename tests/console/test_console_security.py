"""The console's hardening (``console.security``): Origin allow-list, credential, no share
tunnel; checked with Debian's chromium (Playwright), the ``websockets`` client and the CLI."""

from __future__ import annotations

import http.server
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import msgspec.msgpack
import pytest
import viser
import websockets.exceptions
from websockets.sync.client import connect as ws_connect

from bench.browser import CHROMIUM, CHROMIUM_ARGS
from console.security import TOKEN_COOKIE, secure_viser_server
from transport.wire.session import free_tcp_endpoint

ROOT = Path(__file__).resolve().parents[2]
SUBPROTOCOL = f"viser-v{viser.__version__}"
TOKEN = "s3cret-console-token"

pytestmark = pytest.mark.skipif(
    not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} missing (apt-get install -y chromium)"
)
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright not installed")

HOSTILE_PAGE = """<!doctype html><html><head><title>pending</title></head><body><script>
const ws = new WebSocket("ws://127.0.0.1:{port}", ["{proto}"]);
ws.onopen = () => {{ document.title = "open"; }};
ws.onclose = () => {{ if (document.title !== "open") document.title = "closed"; }};
</script></body></html>"""


def _free_port() -> int:
    return int(free_tcp_endpoint().rsplit(":", 1)[1])


def _start_console(
    port: int, *extra: str, env: dict[str, str] | None = None
) -> subprocess.Popen[str]:
    """``omnisurf console`` joined to no controller (the GUI is built without one)."""
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "omnisurf_cli.main",
            "console",
            "--port",
            str(port),
            "--connect",
            free_tcp_endpoint(),
            *extra,
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, **(env or {})},
    )
    assert proc.stdout is not None
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        if re.search(r"omnisurf console at http://", line):
            threading.Thread(target=proc.stdout.read, daemon=True).start()  # keep draining
            return proc
    proc.kill()
    pytest.fail("omnisurf console did not print its URL")


def _stop(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture(scope="module")
def console_port() -> Iterator[int]:
    port = _free_port()
    proc = _start_console(port)
    yield port
    _stop(proc)


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


def _status_of(url: str, **kwargs: object) -> int:
    """101 if the websocket upgrade succeeded, else the HTTP status of the refusal."""
    try:
        with ws_connect(url, subprotocols=[SUBPROTOCOL], open_timeout=5, **kwargs):
            return 101
    except websockets.exceptions.InvalidStatus as exc:
        return exc.response.status_code


def test_hostile_page_is_refused_own_page_connects(console_port: int, browser: object) -> None:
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
        page = browser.new_page()  # type: ignore[attr-defined]
        page.goto(f"http://127.0.0.1:{hostile.server_address[1]}/")
        page.wait_for_function("document.title !== 'pending'", timeout=10_000)
        assert page.title() == "closed"
        page.goto(f"http://127.0.0.1:{console_port}/")
        page.get_by_role("button", name="E-STOP").wait_for(timeout=20_000)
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
    server = secure_viser_server("127.0.0.1", _free_port(), label="test")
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


def test_beyond_loopback_without_credential_refuses_to_start() -> None:
    env = {k: v for k, v in os.environ.items() if k != "OMNISURF_CONSOLE_TOKEN"}
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "omnisurf_cli.main",
            "console",
            "--host",
            "0.0.0.0",
            "--port",
            str(_free_port()),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
        timeout=30,
    )
    assert done.returncode == 2
    assert "--credential" in done.stderr


def test_credential_is_required_on_the_websocket(browser: object) -> None:
    port = _free_port()
    proc = _start_console(port, "--host", "0.0.0.0", env={"OMNISURF_CONSOLE_TOKEN": TOKEN})
    try:
        url, origin = f"ws://127.0.0.1:{port}", f"http://127.0.0.1:{port}"
        assert _status_of(url, origin=origin) == 401
        assert _status_of(f"{url}/?token=wrong", origin=origin) == 401
        assert _status_of(f"{url}/?token={TOKEN}", origin="http://evil.example") == 403
        assert _status_of(f"{url}/?token={TOKEN}", origin=origin) == 101
        cookie = {"Cookie": f"{TOKEN_COOKIE}={TOKEN}"}
        assert _status_of(url, origin=origin, additional_headers=cookie) == 101

        page = browser.new_page()  # type: ignore[attr-defined]
        page.goto(f"http://127.0.0.1:{port}/")  # no token: the GUI never arrives
        page.wait_for_timeout(1500)
        assert page.get_by_role("button", name="E-STOP").count() == 0
        page.goto(f"http://127.0.0.1:{port}/?token={TOKEN}")  # sets the cookie
        page.get_by_role("button", name="E-STOP").wait_for(timeout=20_000)
        page.close()
    finally:
        _stop(proc)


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
