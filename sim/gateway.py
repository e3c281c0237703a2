"""``SimGateway``: the MuJoCo world behind the keys, encodings and route tokens
zenoh-bridge-ros2dds shows for the real robot, so ``omnisurf controller --target ros`` can be run
without the robot. It models the real stack, hazards included: it has no safeguard the real
stack lacks unless a bench asks for one.

What it shows, as the robot profile (``transport.wire.robot_profile``) says (CDR with the
4-byte header, no Zenoh encoding, as the bridge does):

- joint states (the UR joint names with the profile's prefix) and the wrench (frame
  ``tool0_controller``, the profile's sign, minus the offset of the last ``zero_ftsensor``) at
  500 Hz; odometry at 100 Hz; speed scaling (100 %, the profile's unit) at 25 Hz;
- robot mode, safety mode and ``robot_program_running``: latched, through ``latched_publisher``
  (an advanced publisher with a one-sample cache, as the bridge serves a transient-local
  route), put on change only (``set_robot_mode``, ``set_safety_mode``, ``set_program_running``);
- the queryable ``zero_ftsensor`` (std_srvs/Trigger);
- the bridge's liveliness token of every route with its ROS type
  (``transport.wire.bridge_routes.token_key``): MP per published topic, MS per command topic,
  SS for ``zero_ftsensor``.

Commands: the arm's Float64MultiArray (6) and the base command decoded as the type the
simulated robot has (``GatewayConfig.base_type``, default the profile's) the way a DDS
subscriber would: the bridge does no type check, so a TwistStamped sent to a Twist subscriber
is read as a Twist from its first 48 bytes (wrong numbers: the stamp as speeds), a Twist sent
to a TwistStamped subscriber does not decode and is dropped. Watchdogs as on the real robot:

- the base: the profile's base timeout (the Robotnik controller's ``cmd_vel_timeout``);
- the arm: NONE. The stock forward_velocity_controller holds its last command forever, so a
  controller that dies leaves the arm moving (the hazard ``omnisurf relay`` removes).
  ``GatewayConfig.arm_watchdog`` adds one for benches only: a safeguard the real stack lacks.

The arm moves only while the program runs, the robot mode is RUNNING and the safety mode NORMAL
(the UR executes nothing otherwise); the held command applies again when they are back.

The world runs in real time: ``SimRobot(paced=True)`` holds each 2 ms period to the wall clock.
ROS header stamps are wall time (ROS time). The session must be opened with timestamping on
(``open_session(..., timestamping=True)``: the latched publishers need it).
"""

from __future__ import annotations

import logging
import math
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
from transport.ros_gateway.latched import latched_publisher
from transport.wire import codec, qos, ros_messages
from transport.wire import msgtypes as t
from transport.wire.bridge_routes import token_key
from transport.wire.geometry import planar_of_twist
from transport.wire.keys import RosTopics
from transport.wire.robot_profile import RobotProfile, load_profile
from transport.wire.ros_messages import (
    robot_mode_msg,
    safety_mode_msg,
    speed_scaling_msg,
    trigger_response,
)

log = logging.getLogger(__name__)
RUNNING, NORMAL = 7, 1
TRIGGER = "std_srvs/srv/Trigger"
_TWIST_CDR = 4 + 6 * 8  # a Twist's CDR bytes: the header and six doubles


ZERO_WINDOW = 250  # periods averaged by zero_ftsensor (0.5 s at 500 Hz)


@dataclass(frozen=True, slots=True)
class GatewayConfig:
    """The simulated robot: its profile, rates and what differs from the profile.

    Attributes:
        profile: topics, joint prefix, wrench sign, speed-scaling unit, base command type and
            base timeout (the base's watchdog).
        base_type: the base command type the simulated robot has, in its route token and its
            decoding; None: the profile's. Another type simulates a robot whose base differs
            from the profile.
        arm_watchdog: None: no arm watchdog, as on the real robot; else the arm stops this long
            after its last command [s] (benches only: a safeguard the real stack lacks).
        control_dt: world period [s] (joint_states and wrench rate: 500 Hz).
        odom_decimation: odometry every this many periods (100 Hz).
    """

    profile: RobotProfile = field(default_factory=load_profile)
    base_type: str | None = None
    arm_watchdog: float | None = None
    control_dt: float = 0.002
    odom_decimation: int = 5

    @property
    def topics(self) -> RosTopics:
        """The profile's topics."""
        return self.profile.ros_topics()

    @property
    def robot_base_type(self) -> str:
        """The base command type the simulated robot has."""
        return self.base_type or self.profile.base.command_type

    @property
    def base_watchdog(self) -> float:
        """The base stops this long after its last command [s] (the profile's timeout)."""
        return self.profile.base.timeout


