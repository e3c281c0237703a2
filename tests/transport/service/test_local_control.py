"""The local control socket: private (0600 in a 0700 directory), one live controller per robot and
host, a stale socket replaced, removed at close; and a latched E-stop reset through it on the
running service, for the stop that was shown only (real Zenoh loopback, real MuJoCo world). The
refusal while the cause holds: test_service_robot_fault.py."""

from __future__ import annotations

import os
import socket
import stat
from pathlib import Path
from typing import Any

import pytest

from tests.transport.service.service_rig import ROBOT, Rig, wait_for
from transport.service.local_control import (
    LocalControlError,
    LocalControlServer,
    request,
    socket_path,
)


class _Service:
    def __init__(self) -> None:
        self.resets: list[int] = []

    def status(self) -> dict[str, Any]:
        return {"latched": True, "causes": ["E-stop by console 'x'"], "generation": 3}

    def locally(self, generation: int) -> str:
        self.resets.append(generation)
        return "" if generation == 3 else "reset refused: the stop changed"


def _mode(path: Path) -> int:
    return stat.S_IMODE(os.lstat(path).st_mode)


def test_the_socket_is_private_answers_and_is_removed_at_close(tmp_path: Path) -> None:
    directory = tmp_path / "rt"
    service = _Service()
    server = LocalControlServer("bot", service, directory)
    server.start()
    try:
        path = socket_path("bot", directory)
        assert stat.S_ISSOCK(os.lstat(path).st_mode)
        assert _mode(path) == 0o600 and _mode(directory) == 0o700
        status = request("bot", {"request": "status"}, directory)
        assert status == {"ok": True, **service.status()}
        assert request("bot", {"request": "reset", "generation": 3}, directory)["ok"]
        refused = request("bot", {"request": "reset", "generation": 2}, directory)
        assert refused == {"ok": False, "reason": "reset refused: the stop changed"}
        for bad, words in (
            ({"request": "reset"}, "generation = None"),
            ({"request": "reset", "generation": True}, "generation = True"),
            ({"request": "fly"}, "allowed status, reset"),
        ):
            answer = request("bot", bad, directory)
            assert not answer["ok"] and words in answer["reason"], answer
        assert service.resets == [3, 2]
        # Junk on the socket: a reason, and the socket serves on.
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as raw:
            raw.settimeout(5.0)
            raw.connect(os.fspath(path))
            raw.sendall(b"\xff\xfe not json\n")
            assert b"not a JSON line" in raw.recv(4096)
        assert request("bot", {"request": "status"}, directory)["ok"]
    finally:
        server.close()
    assert not path.exists()
    with pytest.raises(LocalControlError, match="no controller of robot 'bot' runs"):
        request("bot", {"request": "status"}, directory)


def test_a_second_controller_of_the_robot_is_refused_and_a_stale_socket_replaced(
    tmp_path: Path,
) -> None:
    directory = tmp_path / "rt"
    directory.mkdir(mode=0o700)
    path = socket_path("bot", directory)
    stale = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    stale.bind(os.fspath(path))  # a killed controller's: bound, never removed
    stale.close()
    first = LocalControlServer("bot", _Service(), directory)
    first.start()
    try:
        assert request("bot", {"request": "status"}, directory)["ok"]
        second = LocalControlServer("bot", _Service(), directory)
        with pytest.raises(
            LocalControlError, match=f"another controller of robot 'bot'.*pid {os.getpid()}"
        ):
            second.start()
        assert request("bot", {"request": "status"}, directory)["ok"]  # the first one serves on
        other = LocalControlServer("other", _Service(), directory)  # another robot: its own
        other.start()
        other.close()
    finally:
        first.close()
    assert not path.exists()
    again = LocalControlServer("bot", _Service(), directory)  # the lock is free again
    again.start()
    again.close()


def test_a_directory_open_to_others_or_a_file_in_the_way_is_refused(tmp_path: Path) -> None:
    open_dir = tmp_path / "open"
    open_dir.mkdir()
    open_dir.chmod(0o755)
    with pytest.raises(LocalControlError, match="mode 0755: allowed .* mode 0700"):
        LocalControlServer("bot", _Service(), open_dir).start()
    private = tmp_path / "private"
    private.mkdir(mode=0o700)
    (private / "bot.sock").write_text("not a socket")
    with pytest.raises(LocalControlError, match="is not a socket"):
        LocalControlServer("bot", _Service(), private).start()
    link = tmp_path / "link"
    link.symlink_to(private)
    with pytest.raises(LocalControlError, match="not a directory"):
        LocalControlServer("bot2", _Service(), link).start()


def test_a_latched_estop_is_reset_on_the_host_for_the_stop_that_was_shown(rig: Rig) -> None:
    c = rig.console
    directory = rig.runtime_dir
    assert _mode(socket_path(ROBOT, directory)) == 0o600
    status = request(ROBOT, {"request": "status"}, directory)
    assert status["ok"] and not status["latched"] and status["mode"] == "idle"
    answer = request(ROBOT, {"request": "reset", "generation": status["generation"]}, directory)
    assert not answer["ok"] and "nothing to reset" in answer["reason"]

    c.secret = ""  # a console that gives no secret: its stop is the host's to reset
    assert c.mode("estop").accepted
    assert wait_for(lambda: c.state().mode == "stopped", 1.0)
    status = request(ROBOT, {"request": "status"}, directory)
    assert status["latched"] and status["mode"] == "stopped" and status["refusal"] == ""
    assert status["causes"] == ["E-stop by console 'c1' (reset by the controller's host only)"]
    assert c.lease("acquire").accepted
    reply = c.mode("reset")
    assert not reply.accepted and "the controller's host only" in reply.reason

    status = request(ROBOT, {"request": "status"}, directory)
    old = status["generation"]
    assert c.mode("estop").accepted  # the stop changes after it was shown
    answer = request(ROBOT, {"request": "reset", "generation": old}, directory)
    assert not answer["ok"] and "changed since it was shown" in answer["reason"]
    status = request(ROBOT, {"request": "status"}, directory)
    answer = request(ROBOT, {"request": "reset", "generation": status["generation"]}, directory)
    assert answer == {"ok": True, "reason": ""}
    assert wait_for(lambda: c.state().mode == "idle", 1.0)
    assert wait_for(lambda: any("stop reset on the controller's host" in e for e in c.events), 1.0)
