"""Recording of headless runs, one tick at a time: what the controller received and sent, the
robot's feedback, the controller state and events, as ROS 2 messages into a SessionRecorder."""

from __future__ import annotations

import datetime
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from transport import msgtypes as t
from transport.codec import (
    event_msg,
    joint_state_msg,
    odometry_msg,
    operator_command_to_msg,
    step_result_to_state_msg,
    trajectory_request_to_msg,
    twist_stamped_msg,
    wrench_stamped_msg,
)
from transport.sim_truth import sim_truth_msg

if TYPE_CHECKING:
    from controller.robot import Feedback
    from controller.tracker import StepResult

from transport.recorder import (
    TOPIC_BASE_CMD,
    TOPIC_EVENTS,
    TOPIC_JOINT_STATES,
    TOPIC_ODOMETRY,
    TOPIC_OPERATOR,
    TOPIC_SIM_TRUTH,
    TOPIC_STATE,
    TOPIC_TRAJECTORY,
    TOPIC_WRENCH,
    SessionRecorder,
)


def session_metadata(
    *, robot: str, scenario: str = "", seed: int | None = None, **extra: str
) -> dict[str, str]:
    """The ``session`` metadata: robot, start time (UTC, ISO 8601), omnisurf version, scenario."""
    try:
        from importlib.metadata import version

        omnisurf_version = version("omnisurf")
    except Exception:  # not installed (source tree)
        omnisurf_version = "unknown"
    data = {
        "robot": robot,
        "start_time": datetime.datetime.now(datetime.UTC).isoformat(),
        "omnisurf_version": omnisurf_version,
        "scenario": scenario,
        "seed": "" if seed is None else str(seed),
    }
    data.update(extra)
    return data


MJCF_METADATA = "robot_mjcf"  # metadata {"text": the robot description's MJCF}
MJCF_ATTACHMENT = "robot.xml"


def record_mjcf(rec: SessionRecorder, mjcf: str) -> None:
    """Records the robot description a session ran with (metadata ``robot_mjcf`` and attachment
    ``robot.xml``), so a replay can draw the robot without the source tree it ran from."""
    rec.attach(MJCF_ATTACHMENT, mjcf.encode(), "application/xml")
    rec.add_metadata(MJCF_METADATA, {"text": mjcf})


def parameters_metadata(params: Any) -> dict[str, str]:
    """A dataclass of parameters as metadata: one string per field (JSON for non-scalars)."""
    import dataclasses

    out: dict[str, str] = {}
    for name, value in dataclasses.asdict(params).items():
        out[name] = value if isinstance(value, str) else json.dumps(value, default=_jsonable)
    return out


