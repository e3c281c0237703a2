"""``RosRobot``: the ``controller.robot_io.Robot`` protocol on the real robot, through
zenoh-bridge-ros2dds.

What goes over the wire is exactly what the bridge exposes (docs/protocol.md, "Robot bridge
keys"): ROS topic ``/a/b`` is key ``a/b`` (``ns/a/b`` with the bridge's ``namespace``), CDR
payloads with the 4-byte header and no Zenoh encoding (each payload is decoded as the type its
key carries); a ROS service is a Zenoh queryable on the same mapping.

Before any command: the bridge does no type check (it hands DDS the bytes it is given), so
nothing, not one byte, is put on a command key while a command topic's ROS subscriber (MS
route) or a feedback topic's ROS publisher (MP route) is missing or has another type than the
profile's (``transport.ros_gateway.liveliness``); another type is a ``bridge_route`` fault
naming the key and both types. With a safety relay (``RosRobotConfig.relay_robot``) commands go
to the relay's keys only, and the robot is not ready while the relay's token is absent.

``read`` never blocks: Zenoh callbacks keep the newest sample of each stream with its arrival
time. The latched topics (robot and safety modes, ``robot_program_running``) are read through
``LatchedTopic``, so a controller started after the robot still gets them. ``write`` puts the
joint speeds on every call and the base command every ``base_decimation`` calls (and at once
when it becomes zero); explicit zeros while not ready or faulted.

Faults (``transport.service.robot_health``, ``transport.ros_gateway.checks``): joint states or
wrench without a new sample for ``stale_ticks`` reads *and* ``stale_after`` (receive times; see
``RosRobotConfig``), odometry older than ``odom_stale_after``, safety mode not NORMAL, robot mode
not RUNNING, the External Control program not running, a route gone or retyped, the relay gone,
once ready. A fault zeroes every command, sets ``fault``, is kept in ``report`` and calls
``on_fault`` once (the service E-stops the loop). The hold clears only when every check passes
and the loop itself commands zero, so motion never resumes by itself (``on_clear``); the report
stays until a reset (``reset_fault``).

Wrench sign (``controller.wrench``: what the outside applies to the tool): the UR driver's
``force_torque_sensor_broadcaster/wrench`` (frame ``tool0_controller``, the pendant's TCP at the
flange) is *assumed* to follow it (profile ``wrench_sign = "external"``; not checked on the
robot); ``reaction`` negates the reading. With a payload set on the pendant the reading excludes
the tool's weight; zero the sensor (``zero_ftsensor``) with the tool in the air, tare before
contact.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import zenoh

from controller.description import ARM_JOINTS
from controller.robot_io import Command, Feedback
from transport.ros_gateway.checks import link_problem, mode_problem
from transport.ros_gateway.config import RosRobotConfig
from transport.ros_gateway.latched import LatchedTopic
from transport.ros_gateway.liveliness import RelayWatch, RouteCheck, RouteWatch
from transport.ros_gateway.staleness import Latest, StaleRule
from transport.ros_gateway.trigger import call_trigger
from transport.service.robot_health import FaultReport, RobotFault, RobotHealth
from transport.wire import codec, keys, qos, ros_messages
from transport.wire import msgtypes as t
from transport.wire.errors import CodecError
from transport.wire.geometry import planar_twist
from transport.wire.keys import ros_topic_key
from transport.wire.validate import BRIDGE_ROUTE, FEEDBACK_STALE

log = logging.getLogger(__name__)
WAITING = (FEEDBACK_STALE, "waiting for feedback")


class RosRobot:
    """The real robot over zenoh-bridge-ros2dds (see the module docstring).

    Args:
        session: an open Zenoh session reaching the bridge (and the relay); the caller closes
            it after ``close``.
        config: topics, sign, relay and staleness settings.
        clock: the controller's monotonic clock [s] (feedback stamps, staleness).
        on_fault: called once with the fault when one appears (from the loop thread).
        on_clear: called once with a text when the command hold clears.

    Attributes:
        fault: why the commands are held at zero, or None.
        report: the fault kept for the status until a reset.
        robot_mode: (mode, name) of the last RobotMode, or None.
        safety_mode: (mode, name) of the last SafetyMode, or None.
        program_running: the last robot_program_running, or None.
        speed_scaling: the last speed scaling as a fraction, or None.
        refused: decode failures per stream name.
        keys: every bridge key of the robot's topics, by ``RosTopics`` field name.
        command_keys: (arm, base) keys the commands go to: the relay's or the bridge's.
    """

    def __init__(
        self,
        session: zenoh.Session,
        config: RosRobotConfig | None = None,
        *,
        clock: Callable[[], float] = time.monotonic,
        on_fault: Callable[[RobotFault], None] | None = None,
        on_clear: Callable[[str], None] | None = None,
    ) -> None:
        self.session = session
        self.config = cfg = config or RosRobotConfig()
        self.clock = clock
        self.on_fault = on_fault
        self.on_clear = on_clear
        self.fault: RobotFault | None = None
        self.report = FaultReport()
        self.robot_mode: tuple[int, str] | None = None
        self.safety_mode: tuple[int, str] | None = None
        self.program_running: bool | None = None
        self.speed_scaling: float | None = None
        self.refused: dict[str, int] = {}
        self._lock = threading.Lock()
        self._joints = Latest()
        self._wrench = Latest()
        self._odom = Latest()
        feedback_rule = StaleRule(cfg.stale_after, cfg.stale_ticks)
        self._streams = (
            ("joint_states", self._joints, feedback_rule),
            ("wrench", self._wrench, feedback_rule),
            ("odometry", self._odom, StaleRule(cfg.odom_stale_after, 0)),
        )
        self._ready = False
        self._writes = 0
        self._last_base = np.zeros(3)
        self._problem_now: tuple[str, str] | None = (BRIDGE_ROUTE, "no bridge route read yet")
        topics = cfg.topics
        self.keys = topics.keys()
        self.keys["program_running"] = ros_topic_key(topics.program_running, topics.namespace)
        self._base_type = cfg.base_type
        self._commanded, self._published = cfg.commanded_types(), cfg.published_types()
        relay = cfg.relay_robot
        self.command_keys = (
            (keys.relay_arm(relay), keys.relay_base(relay))
            if relay is not None
            else (self.keys["arm_command"], self.keys["base_command"])
        )
        # Declared at the first put, once the routes are checked: nothing on a command key before.
        self._pubs: tuple[zenoh.Publisher, zenoh.Publisher] | None = None
        self._routes = RouteWatch(session)
        self._route_version = -1
        self._route_check = RouteCheck((), ("no bridge route read yet",))
        self._relay = RelayWatch(session, keys.relay_alive(relay)) if relay is not None else None
        sub = session.declare_subscriber
        self._subs = [
            sub(self.keys["joint_states"], self._guard("joint_states", self._on_joints)),
            sub(self.keys["wrench"], self._guard("wrench", self._on_wrench)),
            sub(self.keys["odometry"], self._guard("odometry", self._on_odom)),
            sub(self.keys["speed_scaling"], self._guard("speed_scaling", self._on_scaling)),
        ]
        self._latched = [
            LatchedTopic(session, self.keys["safety_mode"], t.SAFETY_MODE, self._on_safety),
            LatchedTopic(session, self.keys["robot_mode"], t.ROBOT_MODE, self._on_robot_mode),
            LatchedTopic(session, self.keys["program_running"], t.BOOL, self._on_program),
        ]

    # --- Zenoh callbacks (Zenoh threads) ------------------------------------------------------

    def _guard(self, name: str, handle: Callable[[Any], None]) -> Callable[[Any], None]:
        type_name = {
            "joint_states": t.JOINT_STATE,
            "wrench": t.WRENCH_STAMPED,
            "odometry": t.ODOMETRY,
            "speed_scaling": t.FLOAT64,
        }[name]

        def run(sample: Any) -> None:
            msg, reason = codec.decode_safe(sample.payload, type_name)
            if msg is None:
                self._refuse(name, reason)
                return
            try:
                handle(msg)
            except CodecError as exc:
                self._refuse(name, str(exc))
            except Exception:
                log.exception("ros robot: %s callback failed", name)

        return run

    def _refuse(self, name: str, reason: str) -> None:
        n = self.refused[name] = self.refused.get(name, 0) + 1
        if n == 1 or n % 1000 == 0:
            log.warning("ros robot: %s refused (%d so far): %s", name, n, reason)

    def _store(self, slot: Latest, value: Any) -> None:
        now = self.clock()
        with self._lock:
            slot.store(value, now)

    def _on_joints(self, msg: Any) -> None:
        self._store(
            self._joints,
            ros_messages.read_joint_state(msg, ARM_JOINTS, prefix=self.config.joint_prefix),
        )

    def _on_wrench(self, msg: Any) -> None:
        w = ros_messages.read_wrench_stamped(msg)
        self._store(self._wrench, -w if self.config.wrench_is_reaction else w)

    def _on_odom(self, msg: Any) -> None:
        self._store(self._odom, ros_messages.read_odometry(msg))

    def _on_safety(self, msg: Any) -> None:
        self.safety_mode = ros_messages.read_safety_mode(msg)

    def _on_robot_mode(self, msg: Any) -> None:
        self.robot_mode = ros_messages.read_robot_mode(msg)

    def _on_program(self, msg: Any) -> None:
        self.program_running = bool(msg.data)

    def _on_scaling(self, msg: Any) -> None:
        self.speed_scaling = ros_messages.read_speed_scaling(
            msg, percent=self.config.speed_scaling_percent
        )

    # --- Robot protocol (loop thread) ---------------------------------------------------------

    @property
    def ready(self) -> bool:
        """Every check of ``read`` has passed once (routes, relay, feedback, modes, program)."""
        return self._ready

    @property
    def waiting_for(self) -> str:
        """Why the robot is not ready or is faulted now ("" when every check passes)."""
        problem = self._problem_now
        return f"{problem[0]}: {problem[1]}" if problem is not None else ""

    def _link_problem(self) -> tuple[str, str] | None:
        version = self._routes.version
        if version != self._route_version:
            self._route_version = version
            self._route_check = self._routes.check(self._commanded, self._published)
        return link_problem(self._route_check, self._relay)

    def _mode_problem(self) -> tuple[str, str] | None:
        return mode_problem(
            self.config, self.keys, self.safety_mode, self.robot_mode, self.program_running
        )

    def _stale_problem(self, now: float) -> tuple[str, str] | None:
        problem = None
        for name, slot, rule in self._streams:
            slot.tick()  # every stream counts its reads, even after one is found stale
            if problem is None and rule.stale(slot, now):
                problem = FEEDBACK_STALE, rule.describe(f"{name} ({self.keys[name]})", slot, now)
        return problem

    def read(self) -> Feedback:
        """The newest feedback, stamped now on the controller clock; never blocks. Zeros for
        what has not arrived yet (commands stay zero until ``ready``)."""
        now = self.clock()
        link = self._link_problem()
        with self._lock:
            joints, wrench, odom = self._joints.value, self._wrench.value, self._odom.value
            seen = self._all_seen()
            stale = self._stale_problem(now) if seen else WAITING
        problem = link or stale or self._mode_problem()
        if not self._ready and problem is None:
            self._ready = True
        refusal = bool(self._route_check.wrong)  # a wrong type is a fault even before ready
        if (self._ready or refusal) and problem is not None and self.fault is None:
            self.fault = RobotFault(problem[0], problem[1], now)
            self.report.raise_fault(self.fault)
            log.warning("ros robot: fault %s: %s", *problem)
            if self.on_fault is not None:
                self.on_fault(self.fault)
        self._problem_now = problem
        q, qd = joints if joints is not None else (np.zeros(6), np.zeros(6))
        pose, twist = odom if odom is not None else (np.zeros(3), np.zeros(3))
        return Feedback(
            stamp=now,
            q_arm=q,
            qd_arm=qd,
            base_pose=pose,
            base_velocity=twist,
            wrench_sensor=wrench if wrench is not None else np.zeros(6),
        )

    def _all_seen(self) -> bool:
        return bool(self._joints.count and self._wrench.count and self._odom.count)

    def write(self, command: Command) -> None:
        """Puts the arm command, and the base command every ``base_decimation`` calls; zeros
        while not ready or faulted, nothing at all while a route is missing or of another type.
        A fault clears here once every check passes again and ``command`` is zero."""
        qd = np.asarray(command.qd_arm, dtype=float)
        vb = np.asarray(command.base_velocity, dtype=float)
        is_zero = not (qd.any() or vb.any())
        problem = self._problem_now
        if self.fault is not None and is_zero and problem is None:
            cleared, self.fault = self.fault, None
            log.warning("ros robot: fault cleared (%s)", cleared)
            if self.on_clear is not None:
                self.on_clear(
                    f"robot fault cleared: routes, feedback, safety NORMAL, robot RUNNING, "
                    f"program running ({cleared.kind}: {cleared.reason})"
                )
        if problem is not None and problem[0] == BRIDGE_ROUTE:
            return  # not one byte on a key whose route is unknown or of another type
        if self.fault is not None or not self._ready:
            qd, vb = np.zeros(6), np.zeros(3)
        self._put(qd, vb)

    def _put(self, qd: np.ndarray, vb: np.ndarray) -> None:
        if self._pubs is None:
            options = qos.ROBOT_COMMAND.publisher_options()  # no encoding: the bridge sets none
            arm_key, base_key = self.command_keys
            declare = self.session.declare_publisher
            self._pubs = (declare(arm_key, **options), declare(base_key, **options))
        arm_pub, base_pub = self._pubs
        arm_pub.put(codec.encode(ros_messages.float64_multi_array_msg(qd)))
        self._writes += 1
        base_now = self._writes % max(1, self.config.base_decimation) == 0 or (
            not vb.any() and self._last_base.any()
        )
        if base_now:
            self._last_base = vb
            base_pub.put(codec.encode(self._base_msg(vb)))

    def _base_msg(self, vb: np.ndarray) -> Any:
        if self._base_type == t.TWIST_STAMPED:
            return ros_messages.twist_stamped_msg(vb, stamp=time.time())
        return planar_twist(vb)

    # --- health (any thread) -----------------------------------------------------------------

    def health(self) -> RobotHealth:
        """The fault kept until a reset and the modes and speed scaling as last received."""
        safety, mode, scaling = self.safety_mode, self.robot_mode, self.speed_scaling
        return RobotHealth(
            fault=self.report.fault,
            active=self.fault is not None,
            safety_mode=safety[1] if safety is not None else "",
            robot_mode=mode[1] if mode is not None else "",
            speed_scaling=scaling if scaling is not None else float("nan"),
        )

    def reset_fault(self) -> bool:
        """A reset request: forgets the kept fault once the command hold has cleared; True
        when no fault is kept now."""
        return self.report.reset(active=self.fault is not None)

    # --- services and lifecycle ---------------------------------------------------------------

    def zero_ftsensor(self, timeout: float = 2.0) -> tuple[bool, str]:
        """Calls ``io_and_status_controller/zero_ftsensor`` (std_srvs/Trigger) as a Zenoh
        query; blocks up to ``timeout`` [s]. Returns (success, message)."""
        return call_trigger(self.session, self.keys["zero_ftsensor"], timeout)

    def wait_ready(self, timeout: float, period: float = 0.02) -> bool:
        """Reads and writes zero commands every ``period`` [s] until ``ready`` (or ``timeout``
        [s], or a route of another type: then ``fault`` says which)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.read()
            self.write(Command.zero())
            if self._ready or self._route_check.wrong:
                break
            time.sleep(period)
        return self._ready

    def close(self) -> None:
        """Zero commands (if the routes match) and undeclares everything (not the session)."""
        problem = self._problem_now
        if self._pubs is not None and not (problem is not None and problem[0] == BRIDGE_ROUTE):
            try:
                self._put(np.zeros(6), np.zeros(3))
                self._pubs[1].put(codec.encode(self._base_msg(np.zeros(3))))
            except Exception as exc:
                log.debug("ros robot: final zero failed: %s", exc)
        entities: list[Any] = [*self._subs, *self._latched, self._routes]
        entities += [*(self._pubs or ()), *([self._relay] if self._relay is not None else [])]
        for entity in entities:
            try:
                entity.undeclare() if hasattr(entity, "undeclare") else entity.close()
            except Exception as exc:
                log.debug("ros robot: undeclare failed: %s", exc)