class SimGateway:
    """A scenario's MuJoCo world served as the bridge would serve the real robot.

    Args:
        scenario: the world, start pose and disturbances (its timeline is not played).
        session: an open Zenoh session with timestamping on; the caller closes it after
            ``stop``.
        config: profile, rates and watchdog.

    Attributes:
        sim: the simulated robot (ground truth for tests).
        keys: bridge key per topic (``RosTopics`` field names and ``program_running``).
        arm_command, base_command: the commands applied now (after the watchdogs).
        silenced: feedback streams not published (``joint_states``, ``wrench``, ``odometry``):
            a stream that stops, as a broken driver or link would show it.
        received: command samples received per key (decoded or not).
        refused: command samples dropped (they did not decode as the robot's type).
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
        profile = cfg.profile
        self.keys = cfg.topics.keys()
        self.keys["program_running"] = profile.key(profile.arm.program_running_topic)
        self.names = [profile.arm.joint_prefix + n for n in ARM_JOINTS]
        self._reaction = profile.arm.wrench_sign == "reaction"
        self._percent = profile.arm.speed_scaling_unit == "percent"
        self.arm_command = np.zeros(6)
        self.base_command = np.zeros(3)
        self._arm_in = (np.zeros(6), -float("inf"))
        self._base_in = (np.zeros(3), -float("inf"))
        self._ft_offset = np.zeros(6)
        # The raw readings of the last ZERO_WINDOW periods: zero_ftsensor takes their mean (the
        # driver's service is assumed to zero on an averaged reading, not on one noisy sample).
        self._recent_wrench = np.zeros((ZERO_WINDOW, 6))
        self._lock = threading.Lock()
        self._halt = threading.Event()
        self._status = {"robot_mode": RUNNING, "safety_mode": NORMAL, "program_running": True}
        self._latched: dict[str, Any] = {}
        self.refused = 0
        self.received: dict[str, int] = {}
        self.periods = 0
        self.silenced: set[str] = set()
        self._thread = threading.Thread(target=self._run, name="sim-gateway", daemon=True)
        self._entities: list[Any] = []

    # --- lifecycle ----------------------------------------------------------------------------

    def start(self) -> None:
        """Declares every key and route token, puts the latched status and starts the world."""
        s, k, cfg = self.session, self.keys, self.config
        fb = qos.ROBOT_FEEDBACK.publisher_options()
        self._joints_pub = s.declare_publisher(k["joint_states"], **fb)
        self._wrench_pub = s.declare_publisher(k["wrench"], **fb)
        self._odom_pub = s.declare_publisher(k["odometry"], **fb)
        self._scaling_pub = s.declare_publisher(k["speed_scaling"], **fb)
        self._latched = {name: latched_publisher(s, k[name]) for name in self._status}
        self._entities += [
            self._joints_pub,
            self._wrench_pub,
            self._odom_pub,
            self._scaling_pub,
            *self._latched.values(),
            s.declare_subscriber(k["arm_command"], self._on_arm),
            s.declare_subscriber(k["base_command"], self._on_base),
            s.declare_queryable(k["zero_ftsensor"], self._on_zero, complete=True),
        ]
        zid = str(s.info.zid())
        profile = cfg.profile
        routes = [
            ("MP", profile.key(topic), typ) for topic, typ in profile.published_types().items()
        ]
        routes += [
            ("MS", k["arm_command"], t.FLOAT64_MULTI_ARRAY),
            ("MS", k["base_command"], cfg.robot_base_type),
            ("SS", k["zero_ftsensor"], TRIGGER),
        ]
        liveliness = s.liveliness()
        self._entities += [liveliness.declare_token(token_key(zid, *r)) for r in routes]
        for name, value in self._status.items():
            self._put_status(name, value)
        self._thread.start()

    def stop(self) -> None:
        """Stops the world thread and undeclares everything (the session stays open)."""
        self._halt.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for e in self._entities:
            try:
                e.undeclare()
            except Exception as exc:
                log.debug("sim gateway: undeclare failed: %s", exc)

    def alive(self) -> bool:
        """The world thread runs."""
        return self._thread.is_alive()

    # --- the robot's latched status ------------------------------------------------------------

    def set_robot_mode(self, mode: int) -> None:
        """The UR's robot mode (RUNNING = 7); put when it changes."""
        self._set("robot_mode", int(mode))

    def set_safety_mode(self, mode: int) -> None:
        """The UR's safety mode (NORMAL = 1, PROTECTIVE_STOP = 3); put when it changes."""
        self._set("safety_mode", int(mode))

    def set_program_running(self, running: bool) -> None:
        """Whether the External Control program runs on the UR; put when it changes."""
        self._set("program_running", bool(running))

    def _set(self, name: str, value: Any) -> None:
        with self._lock:
            changed = self._status[name] != value
            self._status[name] = value
        if changed and self._latched:
            self._put_status(name, value)

    def _put_status(self, name: str, value: Any) -> None:
        if name == "robot_mode":
            msg = robot_mode_msg(value)
        elif name == "safety_mode":
            msg = safety_mode_msg(value)
        else:
            msg = codec.msg_class(t.BOOL)(data=bool(value))
        self._latched[name].put(codec.encode(msg))

    def _arm_enabled(self) -> bool:
        st = self._status
        return (
            bool(st["program_running"])
            and st["robot_mode"] == RUNNING
            and (st["safety_mode"] == NORMAL)
        )

    # --- Zenoh callbacks ----------------------------------------------------------------------

    def _count(self, key: str) -> None:
        with self._lock:
            self.received[key] = self.received.get(key, 0) + 1

    def _on_arm(self, sample: Any) -> None:
        self._count(self.keys["arm_command"])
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
        self._count(self.keys["base_command"])
        twist, reason = self._decode_base(sample.payload.to_bytes())
        if twist is None:
            self._refuse(reason)
            return
        lin, ang = self.config.profile.base.linear_limit, self.config.profile.base.angular_limit
        twist = np.clip(twist, [-lin, -lin, -ang], [lin, lin, ang])  # the base controller's limits
        with self._lock:
            self._base_in = (twist, time.monotonic())

    def _decode_base(self, data: bytes) -> tuple[np.ndarray | None, str]:
        """The base command as a DDS subscriber of the robot's type reads these bytes."""
        base_type = self.config.robot_base_type
        if base_type == t.TWIST and len(data) > _TWIST_CDR:
            data = data[:_TWIST_CDR]  # DDS reads a Twist's fields and ignores what follows
        msg, reason = codec.decode_safe(data, base_type)
        if msg is None:
            return None, reason
        twist = (
            ros_messages.read_twist_stamped(msg)
            if base_type == t.TWIST_STAMPED
            else (planar_of_twist(msg))
        )
        if not all(math.isfinite(v) for v in twist):
            # What the real controller does with NaN is unknown; MuJoCo cannot take it.
            return None, f"base command {twist.tolist()} is not finite"
        return twist, ""

    def _on_zero(self, query: Any) -> None:
        with self._lock:
            filled = self._recent_wrench[: max(1, min(self.periods, ZERO_WINDOW))]
            self._ft_offset = filled.mean(axis=0)  # the raw reading now reads zero
        query.reply(str(query.key_expr), codec.encode(trigger_response(True, "F/T sensor zeroed")))

    def _refuse(self, reason: str) -> None:
        self.refused += 1
        if self.refused == 1 or self.refused % 1000 == 0:
            log.warning("sim gateway: command dropped (%d so far): %s", self.refused, reason)

    # --- the world thread ---------------------------------------------------------------------

    def _run(self) -> None:
        cfg, sim = self.config, self.sim
        arm_watchdog = math.inf if cfg.arm_watchdog is None else cfg.arm_watchdog
        try:
            while not self._halt.is_set():
                now = time.monotonic()
                with self._lock:
                    (arm, t_arm), (base, t_base) = self._arm_in, self._base_in
                    enabled = self._arm_enabled()
                fresh = enabled and now - t_arm <= arm_watchdog
                self.arm_command = arm if fresh else np.zeros(6)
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
            self._recent_wrench[self.periods % ZERO_WINDOW] = fb.wrench_sensor
            wrench = fb.wrench_sensor - self._ft_offset
        if "wrench" not in silenced:
            shown = -wrench if self._reaction else wrench
            self._wrench_pub.put(codec.encode(ros_messages.wrench_stamped_msg(shown, stamp=stamp)))
        if n % max(1, self.config.odom_decimation) == 0 and "odometry" not in silenced:
            odom = ros_messages.odometry_msg(fb.base_pose, fb.base_velocity, stamp=stamp)
            self._odom_pub.put(codec.encode(odom))
        if n % 20 == 1:
            self._scaling_pub.put(codec.encode(speed_scaling_msg(1.0, percent=self._percent)))
