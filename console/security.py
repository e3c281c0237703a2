"""Hardening of the console's viser server: Origin allow-list, credential, no share tunnel.

viser 1.1 binds where it is told, has no authentication and no Origin check (a page from any
other origin can open its websocket and move the controls), and any client can ask it for a
public share tunnel. :func:`secure_viser_server` builds a ``viser.ViserServer`` with three
protections:

* **Origin allow-list** on the websocket upgrade: only ``http://<host>:<port>``,
  ``http://127.0.0.1:<port>`` and ``http://localhost:<port>`` of this console (the port it
  actually bound) are accepted, plus origins given in ``allowed_origins``; any other Origin,
  or none, gets HTTP 403 before the upgrade.
* **Credential** (required by :func:`check_bind` when bound beyond loopback, optional
  otherwise): the websocket upgrade must carry the token, as the query parameter ``?token=``
  of the websocket URL (non-browser clients) or as the cookie ``omnisurf_console_token``. viser's
  browser client drops the page's query string when it builds the websocket URL, so the
  browser flow is: open ``http://<host>:<port>/?token=<TOKEN>`` once; the page response then
  sets the cookie (``HttpOnly; SameSite=Strict``) and the client's websocket carries it. A
  missing or wrong token gets HTTP 401. The static page itself stays readable without a token
  (it is viser's stock client; all state flows over the websocket).
* **No share tunnel**: viser's ``ShareUrlRequest`` / ``ShareUrlDisconnect`` handlers are
  removed and replaced by ones that only log and count the refusal, and the server's
  ``request_share_url`` is replaced by a refusal, so neither a client nor server code can open
  a public tunnel.

How it hooks into viser 1.1 (``viser/infra/_infra.py``): ``WebsockServer._background_worker``
calls ``websockets.asyncio.server.serve(ws_handler, host, port, process_request=...)`` from its
own thread while ``ViserServer.__init__`` waits for it to bind. For the duration of that
constructor only (under a module lock), ``websockets.asyncio.server.serve`` is replaced by a
wrapper that recognises viser's call by its handler's ``__qualname__`` and wraps the
``process_request`` it passes (viser's static-file server) with the checks above; other callers
pass through unchanged. If viser did not go through the wrapper (another viser version), the
server is stopped and :class:`RuntimeError` raised: the hook fails closed.

What it does not do: TLS (the token crosses the network in clear text beyond loopback; put the
console behind a TLS proxy or an SSH tunnel), rate limiting, or per-user roles. On loopback
without a credential, a local process can still connect by sending the console's own Origin.
"""

from __future__ import annotations

import hmac
import http
import ipaddress
import logging
import threading
from collections.abc import Callable, Iterable
from http.cookies import SimpleCookie
from typing import Any
from urllib.parse import parse_qs, urlsplit

import viser
import websockets.asyncio.server as ws_server
from viser import _messages

log = logging.getLogger(__name__)

TOKEN_ENV = "OMNISURF_CONSOLE_TOKEN"
TOKEN_PARAM = "token"
TOKEN_COOKIE = "omnisurf_console_token"
LOOPBACK_NAMES = ("localhost",)
_VISER_HANDLER_QUALNAME = "WebsockServer._background_worker.<locals>.ws_handler"

_patch_lock = threading.Lock()

ProcessRequest = Callable[[Any, Any], Any]


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address or name (127.0.0.0/8, ::1, localhost)."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_bind(host: str, credential: str | None) -> None:
    """Refuses a bind beyond loopback without a credential.

    Args:
        host: the address the console binds.
        credential: the token, or None.

    Raises:
        ValueError: ``host`` is not loopback and ``credential`` is empty.
    """
    if not is_loopback(host) and not credential:
        raise ValueError(
            f"--host {host} is beyond loopback: the console needs a credential, give "
            f"--credential TOKEN or set {TOKEN_ENV}"
        )


def _url_host(host: str) -> str:
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


