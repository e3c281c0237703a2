"""The relay's test rig: a bridge stand-in (``bridge_standin``: a Zenoh session that listens, as
the bridge does, and reports every sample on the profile's arm and base command keys and the
relay's events), the relay (``omnisurf relay``) and a stand-in controller (``fake_controller``),
each a subprocess in a process group of its own, at the deployed real-time priority
(``tests.priority``), killed and checked gone at the end."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tests import priority
from tests.waits import value_within
from transport.wire.robot_profile import RobotProfile, load_profile
from transport.wire.session import free_tcp_endpoint

REPO = Path(__file__).resolve().parents[3]
STOP_BOUND = 0.060  # the relay's safety requirement: zeros within this of the last command [s]


def wait_for(cond: Callable[[], Any], timeout: float, what: str) -> Any:
    """``cond()`` once it is truthy, polled until ``timeout`` [s]; else the test fails."""
    return value_within(what, cond, timeout)


@dataclass
class Seen:
    """One command sample on a bridge key: arrival [s, monotonic] and its values."""

    t: float
    values: tuple[float, ...]

    @property
    def zero(self) -> bool:
        return not any(self.values)


@dataclass
class Bridge:
    """The bridge stand-in's records, appended as its lines arrive (``bridge_standin``)."""

    profile: RobotProfile
    arm: list[Seen] = field(default_factory=list)
    base: list[Seen] = field(default_factory=list)
    events: list[tuple[float, str, str]] = field(default_factory=list)
    relay_alive: threading.Event = field(default_factory=threading.Event)
    ready: threading.Event = field(default_factory=threading.Event)

    def read(self, lines: Iterator[bytes]) -> None:
        """Appends every record of the stand-in's stdout until it closes."""
        for line in lines:
            rec = json.loads(line)
            kind, now, value = rec["k"], rec["t"], rec["v"]
            if kind == "arm":
                self.arm.append(Seen(now, tuple(value)))
            elif kind == "base":
                self.base.append(Seen(now, tuple(value)))
            elif kind == "event":
                self.events.append((now, value[0], value[1]))
            elif kind == "relay_alive":
                self.relay_alive.set()
            elif kind == "ready":
                self.ready.set()

    def texts(self, level: str | None = None) -> list[str]:
        return [text for _, lv, text in list(self.events) if level is None or lv == level]

    def forwarding(self) -> bool:
        """The newest sample on both keys is a non-zero command."""
        arm, base = self.arm[-1:], self.base[-1:]
        return bool(arm and base and not arm[0].zero and not base[0].zero)


def stop_gap(samples: list[Seen], after: float) -> tuple[float, Seen, Seen] | None:
    """(gap [s], last non-zero, first zero) of the first zero after a non-zero sample that
    arrived after ``after`` [s, monotonic]; None while there is none."""
    xs = list(samples)
    for prev, cur in zip(xs, xs[1:], strict=False):
        if cur.t >= after and cur.zero and not prev.zero:
            return cur.t - prev.t, prev, cur
    return None


@dataclass
class Group:
    """A subprocess leading its own process group; its stderr goes to a file."""

    proc: subprocess.Popen[bytes]
    log: Path

    @property
    def pgid(self) -> int:
        return self.proc.pid

    def signal(self, signum: int) -> None:
        os.killpg(self.pgid, signum)

    def stderr(self) -> str:
        return self.log.read_text(errors="replace") if self.log.exists() else ""

    def kill(self) -> None:
        """SIGKILL to the group, reaped, and checked: nothing of it is left running."""
        with suppress(ProcessLookupError):
            os.killpg(self.pgid, signal.SIGKILL)
        self.proc.wait(10.0)
        deadline = time.monotonic() + 5.0
        while True:
            try:
                os.killpg(self.pgid, 0)
            except ProcessLookupError:
                return
            if time.monotonic() >= deadline:
                raise AssertionError(f"process group {self.pgid} still has processes")
            time.sleep(0.01)


