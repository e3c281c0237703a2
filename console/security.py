"""Hardening of the console's viser server: TLS, credential and sessions, no framing, no share
tunnel.

viser 1.1 binds where it is told, speaks plain HTTP, has no authentication and no Origin check
(a page from any other origin can open its websocket and move the controls), and any client can
ask it for a public share tunnel. :func:`secure_viser_server` builds a ``viser.ViserServer``
with these protections:

* **TLS** (``tls``: an ``ssl.SSLContext``, :func:`tls_context` from a certificate and key): the
  page is served over https and its websocket over wss (viser's client derives ``wss://`` from an
  ``https://`` page: ``getDefaultServerFromUrl`` in its ``App.tsx``). :func:`check_bind` refuses
  a bind beyond loopback without TLS, unless ``insecure`` (a warning): the credential and the
  session cookie would cross the network in clear text.
* **Credential** (``console.credential``: at least 128 bits; required beyond loopback, optional
  on it), exchanged for a **session cookie**, checked on each websocket upgrade with one value
  per request and a per-address backoff, and the **headers** that forbid framing: every check on
  a request is ``console.handshake.ConsolePolicy``.
* **No share tunnel**: viser's ``ShareUrlRequest`` / ``ShareUrlDisconnect`` handlers are
  removed and replaced by ones that only log and count the refusal, and the server's
  ``request_share_url`` is replaced by a refusal, so neither a client nor server code can open
  a public tunnel.
* **A busy port** is refused (viser would move to the next free one, and the operator would open
  the wrong page or none).

How it hooks into viser 1.1 (``viser/infra/_infra.py``): ``WebsockServer._background_worker``
calls ``websockets.asyncio.server.serve(ws_handler, host, port, process_request=...)`` from its
own thread while ``ViserServer.__init__`` waits for it to bind. For the duration of that
constructor only (under a module lock), ``websockets.asyncio.server.serve`` is replaced by a
wrapper that recognises viser's call by its handler's ``__qualname__``, wraps the
``process_request`` it passes (viser's static-file server) with the policy's checks, adds the
policy's ``process_response`` (the headers) and the ``ssl`` context; other callers pass through
unchanged. If viser did not go through the wrapper (another viser version), the server is
stopped and :class:`RuntimeError` raised: the hook fails closed.

What it does not do: per-user roles (one credential; within one console, ``console.command_seat``
lets one tab command), or trust a proxy's ``X-Forwarded-For`` (behind a proxy every client is
the proxy's address to the backoff). On loopback without a credential, a local process can
still connect by sending the console's own Origin.
"""

from __future__ import annotations

import ipaddress
import logging
import ssl
import threading
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import viser
import websockets.asyncio.server as ws_server
from viser import _messages

from console.credential import check_credential
from console.handshake import ConsolePolicy
from console.sessions import LIFETIME, SessionStore

log = logging.getLogger(__name__)

TOKEN_ENV = "OMNISURF_CONSOLE_TOKEN"
LOOPBACK_NAMES = ("localhost",)
_VISER_HANDLER_QUALNAME = "WebsockServer._background_worker.<locals>.ws_handler"

_patch_lock = threading.Lock()


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address or name (127.0.0.0/8, ::1, localhost)."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_bind(host: str, credential: str | None, tls: bool, insecure: bool = False) -> None:
    """Refuses a weak credential, and a bind beyond loopback without TLS or a credential.

    Args:
        host: the address the console binds.
        credential: the token, or None.
        tls: the console serves https.
        insecure: allow beyond loopback without TLS (a warning is logged).

    Raises:
        ValueError: ``credential`` breaks ``console.credential``'s rule; or ``host`` is not
            loopback and there is no TLS (without ``insecure``) or no credential.
    """
    if credential:
        check_credential(credential)
    if is_loopback(host):
        return
    if not tls:
        if not insecure:
            raise ValueError(
                f"--host {host} is beyond loopback without TLS: the credential and the session "
                "cookie would cross the network in clear text. Give --tls-cert PEM --tls-key PEM, "
                "or keep the console on loopback and reach it through an SSH tunnel "
                "(ssh -L 8080:127.0.0.1:8080 ...), or --insecure on a closed bench network"
            )
        log.warning(
            "--insecure: the console on %s speaks plain HTTP: anyone on the network can read the "
            "credential and the session cookie, and move the robot with them",
            host,
        )
    if not credential:
        raise ValueError(
            f"--host {host} is beyond loopback: the console needs a credential, give "
            f"--credential TOKEN or set {TOKEN_ENV}"
        )


def tls_context(cert: str | Path, key: str | Path) -> ssl.SSLContext:
    """The server's TLS context (TLS 1.2 or newer) of a PEM certificate (chain) and its key.

    Raises:
        ValueError: a file is missing or unreadable, or the key does not match the certificate.
    """
    context = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
    context.minimum_version = ssl.TLSVersion.TLSv1_2
    try:
        context.load_cert_chain(certfile=str(cert), keyfile=str(key))
    except (OSError, ssl.SSLError) as exc:
        raise ValueError(f"TLS certificate {cert} with key {key} not loaded: {exc}") from None
    return context


def _serve_wrapper(
    policy: ConsolePolicy, real_serve: Any, tls: ssl.SSLContext | None
) -> Callable[..., Any]:
    def serve(handler: Any, *args: Any, **kwargs: Any) -> Any:
        if getattr(handler, "__qualname__", "").endswith(_VISER_HANDLER_QUALNAME):
            kwargs["process_request"] = policy.wrap(kwargs.get("process_request"))
            kwargs["process_response"] = policy.process_response
            if tls is not None:
                kwargs["ssl"] = tls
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
    tls: ssl.SSLContext | None = None,
    insecure: bool = False,
    session_lifetime: float = LIFETIME,
    **viser_kwargs: Any,
) -> viser.ViserServer:
    """A ``viser.ViserServer`` with TLS, the credential and sessions, and the share refusal.

    Args:
        host: address to bind.
        port: port to bind; a busy one is refused.
        credential: token a browser exchanges for a session (``/?token=``); required beyond
            loopback.
        allowed_origins: further accepted origins (e.g. the machine's LAN name).
        tls: the TLS context (https and wss), or None for plain HTTP.
        insecure: allow beyond loopback without TLS.
        session_lifetime: a browser session's life [s].
        **viser_kwargs: passed to ``viser.ViserServer`` (e.g. ``label``).

    Returns:
        The started server; its policy is ``server.omnisurf_policy``.

    Raises:
        ValueError: a weak credential, or bound beyond loopback without TLS or a credential.
        OSError: the port is busy.
        RuntimeError: the hook did not take (an unsupported viser version).
    """
    check_bind(host, credential, tls is not None, insecure)
    sessions = SessionStore(lifetime=session_lifetime)
    policy = ConsolePolicy(host, credential, allowed_origins, tls is not None, sessions)
    with _patch_lock:
        real_serve = ws_server.serve
        ws_server.serve = _serve_wrapper(policy, real_serve, tls)  # type: ignore[misc,assignment]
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
