"""What a decoded message must satisfy before anyone acts on it: size limits per type and content
checks (finite numbers, sane magnitudes, known choices).

A check returns ``""`` when the message is fine, else the reason, naming the field, its value and
what is allowed. Checks never raise on a message that decoded (every field has its declared type).
Controller state and status may carry NaN (σ_min and manipulability are NaN while stopped);
commands may not.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from transport.wire import msgtypes as t
from transport.wire.errors import CodecError
from transport.wire.toml_bounds import toml_problem

MAX_SPEED = 10.0  # |linear velocity| above this is absurd [m/s]
MAX_RATE = 10.0  # |angular velocity| above this is absurd [rad/s]
MAX_TRAJECTORY_VALUE = 1e3  # trajectory lengths [m] / speeds [m/s] above this are absurd
MAX_ID = 64  # characters of a console or controller id
MAX_SECRET = 64  # characters of a lease token or a console secret
MIN_CONSOLE_SECRET = 16  # characters of a console secret that is not empty
MAX_PARAMETERS = 256  # keys in one ParameterChange
MAX_TOML_VALUE = 4096  # characters of one TOML value

MODE_REQUESTS = ("approach", "retract", "stop", "teleop", "auto", "estop", "reset", "tare")
LEASE_ACTIONS = ("acquire", "renew", "release")
EVENT_LEVELS = ("info", "warn", "fault")
TARGETS = ("sim", "ros")
# A robot fault as the status reports it (transport.service.robot_health keeps and resets them).
FAULT_NONE = "none"
FEEDBACK_STALE = "feedback_stale"
SAFETY_MODE = "safety_mode"
ROBOT_MODE = "robot_mode"
ROBOT_PROGRAM = "robot_program"  # the UR's External Control program is not running
BRIDGE_ROUTE = "bridge_route"  # a bridge route is missing or has another type than the profile's
RELAY = "relay"  # the safety relay's liveliness token is gone
FAULT_KINDS = (
    FAULT_NONE,
    FEEDBACK_STALE,
    SAFETY_MODE,
    ROBOT_MODE,
    ROBOT_PROGRAM,
    BRIDGE_ROUTE,
    RELAY,
)
TRAJECTORY_KINDS = ("raster", "spiral")
RASTER_DIRECTIONS = ("+x", "-x", "+y", "-y")
SPIRAL_DIRECTIONS = ("ccw", "cw")
MODES = ("idle", "approach", "teleop", "auto", "hold", "retract", "stopped")
FAULTS = ("none", "force_limit", "estop")
REPLAY_ACTIONS = ("play", "pause", "speed", "seek", "status")
KEY_PATTERN = re.compile(r"[a-z_][a-z0-9_]*(\.[a-z_][a-z0-9_]*)*")

_KIB = 1024
# Largest accepted payload per type, CDR header included [bytes]; other types: DEFAULT_MAX_SIZE.
MAX_SIZE: dict[str, int] = {
    t.OPERATOR_COMMAND: 512,
    t.MODE_REQUEST: 512,
    t.MODE_REPLY: 4 * _KIB,
    t.TRAJECTORY_REQUEST: 1 * _KIB,
    t.PARAMETER_CHANGE: 64 * _KIB,
    t.PARAMETER_REPLY: 8 * _KIB,
    t.LEASE_REQUEST: 512,
    t.LEASE_REPLY: 4 * _KIB,
    t.CONTROLLER_STATE: 8 * _KIB,
    t.CONTROLLER_STATUS: 2 * _KIB,
    t.CONTROLLER_EVENT: 8 * _KIB,
    t.ROBOT_DESCRIPTION: 4 * _KIB * _KIB,
    t.JOINT_STATE: 8 * _KIB,
    t.WRENCH_STAMPED: 512,
    t.TWIST_STAMPED: 512,
    t.TWIST: 128,
    t.ODOMETRY: 2 * _KIB,
    t.FLOAT64: 64,
    t.BOOL: 64,
    t.FLOAT64_MULTI_ARRAY: 4 * _KIB,
    t.ROBOT_MODE: 64,
    t.SAFETY_MODE: 64,
    t.TRIGGER_REQUEST: 64,
    t.TRIGGER_RESPONSE: 4 * _KIB,
    t.SIM_TRUTH: 1 * _KIB,
    t.REPLAY_CONTROL: 512,
    t.REPLAY_REPLY: 4 * _KIB,
    t.REPLAY_STATUS: 2 * _KIB,
}
DEFAULT_MAX_SIZE = 1024 * _KIB


def max_size(type_name: str) -> int:
    """The largest payload accepted for ``type_name`` [bytes]."""
    return MAX_SIZE.get(type_name, DEFAULT_MAX_SIZE)


def parse_toml_value(text: str) -> Any:
    """The value of one TOML value literal (``"90.0"``, ``"true"``, ``'"shared_base"'``).

    Raises:
        CodecError: not exactly one TOML value.
    """
    if len(text) > MAX_TOML_VALUE:
        raise CodecError(f"TOML value of {len(text)} characters: allowed at most {MAX_TOML_VALUE}")
    if problem := toml_problem(text):
        raise CodecError(f"TOML value: {problem}")
    try:
        table = tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError as exc:
        raise CodecError(
            f"TOML value {text!r} does not parse ({exc}): allowed one TOML value"
        ) from None
    if list(table) != ["v"]:
        raise CodecError(f"TOML value {text!r}: allowed exactly one value, no extra keys")
    return table["v"]


def _finite(pairs: Iterable[tuple[str, float]]) -> str:
    for name, v in pairs:
        if not math.isfinite(v):
            return f"{name} = {v}: allowed a finite number"
    return ""


def _stamp(msg: Any) -> str:
    stamp = msg.header.stamp
    if stamp.nanosec >= 1_000_000_000:
        return f"header.stamp.nanosec = {stamp.nanosec}: allowed [0, 1e9)"
    return ""


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    return "" if value in allowed else f"{name} = {value!r}: allowed {', '.join(allowed)}"


def _console(msg: Any) -> str:
    cid = msg.console_id
    if len(cid) > MAX_ID or not cid.isprintable():
        return f"console_id {cid[:80]!r}: allowed at most {MAX_ID} printable characters"
    return ""


def _secret(name: str, value: str, minimum: int = 0) -> str:
    """A lease token or console secret: empty, or ``minimum``-``MAX_SECRET`` printable ASCII
    characters. The reason names its length only: a secret is never echoed."""
    if not value:
        return ""
    if not minimum <= len(value) <= MAX_SECRET or not (value.isascii() and value.isprintable()):
        low = max(minimum, 1)
        return (
            f"{name} of {len(value)} characters (not shown): allowed empty or {low}-{MAX_SECRET} "
            "printable ASCII characters"
        )
    return ""


def _credentials(msg: Any, console_secret: bool = False) -> str:
    """The lease token of a command (and, when it has one, its console secret)."""
    reason = _secret("lease_token", msg.lease_token)
    if console_secret and not reason:
        reason = _secret("console_secret", msg.console_secret, MIN_CONSOLE_SECRET)
    return reason


def _vec(prefix: str, v: Any) -> list[tuple[str, float]]:
    return [(f"{prefix}.x", v.x), (f"{prefix}.y", v.y), (f"{prefix}.z", v.z)]


def _operator_command(m: Any) -> str:
    tool, base = m.tool_velocity, m.base_velocity
    fields = _vec("tool_velocity", tool)
    fields += _vec("base_velocity.linear", base.linear) + _vec(
        "base_velocity.angular", base.angular
    )
    if reason := _stamp(m) or _finite(fields) or _console(m) or _credentials(m):
        return reason
    unused = (
        ("tool_velocity.z", tool.z),
        ("base_velocity.linear.z", base.linear.z),
        ("base_velocity.angular.x", base.angular.x),
        ("base_velocity.angular.y", base.angular.y),
    )
    for name, v in unused:
        if v != 0.0:
            return f"{name} = {v}: allowed 0 (not commanded by the operator)"
    if (s := math.hypot(tool.x, tool.y)) > MAX_SPEED:
        return f"|tool_velocity| = {s:.3g} m/s: allowed at most {MAX_SPEED} m/s"
    if (s := math.hypot(base.linear.x, base.linear.y)) > MAX_SPEED:
        return f"|base_velocity.linear| = {s:.3g} m/s: allowed at most {MAX_SPEED} m/s"
    if abs(base.angular.z) > MAX_RATE:
        return f"base_velocity.angular.z = {base.angular.z:.3g} rad/s: allowed |w| <= {MAX_RATE}"
    return ""


def _mode_request(m: Any) -> str:
    return (
        _stamp(m)
        or _choice("request", m.request, MODE_REQUESTS)
        or _console(m)
        or _credentials(m, console_secret=True)
    )


def _lease_request(m: Any) -> str:
    if not m.console_id:
        return "console_id is empty: allowed a non-empty id of at most 64 characters"
    return (
        _stamp(m)
        or _choice("action", m.action, LEASE_ACTIONS)
        or _console(m)
        or _credentials(m, console_secret=True)
    )


def _trajectory_request(m: Any) -> str:
    names = ("width", "step_over", "speed", "pitch", "outer_radius")
    fields = [(n, getattr(m, n)) for n in names]
    if reason := _stamp(m) or _finite(fields) or _console(m) or _credentials(m):
        return reason
    for name, v in fields:
        if abs(v) > MAX_TRAJECTORY_VALUE:
            return f"{name} = {v:.3g}: allowed |value| <= {MAX_TRAJECTORY_VALUE}"
    if reason := _choice("kind", m.kind, TRAJECTORY_KINDS):
        return reason
    if m.kind == "raster":
        return _choice("start_direction", m.start_direction, RASTER_DIRECTIONS)
    return _choice("direction", m.direction, SPIRAL_DIRECTIONS)


def _parameter_change(m: Any) -> str:
    keys, values = m.keys, m.values_toml
    if reason := _stamp(m) or _console(m) or _credentials(m):
        return reason
    if len(keys) != len(values):
        return f"{len(keys)} keys but {len(values)} values_toml: allowed one value per key"
    if len(keys) > MAX_PARAMETERS:
        return f"{len(keys)} parameters in one change: allowed at most {MAX_PARAMETERS}"
    for key, text in zip(keys, values, strict=True):
        if not KEY_PATTERN.fullmatch(key):
            return f"parameter key {key[:80]!r}: allowed dotted lower-case names (a.b_c)"
        try:
            parse_toml_value(text)
        except CodecError as exc:
            return f"parameter {key}: {exc}"
    return ""


def _state(m: Any) -> str:
    for name in ("joint_positions", "joint_velocity_command"):
        if len(getattr(m, name)) != 9:
            return f"{name} has {len(getattr(m, name))} values: allowed 9 (3 base + 6 arm)"
    return _stamp(m) or _choice("mode", m.mode, MODES) or _choice("fault", m.fault, FAULTS)


def _array_finite(name: str, a: np.ndarray) -> str:
    if a.size and not np.isfinite(a).all():
        return f"{name} holds a NaN or infinite value: allowed finite numbers"
    return ""


def _joint_state(m: Any) -> str:
    n = len(m.name)
    if len(m.position) != n:
        return f"{len(m.position)} positions for {n} names: allowed one per name"
    for name in ("velocity", "effort"):
        if len(getattr(m, name)) not in (0, n):
            return f"{len(getattr(m, name))} {name} values for {n} names: allowed 0 or {n}"
    return (
        _stamp(m) or _array_finite("position", m.position) or _array_finite("velocity", m.velocity)
    )


def _wrench_stamped(m: Any) -> str:
    w = m.wrench
    return _stamp(m) or _finite(_vec("wrench.force", w.force) + _vec("wrench.torque", w.torque))


def _twist_stamped(m: Any) -> str:
    tw = m.twist
    return _stamp(m) or _finite(_vec("twist.linear", tw.linear) + _vec("twist.angular", tw.angular))


def _odometry(m: Any) -> str:
    p, tw = m.pose.pose, m.twist.twist
    fields = _vec("pose.position", p.position) + _vec("twist.linear", tw.linear)
    fields += _vec("twist.angular", tw.angular) + _vec("pose.orientation", p.orientation)
    fields.append(("pose.orientation.w", p.orientation.w))
    return _stamp(m) or _finite(fields)


def _replay_control(m: Any) -> str:
    return (
        _stamp(m)
        or _choice("action", m.action, REPLAY_ACTIONS)
        or _finite([("value", m.value)])
        or _console(m)
    )


def _replay_status(m: Any) -> str:
    fields = [("position", m.position), ("duration", m.duration), ("speed", m.speed)]
    return _stamp(m) or _finite(fields)


CHECKS: dict[str, Callable[[Any], str]] = {
    t.OPERATOR_COMMAND: _operator_command,
    t.MODE_REQUEST: _mode_request,
    t.LEASE_REQUEST: _lease_request,
    t.TRAJECTORY_REQUEST: _trajectory_request,
    t.PARAMETER_CHANGE: _parameter_change,
    t.CONTROLLER_STATE: _state,
    t.CONTROLLER_STATUS: lambda m: _stamp(m) or _choice("target", m.target, TARGETS),
    t.LEASE_REPLY: lambda m: _secret("lease_token", m.lease_token),
    t.CONTROLLER_EVENT: lambda m: _stamp(m) or _choice("level", m.level, EVENT_LEVELS),
    t.JOINT_STATE: _joint_state,
    t.WRENCH_STAMPED: _wrench_stamped,
    t.TWIST_STAMPED: _twist_stamped,
    t.ODOMETRY: _odometry,
    t.FLOAT64_MULTI_ARRAY: lambda m: _array_finite("data", m.data),
    t.FLOAT64: lambda m: _finite([("data", m.data)]),
    t.REPLAY_CONTROL: _replay_control,
    t.REPLAY_STATUS: _replay_status,
    t.REPLAY_REPLY: lambda m: _replay_status(m.status),
}


def check(msg: Any, type_name: str) -> str:
    """``""`` when ``msg`` (of ``type_name``) may be acted on, else why not."""
    fn = CHECKS.get(type_name)
    return fn(msg) if fn is not None else ""
