"""The whole law on an ideal robot pressing a spring plane."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from controller import description
from controller.configuration import RobotModel
from controller.modes import Mode, Request
from controller.params import ControllerParams, with_overrides
from controller.raster import Raster, RasterParams
from controller.robot_io import OperatorInput
from controller.tracker import SurfaceTracker, TrackerState
from sim.ideal_plane import SpringPlane


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel()


def make_world(robot, tilt=0.0):
    forward = np.array([1.0, 0.0, 0.0])  # the home pose points the tool along +x
    normal = -forward
    if tilt:
        normal = pin.exp3(np.array([0.0, 0.0, tilt])) @ normal
    return SpringPlane(robot, normal)


def run(tracker, world, state, seconds, operator=None, requests_at=None, record=None):
    requests_at = requests_at or {}
    n = int(round(seconds / tracker.params.dt))
    result = None
    for i in range(n):
        fb = world.read()
        op = (
            operator(world.t, i)
            if operator
            else OperatorInput(
                np.zeros(2), np.zeros(3), world.t, int(world.t / tracker.params.dt) + 1
            )
        )
        state, result = tracker.step(state, fb, op, tuple(requests_at.get(i, ())))
        world.write(result.command)
        if record is not None:
            record.append((world.t, world.press_force(), result))
    return state, result


def approach(tracker, world, state):
    state, _ = run(tracker, world, state, 0.01, requests_at={0: [Request.APPROACH]})
    for _ in range(200):
        state, result = run(tracker, world, state, 0.05)
        if result.mode is Mode.TELEOP:
            return state
    raise AssertionError("no contact")


def test_contact_force_settles_at_the_setpoint_and_the_tool_aligns_with_a_tilted_plane(robot):
    tracker = SurfaceTracker(ControllerParams(), robot)
    world = make_world(robot, tilt=np.deg2rad(8.0))
    state = approach(tracker, world, TrackerState())
    start_tilt = world.tilt()
    state, result = run(tracker, world, state, 3.0)
    assert start_tilt > np.deg2rad(5.0)
    assert world.press_force() == pytest.approx(25.0, abs=0.5)
    assert world.tilt() < np.deg2rad(0.5)
    assert result.mode is Mode.TELEOP and result.fault == "none"


def test_operator_base_command_passes_through_the_null_space_and_the_tool_holds(robot):
    tracker = SurfaceTracker(ControllerParams(), robot)
    world = make_world(robot)
    state = approach(tracker, world, TrackerState())
    state, _ = run(tracker, world, state, 1.0)
    tip0 = robot.configuration(world.q).T_odom_contact[:3, 3].copy()

    def operator(t, i):  # base sideways (along the plane), 0.1 m/s
        return OperatorInput(np.zeros(2), np.array([0.0, 0.1, 0.0]), t, 10_000 + i)

    log = []
    state, result = run(tracker, world, state, 2.0, operator=operator, record=log)
    np.testing.assert_allclose(result.command.base_velocity, [0.0, 0.1, 0.0], atol=1e-9)
    tip = robot.configuration(world.q).T_odom_contact[:3, 3]
    assert np.linalg.norm((tip - tip0)[1:]) < 2e-3  # the arm compensated the base
    forces = np.array([f for _, f, _ in log])
    assert np.abs(forces[-250:] - 25.0).max() < 0.5


def test_base_command_along_the_normal_is_scaled_to_the_normal_speed_limit(robot):
    tracker = SurfaceTracker(ControllerParams(), robot)
    world = make_world(robot)
    state = approach(tracker, world, TrackerState())

    def operator(t, i):
        return OperatorInput(np.zeros(2), np.array([0.2, 0.05, 0.0]), t, 10_000 + i)

    state, result = run(tracker, world, state, 2.0, operator=operator)
    v = result.command.base_velocity
    assert "base_scaled" in result.diagnostics.flags
    assert abs(v[0]) == pytest.approx(0.02, rel=1e-3)  # v_zLim along the normal
    assert v[1] / v[0] == pytest.approx(0.05 / 0.2, rel=1e-6)  # the operator's direction kept


def test_switching_teleop_and_auto_never_jumps_the_tool_command(robot):
    params = ControllerParams()
    tracker = SurfaceTracker(params, robot)
    world = make_world(robot)
    state = approach(tracker, world, TrackerState())
    state, _ = run(tracker, world, state, 0.5)  # settle after the impact
    state = tracker.set_trajectory(
        state, Raster(RasterParams(width=0.1, step_over=0.02, passes=3, speed=0.05))
    )

    def operator(t, i):
        return OperatorInput(np.array([0.0, -0.04]), np.zeros(3), t, 10_000 + i)

    log = []
    state, _ = run(
        tracker,
        world,
        state,
        3.0,
        operator=operator,
        requests_at={250: [Request.AUTO], 900: [Request.TELEOP], 1200: [Request.AUTO]},
        record=log,
    )
    modes = [r.mode for _, _, r in log]
    assert Mode.AUTO in modes and modes[1000] is Mode.TELEOP
    xy = np.array([r.diagnostics.tool_twist[:2] for _, _, r in log])
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    assert steps.max() <= params.tool_acceleration * params.dt + 1e-12
    forces = np.array([f for _, f, _ in log])
    assert np.abs(forces - 25.0).max() < 3.0


def test_stale_operator_input_stops_tool_and_base_at_the_deadmans_deceleration(robot):
    params = ControllerParams()
    tracker = SurfaceTracker(params, robot)
    world = make_world(robot)
    state = approach(tracker, world, TrackerState())

    def operator(t, i):  # the last command arrives at i = 500 and then nothing
        j = min(i, 500)
        return OperatorInput(
            np.array([0.0, 0.05]), np.array([0.0, 0.1, 0.0]), j * 0.002 + state_t0, 10_000 + j
        )

    state_t0 = world.t
    log = []
    state, result = run(tracker, world, state, 2.0, operator=operator, record=log)
    base = np.array([r.command.base_velocity for _, _, r in log])
    tool = np.array([r.diagnostics.tool_twist[:2] for _, _, r in log])
    stale = ["stale_input" in r.diagnostics.flags for _, _, r in log]
    first_stale = stale.index(True)
    assert first_stale == pytest.approx(500 + params.operator_timeout / params.dt, abs=2)
    steps = np.abs(np.diff(base, axis=0)).max(axis=0)[1]
    assert steps == pytest.approx(params.stop.deceleration * params.dt)  # not the comfort 0.25
    tool_steps = np.linalg.norm(np.diff(tool, axis=0), axis=1)
    assert tool_steps.max() <= params.stop.deceleration * params.dt + 1e-12
    # 0.1 m/s at 1 m/s²: 0.1 s (50 ticks) after the input went stale, both are zero.
    stopped = first_stale + int(round(0.1 / (params.stop.deceleration * params.dt))) + 1
    assert not base[stopped:].any() and not tool[stopped:].any()
    assert np.abs(base[first_stale - 1, 1]) == pytest.approx(0.1)


def test_estop_zeroes_every_command_at_once(robot):
    tracker = SurfaceTracker(ControllerParams(), robot)
    world = make_world(robot)
    state = approach(tracker, world, TrackerState())

    def operator(t, i):
        return OperatorInput(np.array([0.03, 0.0]), np.array([0.0, 0.1, 0.0]), t, 10_000 + i)

    state, before = run(tracker, world, state, 0.5, operator=operator)
    assert np.abs(before.command.base_velocity).max() > 0.05
    state, after = run(
        tracker, world, state, 0.002, operator=operator, requests_at={0: [Request.ESTOP]}
    )
    assert after.mode is Mode.STOPPED
    assert not after.command.qd_arm.any() and not after.command.base_velocity.any()


def test_out_of_order_and_non_finite_operator_inputs_are_refused(robot):
    tracker = SurfaceTracker(ControllerParams(), robot)
    world = make_world(robot)
    state = TrackerState()
    fb = world.read()
    good = OperatorInput(np.zeros(2), np.array([0.1, 0.0, 0.0]), 0.0, 5)
    state, _ = tracker.step(state, fb, good)
    for bad in (
        OperatorInput(np.zeros(2), np.array([0.2, 0.0, 0.0]), 0.0, 4),  # older sequence
        OperatorInput(np.zeros(2), np.array([0.2, 0.0, 0.0]), 0.0, 5),  # replayed
        OperatorInput(np.zeros(2), np.array([np.nan, 0.0, 0.0]), 0.0, 6),
    ):
        state, _ = tracker.step(state, fb, bad)
    assert state.operator is good and state.operator_refused == 3


ANGLED_TOOL_SITE = (
    '<site name="contact_point" pos="0 -0.08 0.13856406460551018" '
    'quat="0.9659258262890683 0.25881904510252074 0 0" size="0.008"/>'
)


@pytest.fixture(scope="module")
def angled_tool_robot(tmp_path_factory) -> RobotModel:
    """The robot with a spindle angled 30° off the flange axis, as angle grinders are."""
    text = description.MJCF_PATH.read_text()
    coaxial = '<site name="contact_point" pos="0 0 0.16" size="0.008"/>'
    assert coaxial in text
    path = tmp_path_factory.mktemp("angled") / "angled_tool.xml"
    path.write_text(text.replace(coaxial, ANGLED_TOOL_SITE))
    return RobotModel(path)


def test_five_dimensional_task_keeps_a_larger_manipulability_margin(angled_tool_robot):
    """The same tool motion with φ_z free and the null space raising manipulability.

    With the shipped coaxial tool, φ_z is wrist_3 alone, on which a UR's manipulability does not
    depend; an angled tool turns φ_z into a whole-arm motion the null space can use.
    """
    robot = angled_tool_robot
    margins = {}
    for dims in (6, 5):
        params = with_overrides(ControllerParams(), {"task_dims": dims})
        tracker = SurfaceTracker(params, robot)
        world = make_world(robot)
        state = approach(tracker, world, TrackerState())

        def operator(t, i):  # slide the tool toward a singular configuration
            return OperatorInput(np.array([0.0, -0.06]), np.zeros(3), t, 10_000 + i)

        log = []
        run(tracker, world, state, 4.0, operator=operator, record=log)
        margins[dims] = min(r.diagnostics.manipulability for _, _, r in log)
        forces = np.array([f for _, f, _ in log])
        assert np.abs(forces[250:] - 25.0).max() < 3.0
    assert margins[6] < 0.002 < 0.01 < margins[5], margins  # 6-D reaches a singularity


class LaggingBase(SpringPlane):
    """The ideal robot, except the base follows its command through a 0.15 s lag."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.lagged = np.zeros(3)

    def write(self, command):
        self.lagged = self.lagged + (command.base_velocity - self.lagged) * (0.002 / 0.152)
        super().write(type(command)(qd_arm=command.qd_arm, base_velocity=self.lagged.copy()))


