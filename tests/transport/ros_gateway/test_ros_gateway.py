"""The real robot's gateway: ``omnisurf sim-gateway`` (the MuJoCo world behind the keys
zenoh-bridge-ros2dds shows) and ``omnisurf controller --target ros --no-relay`` as two processes
over real Zenoh on loopback, driven from this process as a console: it presses 25 N, and when
the controller is SIGKILLed the arm keeps moving (the stock forward_velocity_controller holds its
last command: the hazard the safety relay removes) while the base stops after the profile's
timeout; plus ``RosRobot``'s staleness fault against a fake robot."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from controller.description import ARM_JOINTS
from controller.robot_io import Command
from tests.priority import prioritised
from tests.waits import holds_within
from transport.ros_gateway.latched import latched_publisher
from transport.ros_gateway.robot import RosRobot, RosRobotConfig
from transport.service.robot_health import RobotFault
from transport.wire import codec, keys, operator_messages, qos, ros_messages
from transport.wire import msgtypes as t
from transport.wire.bridge_routes import token_key
from transport.wire.keys import RosTopics
from transport.wire.robot_profile import load_profile
from transport.wire.ros_messages import robot_mode_msg, safety_mode_msg
from transport.wire.session import free_tcp_endpoint, open_session

REPO = Path(__file__).resolve().parents[3]
ROBOT = "rosgw"
# Three Python processes on this 2-core VM, shared with other work: at a load average of 5 the
# simulated robot's 500 Hz stream itself went silent for over 50 ms (the default rule, 50 ms and
# 10 ticks, tripped in one run of three; bench/feedback_staleness.py saw 0.6 s silences at a load
# of 6), so the end-to-end run allows 250 ms / 100 ticks (1 s for odometry). The default rule is
# unit-tested in test_staleness.py; the fake-publisher test below sets 10 ms / 5 ticks.
STALE = ("--stale-after", "0.25", "--stale-ticks", "100", "--odom-stale-after", "1.0")
# Beside two busy processes the gateway and the controller each need about 60 % of a core, their
# fair share: the gateway's stamps went 0.1-0.3 s without a sample and the controller's loop
# stalled up to 0.5 s, so the stale rule E-stopped or, the arm holding its last speed on the
# approach, the force limit retracted. At tests.priority's nice neither stalls over 0.1 s.


def _wait(predicate: Callable[[], bool], timeout: float) -> bool:
    return holds_within(predicate, timeout, 0.005)


def _omnisurf(*args: str) -> subprocess.Popen[bytes]:
    exe = Path(sys.executable).with_name("omnisurf")
    return subprocess.Popen(
        [str(exe), *args],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        start_new_session=True,  # its own process group, ended as a whole
        preexec_fn=prioritised,  # after the setsid: the new session's scheduling group
    )


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _end(proc: subprocess.Popen[bytes]) -> str:
    """Kills the process's whole group, waits until none of it is left; its stderr's tail."""
    if _group_alive(proc.pid):
        os.killpg(proc.pid, signal.SIGKILL)
    _, err = proc.communicate(timeout=30.0)
    assert _wait(lambda: not _group_alive(proc.pid), 30.0), "a process of its group is left"
    return err.decode(errors="replace")[-2000:] if err else ""


class _Console:
    """Lease, mode queries, a 50 Hz operator stream, and the state and events that come back."""

    def __init__(self, session: zenoh.Session) -> None:
        self.session, self.id, self.seq = session, "gwtest", 0
        self.token = ""  # the lease's, from the acquire
        self.states: list[tuple[float, Any]] = []
        self.events: list[str] = []
        self.base = (0.0, 0.0, 0.0)
        self.tool = (0.0, 0.0)
        self._halt = threading.Event()
        self._thread: threading.Thread | None = None
        session.declare_subscriber(keys.state(ROBOT), self._on_state)
        session.declare_subscriber(keys.events(ROBOT), self._on_event)
        self.pub = session.declare_publisher(
            keys.operator(ROBOT),
            encoding=codec.encoding_of(t.OPERATOR_COMMAND),
            **qos.OPERATOR.publisher_options(),
        )

    def _on_state(self, sample: Any) -> None:
        msg, reason = codec.decode_sample(sample, t.CONTROLLER_STATE)
        assert msg is not None, reason
        self.states.append((time.monotonic(), msg))

    def _on_event(self, sample: Any) -> None:
        msg, _ = codec.decode_sample(sample, t.CONTROLLER_EVENT)
        if msg is not None:
            self.events.append(f"{msg.level}: {msg.text}")

    def state(self) -> Any:
        return self.states[-1][1] if self.states else None

    def query(self, key: str, msg: Any, reply_type: str) -> Any:
        for _ in range(100):
            replies = list(
                self.session.get(
                    key,
                    payload=codec.encode(msg),
                    encoding=codec.encoding_of(msg.__msgtype__),
                    timeout=2.0,
                )
            )
            if replies and replies[0].ok is not None:
                reply, reason = codec.decode_sample(replies[0].ok, reply_type)
                assert reply is not None, reason
                return reply
            time.sleep(0.05)
        raise AssertionError(f"no reply on {key}")

    def lease(self) -> Any:
        msg = operator_messages.lease_request_to_msg(
            "acquire", stamp=time.monotonic(), seq=0, console_id=self.id
        )
        reply = self.query(keys.lease(ROBOT), msg, t.LEASE_REPLY)
        self.token = reply.lease_token
        return reply

    def mode(self, request: str) -> Any:
        self.seq += 1
        msg = operator_messages.mode_request_to_msg(
            request,
            stamp=time.monotonic(),
            seq=self.seq,
            console_id=self.id,
            lease_token=self.token,
        )
        return self.query(keys.mode(ROBOT), msg, t.MODE_REPLY)

    def stream(self) -> None:
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._halt.wait(0.02):
            self.seq += 1
            msg = operator_messages.operator_command_to_msg(
                self.tool,
                self.base,
                stamp=time.monotonic(),
                seq=self.seq,
                console_id=self.id,
                lease_token=self.token,
            )
            self.pub.put(codec.encode(msg))

    def stop(self) -> None:
        self._halt.set()
        if self._thread is not None:
            self._thread.join()


class _Feedback:
    """The gateway's odometry and joint states, as the bridge would show them: the base's
    speed and the MuJoCo arm's joint speeds."""

    def __init__(self, session: zenoh.Session) -> None:
        self.twists: list[tuple[float, np.ndarray]] = []
        self.joint_speeds: list[tuple[float, float]] = []  # (arrival, max |qd|)
        topics = load_profile().ros_topics()
        session.declare_subscriber(topics.key("odometry"), self._on_odom)
        session.declare_subscriber(topics.key("joint_states"), self._on_joints)

    def _on_odom(self, sample: Any) -> None:
        msg, reason = codec.decode_safe(sample.payload, t.ODOMETRY, sample.encoding)
        assert msg is not None, reason
        self.twists.append((time.monotonic(), ros_messages.read_odometry(msg)[1]))

    def _on_joints(self, sample: Any) -> None:
        msg, reason = codec.decode_safe(sample.payload, t.JOINT_STATE, sample.encoding)
        assert msg is not None, reason
        _, qd = ros_messages.read_joint_state(msg, ARM_JOINTS)
        self.joint_speeds.append((time.monotonic(), float(np.abs(qd).max())))

    def speed_since(self, start: float) -> float:
        recent = [np.abs(v).max() for when, v in self.twists if when >= start]
        return max(recent) if recent else float("nan")

    def arm_speeds(self, start: float, end: float) -> list[float]:
        return [v for when, v in self.joint_speeds if start <= when <= end]