def spawn(args: list[str], log: Path, *, prioritised: bool = False) -> Group:
    """``python ARGS`` in a new session (its own process group), from the repository; at the
    deployed real-time priority (``tests.priority``) when ``prioritised``."""
    with log.open("wb") as err:
        proc = subprocess.Popen(
            [sys.executable, *args],
            cwd=REPO,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=err,
            start_new_session=True,
            preexec_fn=priority.prioritised if prioritised else None,
        )
    return Group(proc, log)


@dataclass
class Rig:
    """A running bridge stand-in and relay; ``controller(...)`` starts a stand-in controller."""

    bridge: Bridge
    relay: Group
    relay_listen: str
    tmp: Path
    groups: list[Group]

    def controller(self, *args: str) -> Group:
        robot = self.bridge.profile.name
        g = spawn(
            [
                "-m",
                "tests.transport.relay.fake_controller",
                "--connect",
                self.relay_listen,
                "--robot",
                robot,
                *args,
            ],
            self.tmp / f"controller{len(self.groups)}.log",
            prioritised=True,  # a stand-in for the 500 Hz controller: starved, it stops the relay
        )
        self.groups.append(g)
        return g

    def why(self) -> str:
        """The relay's stderr and the events, for assertion messages."""
        return f"relay stderr:\n{self.relay.stderr()[-3000:]}\nevents: {self.bridge.texts()}"


@contextmanager
def running_rig(tmp: Path, *relay_args: str, profile_path: Path | None = None) -> Iterator[Rig]:
    """The bridge stand-in listening, the relay connected to it (and listening for the
    controller), its token seen; everything killed and checked gone at the end."""
    profile = load_profile(profile_path)
    bridge_ep, relay_ep = free_tcp_endpoint(), free_tcp_endpoint()
    profile_args = ["--robot-profile", str(profile_path)] if profile_path else []
    bridge = Bridge(profile)
    groups: list[Group] = []
    try:
        with (tmp / "bridge.log").open("wb") as err:
            standin = subprocess.Popen(
                [sys.executable, "-m", "tests.transport.relay.bridge_standin",
                 "--listen", bridge_ep, *profile_args],
                cwd=REPO, env={**os.environ, "PYTHONUNBUFFERED": "1"},
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=err,
                start_new_session=True, preexec_fn=priority.prioritised,
            )  # fmt: skip
        groups.append(Group(standin, tmp / "bridge.log"))
        assert standin.stdout is not None
        threading.Thread(target=bridge.read, args=(standin.stdout,), daemon=True).start()
        if not bridge.ready.wait(60.0):
            raise AssertionError(f"no bridge stand-in\n{groups[0].stderr()[-3000:]}")
        relay = spawn(
            ["-m", "omnisurf_cli.main", "relay", "--connect", bridge_ep, "--listen", relay_ep,
             *profile_args, *relay_args],
            tmp / "relay.log",
            prioritised=True,  # the 60 ms stop is the relay's real-time bound
        )  # fmt: skip
        groups.append(relay)
        rig = Rig(bridge, relay, relay_ep, tmp, groups)
        assert bridge.relay_alive.wait(30.0), f"no relay token\n{rig.why()}"
        yield rig
    finally:
        if len(groups) > 1:
            _print_relay_stats(groups[1])
        for g in groups:
            g.kill()


def _print_relay_stats(relay: Group) -> None:
    """SIGTERM to the relay, whose last line (forwarded, stops, the watchdog's latest wake-up)
    goes to the test's output; a failing test shows it."""
    with suppress(ProcessLookupError):
        os.killpg(relay.pgid, signal.SIGTERM)
    with suppress(subprocess.TimeoutExpired):
        relay.proc.wait(10.0)
    lines = relay.stderr().strip().splitlines()
    print(f"\n{lines[-1] if lines else 'the relay wrote nothing'}")