@pytest.mark.parametrize(("gain", "expect_small"), [(0.0, False), (2.0, True)])
def test_odometry_feedback_eq7_keeps_the_tool_still_while_the_base_lags(robot, gain, expect_small):
    params = with_overrides(ControllerParams(), {"odometry_gain": gain})
    tracker = SurfaceTracker(params, robot)
    world = LaggingBase(robot, np.array([-1.0, 0.0, 0.0]))
    state = approach(tracker, world, TrackerState())
    state, _ = run(tracker, world, state, 0.5)
    tip0 = robot.configuration(world.q).T_odom_contact[:3, 3].copy()

    def operator(t, i):  # base sideways along the plane
        return OperatorInput(np.zeros(2), np.array([0.0, 0.1, 0.0]), t, 10_000 + i)

    run(tracker, world, state, 3.0, operator=operator)
    drift = np.linalg.norm((robot.configuration(world.q).T_odom_contact[:3, 3] - tip0)[1:])
    # Without feedback the lag's 15 mm (0.1 m/s x 0.15 s) stays as a tool offset.
    assert (drift < 3e-3) if expect_small else (drift > 1e-2), drift


def test_near_singularity_is_flagged_and_the_base_stays_the_operators(robot):
    """The paper's choice, the reach scaling (base shaping step 2b) off."""
    params = with_overrides(ControllerParams(), {"base": {"keep_reach": False}})
    tracker = SurfaceTracker(params, robot)
    world = make_world(robot)
    # Drive the base along the plane until the arm cannot keep the tool where it is.
    state = approach(tracker, world, TrackerState())

    def operator(t, i):
        return OperatorInput(np.zeros(2), np.array([0.0, 0.25, 0.0]), t, 10_000 + i)

    log = []
    run(tracker, world, state, 8.0, operator=operator, record=log)
    flagged = [r for _, _, r in log if "near_singularity" in r.diagnostics.flags]
    assert flagged, "the arm never came near its workspace edge"
    for r in flagged:
        assert r.diagnostics.lambda_ > 0.0
        assert np.abs(r.command.qd_arm).max() <= np.pi + 1e-9  # bounded
    # W (11): the arm blocks, the base stays the operator's (the paper's safety choice).
    shaping = {"base_accel_limited", "base_scaled", "base_saturated"}
    settled = [r for r in flagged if not shaping & r.diagnostics.flags]
    assert settled
    for r in settled:
        np.testing.assert_allclose(r.command.base_velocity, [0.0, 0.25, 0.0], atol=1e-6)