def test_press_25_n_then_a_killed_controller_without_relay_leaves_the_arm_moving() -> None:
    gw_ep, ctl_ep = free_tcp_endpoint(), free_tcp_endpoint()
    gateway = _omnisurf("sim-gateway", "--listen", gw_ep)
    controller = _omnisurf(
        "controller",
        "--target",
        "ros",
        "--robot",
        ROBOT,
        "--no-relay",
        "--connect",
        gw_ep,
        "--listen",
        ctl_ep,
        *STALE,
        "--no-record",
    )
    sessions: list[zenoh.Session] = []
    console: _Console | None = None
    try:
        sessions.append(open_session(connect=[ctl_ep]))
        sessions.append(open_session(connect=[gw_ep]))
        console = _Console(sessions[0])
        feedback = _Feedback(sessions[1])
        t0 = time.monotonic()
        assert _wait(lambda: console.state() is not None, 60.0), "no controller state"
        assert console.pub.matching_status.matching or _wait(
            lambda: console.pub.matching_status.matching, 2.0
        )
        startup = time.monotonic() - t0
        assert console.lease().accepted
        console.stream()
        assert console.mode("tare").accepted
        # zero_ftsensor on the gateway, then the loop averages the tool weight
        assert _wait(lambda: any("tare: sensor bias" in e for e in console.events), 60.0)
        assert console.mode("approach").accepted
        t_approach = time.monotonic()
        # in contact, or stopped by a fault (no sooner than the fault)
        _wait(lambda: console.state().mode in ("teleop", "stopped"), 120.0)
        assert console.state().mode == "teleop", console.events
        t_contact = time.monotonic() - t_approach
        assert any("zero_ftsensor: done" in e for e in console.events), console.events
        # It stays in contact for 2 s (1 s to settle, the mean over the next second).
        assert not _wait(lambda: console.state().mode != "teleop", 2.0), console.events
        start = time.monotonic() - 1.0
        forces = [s.press_force for when, s in console.states if when >= start]
        mean = float(np.mean(forces))
        print(
            f"startup {startup:.2f} s, contact {t_contact:.2f} s after approach, "
            f"force {mean:.2f} N mean, {np.std(forces):.2f} N sd over {len(forces)} states"
        )
        assert abs(mean - 25.0) <= 3.0, (mean, console.events)
        assert console.state().mode == "teleop"
        assert not any(e.startswith("fault") for e in console.events), console.events
        # The operator moves the tool along the pipe and drives the base; then the controller
        # is killed. No relay: nothing stops the arm.
        console.tool, console.base = (0.02, 0.0), (0.0, 0.06, 0.0)
        assert _wait(lambda: feedback.speed_since(time.monotonic() - 0.1) > 0.03, 5.0)
        assert _wait(lambda: min(feedback.arm_speeds(time.monotonic() - 0.1, 1e18)) > 1e-3, 5.0)
        os.killpg(controller.pid, signal.SIGKILL)
        controller.wait(timeout=10.0)
        killed = time.monotonic()
        # The hazard: the MuJoCo arm's joints keep the last commanded speeds.
        assert _wait(lambda: time.monotonic() - killed > 1.5, 3.0)
        after = feedback.arm_speeds(killed + 0.05, killed + 1.5)
        assert len(after) >= 100, len(after)  # the gateway kept publishing at 500 Hz
        print(f"arm joint speed after the kill: min {min(after):.4f} rad/s over 1.45 s")
        assert min(after) > 1e-3, "the arm stopped: the simulated robot has a safeguard"
        # The base stops after the profile's 2 s cmd_vel timeout, not sooner.
        assert _wait(lambda: feedback.speed_since(time.monotonic() - 0.05) < 0.005, 6.0)
        stopped = time.monotonic() - killed
        print(f"base stopped {stopped:.2f} s after the controller was killed")
        assert stopped >= 1.8, stopped
        assert min(feedback.arm_speeds(time.monotonic() - 0.2, 1e18)) > 1e-3
    finally:
        if console is not None:
            console.stop()
        for s in sessions:
            s.close()
        for proc in (controller, gateway):
            err = _end(proc)
            if err:
                print(err)


