"""The checks on every HTTP request the console's viser server answers (``ConsolePolicy``).

* **Origin allow-list** on the websocket upgrade: only this console's own origins
  (``<scheme>://<host>:<port>``, ``127.0.0.1`` and ``localhost`` on the port it bound; https
  under TLS) and those given in ``allowed_origins``; any other Origin, or none: HTTP 403.
* **One credential per upgrade**: a websocket upgrade presents either the credential as the
  query parameter ``?token=`` (non-browser clients) or this console's session cookie, exactly
  one value in all. More than one (two ``token=`` values, a token and a cookie, two cookies):
  401. A missing or wrong value: 401; the credential is compared with ``hmac.compare_digest``.
* **Backoff**: wrong values are counted per remote address (``console.backoff``); an address
  with 20 of them within a minute gets 429 (with ``Retry-After``) for every handshake, the right
  one too, until the window clears.
* **Session cookie** (``console.sessions``): a page opened with the right ``?token=`` gets a
  session id cookie (``HttpOnly; SameSite=Strict; Max-Age`` of 12 h; ``Secure`` and the
  ``__Host-`` prefix under TLS) and a 303 redirect to the same path without the token, so the
  credential leaves the address bar and the history. The cookie's name carries the port: two
  consoles on one host keep their own sessions. A websocket of a session is closed when the
  session expires.
* **Headers on every response**: ``X-Frame-Options: DENY`` and
  ``Content-Security-Policy: frame-ancestors 'none'`` (no other origin may frame the console:
  a framed console page would pass the Origin check, its websocket being the console's own),
  ``X-Content-Type-Options: nosniff``, ``Referrer-Policy: no-referrer``.

The static page itself stays readable without a credential (it is viser's stock client; all
state flows over the websocket).
"""

from __future__ import annotations

import asyncio
import hmac
import http
import logging
import time
from collections.abc import Callable, Iterable
from typing import Any
from urllib.parse import parse_qs, parse_qsl, urlencode, urlsplit

from websockets.frames import CloseCode

from console.backoff import FailureBackoff
from console.sessions import SessionStore

log = logging.getLogger(__name__)

TOKEN_PARAM = "token"
SESSION_COOKIE = "omnisurf_session"  # the name is f"{SESSION_COOKIE}_{port}"
SECURITY_HEADERS = {
    "X-Frame-Options": "DENY",
    "Content-Security-Policy": "frame-ancestors 'none'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
}

ProcessRequest = Callable[[Any, Any], Any]


def url_host(host: str) -> str:
    """``host`` as it appears in a URL (an IPv6 address in brackets)."""
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