class TickRecorder:
    """Records the topics of each control tick into a ``SessionRecorder``.

    Per tick: ``/omnisurf/state`` (every ``state_every``-th tick), the operator command as
    received, ``/joint_states``, the F/T wrench, the base odometry, the base command, and one
    ``/omnisurf/events`` message per event; in a headless run also the simulator's truth
    (``/omnisurf/sim/truth``, SimTruth, every tick) and each trajectory submitted
    (``/omnisurf/cmd/trajectory``). Log times are the feedback's stamp [ns].

    Args:
        recorder: where to write.
        arm_joints: names of the arm joints, in ``Feedback.q_arm`` order.
        state_every: record the ControllerState every n-th tick (1: every tick).
        sim_truth: record the simulator's truth (``tick_sim``).
    """

    def __init__(
        self,
        recorder: SessionRecorder,
        arm_joints: Sequence[str],
        state_every: int = 1,
        sim_truth: bool = True,
    ) -> None:
        self.recorder = recorder
        self.arm_joints = tuple(arm_joints)
        self.state_every = max(1, int(state_every))
        self.sim_truth = bool(sim_truth)
        self._trajectory_seq = 0

    def tick(
        self,
        tick: int,
        feedback: Feedback,
        result: StepResult,
        *,
        T_odom_contact: np.ndarray,
        force_setpoint: float,
        tool_velocity: np.ndarray,
        base_velocity: np.ndarray,
        operator_stamp: float,
        operator_seq: int,
    ) -> None:
        """Records one tick (see the class)."""
        stamp = float(feedback.stamp)
        ns = int(round(stamp * 1e9))
        rec = self.recorder.record
        if tick % self.state_every == 0:
            state = step_result_to_state_msg(
                feedback,
                result,
                T_odom_contact=T_odom_contact,
                force_setpoint=force_setpoint,
                operator_base_velocity=base_velocity,
                tick=tick,
            )
            rec(TOPIC_STATE, t.CONTROLLER_STATE, state, ns)
        op = operator_command_to_msg(
            tool_velocity, base_velocity, stamp=operator_stamp, seq=operator_seq
        )
        rec(TOPIC_OPERATOR, t.OPERATOR_COMMAND, op, ns)
        joints = joint_state_msg(self.arm_joints, feedback.q_arm, feedback.qd_arm, stamp=stamp)
        rec(TOPIC_JOINT_STATES, t.JOINT_STATE, joints, ns)
        rec(
            TOPIC_WRENCH,
            t.WRENCH_STAMPED,
            wrench_stamped_msg(feedback.wrench_sensor, stamp=stamp),
            ns,
        )
        rec(
            TOPIC_ODOMETRY,
            t.ODOMETRY,
            odometry_msg(feedback.base_pose, feedback.base_velocity, stamp=stamp),
            ns,
        )
        rec(
            TOPIC_BASE_CMD,
            t.TWIST_STAMPED,
            twist_stamped_msg(result.command.base_velocity, stamp=stamp),
            ns,
        )
        for text in result.events:
            rec(TOPIC_EVENTS, t.CONTROLLER_EVENT, event_msg(text, stamp=stamp), ns)

    def tick_sim(
        self,
        tick: int,
        robot: Any,
        feedback: Feedback,
        result: StepResult,
        op: Any,
        force_setpoint: float,
        truth: Mapping[str, Any] | None = None,
    ) -> None:
        """Records one tick of a headless run: ``robot`` a ``sim.robot.SimRobot`` (its pad pose
        stands for the contact pose), ``op`` the operator script's tick (``tool``, ``base``), sent
        with the tick's stamp and the tick as its sequence number; ``truth`` the tick's
        ``sim.run_log.raw_truth(robot)``, recorded as SimTruth."""
        if self.sim_truth and truth is not None:
            ns = int(round(float(feedback.stamp) * 1e9))
            msg = sim_truth_msg(float(feedback.stamp), tick, truth)
            self.recorder.record(TOPIC_SIM_TRUTH, t.SIM_TRUTH, msg, ns)
        self.tick(
            tick,
            feedback,
            result,
            T_odom_contact=site_pose(robot.data, robot.world.contact_site_id),
            force_setpoint=force_setpoint,
            tool_velocity=op.tool,
            base_velocity=op.base,
            operator_stamp=feedback.stamp,
            operator_seq=tick,
        )

    def trajectory(self, spec: Any, stamp: float) -> None:
        """Records a trajectory submitted at ``stamp`` [s] (``RasterParams`` or
        ``SpiralParams``) as the TrajectoryRequest a console would send."""
        self._trajectory_seq += 1
        msg = trajectory_request_to_msg(spec, stamp=stamp, seq=self._trajectory_seq)
        self.recorder.record(TOPIC_TRAJECTORY, t.TRAJECTORY_REQUEST, msg, int(round(stamp * 1e9)))

    def run_summary(self, wall_seconds: float, tick_percentiles_us: Mapping[str, float]) -> None:
        """Records the run's timing (metadata ``run``: ``wall_seconds`` [s], tick percentiles
        [µs], as exact float reprs), which only the running process knows."""
        data = {"wall_seconds": repr(float(wall_seconds))}
        data.update({k: repr(float(v)) for k, v in tick_percentiles_us.items()})
        self.recorder.add_metadata("run", data)

    def close(self) -> None:
        """Closes the recording (``SessionRecorder.close``)."""
        self.recorder.close()

    def close_into(self, path: str | Path) -> Path:
        """Closes the recording and moves it to ``path`` (if elsewhere); returns ``path``."""
        self.recorder.close()
        target = Path(path)
        if self.recorder.path.resolve() != target.resolve():
            target.parent.mkdir(parents=True, exist_ok=True)
            self.recorder.path.replace(target)
            self.recorder.path = target
        return target


def _jsonable(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray) else str(value)


def site_pose(data: Any, site_id: int) -> np.ndarray:
    """The (4, 4) pose of a MuJoCo site in the world frame (``mujoco.MjData``, site index): the
    simulator's pad pose, cheaper than the controller's forward kinematics."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(data.site_xmat[site_id]).reshape(3, 3)
    T[:3, 3] = data.site_xpos[site_id]
    return T


def headless_recorder(
    path: str | Path, scenario: Any, state_every: int = 1, sim_truth: bool = True
) -> TickRecorder:
    """A ``TickRecorder`` for a headless run of ``scenario`` (a ``sim.scenario.Scenario``): the
    session metadata, the controller parameters (metadata ``parameters``), the robot's MJCF
    (``record_mjcf``) and the scenario TOML (attachment ``scenario.toml``); ``sim_truth``
    False leaves the simulator's truth out (a recording as a real robot's would be)."""
    from controller.description import ARM_JOINTS, MJCF_PATH

    meta = session_metadata(
        robot="rb-kairos-ur5e (sim)",
        scenario=str(getattr(scenario, "name", "")),
        seed=getattr(getattr(scenario, "disturbances", None), "seed", None),
        target="sim",
        duration_s=str(getattr(scenario, "duration", "")),
        state_every=str(state_every),
    )
    rec = SessionRecorder(path, meta)
    rec.add_metadata("parameters", parameters_metadata(scenario.controller))
    record_mjcf(rec, MJCF_PATH.read_text())  # the world is built from it (sim.world)
    source = getattr(scenario, "source", "")
    if source:
        rec.attach("scenario.toml", source.encode(), "application/toml")
        rec.add_metadata("scenario_toml", {"text": source})
    return TickRecorder(rec, ARM_JOINTS, state_every=state_every, sim_truth=sim_truth)