def test_ros_robot_staleness_fault_with_a_fake_publisher() -> None:
    ep = free_tcp_endpoint()
    robot_side = open_session(listen=[ep], timestamping=True)
    ctl_side = open_session(connect=[ep])
    faults: list[RobotFault] = []
    clears: list[str] = []
    arm: list[np.ndarray] = []
    topics = RosTopics(namespace="ns1")
    config = RosRobotConfig(topics=topics, joint_prefix="arm_", stale_after=0.010, stale_ticks=5)
    try:
        k = topics.keys()
        assert k["joint_states"] == "ns1/joint_states"
        robot_side.declare_subscriber(
            k["arm_command"],
            lambda s: arm.append(
                ros_messages.read_float64_multi_array(
                    codec.decode_safe(s.payload, t.FLOAT64_MULTI_ARRAY)[0]
                )
            ),
        )
        # The bridge's route tokens and latched status, as a bridge shows them.
        zid = str(robot_side.info.zid())
        routes = [("MS", key, typ) for key, typ in config.commanded_types().items()]
        routes += [("MP", key, typ) for key, typ in config.published_types().items()]
        tokens = [robot_side.liveliness().declare_token(token_key(zid, *r)) for r in routes]
        status = {
            k["safety_mode"]: safety_mode_msg(1),
            k["robot_mode"]: robot_mode_msg(7),
            "ns1/io_and_status_controller/robot_program_running": codec.msg_class(t.BOOL)(
                data=True
            ),
        }
        latched = [latched_publisher(robot_side, key) for key in status]
        for pub, msg in zip(latched, status.values(), strict=True):
            pub.put(codec.encode(msg))
        robot = RosRobot(ctl_side, config, on_fault=faults.append, on_clear=clears.append)
        names = ["arm_" + n for n in reversed(ARM_JOINTS)]  # any order, prefixed

        def publish() -> None:
            stamp = time.time()
            q = np.arange(6.0)[::-1].copy()  # the builder needs a contiguous array
            robot_side.put(
                k["joint_states"],
                codec.encode(ros_messages.joint_state_msg(names, q, np.zeros(6), stamp=stamp)),
            )
            w = (1.0, 2.0, -3.0, 0.1, 0.2, 0.3)
            robot_side.put(
                k["wrench"], codec.encode(ros_messages.wrench_stamped_msg(w, stamp=stamp))
            )
            odom = ros_messages.odometry_msg((1.0, 2.0, 0.5), (0.1, 0.0, 0.0), stamp=stamp)
            robot_side.put(k["odometry"], codec.encode(odom))

        command = Command(qd_arm=np.full(6, 0.1), base_velocity=np.zeros(3))
        deadline = time.monotonic() + 5.0
        while not robot.ready and time.monotonic() < deadline:
            publish()
            robot.read()
            robot.write(command)
            time.sleep(0.002)
        assert robot.ready and robot.safety_mode == (1, "NORMAL")
        assert robot.robot_mode == (7, "RUNNING")
        fb = robot.read()
        np.testing.assert_allclose(fb.q_arm, np.arange(6.0))  # reordered to the UR names
        np.testing.assert_allclose(fb.wrench_sensor, (1.0, 2.0, -3.0, 0.1, 0.2, 0.3))
        np.testing.assert_allclose(fb.base_pose, (1.0, 2.0, 0.5), atol=1e-12)
        robot.write(command)
        assert _wait(lambda: bool(arm) and arm[-1][0] == 0.1, 1.0)
        # The publisher goes silent: a fault after ~10 ms / 5 ticks, commands zero.
        silent = time.monotonic()
        while robot.fault is None and time.monotonic() - silent < 1.0:
            robot.read()
            robot.write(command)
            time.sleep(0.002)
        after = time.monotonic() - silent
        assert robot.fault is not None and robot.fault.kind == "feedback_stale", robot.fault
        assert robot.fault.reason.startswith("joint_states (ns1/joint_states) stale")
        assert 0.009 <= after <= 0.1, after
        assert faults == [robot.fault]
        robot.write(command)
        assert _wait(lambda: arm[-1].tolist() == [0.0] * 6, 1.0)
        # Fresh feedback alone does not clear it while the loop still commands motion ...
        for _ in range(10):
            publish()
            time.sleep(0.002)
            robot.read()
            robot.write(command)
        assert robot.fault is not None and not clears

        # ... a zero command from the loop (after its E-stop) does, once a read found it fresh.
        def fresh() -> bool:
            publish()
            time.sleep(0.002)
            robot.read()
            return robot.waiting_for == ""

        assert _wait(fresh, 5.0), robot.waiting_for
        robot.write(Command.zero())
        assert robot.fault is None and len(clears) == 1
        robot.close()
        del tokens
    finally:
        ctl_side.close()
        robot_side.close()