class ConsolePolicy:
    """The checks on the console's HTTP requests, and the refusals of share-tunnel requests.

    Args:
        host: the address the server binds.
        credential: the token a browser exchanges for a session, or None for none required.
        allowed_origins: further accepted origins, e.g. ``["https://robot-pc.lan:8080"]``.
        tls: the server speaks https and wss.
        sessions: the session store (default: 12 h sessions).
        backoff: the failure counts (default: 20 per address per minute).
        clock: monotonic time [s].
    """

    def __init__(
        self,
        host: str,
        credential: str | None = None,
        allowed_origins: Iterable[str] = (),
        tls: bool = False,
        sessions: SessionStore | None = None,
        backoff: FailureBackoff | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.host = host
        self.credential = credential or None
        self.extra_origins = {o.rstrip("/").lower() for o in allowed_origins}
        self.tls = tls
        self.sessions = sessions if sessions is not None else SessionStore()
        self.backoff = backoff if backoff is not None else FailureBackoff()
        self.clock = clock
        self.share_refusals = 0
        self.installed = False
        self._expiry_tasks: set[asyncio.Task[None]] = set()

    def origins(self, port: int) -> set[str]:
        """The accepted Origin values for a server on ``port``."""
        scheme = "https" if self.tls else "http"
        hosts = {url_host(self.host), "127.0.0.1", "localhost"}
        return {f"{scheme}://{h}:{port}".lower() for h in hosts} | self.extra_origins

    def cookie_name(self, port: int) -> str:
        """The session cookie's name for a server on ``port``."""
        return f"{'__Host-' if self.tls else ''}{SESSION_COOKIE}_{port}"

    def presented(self, request: Any, port: int) -> tuple[list[str], list[str]]:
        """The credential values a request presents: its ``token`` query values and its
        session cookie values (every ``Cookie`` header, every occurrence of the name)."""
        tokens = parse_qs(urlsplit(request.path).query, keep_blank_values=True).get(TOKEN_PARAM, [])
        name, sessions = self.cookie_name(port), []
        for header in request.headers.get_all("Cookie"):
            for pair in header.split(";"):
                key, eq, value = pair.strip().partition("=")
                if eq and key == name:
                    sessions.append(value)
        return tokens, sessions

    def wrap(self, inner: ProcessRequest | None) -> ProcessRequest:
        """Wraps viser's ``process_request`` (its static-file server) with the checks."""

        def process_request(connection: Any, request: Any) -> Any:
            if request.headers.get("Upgrade", "").lower() == "websocket":
                return self._check_upgrade(connection, request)
            if self.credential is not None:
                tokens, _ = self.presented(request, connection.local_address[1])
                if tokens:
                    return self._exchange(connection, request, tokens)
            return inner(connection, request) if inner is not None else None

        return process_request

    def process_response(self, connection: Any, request: Any, response: Any) -> None:
        """Adds the security headers to every response (``process_response`` of the server)."""
        for name, value in SECURITY_HEADERS.items():
            response.headers[name] = value

    def refuse_share(self, client_id: Any = None, message: Any = None) -> None:
        """Refuses a share-tunnel request (a message handler and ``request_share_url``)."""
        self.share_refusals += 1
        log.warning(
            "refused a share-tunnel request (client %s): the console stays private", client_id
        )

    # --- internals ----------------------------------------------------------------------------

    def _check_upgrade(self, connection: Any, request: Any) -> Any:
        port = connection.local_address[1]
        origin = request.headers.get("Origin", "").rstrip("/").lower()
        if origin not in self.origins(port):
            return self._refuse(
                connection, http.HTTPStatus.FORBIDDEN, f"origin {origin or '(none)'} not allowed"
            )
        if self.credential is None:
            return None
        address, now = _address(connection), self.clock()
        if (busy := self._backed_off(connection, address, now)) is not None:
            return busy
        tokens, sessions = self.presented(request, port)
        values = tokens + sessions
        if not values:
            return self._refuse(
                connection,
                http.HTTPStatus.UNAUTHORIZED,
                "no console credential: open the page with ?token= once",
                quiet=True,
            )
        if len(values) > 1:
            self.backoff.fail(address, "\n".join(values), now)
            return self._refuse(
                connection, http.HTTPStatus.UNAUTHORIZED, "more than one console credential"
            )
        remaining = None
        if tokens:
            ok = hmac.compare_digest(tokens[0].encode(), self.credential.encode())
        else:
            remaining = self.sessions.remaining(sessions[0], now)
            ok = remaining > 0.0
        if not ok:
            self.backoff.fail(address, values[0], now)
            what = "wrong console token" if tokens else "unknown or expired console session"
            # A stale session is a tab left open, retrying every second: not worth a warning.
            quiet = not tokens
            return self._refuse(connection, http.HTTPStatus.UNAUTHORIZED, what, quiet=quiet)
        if remaining is not None:
            self._close_at_expiry(connection, remaining)
        return None

    def _exchange(self, connection: Any, request: Any, tokens: list[str]) -> Any:
        """A page opened with ``?token=``: the session cookie and a redirect without the token."""
        assert self.credential is not None
        address, now = _address(connection), self.clock()
        if (busy := self._backed_off(connection, address, now)) is not None:
            return busy
        if len(tokens) > 1 or not hmac.compare_digest(tokens[0].encode(), self.credential.encode()):
            self.backoff.fail(address, "\n".join(tokens), now)
            what = "more than one console token" if len(tokens) > 1 else "wrong console token"
            return self._refuse(connection, http.HTTPStatus.UNAUTHORIZED, what)
        session = self.sessions.issue(now)
        response = connection.respond(http.HTTPStatus.SEE_OTHER, "")
        response.headers["Location"] = _without_token(request.path)
        response.headers["Cache-Control"] = "no-store"
        port = connection.local_address[1]
        cookie = (
            f"{self.cookie_name(port)}={session}; Path=/; Max-Age={int(self.sessions.lifetime)}; "
            "HttpOnly; SameSite=Strict"
        )
        response.headers["Set-Cookie"] = cookie + ("; Secure" if self.tls else "")
        return response

    def _backed_off(self, connection: Any, address: str, now: float) -> Any:
        wait = self.backoff.retry_after(address, now)
        if wait <= 0.0:
            return None
        response = self._refuse(
            connection,
            http.HTTPStatus.TOO_MANY_REQUESTS,
            "too many wrong console credentials",
            quiet=True,
        )
        response.headers["Retry-After"] = str(max(1, round(wait + 0.5)))
        return response

    def _refuse(
        self, connection: Any, status: http.HTTPStatus, reason: str, quiet: bool = False
    ) -> Any:
        level = logging.INFO if quiet else logging.WARNING
        log.log(level, "refused %s from %s: %s", status.value, connection.remote_address, reason)
        return connection.respond(status, reason + "\n")

    def _close_at_expiry(self, connection: Any, remaining: float) -> None:
        async def expire() -> None:
            try:
                await asyncio.wait_for(connection.wait_closed(), remaining)
            except TimeoutError:
                await connection.close(CloseCode.POLICY_VIOLATION, "console session expired")

        task = asyncio.get_running_loop().create_task(expire())
        self._expiry_tasks.add(task)
        task.add_done_callback(self._expiry_tasks.discard)


def _address(connection: Any) -> str:
    remote = connection.remote_address
    return str(remote[0]) if isinstance(remote, tuple) else str(remote)


def _without_token(path: str) -> str:
    """The same path and query without ``token``; one leading slash (``//host`` would send the
    browser to another host)."""
    split = urlsplit(path)
    kept = [(k, v) for k, v in parse_qsl(split.query, keep_blank_values=True) if k != TOKEN_PARAM]
    return "/" + split.path.lstrip("/") + (f"?{urlencode(kept)}" if kept else "")
