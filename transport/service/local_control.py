"""The controller's local control socket: a latched stop reset from the controller's own host.

A stop is reset by the console that pressed it (``transport.service.stop_latch``). When that
console is gone (its browser closed, its process restarted with a new secret) or the stop was
pressed in nobody's name (a fault with no lease holder), someone must still be able to reset it,
and that someone should be at the robot: on the host that runs the controller, as the user who
runs it. So the controller listens on a Unix domain socket that only that user can reach:

- its directory is ``$OMNISURF_RUNTIME_DIR`` if set, else ``$XDG_RUNTIME_DIR/omnisurf``, else
  ``/tmp/omnisurf-<uid>``; created with mode 0700, and refused when it is a symlink, someone
  else's, or open to group or others;
- the socket is ``<robot>.sock`` with mode 0600, and a peer of another uid is turned away
  (``SO_PEERCRED``) even so;
- ``<robot>.lock`` beside it holds an exclusive ``flock`` while the controller runs: a second
  controller of the same robot on this host is refused at start, and a socket left by a killed
  one (the lock then free) is replaced;
- the socket is removed at exit (``close``, or at interpreter exit as a fallback).

Requests are one JSON object per connection, one line, answered by one line:
``{"request": "status"}`` gives the mode, the stop's causes, its generation and why a reset would
be refused; ``{"request": "reset", "generation": N}`` resets the stop that was shown as ``N``
(``omnisurf reset --robot NAME``: ``omnisurf_cli.reset_commands``), never while its cause holds.
"""

from __future__ import annotations

import atexit
import contextlib
import fcntl
import json
import logging
import os
import select
import socket
import stat
import struct
import tempfile
import threading
from pathlib import Path
from typing import Any, Protocol

from transport.wire import keys
from transport.wire.errors import TransportError

log = logging.getLogger(__name__)

RUNTIME_DIR_ENV = "OMNISURF_RUNTIME_DIR"
MAX_LINE = 64 * 1024  # bytes of one request or answer
IO_TIMEOUT = 5.0  # a peer has this long to send its line, a client to get its answer [s]
POLL_PERIOD = 0.2  # how often the accept loop looks whether it should end [s]
MAX_SOCKET_PATH = 107  # bytes of a Unix socket path (sun_path less its terminator)


class LocalControlError(TransportError):
    """The local control socket cannot be opened or reached, or answered badly."""


class LocalControlled(Protocol):
    """What the socket serves (``transport.service.resets.Resets``)."""

    def status(self) -> dict[str, Any]: ...

    def locally(self, generation: int) -> str: ...


def runtime_dir() -> Path:
    """The directory of the sockets of this user's controllers."""
    if env := os.environ.get(RUNTIME_DIR_ENV):
        return Path(env)
    if xdg := os.environ.get("XDG_RUNTIME_DIR"):
        return Path(xdg) / "omnisurf"
    return Path(tempfile.gettempdir()) / f"omnisurf-{os.getuid()}"


def socket_path(robot: str, directory: Path | None = None) -> Path:
    """The socket of robot ``robot``'s controller on this host.

    Raises:
        KeyExprError: not a valid robot name.
        LocalControlError: the path is too long for a Unix socket.
    """
    name = keys.check_name("robot name", robot)
    path = (directory if directory is not None else runtime_dir()) / f"{name}.sock"
    if len(os.fsencode(path)) > MAX_SOCKET_PATH:
        raise LocalControlError(
            f"local control socket {path}: {len(os.fsencode(path))} bytes, allowed at most "
            f"{MAX_SOCKET_PATH} (a shorter ${RUNTIME_DIR_ENV})"
        )
    return path


def _private_dir(directory: Path) -> None:
    """Creates ``directory`` (0700) or checks that it is this user's and closed to others."""
    try:
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = os.lstat(directory)
    except OSError as exc:
        raise LocalControlError(f"local control directory {directory}: {exc}") from None
    if not stat.S_ISDIR(info.st_mode):
        raise LocalControlError(
            f"local control directory {directory} is not a directory (a symlink?): allowed a "
            "directory of this user with mode 0700"
        )
    if info.st_uid != os.getuid() or info.st_mode & 0o077:
        raise LocalControlError(
            f"local control directory {directory} is owned by uid {info.st_uid} with mode "
            f"{stat.S_IMODE(info.st_mode):04o}: allowed this user's (uid {os.getuid()}) with "
            f"mode 0700; fix it or set ${RUNTIME_DIR_ENV}"
        )