def test_a_base_driven_away_stops_short_of_the_arms_reach_and_keeps_the_contact(robot):
    """The base slammed along the plane at full speed: the reach scaling slows it down to a stop
    before the arm is straight, in the operator's direction, and the tool stays pressed."""
    params = ControllerParams()
    tracker = SurfaceTracker(params, robot)
    world = make_world(robot)
    state = approach(tracker, world, TrackerState())

    def operator(t, i):
        return OperatorInput(np.zeros(2), np.array([0.0, 0.3, 0.0]), t, 10_000 + i)

    log = []
    state, _ = run(tracker, world, state, 8.0, operator=operator, record=log)
    margins = [r.diagnostics.reach_margin for _, _, r in log]
    assert min(margins) > 0.5 * params.base.reach_floor
    base = np.array([r.command.base_velocity for _, _, r in log])
    assert np.all(base[:, 1] >= -1e-9) and np.all(base[:, 1] <= 0.3 + 1e-9)
    assert np.abs(base[:, [0, 2]]).max() < 1e-9  # the operator's direction, scaled
    assert base[-1, 1] < 0.01  # come to a stop
    assert state.modes.mode is Mode.TELEOP
    assert all(press > 10.0 for _, press, _ in log[len(log) // 2 :])


@pytest.mark.parametrize(
    "weights",
    [
        (1e8, 1e8, 1e8, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0),  # (11): the base blocked, the gram serves
        (1.0,) * 9,  # the base free at unit weight: the arm's gram is not the solve's
        (100.0, 100.0, 100.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0),  # (12)
    ],
)
def test_kinematics_that_came_with_the_reading_give_the_same_step_bit_for_bit(robot, weights):
    """``RobotModel.kinematics_into`` (what the world process attaches to a reading, with the
    arm's Gram eigendecomposition) against the law running its own kinematics."""
    from dataclasses import replace

    from controller.configuration import KINEMATICS_SIZE, Configuration

    params = with_overrides(ControllerParams(), {"weights": weights})
    tracker = SurfaceTracker(params, robot)
    world = make_world(robot, tilt=np.deg2rad(5.0))
    state = approach(tracker, world, TrackerState())
    for i in range(200):  # in contact, the base driven along the surface
        fb = world.read()
        v = np.empty(KINEMATICS_SIZE)
        robot.kinematics_into(fb.q(), v)
        attached = replace(fb, kinematics=Configuration.from_vector(fb.q(), v))
        op = OperatorInput(np.array([0.02, 0.0]), np.array([0.0, 0.05, 0.0]), world.t, i + 10**6)
        state_a, a = tracker.step(state, fb, op)
        state_b, b = tracker.step(state, attached, op)
        np.testing.assert_array_equal(a.command.qd_arm, b.command.qd_arm)
        np.testing.assert_array_equal(a.command.base_velocity, b.command.base_velocity)
        assert a.diagnostics.sigma_min == b.diagnostics.sigma_min
        assert a.diagnostics.manipulability == b.diagnostics.manipulability
        state = state_a
        world.write(a.command)
    assert a.mode is Mode.TELEOP
