"""``SimGateway``: the MuJoCo world behind the keys and encodings zenoh-bridge-ros2dds shows for
the real robot, so ``omnisurf controller --target ros`` can be run without the robot.

What it shows (``transport.wire.keys.RosTopics``, optional namespace; CDR with the 4-byte header, no
Zenoh encoding, as the bridge does):

- ``joint_states`` (JointState, the UR joint names with ``joint_prefix``) at 500 Hz;
- ``force_torque_sensor_broadcaster/wrench`` (WrenchStamped, frame ``tool0_controller``) at
  500 Hz, with the sign ``transport.ros_gateway.robot`` assumes of the UR driver (the wrench the
  outside applies to the tool) minus the offset captured by the last ``zero_ftsensor`` call;
- ``robot/robotnik_base_control/odom`` (Odometry) at 100 Hz;
- ``io_and_status_controller/safety_mode`` NORMAL and ``robot_mode`` RUNNING (latched: put
  once at start, then answered to queries as the bridge's publication cache does);
- ``speed_scaling_state_broadcaster/speed_scaling`` (100 %) at 25 Hz;
- the queryable ``io_and_status_controller/zero_ftsensor`` (std_srvs/Trigger).

It takes ``forward_velocity_controller/commands`` (Float64MultiArray, 6) and
``robot/robotnik_base_control/cmd_vel`` (TwistStamped) with the robot's own watchdogs: the
base stops 0.5 s after its last command, the arm 0.1 s after its last command.

The world runs in real time: ``SimRobot(paced=True)`` holds each 2 ms period to the wall clock.
ROS header stamps are wall time (ROS time).
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import zenoh

from controller.description import ARM_JOINTS
from controller.robot_io import Command
from sim.robot import SimRobot
from sim.scenario import Scenario
from sim.world import build_world
from transport.wire import codec, qos, ros_messages
from transport.wire import msgtypes as t
from transport.wire.keys import RosTopics
from transport.wire.ros_messages import (
    robot_mode_msg,
    safety_mode_msg,
    speed_scaling_msg,
    trigger_response,
)

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class GatewayConfig:
    """Rates and watchdogs of the simulated robot.

    Attributes:
        topics: topic names and the bridge namespace.
        joint_prefix: prefix of the published arm joint names.
        control_dt: world period [s] (joint_states and wrench rate: 500 Hz).
        odom_decimation: odometry every this many periods (100 Hz).
        base_watchdog: the base stops this long after its last cmd_vel [s].
        arm_watchdog: the arm stops this long after its last command [s].
    """

    topics: RosTopics = field(default_factory=RosTopics)
    joint_prefix: str = ""
    control_dt: float = 0.002
    odom_decimation: int = 5
    base_watchdog: float = 0.5
    arm_watchdog: float = 0.1


class SimGateway:
    """A scenario's MuJoCo world served as the bridge would serve the real robot.

    Args:
        scenario: the world, start pose and disturbances (its timeline is not played).
        session: an open Zenoh session; the caller closes it after ``stop``.
        config: topics, rates and watchdogs.

    Attributes:
        sim: the simulated robot (ground truth for tests).
        arm_command, base_command: the commands applied now (after the watchdogs).
        silenced: feedback streams not published (``joint_states``, ``wrench``, ``odometry``):
            a stream that stops, as a broken driver or link would show it.
    """

    def __init__(
        self, scenario: Scenario, session: zenoh.Session, config: GatewayConfig | None = None
    ) -> None:
        self.config = cfg = config or GatewayConfig()
        self.session = session
        world = build_world(
            scenario.surfaces,
            timestep=scenario.timestep,
            base_start=scenario.base_start,
            arm_start=scenario.arm_start,
        )
        self.sim = SimRobot(world, scenario.disturbances, control_dt=cfg.control_dt, paced=True)
        self.keys = cfg.topics.keys()
        self.names = [cfg.joint_prefix + n for n in ARM_JOINTS]
        self.arm_command = np.zeros(6)
        self.base_command = np.zeros(3)
        self._arm_in = (np.zeros(6), -float("inf"))
        self._base_in = (np.zeros(3), -float("inf"))
        self._ft_offset = np.zeros(6)
        self._last_wrench = np.zeros(6)
        self._lock = threading.Lock()
        self._halt = threading.Event()
        self.refused = 0
        self.periods = 0
        self.silenced: set[str] = set()
        self._thread = threading.Thread(target=self._run, name="sim-gateway", daemon=True)
        self._entities: list[Any] = []

    # --- lifecycle ----------------------------------------------------------------------------

    def start(self) -> None:
        """Declares every key, puts the latched modes and starts the world thread."""
        s, k = self.session, self.keys
        fb = qos.ROBOT_FEEDBACK.publisher_options()
        self._joints_pub = s.declare_publisher(k["joint_states"], **fb)
        self._wrench_pub = s.declare_publisher(k["wrench"], **fb)
        self._odom_pub = s.declare_publisher(k["odometry"], **fb)
        self._scaling_pub = s.declare_publisher(k["speed_scaling"], **fb)
        self._latched = {
            k["safety_mode"]: codec.encode(safety_mode_msg(1)),
            k["robot_mode"]: codec.encode(robot_mode_msg(7)),
        }
        self._entities += [
            self._joints_pub,
            self._wrench_pub,
            self._odom_pub,
            self._scaling_pub,
            s.declare_subscriber(k["arm_command"], self._on_arm),
            s.declare_subscriber(k["base_command"], self._on_base),
            s.declare_queryable(k["zero_ftsensor"], self._on_zero, complete=True),
        ]
        for key, payload in self._latched.items():
            self._entities.append(s.declare_queryable(key, self._on_latched, complete=True))
            s.put(key, payload)
        self._thread.start()

    def stop(self) -> None:
        """Stops the world thread and undeclares everything (the session stays open)."""
        self._halt.set()
        self._thread.join(timeout=2.0)
        for e in self._entities:
            try:
                e.undeclare()
            except Exception as exc:
                log.debug("sim gateway: undeclare failed: %s", exc)

    def alive(self) -> bool:
        """The world thread runs."""
        return self._thread.is_alive()

    # --- Zenoh callbacks ----------------------------------------------------------------------

    def _on_arm(self, sample: Any) -> None:
        msg, reason = codec.decode_safe(sample.payload, t.FLOAT64_MULTI_ARRAY)
        if msg is None:
            self._refuse(reason)
            return
        if len(msg.data) != 6:
            self._refuse(f"arm command of {len(msg.data)} values: allowed 6")
            return
        with self._lock:
            self._arm_in = (np.asarray(msg.data, dtype=float), time.monotonic())

    def _on_base(self, sample: Any) -> None:
        msg, reason = codec.decode_safe(sample.payload, t.TWIST_STAMPED)
        if msg is None:
            self._refuse(reason)
            return
        with self._lock:
            self._base_in = (ros_messages.read_twist_stamped(msg), time.monotonic())

    def _on_latched(self, query: Any) -> None:
        key = str(query.key_expr)
        payload = self._latched.get(key)
        if payload is not None:
            query.reply(key, payload)

    def _on_zero(self, query: Any) -> None:
        with self._lock:
            self._ft_offset = self._last_wrench.copy()  # the raw reading now reads zero
        query.reply(str(query.key_expr), codec.encode(trigger_response(True, "F/T sensor zeroed")))

    def _refuse(self, reason: str) -> None:
        self.refused += 1
        if self.refused == 1 or self.refused % 1000 == 0:
            log.warning("sim gateway: command refused (%d so far): %s", self.refused, reason)

    # --- the world thread ---------------------------------------------------------------------

    def _run(self) -> None:
        cfg, sim = self.config, self.sim
        try:
            while not self._halt.is_set():
                now = time.monotonic()
                with self._lock:
                    (arm, t_arm), (base, t_base) = self._arm_in, self._base_in
                self.arm_command = arm if now - t_arm <= cfg.arm_watchdog else np.zeros(6)
                self.base_command = base if now - t_base <= cfg.base_watchdog else np.zeros(3)
                sim.write(Command(qd_arm=self.arm_command, base_velocity=self.base_command))
                self._publish(sim.read())
        except Exception:
            log.exception("sim gateway: the world thread stopped")
            raise

    def _publish(self, fb: Any) -> None:
        stamp = time.time()
        self.periods += 1
        n, silenced = self.periods, self.silenced
        if "joint_states" not in silenced:
            joints = ros_messages.joint_state_msg(self.names, fb.q_arm, fb.qd_arm, stamp=stamp)
            self._joints_pub.put(codec.encode(joints))
        with self._lock:
            self._last_wrench = fb.wrench_sensor
            wrench = fb.wrench_sensor - self._ft_offset
        if "wrench" not in silenced:
            self._wrench_pub.put(codec.encode(ros_messages.wrench_stamped_msg(wrench, stamp=stamp)))
        if n % max(1, self.config.odom_decimation) == 0 and "odometry" not in silenced:
            odom = ros_messages.odometry_msg(fb.base_pose, fb.base_velocity, stamp=stamp)
            self._odom_pub.put(codec.encode(odom))
        if n % 20 == 1:
            self._scaling_pub.put(codec.encode(speed_scaling_msg(1.0)))
