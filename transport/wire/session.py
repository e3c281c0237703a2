"""Opening a Zenoh session with explicit endpoints.

Defaults follow what was checked on these machines (docs/protocol.md, "Sessions"): multicast
scouting and gossip off, so a node only talks to the endpoints it is given; a peer keeps
Zenoh's default reconnection, so a console started before the controller connects once the
controller appears, and again after restarts. Callbacks run on Zenoh threads and keep the
interpreter alive: always ``close()`` the session (or use it as a context manager).
"""

from __future__ import annotations

import json
import re
import socket
from collections.abc import Sequence
from pathlib import Path

import zenoh

from transport.wire.errors import SessionError

MODES = ("peer", "client", "router")
_ENDPOINT = re.compile(r"[a-z][a-z0-9+-]*/\S+")
_RUST_LOCATION = re.compile(r" at /\S+\.rs:\d+\.?")


def _check_endpoints(kind: str, endpoints: Sequence[str]) -> list[str]:
    if isinstance(endpoints, str):
        raise SessionError(f"{kind} = {endpoints!r}: allowed a list of endpoints, not a string")
    out = []
    for e in endpoints:
        if not isinstance(e, str) or not _ENDPOINT.fullmatch(e):
            raise SessionError(
                f"{kind} endpoint {e!r}: allowed <protocol>/<address>, e.g. tcp/127.0.0.1:7447"
            )
        out.append(e)
    return out


def session_config(
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    config_file: str | Path | None = None,
    mode: str | None = None,
    *,
    multicast_scouting: bool | None = None,
    gossip: bool | None = None,
    timestamping: bool | None = None,
    shared_memory: bool | None = None,
) -> zenoh.Config:
    """The Zenoh configuration ``open_session`` uses.

    Args:
        listen: endpoints to listen on, e.g. ``["tcp/127.0.0.1:7447"]``. Without a config file
            exactly these (none: no listener); with one, a non-empty list replaces the file's.
        connect: endpoints to connect to, same rules.
        config_file: a Zenoh JSON5 configuration file read first (TLS, access control ...).
        mode: ``peer``, ``client`` or ``router``; None: the config file's mode, else ``peer``.
        multicast_scouting: ``scouting/multicast/enabled``; None: the file's value, else off.
        gossip: ``scouting/gossip/enabled``; None: the file's value, else off.
        timestamping: ``timestamping/enabled`` (a publisher with a cache for late joiners, as
            the bridge's latched routes, needs it); None: the file's value, else Zenoh's default.
        shared_memory: ``transport/shared_memory/enabled``; None: the file's value, else off.
            Zenoh's default (on) creates a ``/dev/shm/<n>.zenoh`` segment per session that only
            a clean exit removes: a killed process (``kill -9``, an OOM kill, a container stop)
            leaves it behind. The project's messages are small and go over loopback TCP at
            ~0.1 ms, so nothing is gained from it (docs/protocol.md, "Sessions").

    Raises:
        SessionError: bad mode, endpoint syntax or config file.
    """
    if config_file is None:
        mode = mode or "peer"
        multicast_scouting = bool(multicast_scouting)
        gossip = bool(gossip)
        shared_memory = bool(shared_memory)
    if mode is not None and mode not in MODES:
        raise SessionError(f"mode {mode!r}: allowed {', '.join(MODES)}")
    listen_eps = _check_endpoints("listen", listen)
    connect_eps = _check_endpoints("connect", connect)
    if mode == "client" and not connect_eps and config_file is None:
        raise SessionError("mode client needs at least one connect endpoint (scouting is off)")
    try:
        config = zenoh.Config.from_file(str(config_file)) if config_file else zenoh.Config()
    except zenoh.ZError as exc:
        raise SessionError(f"Zenoh config file {config_file}: {_clean(exc)}") from exc
    settings: list[tuple[str, object]] = [("mode", mode)] if mode is not None else []
    if config_file is None or listen_eps:
        settings.append(("listen/endpoints", listen_eps))
    if config_file is None or connect_eps:
        settings.append(("connect/endpoints", connect_eps))
    if multicast_scouting is not None:
        settings.append(("scouting/multicast/enabled", bool(multicast_scouting)))
    if gossip is not None:
        settings.append(("scouting/gossip/enabled", bool(gossip)))
    if timestamping is not None:
        settings.append(("timestamping/enabled", bool(timestamping)))
    if shared_memory is not None:
        settings.append(("transport/shared_memory/enabled", bool(shared_memory)))
    for key, value in settings:
        try:
            config.insert_json5(key, json.dumps(value))
        except zenoh.ZError as exc:
            raise SessionError(f"Zenoh config {key} = {value!r}: {_clean(exc)}") from exc
    return config


def open_session(
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    config_file: str | Path | None = None,
    mode: str | None = None,
    *,
    multicast_scouting: bool | None = None,
    gossip: bool | None = None,
    timestamping: bool | None = None,
    shared_memory: bool | None = None,
) -> zenoh.Session:
    """Opens a Zenoh session (arguments as ``session_config``).

    Returns:
        The open session; the caller closes it.

    Raises:
        SessionError: bad arguments, an endpoint that cannot be listened on (address in use,
            not an address of this machine), or, in client mode, no router reachable. The
            message names the endpoint.
    """
    config = session_config(
        listen,
        connect,
        config_file,
        mode,
        multicast_scouting=multicast_scouting,
        gossip=gossip,
        timestamping=timestamping,
        shared_memory=shared_memory,
    )
    try:
        return zenoh.open(config)
    except zenoh.ZError as exc:
        reason = _clean(exc)
        failed = [e for e in listen if e in reason]
        if failed or "listener" in reason.lower():
            where = ", ".join(failed or listen)
            raise SessionError(
                f"cannot listen on {where}: {reason} (allowed: a free port on an address of "
                "this machine, e.g. tcp/127.0.0.1:0 for any free port)"
            ) from exc
        raise SessionError(
            f"cannot open a Zenoh {mode or 'configured'} session (listen {list(listen)}, connect "
            f"{list(connect)}): {reason}"
        ) from exc


def free_tcp_endpoint(host: str = "127.0.0.1") -> str:
    """``tcp/<host>:<port>`` with a port that was free a moment ago (for tests and tools)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        port = s.getsockname()[1]
    return f"tcp/{host}:{port}"


def _clean(exc: BaseException) -> str:
    """Zenoh's error text without the Rust source locations."""
    return _RUST_LOCATION.sub("", str(exc)).strip()
