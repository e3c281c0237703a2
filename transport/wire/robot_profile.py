"""A robot profile: how one real robot's ROS 2 stack shows through zenoh-bridge-ros2dds.

Namespaces, every topic name and message type, the arm's joint prefix, the wrench's sign, the
speed-scaling unit, the arm's joint speed limits, the base's limits and timeout, and the safety
relay's timeout. One TOML file (``--robot-profile FILE``) that the controller, the safety relay,
the simulated gateway and ``omnisurf deploy-config`` all read, so they cannot disagree. The
shipped profile (``transport/wire/profiles/rbkairos_ur5e.toml``) says where each value comes
from and that each must be confirmed on the robot with ``ros2 topic info -v``.

A bad file is refused with a ``ProfileError`` that names the key, the value and what is allowed.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from transport.wire import msgtypes as t
from transport.wire.errors import TransportError
from transport.wire.keys import RosTopics, ros_topic_key
from transport.wire.toml_bounds import toml_problem

PROFILES = Path(__file__).with_name("profiles")
DEFAULT_PROFILE = PROFILES / "rbkairos_ur5e.toml"
WRENCH_SIGNS = ("external", "reaction")
SPEED_SCALING_UNITS = ("percent", "fraction")
RELAY_TIMEOUT_RANGE = (0.010, 0.200)  # [s]
MAX_JOINT_SPEED = 2 * math.pi  # no UR joint is rated faster [rad/s]


class ProfileError(TransportError, ValueError):
    """A robot profile is unreadable or a value is not allowed."""


@dataclass(frozen=True, slots=True)
class ArmProfile:
    """The UR arm's topics through the bridge.

    Attributes:
        joint_prefix: prefix of the arm joint names in ``joint_states``.
        command_topic: joint speeds, Float64MultiArray (6) [rad/s].
        joint_states_topic: JointState [rad, rad/s].
        wrench_topic: wrist F/T, WrenchStamped [N, N·m].
        wrench_sign: ``external`` (what the outside applies to the tool, as
            ``controller.wrench``) or ``reaction`` (negated on reading).
        speed_scaling_topic: Float64.
        speed_scaling_unit: ``percent`` or ``fraction``.
        robot_mode_topic, safety_mode_topic, program_running_topic: latched status topics.
        zero_ftsensor_service: std_srvs/Trigger service that zeroes the F/T sensor.
        joint_speed_limits: the largest joint speed commanded, per joint [rad/s], (6,).
    """

    joint_prefix: str
    command_topic: str
    joint_states_topic: str
    wrench_topic: str
    wrench_sign: str
    speed_scaling_topic: str
    speed_scaling_unit: str
    robot_mode_topic: str
    safety_mode_topic: str
    program_running_topic: str
    zero_ftsensor_service: str
    joint_speed_limits: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class BaseProfile:
    """The mecanum base's topics and limits.

    Attributes:
        command_topic: base twist in base_link [m/s, rad/s].
        stamped: the command is TwistStamped (else Twist).
        odometry_topic: Odometry (odom -> base_link).
        linear_limit: the base controller's speed limit [m/s].
        angular_limit: its yaw rate limit [rad/s].
        timeout: its own command timeout [s].
    """

    command_topic: str
    stamped: bool
    odometry_topic: str
    linear_limit: float
    angular_limit: float
    timeout: float

    @property
    def command_type(self) -> str:
        """The ROS type of the base command."""
        return t.TWIST_STAMPED if self.stamped else t.TWIST


@dataclass(frozen=True, slots=True)
class RateProfile:
    """The lowest healthy rate of each feedback stream [Hz]."""

    joint_states: float
    wrench: float
    odometry: float
    speed_scaling: float


@dataclass(frozen=True, slots=True)
class RobotProfile:
    """One robot's profile (see the module).

    Attributes:
        name: the robot's name (the ``<robot>`` of omnisurf's keys).
        namespace: the bridge's ``namespace`` option ("" for none).
        arm: the UR arm.
        base: the base.
        rates: the lowest healthy rate of each feedback stream.
        relay_timeout: no valid command for this long and the safety relay publishes zeros [s].
        source: the file it was read from ("" when built in code).
    """

    name: str
    namespace: str
    arm: ArmProfile
    base: BaseProfile
    rates: RateProfile
    relay_timeout: float
    source: str = ""

    def feedback_rates(self) -> dict[str, float]:
        """ROS topic -> lowest healthy rate [Hz] of each feedback stream."""
        return {
            self.arm.joint_states_topic: self.rates.joint_states,
            self.arm.wrench_topic: self.rates.wrench,
            self.base.odometry_topic: self.rates.odometry,
            self.arm.speed_scaling_topic: self.rates.speed_scaling,
        }

    def ros_topics(self) -> RosTopics:
        """The topic names, as ``RosTopics`` (which turns each into its bridge key)."""
        a, b = self.arm, self.base
        return RosTopics(
            namespace=self.namespace,
            arm_command=a.command_topic,
            joint_states=a.joint_states_topic,
            wrench=a.wrench_topic,
            base_command=b.command_topic,
            odometry=b.odometry_topic,
            robot_mode=a.robot_mode_topic,
            safety_mode=a.safety_mode_topic,
            program_running=a.program_running_topic,
            speed_scaling=a.speed_scaling_topic,
            zero_ftsensor=a.zero_ftsensor_service,
        )

    def key(self, topic: str) -> str:
        """The bridge key of a ROS topic of this robot."""
        return ros_topic_key(topic, self.namespace)

    def published_types(self) -> dict[str, str]:
        """ROS topic -> type of every topic the robot publishes (the bridge's MP routes)."""
        a, b = self.arm, self.base
        return {
            a.joint_states_topic: t.JOINT_STATE,
            a.wrench_topic: t.WRENCH_STAMPED,
            a.speed_scaling_topic: t.FLOAT64,
            a.robot_mode_topic: t.ROBOT_MODE,
            a.safety_mode_topic: t.SAFETY_MODE,
            a.program_running_topic: t.BOOL,
            b.odometry_topic: t.ODOMETRY,
        }

    def commanded_types(self) -> dict[str, str]:
        """ROS topic -> type of every topic the robot takes commands on (the bridge's MS
        routes)."""
        return {
            self.arm.command_topic: t.FLOAT64_MULTI_ARRAY,
            self.base.command_topic: self.base.command_type,
        }


def load_profile(path: str | Path | None = None) -> RobotProfile:
    """Reads a robot profile (None: the shipped RB-Kairos + UR5e one).

    Raises:
        ProfileError: the file cannot be read, is not TOML, or a key is missing, unknown or out
            of range (the message names it).
    """
    path = Path(path) if path is not None else DEFAULT_PROFILE
    try:
        text = path.read_text()
    except OSError as exc:
        raise ProfileError(f"cannot read robot profile {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ProfileError(f"robot profile {path}: not UTF-8 text") from None
    if problem := toml_problem(text):
        raise ProfileError(f"robot profile {path}: {problem}")
    try:
        table = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError) as exc:
        raise ProfileError(f"robot profile {path}: not TOML ({exc})") from None
    return parse_profile(table, source=str(path))


def parse_profile(table: Mapping[str, Any], source: str = "") -> RobotProfile:
    """A ``RobotProfile`` from a TOML table (see ``load_profile``)."""
    where = source or "robot profile"
    _only(table, ("robot", "bridge", "arm", "base", "rates", "relay"), "", where)
    robot = _section(table, "robot", where)
    bridge = _section(table, "bridge", where)
    arm = _section(table, "arm", where)
    base = _section(table, "base", where)
    rates = _section(table, "rates", where)
    relay = _section(table, "relay", where)
    _only(robot, ("name",), "robot.", where)
    _only(bridge, ("namespace",), "bridge.", where)
    _only(relay, ("timeout",), "relay.", where)
    _only(arm, [f.name for f in fields(ArmProfile)], "arm.", where)
    _only(base, [f.name for f in fields(BaseProfile)], "base.", where)
    _only(rates, [f.name for f in fields(RateProfile)], "rates.", where)
    namespace = _text(bridge, "namespace", "bridge.", where, empty=True)
    arm_p = ArmProfile(
        joint_prefix=_text(arm, "joint_prefix", "arm.", where, empty=True),
        command_topic=_topic(arm, "command_topic", namespace, where, "arm."),
        joint_states_topic=_topic(arm, "joint_states_topic", namespace, where, "arm."),
        wrench_topic=_topic(arm, "wrench_topic", namespace, where, "arm."),
        wrench_sign=_choice(arm, "wrench_sign", WRENCH_SIGNS, "arm.", where),
        speed_scaling_topic=_topic(arm, "speed_scaling_topic", namespace, where, "arm."),
        speed_scaling_unit=_choice(arm, "speed_scaling_unit", SPEED_SCALING_UNITS, "arm.", where),
        robot_mode_topic=_topic(arm, "robot_mode_topic", namespace, where, "arm."),
        safety_mode_topic=_topic(arm, "safety_mode_topic", namespace, where, "arm."),
        program_running_topic=_topic(arm, "program_running_topic", namespace, where, "arm."),
        zero_ftsensor_service=_topic(arm, "zero_ftsensor_service", namespace, where, "arm."),
        joint_speed_limits=_limits(arm, "joint_speed_limits", where),
    )
    base_p = BaseProfile(
        command_topic=_topic(base, "command_topic", namespace, where, "base."),
        stamped=_flag(base, "stamped", "base.", where),
        odometry_topic=_topic(base, "odometry_topic", namespace, where, "base."),
        linear_limit=_number(base, "linear_limit", "base.", where, 0.0, 5.0, "m/s"),
        angular_limit=_number(base, "angular_limit", "base.", where, 0.0, 10.0, "rad/s"),
        timeout=_number(base, "timeout", "base.", where, 0.0, 10.0, "s"),
    )
    rates_p = RateProfile(
        **{
            f.name: _number(rates, f.name, "rates.", where, 0.0, 10_000.0, "Hz")
            for f in fields(RateProfile)
        }
    )
    lo, hi = RELAY_TIMEOUT_RANGE
    relay_timeout = _number(relay, "timeout", "relay.", where, lo, hi, "s", closed=True)
    return RobotProfile(
        name=_text(robot, "name", "robot.", where),
        namespace=namespace,
        arm=arm_p,
        base=base_p,
        rates=rates_p,
        relay_timeout=relay_timeout,
        source=source,
    )


def _section(table: Mapping[str, Any], name: str, where: str) -> Mapping[str, Any]:
    value = table.get(name)
    if not isinstance(value, Mapping):
        raise ProfileError(f"{where}: [{name}] is missing or not a table")
    return value


def _only(table: Mapping[str, Any], allowed: Any, prefix: str, where: str) -> None:
    for key in table:
        if key not in allowed:
            raise ProfileError(
                f"{where}: {prefix}{key} is not a profile key; allowed {', '.join(sorted(allowed))}"
            )


def _get(table: Mapping[str, Any], key: str, prefix: str, where: str) -> Any:
    if key not in table:
        raise ProfileError(f"{where}: {prefix}{key} is missing")
    return table[key]


def _text(table: Mapping[str, Any], key: str, prefix: str, where: str, empty: bool = False) -> str:
    value = _get(table, key, prefix, where)
    if not isinstance(value, str) or (not empty and not value):
        allowed = "a string" if empty else "a non-empty string"
        raise ProfileError(f"{where}: {prefix}{key} = {value!r} is not allowed: {allowed}")
    return value


def _topic(table: Mapping[str, Any], key: str, namespace: str, where: str, prefix: str) -> str:
    value = _text(table, key, prefix, where)
    try:
        ros_topic_key(value, namespace)
    except ValueError as exc:
        raise ProfileError(f"{where}: {prefix}{key} = {value!r} is not allowed: {exc}") from None
    return value


def _choice(
    table: Mapping[str, Any], key: str, allowed: tuple[str, ...], prefix: str, where: str
) -> str:
    value = _get(table, key, prefix, where)
    if value not in allowed:
        raise ProfileError(
            f"{where}: {prefix}{key} = {value!r} is not allowed: one of {', '.join(allowed)}"
        )
    return str(value)


def _flag(table: Mapping[str, Any], key: str, prefix: str, where: str) -> bool:
    value = _get(table, key, prefix, where)
    if not isinstance(value, bool):
        raise ProfileError(f"{where}: {prefix}{key} = {value!r} is not allowed: true or false")
    return value


def _number(
    table: Mapping[str, Any],
    key: str,
    prefix: str,
    where: str,
    lo: float,
    hi: float,
    unit: str,
    closed: bool = False,
) -> float:
    value = _get(table, key, prefix, where)
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if ok:
        ok = (lo <= value <= hi) if closed else (lo < value <= hi)
    if not ok:
        bound = f"[{lo}, {hi}]" if closed else f"({lo}, {hi}]"
        raise ProfileError(
            f"{where}: {prefix}{key} = {value!r} is not allowed: a number in {bound} [{unit}]"
        )
    return float(value)


def _limits(table: Mapping[str, Any], key: str, where: str) -> tuple[float, ...]:
    value = _get(table, key, "arm.", where)
    allowed = f"6 numbers in (0, {MAX_JOINT_SPEED:.4f}] [rad/s], shoulder_pan ... wrist_3"
    if not isinstance(value, list) or len(value) != 6:
        raise ProfileError(f"{where}: arm.{key} = {value!r} is not allowed: {allowed}")
    out = []
    for v in value:
        ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or not 0.0 < v <= MAX_JOINT_SPEED:
            raise ProfileError(f"{where}: arm.{key} = {value!r} is not allowed: {allowed}")
        out.append(float(v))
    return tuple(out)


__all__ = [
    "DEFAULT_PROFILE",
    "ArmProfile",
    "BaseProfile",
    "ProfileError",
    "RateProfile",
    "RobotProfile",
    "load_profile",
    "parse_profile",
]
