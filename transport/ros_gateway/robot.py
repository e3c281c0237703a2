"""``RosRobot``: the ``controller.robot_io.Robot`` protocol on the real robot, through
zenoh-bridge-ros2dds.

What goes over the wire is exactly what the bridge exposes (docs/protocol.md, "Robot bridge
keys"): ROS topic ``/a/b`` is key ``a/b`` (``ns/a/b`` with the bridge's ``namespace``
option), payloads are DDS CDR bytes with the 4-byte encapsulation header, and the bridge sets no
Zenoh encoding, so each payload is decoded as the type its key carries and our own puts carry
no encoding either. A ROS service is a Zenoh queryable on the same mapping.

Reading (``read``) never blocks: Zenoh callbacks decode each sample and keep the newest one
with its arrival time; ``read`` returns the newest values, stamped with the controller's clock.

Writing (``write``) puts the six joint speeds on ``forward_velocity_controller/commands`` on
every call and the base twist on ``robotnik_base_control/cmd_vel`` every ``base_decimation``
calls (and at once when the command becomes zero). While the robot is not ready or faulted,
the values put are explicit zeros.

Faults (``transport.service.robot_health``): joint states or the wrench with no new sample for
``stale_ticks`` reads *and* ``stale_after`` of the controller clock (receive times; see
``RosRobotConfig`` for the defaults and why), odometry older than ``odom_stale_after``, a safety
mode other than NORMAL, a robot mode other than RUNNING, or (with ``require_safety_mode`` /
``require_robot_mode``) none received, once the robot has been ready. A fault zeroes every
command, sets ``fault``, is kept in ``report`` and calls ``on_fault`` once (the CLI turns it
into a fault event and an E-stop of the loop). The command hold clears only when the feedback is
fresh again, both modes are fine and the loop itself has commanded zero (after the E-stop), so
motion never resumes by itself; ``on_clear`` reports it. The report stays until a reset
(``reset_fault``) once the hold has cleared, so the status shows it.

Wrench sign (``controller.wrench``: a wrench is what the outside applies to the tool): the UR
ROS 2 driver's ``force_torque_sensor_broadcaster/wrench`` (frame ``tool0_controller``) is
*assumed* to follow the same convention (the controller's TCP force, i.e. the external wrench
acting on the tool, expressed in the TCP frame about the TCP), with the pendant's TCP set to the
flange so that ``tool0_controller`` coincides with ``tool0``. This has not been checked on the
robot. If the driver reports the reaction (what the tool applies to the outside), set
``wrench_is_reaction=True``: the reading is then negated. If a payload is configured on the
pendant, the reading already excludes the tool's weight; zero the sensor (``zero_ftsensor``)
with the tool in the air and tare before contact.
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
from transport.ros_gateway.config import ROBOT_RUNNING, SAFETY_NORMAL, RosRobotConfig
from transport.ros_gateway.staleness import Latest, StaleRule
from transport.service.robot_health import FaultReport, RobotFault, RobotHealth
from transport.wire import codec, qos, ros_messages
from transport.wire import msgtypes as t
from transport.wire.errors import CodecError
from transport.wire.geometry import planar_twist
from transport.wire.validate import FEEDBACK_STALE, ROBOT_MODE, SAFETY_MODE

log = logging.getLogger(__name__)


class RosRobot:
    """The real robot over zenoh-bridge-ros2dds (see the module docstring).

    Args:
        session: an open Zenoh session reaching the bridge; the caller closes it after
            ``close``.
        config: topics, sign and staleness settings.
        clock: the controller's monotonic clock [s] (feedback stamps, staleness).
        on_fault: called once with the fault when one appears (from the loop thread).
        on_clear: called once with a text when the command hold clears.

    Attributes:
        fault: why the commands are held at zero, or None.
        report: the fault kept for the status until a reset.
        robot_mode: (mode, name) of the last RobotMode, or None.
        safety_mode: (mode, name) of the last SafetyMode, or None.
        speed_scaling: the last speed scaling as a fraction, or None.
        refused: decode failures per stream name.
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
        self.config = config or RosRobotConfig()
        self.clock = clock
        self.on_fault = on_fault
        self.on_clear = on_clear
        self.fault: RobotFault | None = None
        self.report = FaultReport()
        self.robot_mode: tuple[int, str] | None = None
        self.safety_mode: tuple[int, str] | None = None
        self.speed_scaling: float | None = None
        self.refused: dict[str, int] = {}
        self._lock = threading.Lock()
        self._joints = Latest()
        self._wrench = Latest()
        self._odom = Latest()
        cfg = self.config
        feedback_rule = StaleRule(cfg.stale_after, cfg.stale_ticks)
        self._streams = (
            ("joint_states", self._joints, feedback_rule),
            ("wrench", self._wrench, feedback_rule),
            ("odometry", self._odom, StaleRule(cfg.odom_stale_after, 0)),
        )
        self._ready = False
        self._writes = 0
        self._last_base = np.zeros(3)
        self._closed = False
        self._problem_now: tuple[str, str] | None = (FEEDBACK_STALE, "waiting for feedback")
        topics = self.config.topics
        self.keys = topics.keys()
        base_type = t.TWIST_STAMPED if self.config.base_stamped else t.TWIST
        self._base_type = base_type
        # No encoding: the bridge neither sets nor reads one.
        self._arm_pub = session.declare_publisher(
            self.keys["arm_command"], **qos.ROBOT_COMMAND.publisher_options()
        )
        self._base_pub = session.declare_publisher(
            self.keys["base_command"], **qos.ROBOT_COMMAND.publisher_options()
        )
        sub = session.declare_subscriber
        self._subs = [
            sub(self.keys["joint_states"], self._guard("joint_states", self._on_joints)),
            sub(self.keys["wrench"], self._guard("wrench", self._on_wrench)),
            sub(self.keys["odometry"], self._guard("odometry", self._on_odom)),
            sub(self.keys["safety_mode"], self._guard("safety_mode", self._on_safety)),
            sub(self.keys["robot_mode"], self._guard("robot_mode", self._on_robot_mode)),
            sub(self.keys["speed_scaling"], self._guard("speed_scaling", self._on_scaling)),
        ]
        # Latched topics: ask the bridge's publication cache for the last sample, until seen.
        self._latched_thread = threading.Thread(
            target=self._fetch_latched, name="ros-robot-latched", daemon=True
        )
        self._latched_thread.start()

    # --- Zenoh callbacks (Zenoh threads) ------------------------------------------------------

    def _guard(self, name: str, handle: Callable[[Any], None]) -> Callable[[Any], None]:
        type_name = {
            "joint_states": t.JOINT_STATE,
            "wrench": t.WRENCH_STAMPED,
            "odometry": t.ODOMETRY,
            "safety_mode": t.SAFETY_MODE,
            "robot_mode": t.ROBOT_MODE,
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

    def _on_scaling(self, msg: Any) -> None:
        self.speed_scaling = ros_messages.read_speed_scaling(
            msg, percent=self.config.speed_scaling_percent
        )

    def _fetch_latched(self) -> None:
        wanted = {"safety_mode": (t.SAFETY_MODE, self._on_safety)}
        wanted["robot_mode"] = (t.ROBOT_MODE, self._on_robot_mode)
        while wanted and not self._closed:
            for name in list(wanted):
                if (self.safety_mode if name == "safety_mode" else self.robot_mode) is not None:
                    del wanted[name]
                    continue
                type_name, handle = wanted[name]
                try:
                    for reply in self.session.get(self.keys[name], timeout=0.5):
                        if reply.ok is not None:
                            msg, _ = codec.decode_safe(reply.ok.payload, type_name)
                            if msg is not None:
                                handle(msg)
                except Exception as exc:  # session closing
                    log.debug("ros robot: latched %s query failed: %s", name, exc)
                    return
            time.sleep(0.2)

    # --- Robot protocol (loop thread) ---------------------------------------------------------

    @property
    def ready(self) -> bool:
        """Fresh joint states, wrench and odometry and (when required) a NORMAL safety mode and
        a RUNNING robot mode have been seen by ``read``; commands are zero until then."""
        return self._ready

    def _mode_problem(self) -> tuple[str, str] | None:
        cfg = self.config
        safety, mode = self.safety_mode, self.robot_mode
        if safety is None and cfg.require_safety_mode:
            return SAFETY_MODE, f"no safety mode received on {self.keys['safety_mode']}"
        if safety is not None and safety[0] != SAFETY_NORMAL:
            return SAFETY_MODE, f"safety mode {safety[1]} ({safety[0]}): allowed NORMAL"
        if mode is None and cfg.require_robot_mode:
            return ROBOT_MODE, f"no robot mode received on {self.keys['robot_mode']}"
        if mode is not None and mode[0] != ROBOT_RUNNING:
            return ROBOT_MODE, f"robot mode {mode[1]} ({mode[0]}): allowed RUNNING"
        return None

    def _problem(self, now: float) -> tuple[str, str] | None:
        problem = None
        for name, slot, rule in self._streams:
            slot.tick()  # every stream counts its reads, even after one is found stale
            if problem is None and rule.stale(slot, now):
                problem = FEEDBACK_STALE, rule.describe(f"{name} ({self.keys[name]})", slot, now)
        return problem or self._mode_problem()

    def read(self) -> Feedback:
        """The newest feedback, stamped now on the controller clock; never blocks. Zeros for
        what has not arrived yet (commands stay zero until ``ready``)."""
        now = self.clock()
        with self._lock:
            joints, wrench, odom = self._joints.value, self._wrench.value, self._odom.value
            seen = self._all_seen()
            problem = self._problem(now) if seen else (FEEDBACK_STALE, "waiting for feedback")
        if not self._ready and problem is None:
            self._ready = True
        if self._ready and problem is not None and self.fault is None:
            self.fault = RobotFault(problem[0], problem[1], now)
            self.report.raise_fault(self.fault)
            log.warning("ros robot: fault %s: %s; commands zeroed", *problem)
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
        while not ready or faulted. A fault clears here once the feedback is fine again and
        ``command`` is zero."""
        qd = np.asarray(command.qd_arm, dtype=float)
        vb = np.asarray(command.base_velocity, dtype=float)
        is_zero = not (qd.any() or vb.any())
        if self.fault is not None and is_zero and self._problem_now is None:
            cleared, self.fault = self.fault, None
            log.warning("ros robot: fault cleared (%s)", cleared)
            if self.on_clear is not None:
                self.on_clear(
                    f"robot fault cleared: feedback fresh, safety NORMAL, robot RUNNING "
                    f"({cleared.kind}: {cleared.reason})"
                )
        if self.fault is not None or not self._ready:
            qd, vb = np.zeros(6), np.zeros(3)
        self._put(qd, vb)

    def _put(self, qd: np.ndarray, vb: np.ndarray) -> None:
        self._arm_pub.put(codec.encode(ros_messages.float64_multi_array_msg(qd)))
        self._writes += 1
        base_now = self._writes % max(1, self.config.base_decimation) == 0 or (
            not vb.any() and self._last_base.any()
        )
        if base_now:
            self._last_base = vb
            self._base_pub.put(codec.encode(self._base_msg(vb)))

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
        request = codec.encode(ros_messages.trigger_request())
        try:
            replies = list(
                self.session.get(
                    self.keys["zero_ftsensor"],
                    payload=request,
                    timeout=timeout,
                    **qos.ROBOT_SERVICE.put_options(),
                )
            )
        except Exception as exc:
            return False, f"zero_ftsensor query failed: {exc}"
        for reply in replies:
            if reply.ok is None:
                continue
            msg, reason = codec.decode_safe(reply.ok.payload, t.TRIGGER_RESPONSE)
            if msg is None:
                return False, f"zero_ftsensor reply refused: {reason}"
            return ros_messages.read_trigger_response(msg)
        return False, f"zero_ftsensor: no reply within {timeout:.1f} s"

    def wait_ready(self, timeout: float, period: float = 0.02) -> bool:
        """Sends zero commands every ``period`` [s] until ``ready`` (or ``timeout`` [s])."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.read()
            self.write(Command.zero())
            if self._ready:
                return True
            time.sleep(period)
        return self._ready

    def close(self) -> None:
        """Sends zero commands and undeclares everything (the session stays open)."""
        self._closed = True
        try:
            self._put(np.zeros(6), np.zeros(3))
            self._base_pub.put(codec.encode(self._base_msg(np.zeros(3))))
        except Exception as exc:
            log.debug("ros robot: final zero failed: %s", exc)
        entities: list[zenoh.Subscriber[Any] | zenoh.Publisher] = [
            *self._subs,
            self._arm_pub,
            self._base_pub,
        ]
        for entity in entities:
            try:
                entity.undeclare()
            except Exception as exc:
                log.debug("ros robot: undeclare failed: %s", exc)