class LocalControlServer:
    """The socket of one controller (``start`` before anything is published, ``close`` last).

    Args:
        robot: the robot name (the socket's name).
        service: what it serves.
        directory: the socket's directory; None: ``runtime_dir()``.
    """

    def __init__(self, robot: str, service: LocalControlled, directory: Path | None = None) -> None:
        self.robot = keys.check_name("robot name", robot)
        self.service = service
        self.directory = directory
        self.path: Path | None = None
        self._lock_file: Any = None
        self._sock: socket.socket | None = None
        self._inode: tuple[int, int] | None = None
        self._halt = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Takes the robot's lock, replaces a stale socket, listens.

        Raises:
            LocalControlError: another live controller of this robot owns the socket, or the
                directory or socket cannot be made private.
        """
        path = socket_path(self.robot, self.directory)
        _private_dir(path.parent)
        lock_path = path.with_suffix(".lock")
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o600)
        except OSError as exc:
            raise LocalControlError(f"local control lock {lock_path}: {exc}") from None
        lock_file = os.fdopen(fd, "r+")
        try:
            fcntl.flock(lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            owner = lock_file.read().strip() or "unknown"
            lock_file.close()
            raise LocalControlError(
                f"another controller of robot {self.robot!r} runs on this host (pid {owner}): it "
                f"owns {path}; stop it first, or give this one another --robot"
            ) from None
        lock_file.seek(0)
        lock_file.truncate()
        lock_file.write(f"{os.getpid()}\n")
        lock_file.flush()
        try:
            self._sock = self._bind(path)
        except BaseException:
            lock_file.close()
            raise
        self._lock_file, self.path = lock_file, path
        self._thread = threading.Thread(
            target=self._serve, name="omnisurf-local-control", daemon=True
        )
        self._thread.start()
        atexit.register(self.close)

    def close(self) -> None:
        """Stops serving, removes the socket (if still ours) and frees the lock."""
        self._halt.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0 * POLL_PERIOD + IO_TIMEOUT)
        self._thread = None
        if self._sock is not None:
            self._sock.close()
            self._sock = None
        if self.path is not None:
            with contextlib.suppress(OSError):
                info = os.lstat(self.path)
                if (info.st_dev, info.st_ino) == self._inode:
                    self.path.unlink()
        if self._lock_file is not None:
            self._lock_file.close()  # frees the flock
            self._lock_file = None
        atexit.unregister(self.close)

    # --- internals ----------------------------------------------------------------------------

    def _bind(self, path: Path) -> socket.socket:
        with contextlib.suppress(FileNotFoundError):
            info = os.lstat(path)
            if not stat.S_ISSOCK(info.st_mode):
                raise LocalControlError(
                    f"{path} exists and is not a socket: allowed a socket, or nothing"
                )
            path.unlink()  # stale: its controller no longer holds the lock
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.bind(os.fspath(path))
            os.chmod(path, 0o600)  # the directory is 0700: nobody reached it in between
            info = os.lstat(path)
            self._inode = (info.st_dev, info.st_ino)
            sock.listen(4)
        except OSError as exc:
            sock.close()
            raise LocalControlError(f"local control socket {path}: {exc}") from None
        return sock

    def _serve(self) -> None:
        sock = self._sock
        while sock is not None and not self._halt.is_set():
            try:
                ready, _, _ = select.select([sock], [], [], POLL_PERIOD)
                if not ready:
                    continue
                conn, _ = sock.accept()
            except (OSError, ValueError):  # closed under us
                return
            with conn:
                try:
                    self._answer(conn)
                except Exception:  # one bad peer never ends the socket
                    log.exception("local control: a request failed")

    def _answer(self, conn: socket.socket) -> None:
        conn.settimeout(IO_TIMEOUT)
        uid = _peer_uid(conn)
        if uid is not None and uid not in (os.getuid(), 0):
            _send(conn, {"ok": False, "reason": f"uid {uid} may not use this socket"})
            return
        try:
            request = _receive(conn)
        except LocalControlError as exc:
            _send(conn, {"ok": False, "reason": str(exc)})
            return
        _send(conn, self._dispatch(request))

    def _dispatch(self, request: dict[str, Any]) -> dict[str, Any]:
        what = request.get("request")
        if what == "status":
            return {"ok": True, **self.service.status()}
        if what == "reset":
            generation = request.get("generation")
            if not isinstance(generation, int) or isinstance(generation, bool):
                return {
                    "ok": False,
                    "reason": f"generation = {generation!r}: allowed the integer the status gave",
                }
            reason = self.service.locally(generation)
            return {"ok": not reason, "reason": reason}
        return {"ok": False, "reason": f"request = {what!r}: allowed status, reset"}


def request(
    robot: str,
    message: dict[str, Any],
    directory: Path | None = None,
    timeout: float = IO_TIMEOUT,
) -> dict[str, Any]:
    """Sends one request to robot ``robot``'s controller on this host; its answer.

    Raises:
        LocalControlError: no controller of that robot runs here, or it did not answer.
    """
    path = socket_path(robot, directory)
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sock.settimeout(timeout)
    with sock:
        try:
            sock.connect(os.fspath(path))
        except (FileNotFoundError, ConnectionRefusedError):
            raise LocalControlError(
                f"no controller of robot {robot!r} runs on this host as this user (no live "
                f"socket at {path})"
            ) from None
        except OSError as exc:
            raise LocalControlError(f"local control socket {path}: {exc}") from None
        try:
            _send(sock, message)
            return _receive(sock)
        except OSError as exc:
            raise LocalControlError(f"local control socket {path}: {exc}") from None


def _send(conn: socket.socket, message: dict[str, Any]) -> None:
    conn.sendall(json.dumps(message).encode("utf-8") + b"\n")


def _receive(conn: socket.socket) -> dict[str, Any]:
    data = b""
    while not data.endswith(b"\n"):
        chunk = conn.recv(MAX_LINE + 1 - len(data))
        if not chunk:
            break
        data += chunk
        if len(data) > MAX_LINE:
            raise LocalControlError(f"a line over {MAX_LINE} bytes: allowed one JSON line")
    try:
        message = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise LocalControlError(
            f"{len(data)} bytes that are not a JSON line: allowed one JSON object"
        ) from None
    if not isinstance(message, dict):
        raise LocalControlError(f"a JSON {type(message).__name__}: allowed one JSON object")
    return message


def _peer_uid(conn: socket.socket) -> int | None:
    """The connecting process's uid (Linux ``SO_PEERCRED``); None where unknown."""
    option = getattr(socket, "SO_PEERCRED", None)
    if option is None:
        return None
    try:
        _pid, uid, _gid = struct.unpack("3i", conn.getsockopt(socket.SOL_SOCKET, option, 12))
    except OSError:
        return None
    return int(uid)