class ConsolePolicy:
    """The checks on a websocket upgrade, and the refusals of share-tunnel requests.

    Args:
        host: the address the server binds.
        credential: the token every websocket upgrade must carry, or None for none.
        allowed_origins: further accepted origins, e.g. ``["http://robot-pc.lan:8080"]``.
    """

    def __init__(
        self, host: str, credential: str | None = None, allowed_origins: Iterable[str] = ()
    ) -> None:
        self.host = host
        self.credential = credential or None
        self.extra_origins = {o.rstrip("/").lower() for o in allowed_origins}
        self.share_refusals = 0
        self.installed = False

    def origins(self, port: int) -> set[str]:
        """The accepted Origin values for a server on ``port``."""
        hosts = {_url_host(self.host), "127.0.0.1", "localhost"}
        return {f"http://{h}:{port}".lower() for h in hosts} | self.extra_origins

    def token_ok(self, request: Any) -> bool:
        """Whether the request carries the credential (query ``token`` or the cookie)."""
        if self.credential is None:
            return True
        given = parse_qs(urlsplit(request.path).query).get(TOKEN_PARAM, [])
        cookie = SimpleCookie()
        try:
            cookie.load(request.headers.get("Cookie", ""))
        except Exception:  # malformed cookie header: treat as absent
            cookie = SimpleCookie()
        if TOKEN_COOKIE in cookie:
            given.append(cookie[TOKEN_COOKIE].value)
        want = self.credential.encode()
        return any(hmac.compare_digest(g.encode(), want) for g in given)

    def refusal(self, connection: Any, request: Any) -> tuple[int, str] | None:
        """The (HTTP status, reason) refusing a websocket upgrade, or None to accept it."""
        port = connection.local_address[1]
        origin = request.headers.get("Origin", "").rstrip("/").lower()
        if origin not in self.origins(port):
            return http.HTTPStatus.FORBIDDEN, f"origin {origin or '(none)'} not allowed"
        if not self.token_ok(request):
            return http.HTTPStatus.UNAUTHORIZED, "missing or wrong console token"
        return None

    def wrap(self, inner: ProcessRequest | None) -> ProcessRequest:
        """Wraps viser's ``process_request`` (its static-file server) with the checks."""

        def process_request(connection: Any, request: Any) -> Any:
            if request.headers.get("Upgrade", "").lower() == "websocket":
                refused = self.refusal(connection, request)
                if refused is not None:
                    status, reason = refused
                    log.warning("refused websocket from %s: %s", connection.remote_address, reason)
                    return connection.respond(status, reason + "\n")
                return None
            response = inner(connection, request) if inner is not None else None
            if response is not None and self.credential is not None and self.token_ok(request):
                query = parse_qs(urlsplit(request.path).query)
                if query.get(TOKEN_PARAM):  # a page opened with ?token=: hand over the cookie
                    response.headers["Set-Cookie"] = (
                        f"{TOKEN_COOKIE}={self.credential}; Path=/; HttpOnly; SameSite=Strict"
                    )
            return response

        return process_request

    def refuse_share(self, client_id: Any = None, message: Any = None) -> None:
        """Refuses a share-tunnel request (a message handler and ``request_share_url``)."""
        self.share_refusals += 1
        log.warning(
            "refused a share-tunnel request (client %s): the console stays private", client_id
        )


def _serve_wrapper(policy: ConsolePolicy, real_serve: Any) -> Callable[..., Any]:
    def serve(handler: Any, *args: Any, **kwargs: Any) -> Any:
        if getattr(handler, "__qualname__", "").endswith(_VISER_HANDLER_QUALNAME):
            kwargs["process_request"] = policy.wrap(kwargs.get("process_request"))
            policy.installed = True
        return real_serve(handler, *args, **kwargs)

    return serve


def _neutralise_share(server: viser.ViserServer, policy: ConsolePolicy) -> None:
    websock = server._websock_server
    for cls in (_messages.ShareUrlRequest, _messages.ShareUrlDisconnect):
        if cls in websock._incoming_handlers:
            websock.unregister_handler(cls)
        websock.register_handler(cls, policy.refuse_share)

    def request_share_url(verbose: bool = True) -> str | None:
        policy.refuse_share("server")
        return None

    server.request_share_url = request_share_url  # type: ignore[method-assign]


def secure_viser_server(
    host: str,
    port: int,
    credential: str | None = None,
    allowed_origins: Iterable[str] = (),
    **viser_kwargs: Any,
) -> viser.ViserServer:
    """A ``viser.ViserServer`` with the Origin check, credential and share refusal.

    Args:
        host: address to bind.
        port: port to bind; a busy one is refused (viser would move to the next free one, and
            the operator would open the wrong page or none).
        credential: token required on every websocket upgrade; required beyond loopback.
        allowed_origins: further accepted origins (e.g. the machine's LAN name).
        **viser_kwargs: passed to ``viser.ViserServer`` (e.g. ``label``).

    Returns:
        The started server; its policy is ``server.omnisurf_policy``.

    Raises:
        ValueError: bound beyond loopback without a credential.
        OSError: the port is busy.
        RuntimeError: the hook did not take (an unsupported viser version).
    """
    check_bind(host, credential)
    policy = ConsolePolicy(host, credential, allowed_origins)
    with _patch_lock:
        real_serve = ws_server.serve
        ws_server.serve = _serve_wrapper(policy, real_serve)  # type: ignore[misc,assignment]
        try:
            server = viser.ViserServer(host=host, port=port, **viser_kwargs)
        finally:
            ws_server.serve = real_serve  # type: ignore[misc]
    if port and server.get_port() != port:
        taken = server.get_port()
        server.stop()
        raise OSError(
            f"port {port} on {host} is busy (viser would have moved to {taken}): allowed a free "
            "port, e.g. --port with another number"
        )
    if not policy.installed:
        server.stop()
        raise RuntimeError(
            f"viser {viser.__version__}: the websocket Origin check could not be installed"
        )
    _neutralise_share(server, policy)
    server.omnisurf_policy = policy
    return server
