"""Preflight: everything that must hold on the real robot before the controller may command it,
checked with motion disabled (nothing is ever put on a command key).

The checks, against a robot profile (``transport.wire.robot_profile``):

- route types: every topic the profile reads is served by the bridge as a ROS publisher (MP) of
  the profile's type, every command topic as a ROS subscriber (MS) of its type, the F/T zeroing
  service as a service server; the bridge does no type check, so a wrong type would reach the
  robot as wrong numbers;
- streams: joint states, wrench, odometry and speed scaling arrive, decode as their type, and at
  no less than the profile's rates (joint states with the profile's prefixed joint names);
- latched modes: robot mode RUNNING, safety mode NORMAL, ``robot_program_running`` true;
- the safety relay is present (its liveliness token), unless ``relay_required`` is False;
- the F/T reading at rest: the magnitude of the mean force while listening is the tool's
  weight (payload not set on the pendant) or zero (payload set, or the sensor zeroed), within
  the sensor's accuracy;
- speed scaling at 100 %;
- the clock offset of the robot's stamps when a stamped command is used (its stamps must be on
  this host's ROS time).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from controller.description import ARM_JOINTS, tool_inertial
from transport.ros_gateway.config import ROBOT_RUNNING, SAFETY_NORMAL
from transport.ros_gateway.latched import LatchedTopic
from transport.ros_gateway.trigger import call_trigger
from transport.wire import codec, keys, ros_messages
from transport.wire import msgtypes as t
from transport.wire.bridge_routes import PUBLISHER, SUBSCRIBER, discover_routes, type_mismatches
from transport.wire.geometry import seconds
from transport.wire.robot_profile import RobotProfile

GRAVITY = 9.81  # [m/s²]
FT_ACCURACY = 4.0  # UR5e built-in F/T force accuracy [N] (UR's UR5e specification sheet)
CLOCK_TOLERANCE = 0.5  # robot stamps this far off this host's clock fail [s]
SERVICE_SERVER = "SS"


@dataclass(frozen=True, slots=True)
class Check:
    """One preflight item: ``ok`` True (passed), False (failed) or None (not applicable)."""

    item: str
    ok: bool | None
    detail: str


class _Stream:
    """Counts the samples of one feedback topic that decode as its type."""

    def __init__(self, session: Any, key: str, type_name: str) -> None:
        self.type_name = type_name
        self.count = 0
        self.refused = ""
        self.last: Any = None
        self.offsets: list[float] = []  # header stamp − this host's clock at receipt [s]
        self.force_sum = np.zeros(3)  # a wrench stream's summed force [N]
        self._lock = threading.Lock()
        self._sub = session.declare_subscriber(key, self._on)

    def _on(self, sample: Any) -> None:
        msg, reason = codec.decode_sample(sample, self.type_name)
        now = time.time()
        with self._lock:
            if msg is None:
                self.refused = reason
                return
            self.count += 1
            self.last = msg
            if self.type_name == t.WRENCH_STAMPED:
                self.force_sum += ros_messages.read_wrench_stamped(msg)[:3]
            header = getattr(msg, "header", None)
            if header is not None and len(self.offsets) < 1000:
                self.offsets.append(seconds(header.stamp) - now)

    def close(self) -> None:
        self._sub.undeclare()


def run_preflight(
    session: Any,
    profile: RobotProfile,
    robot: str,
    *,
    listen: float = 2.0,
    relay_required: bool = True,
    zero_ft: bool = False,
    tool_mass: float | None = None,
    skip: frozenset[str] = frozenset(),
    progress: Callable[[str], None] | None = None,
) -> list[Check]:
    """Runs every check (see the module) and returns them in order; never commands the robot.

    Args:
        session: an open Zenoh session joined to the robot's bridge (and the relay).
        profile: the robot profile.
        robot: the robot name of omnisurf's keys (the relay's token).
        listen: how long the streams are counted [s].
        relay_required: the relay must be present.
        zero_ft: zero the F/T sensor (its Trigger service, no motion) before reading it at rest.
        tool_mass: the tool's mass [kg]; None: the packaged description's.
        skip: items left out (the controller's own start leaves "F/T at rest" to its tare).
        progress: called with a line before each phase (for a terminal).
    """
    say = progress or (lambda _line: None)
    checks: list[Check] = []
    say("reading the bridge's routes ...")
    checks += _route_checks(session, profile)
    if zero_ft:
        say("zeroing the F/T sensor ...")
        ok, message = call_trigger(session, profile.key(profile.arm.zero_ftsensor_service))
        checks.append(Check("F/T zeroed", ok, message or "done"))
    say(f"counting the feedback streams for {listen:.1f} s ...")
    streams = {
        topic: _Stream(session, profile.key(topic), profile.published_types()[topic])
        for topic in profile.feedback_rates()
    }
    latched = {
        topic: LatchedTopic(session, profile.key(topic), profile.published_types()[topic])
        for topic in (
            profile.arm.robot_mode_topic,
            profile.arm.safety_mode_topic,
            profile.arm.program_running_topic,
        )
    }
    try:
        start = time.monotonic()
        counts0 = {topic: s.count for topic, s in streams.items()}
        deadline = start + listen
        while time.monotonic() < deadline:
            time.sleep(0.01)
        elapsed = time.monotonic() - start
        for topic, rate in profile.feedback_rates().items():
            checks.append(
                _stream_check(profile, topic, streams[topic], counts0[topic], elapsed, rate)
            )
        checks += _latched_checks(profile, latched)
        checks.append(_ft_check(streams[profile.arm.wrench_topic], tool_mass))
        checks.append(_scaling_check(profile, streams[profile.arm.speed_scaling_topic]))
        checks.append(_clock_check(profile, streams[profile.arm.joint_states_topic]))
    finally:
        for s in streams.values():
            s.close()
        for lt in latched.values():
            lt.close()
    say("looking for the safety relay ...")
    checks.append(_relay_check(session, robot, relay_required))
    return [c for c in checks if c.item not in skip]


def _route_checks(session: Any, profile: RobotProfile) -> list[Check]:
    routes = discover_routes(session, timeout=2.0)
    out = []
    for kind, types in (
        (PUBLISHER, profile.published_types()),
        (SUBSCRIBER, profile.commanded_types()),
    ):
        for topic, want in types.items():
            key = profile.key(topic)
            problems = type_mismatches(routes, kind, {key: want})
            out.append(Check(f"type {topic}", not problems, problems[0] if problems else want))
    service = profile.arm.zero_ftsensor_service
    want = "std_srvs/srv/Trigger"
    problems = type_mismatches(routes, SERVICE_SERVER, {profile.key(service): want})
    out.append(Check(f"type {service}", not problems, problems[0] if problems else want))
    return out


def _stream_check(
    profile: RobotProfile, topic: str, s: _Stream, count0: int, elapsed: float, rate: float
) -> Check:
    n = s.count - count0
    hz = n / elapsed if elapsed > 0 else 0.0
    if n == 0:
        why = f"no sample in {elapsed:.1f} s"
        return Check(
            f"stream {topic}", False, why + (f"; refused: {s.refused}" if s.refused else "")
        )
    detail = f"{hz:.0f} Hz (at least {rate:.0f})"
    if topic == profile.arm.joint_states_topic:
        try:
            ros_messages.read_joint_state(s.last, ARM_JOINTS, prefix=profile.arm.joint_prefix)
        except Exception as exc:  # CodecError: a joint missing, no velocities
            return Check(f"stream {topic}", False, f"{detail}; {exc}")
    return Check(f"stream {topic}", hz >= rate, detail)


def _latched_checks(profile: RobotProfile, latched: dict[str, LatchedTopic]) -> list[Check]:
    a = profile.arm
    mode = latched[a.robot_mode_topic].wait(1.0)
    safety = latched[a.safety_mode_topic].wait(1.0)
    program = latched[a.program_running_topic].wait(1.0)
    out = []
    if mode is None:
        out.append(Check("robot mode", False, f"nothing on {a.robot_mode_topic} (latched)"))
    else:
        value, name = ros_messages.read_robot_mode(mode)
        out.append(Check("robot mode", value == ROBOT_RUNNING, f"{name} (RUNNING needed)"))
    if safety is None:
        out.append(Check("safety mode", False, f"nothing on {a.safety_mode_topic} (latched)"))
    else:
        value, name = ros_messages.read_safety_mode(safety)
        out.append(Check("safety mode", value == SAFETY_NORMAL, f"{name} (NORMAL needed)"))
    if program is None:
        out.append(Check("program", False, f"nothing on {a.program_running_topic} (latched)"))
    else:
        running = bool(program.data)
        detail = (
            "External Control running"
            if running
            else ("the External Control program is not running: start it on the pendant")
        )
        out.append(Check("program", running, detail))
    return out


def _ft_check(s: _Stream, tool_mass: float | None) -> Check:
    if s.last is None:
        return Check("F/T at rest", False, "no wrench received")
    mass = tool_inertial().mass if tool_mass is None else float(tool_mass)
    weight = mass * GRAVITY
    force = float(np.linalg.norm(s.force_sum / s.count))  # the mean: the sensor's noise averages
    if abs(force - weight) <= FT_ACCURACY:
        return Check("F/T at rest", True, f"|f| {force:.1f} N = the tool's weight {weight:.1f} N")
    if force <= FT_ACCURACY:
        return Check("F/T at rest", True, f"|f| {force:.1f} N: zeroed or payload set")
    return Check(
        "F/T at rest",
        False,
        f"|f| {force:.1f} N is neither 0 nor the tool's weight {weight:.1f} N (±{FT_ACCURACY:.0f}):"
        " something touches the tool, or zero the sensor with the tool in the air",
    )


def _scaling_check(profile: RobotProfile, s: _Stream) -> Check:
    if s.last is None:
        return Check("speed scaling", False, "nothing received")
    percent = profile.arm.speed_scaling_unit == "percent"
    f = ros_messages.read_speed_scaling(s.last, percent=percent)
    return Check(
        "speed scaling", math.isclose(f, 1.0, abs_tol=1e-6), f"{f * 100:.0f} % (100 needed)"
    )


def _clock_check(profile: RobotProfile, s: _Stream) -> Check:
    if not profile.base.stamped:
        return Check("clock offset", None, "the base takes an unstamped Twist: no stamps are sent")
    if not s.offsets:
        return Check("clock offset", False, "no stamped sample received")
    offset = float(np.median(s.offsets))
    ok = abs(offset) <= CLOCK_TOLERANCE
    return Check("clock offset", ok, f"robot stamps {offset * 1e3:+.0f} ms from this host's clock")


def _relay_check(session: Any, robot: str, required: bool) -> Check:
    replies = list(session.liveliness().get(keys.relay_alive(robot), timeout=2.0))
    present = any(r.ok is not None for r in replies)
    if present:
        return Check("relay", True, f"present ({keys.relay_alive(robot)})")
    if not required:
        return Check("relay", None, "absent, and not required (--no-relay)")
    return Check("relay", False, f"no safety relay answers on {keys.relay_alive(robot)}")


def format_table(checks: Sequence[Check]) -> str:
    """The checks as a table: item, PASS / FAIL / n/a, detail."""
    width = max((len(c.item) for c in checks), default=4)
    mark = {True: "PASS", False: "FAIL", None: "n/a "}
    return "\n".join(f"{c.item:<{width}}  {mark[c.ok]}  {c.detail}" for c in checks)


def failures(checks: Sequence[Check]) -> list[Check]:
    """The checks that failed."""
    return [c for c in checks if c.ok is False]


__all__ = ["Check", "failures", "format_table", "run_preflight"]
