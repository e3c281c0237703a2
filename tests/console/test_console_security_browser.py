"""The console over the network, in Debian's chromium (Playwright): a page of another local
origin that frames the console gets no websocket; over TLS the credential leaves the address for
a ``Secure`` session cookie and the page's wss websocket carries it."""

from __future__ import annotations

import http.client
import http.server
import os
import re
import shutil
import ssl
import subprocess
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import viser
import websockets.exceptions
from websockets.sync.client import connect as ws_connect

from bench.browser import CHROMIUM
from console.security import secure_viser_server
from tests.console.browser_actions import ACTION_TIMEOUT_MS, console_url
from tests.console.console_cli import free_port, start_console, stop, wait_output

SUBPROTOCOL = f"viser-v{viser.__version__}"
PAGE_WAIT = ACTION_TIMEOUT_MS  # [ms] a page on a loaded machine renders the GUI in software

pytestmark = pytest.mark.skipif(
    not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} missing (apt-get install -y chromium)"
)

FRAMING_PAGE = """<!doctype html><html><body>
<iframe src="http://127.0.0.1:{port}/" width="800" height="600"></iframe>
</body></html>"""


@pytest.fixture(scope="module")
def certificate(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A self-signed certificate for localhost and 127.0.0.1 (openssl): (cert, key)."""
    openssl = shutil.which("openssl")
    if openssl is None:
        pytest.skip("openssl missing (apt-get install -y openssl)")
    folder = tmp_path_factory.mktemp("tls")
    cert, key = folder / "cert.pem", folder / "key.pem"
    subprocess.run(
        [
            openssl, "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1",
            "-nodes", "-keyout", str(key), "-out", str(cert), "-days", "2",
            "-subj", "/CN=localhost", "-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1",
        ],
        check=True, capture_output=True, timeout=60,
    )  # fmt: skip
    return cert, key


def _serve(html: str) -> http.server.ThreadingHTTPServer:
    body = html.encode()

    class Page(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: object) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Page)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def test_a_page_of_another_local_origin_that_frames_the_console_gets_no_websocket(
    open_page: Callable[..., Any],
) -> None:
    # Loopback without a credential: the framed page would be the console's own page, its
    # websocket the console's own Origin; only the framing headers stand in the way.
    server = secure_viser_server("127.0.0.1", free_port(), label="test")
    port = server.get_port()
    framing = _serve(FRAMING_PAGE.format(port=port))
    try:
        page = open_page()
        blocked: list[str] = []
        messages: list[str] = []
        sockets: list[str] = []
        page.on("requestfailed", lambda r: blocked.append(f"{r.url} {r.failure}"))
        page.on("console", lambda m: messages.append(m.text))
        page.on("websocket", lambda ws: sockets.append(ws.url))
        page.goto(f"http://127.0.0.1:{framing.server_address[1]}/")
        deadline = time.monotonic() + 30.0
        while not blocked and time.monotonic() < deadline:
            page.wait_for_timeout(100)
        assert blocked == [f"http://127.0.0.1:{port}/ net::ERR_BLOCKED_BY_RESPONSE"], blocked
        assert any("frame-ancestors 'none'" in m for m in messages), messages
        assert [f.url for f in page.frames][1:] == ["chrome-error://chromewebdata/"]
        assert sockets == [] and server.get_clients() == {}
        page.close()

        page = open_page()  # the console opened directly connects
        page.goto(console_url(port))
        deadline = time.monotonic() + 30.0
        while not server.get_clients() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert len(server.get_clients()) == 1
        page.close()
    finally:
        framing.shutdown()
        server.stop()


def test_over_tls_the_token_leaves_the_url_for_a_secure_session_cookie(
    open_page: Callable[..., Any], certificate: tuple[Path, Path]
) -> None:
    cert, key = certificate
    port, output = free_port(), []
    tls = ("--tls-cert", str(cert), "--tls-key", str(key))
    proc = start_console(port, "--host", "0.0.0.0", *tls, output=output)  # credential generated
    try:
        text = wait_output(output, "?token=")
        assert f"omnisurf console at https://0.0.0.0:{port}" in text, text
        found = re.search(rf"open https://0\.0\.0\.0:{port}/\?token=([A-Za-z0-9_-]+) once", text)
        assert found is not None, text
        token = found.group(1)

        page = open_page(ignore_https_errors=True)
        context = page.context
        page.goto(f"https://127.0.0.1:{port}/?token={token}")
        page.get_by_role("button", name="E-STOP").wait_for(timeout=PAGE_WAIT)  # over wss
        assert page.url == f"https://127.0.0.1:{port}/"  # the redirect dropped the token
        assert token not in page.evaluate("window.location.href + document.cookie")
        (cookie,) = context.cookies()
        assert cookie["name"] == f"__Host-omnisurf_session_{port}"
        assert cookie["secure"] and cookie["httpOnly"] and cookie["sameSite"] == "Strict"
        assert 11.9 * 3600 < cookie["expires"] - time.time() <= 12 * 3600
        assert cookie["value"] != token

        client_tls = ssl.create_default_context(cafile=str(cert))
        conn = http.client.HTTPSConnection("127.0.0.1", port, context=client_tls, timeout=10)
        conn.request("GET", f"/?token={token}&x=1")
        response = conn.getresponse()
        assert response.status == 303 and response.getheader("Location") == "/?x=1"
        assert "; Secure" in response.getheader("Set-Cookie", "")

        url, origin = f"wss://127.0.0.1:{port}", f"https://127.0.0.1:{port}"
        session = {"Cookie": f"{cookie['name']}={cookie['value']}"}
        with ws_connect(
            url, ssl=client_tls, subprotocols=[SUBPROTOCOL], origin=origin,
            additional_headers=session, open_timeout=30,
        ):  # fmt: skip
            pass
        for refused in (
            {"origin": origin, "additional_headers": {"Cookie": f"{cookie['name']}={token}"}},
            {"origin": f"http://127.0.0.1:{port}", "additional_headers": session},
        ):
            with pytest.raises(websockets.exceptions.InvalidStatus) as exc:
                ws_connect(
                    url, ssl=client_tls, subprotocols=[SUBPROTOCOL], open_timeout=30, **refused
                ).close()
            assert exc.value.response.status_code in (401, 403)
        context.close()
    finally:
        stop(proc)
