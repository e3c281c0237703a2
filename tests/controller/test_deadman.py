"""The deadman's stop: bounded whatever the comfort settings, and motion hold-to-run.

The property: under any accepted parameters, the base and tool commands are zero within
``operator_timeout + STOP_WITHIN`` (0.5 s) of the operator's last sample. The tool's command is
its tangential x, y (the normal axis is the force loop's) and, in an approach, its approach
speed. Checked on the pure shaping over drawn parameter sets, and on the whole law (an ideal
robot on a spring plane) over the extremes of every range it depends on, in teleop, in
automatic mode and in an approach, from the largest velocities each set allows. The stop's
parameters as they are set: ``test_stop_params``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.base_shaping import shape_base_command
from controller.configuration import RobotModel
from controller.deadman import (
    DECELERATION_RANGE,
    STOP_WITHIN,
    YAW_DECELERATION_RANGE,
)
from controller.hybrid_task import ramp_vector
from controller.modes import Mode, Request
from controller.params import (
    ControllerParams,
    with_overrides,
)
from controller.raster import Raster, RasterParams
from controller.robot_io import OperatorInput
from controller.tracker import SurfaceTracker, TrackerState
from sim.ideal_plane import SpringPlane

NORMAL = np.array([-1.0, 0.0, 0.0])  # the home pose points the tool along +x


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel()


# --- the stop on its own: any accepted parameters -------------------------------------------


@st.composite
def accepted_stops(draw):
    """An accepted parameter set with its speed bounds drawn up to what its stop allows, and
    the comfort limits drawn over their whole ranges."""
    dt = draw(st.sampled_from([0.0005, 0.002, 0.01, 0.05]) | st.floats(0.0005, 0.05))
    decel = draw(st.floats(*DECELERATION_RANGE))
    yaw = draw(st.floats(*YAW_DECELERATION_RANGE))
    budget = STOP_WITHIN - 2.0 * dt
    # Up to the largest speed the stop accepts (1 − 1e-12: its rounding stays inside).
    fraction = st.sampled_from([0.0, 1.0 - 1e-12]) | st.floats(0.0, 1.0 - 1e-12)
    v_max = [min(1.5, decel * budget) * draw(fraction) for _ in range(2)]
    v_max.append(min(1.5, yaw * budget) * draw(fraction))
    params = with_overrides(
        ControllerParams(),
        {
            "dt": dt,
            "stop.deceleration": decel,
            "stop.yaw_deceleration": yaw,
            "base.max_velocity": v_max,
            "tool_max_speed": min(0.5, decel * budget) * draw(fraction),
            "base.acceleration_limit": [draw(st.floats(1e-4, 3.0)) for _ in range(3)],
            "base.limit_acceleration": draw(st.booleans()),
            "tool_acceleration": draw(st.floats(0.01, 10.0)),
        },
    )
    return params


@settings(max_examples=200, deadline=None)
@given(
    accepted_stops(),
    st.lists(st.floats(-1.0, 1.0), min_size=5, max_size=5),
    st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
    st.booleans(),
)
def test_any_accepted_parameters_stop_base_and_tool_within_the_bound(
    params, start, normal_row, near_surface
):
    """From any command within the bounds, the stop's zero comes no later than STOP_WITHIN after
    the timeout, with the first stale tick as late as it can be (a period after it)."""
    v_max = np.array(params.base.max_velocity)
    base = np.array(start[:3]) * v_max
    tool = np.array(start[3:]) * params.tool_max_speed / math.sqrt(2.0)
    dt, stop = params.dt, params.stop.base
    t = dt  # after the timeout
    while base.any() or tool.any():
        previous = base
        base = shape_base_command(
            np.zeros(3), base, np.array(normal_row), params.base, dt, near_surface, stop
        ).velocity
        tool = ramp_vector(tool, np.zeros(2), params.stop.deceleration * dt, params.tool_max_speed)
        assert np.all(np.abs(base - previous) <= np.array(stop) * dt * (1 + 1e-9))
        if base.any() or tool.any():
            t += dt
        assert t <= STOP_WITHIN + 1e-9, (t, base, tool)


# --- the whole law: the extremes of every range ---------------------------------------------

_FAST = {"base.max_velocity": [1.5, 1.5, 1.5], "tool_max_speed": 0.5}
SPREAD = {
    "defaults": {},
    # Every speed at its bound, the least stop deceleration that stops it in time, the comfort
    # limits at their least (a comfort stop would take 1500 s), the shortest timeout and loss.
    "fastest, least stop, least comfort": {
        **_FAST,
        "stop.deceleration": 1.5 / (STOP_WITHIN - 0.004) * (1 + 1e-12),
        "stop.yaw_deceleration": 1.5 / (STOP_WITHIN - 0.004) * (1 + 1e-12),
        "base.acceleration_limit": [1e-3, 1e-3, 1e-3],
        "tool_acceleration": 0.01,
        "operator_timeout": 0.01,
        "operator_lost_after": 0.02,
    },
    # The longest period, timeout and loss; the fastest approach.
    "longest period and timeout": {
        **_FAST,
        "dt": 0.05,
        "stop.deceleration": 1.5 / (STOP_WITHIN - 0.1) * (1 + 1e-12),
        "stop.yaw_deceleration": 1.5 / (STOP_WITHIN - 0.1) * (1 + 1e-12),
        "operator_timeout": 5.0,
        "operator_lost_after": 10.0,
        "contact.approach_speed": 0.2,
    },
    # The shortest period, the gentlest stop; eq. (15) off, the base sharing the task (12).
    "shortest period, gentlest stop, shared base": {
        "dt": 0.0005,
        "stop.deceleration": 0.5,
        "stop.yaw_deceleration": 0.5,
        "base.max_velocity": [0.24, 0.24, 0.24],
        "tool_max_speed": 0.24,
        "base.limit_acceleration": False,
        "weights": "shared_base",
        "null_space_gain": 0.5,
        "contact.approach_speed": 0.2,
    },
    # The hardest stop, the sharpest comfort limits.
    "hardest stop": {
        **_FAST,
        "stop.deceleration": 5.0,
        "stop.yaw_deceleration": 10.0,
        "base.acceleration_limit": [3.0, 3.0, 3.0],
        "tool_acceleration": 10.0,
        "base.scale_normal": False,
        "operator_timeout": 1.0,
        "operator_lost_after": 1.2,
    },
}


class Operator:
    """The operator's samples, numbered."""

    def __init__(self) -> None:
        self.seq = 0

    def sample(self, t, tool=(0.0, 0.0), base=(0.0, 0.0, 0.0), enabled=True) -> OperatorInput:
        self.seq += 1
        return OperatorInput(np.array(tool), np.array(base), t, self.seq, enabled)


def tick(tracker, world, state, op=None, requests=()):
    fb = world.read()
    state, result = tracker.step(state, fb, op, tuple(requests))
    world.write(result.command)
    return state, result, fb.stamp


def into_contact(tracker, world, operator):
    """Approach with the deadman held, then settle for 0.2 s in teleop."""
    state, _, _ = tick(tracker, world, TrackerState(), operator.sample(world.t), [Request.APPROACH])
    for _ in range(int(3.0 / tracker.params.dt)):
        state, result, _ = tick(tracker, world, state, operator.sample(world.t))
        if result.mode is Mode.TELEOP:
            break
    assert result.mode is Mode.TELEOP, result.events
    for _ in range(int(0.2 / tracker.params.dt)):
        state, result, _ = tick(tracker, world, state, operator.sample(world.t))
    return state


def silence_after_full_speed(robot, params, scenario):
    """The operator commands the largest velocities the parameters allow (the law's last
    command at them too), then falls silent. Returns (last sample's stamp, its mode, the ticks
    after it as (stamp, result, shaped base command))."""
    tracker = SurfaceTracker(params, robot)
    gap = 0.2 if scenario == "approach" else 0.005
    stiffness = 500.0 if params.dt > 0.01 else 8000.0  # a stable contact at 20 Hz
    world = SpringPlane(robot, NORMAL, gap=gap, stiffness=stiffness, dt=params.dt)
    operator = Operator()
    requests: list[Request] = []
    if scenario == "approach":
        state, requests = TrackerState(), [Request.APPROACH]
    else:
        state = into_contact(tracker, world, operator)
    if scenario == "auto":
        speed = max(min(params.tool_max_speed, 0.5), 0.01)
        raster = Raster(RasterParams(width=0.1, step_over=0.02, passes=3, speed=speed))
        state = tracker.set_trajectory(state, raster)
        requests = [Request.AUTO]
    base = np.array(params.base.max_velocity) * (1.0, -1.0, 1.0)
    tool = params.tool_max_speed * np.array((0.6, 0.8))
    state = state._replace(base_cmd=base, tool_xy=tool)
    for _ in range(3):
        op = operator.sample(world.t, tool, base)
        state, result, _ = tick(tracker, world, state, op, requests)
        requests = []
    last, mode = op.stamp, result.mode
    end = last + max(params.operator_timeout + STOP_WITHIN, params.operator_lost_after) + 0.25
    log = []
    while world.t <= end:
        state, result, stamp = tick(tracker, world, state)
        log.append((stamp, result, state.base_cmd))
    return last, mode, log


@pytest.mark.parametrize("scenario", ["teleop", "auto", "approach"])
@pytest.mark.parametrize("name", list(SPREAD))
def test_base_and_tool_commands_are_zero_within_the_timeout_and_half_a_second(
    robot, name, scenario
):
    params = with_overrides(ControllerParams(), SPREAD[name])
    last, mode, log = silence_after_full_speed(robot, params, scenario)
    assert mode is Mode(scenario)  # the silence began where it should
    timeout, dt = params.operator_timeout, params.dt
    deadline = last + timeout + STOP_WITHIN
    after = [r for stamp, r, _ in log if stamp >= deadline]
    assert after and log[0][2].any()  # still moving at the last sample
    for r in after:
        assert not r.command.base_velocity.any(), (name, r.mode, r.command.base_velocity)
        assert not r.diagnostics.tool_twist[:2].any(), (name, r.mode, r.diagnostics.tool_twist)
    stale = [(r, b) for stamp, r, b in log if stamp > last + timeout]
    # The stop decelerates at its fixed rate, never faster (the shaped base and the tool).
    a_base, a_tool = np.array(params.stop.base) * dt, params.stop.deceleration * dt
    for (r0, b0), (r1, b1) in zip(stale, stale[1:], strict=False):
        assert np.all(np.abs(b1 - b0) <= a_base * (1 + 1e-9) + 1e-15)
        step = np.linalg.norm(r1.diagnostics.tool_twist[:2] - r0.diagnostics.tool_twist[:2])
        assert step <= a_tool * (1 + 1e-9) + 1e-15
    if scenario == "approach":  # hold-to-run: no approach motion on stale input
        paused = [r for r, _ in stale if r.mode is Mode.APPROACH]
        assert all(r.diagnostics.tool_twist[2] == 0.0 for r in paused)


# --- hold-to-run ----------------------------------------------------------------------------


def test_an_approach_runs_only_while_the_operator_holds_the_deadman(robot):
    params = ControllerParams()
    tracker = SurfaceTracker(params, robot)
    world = SpringPlane(robot, NORMAL, gap=0.05)
    operator = Operator()
    tip = lambda: robot.configuration(world.q).T_odom_contact[:3, 3].copy()  # noqa: E731
    # Asked for with nobody on the deadman: approach, paused.
    state, result, _ = tick(tracker, world, TrackerState(), None, [Request.APPROACH])
    start = tip()
    for _ in range(200):
        state, result, _ = tick(tracker, world, state)
        assert result.mode is Mode.APPROACH and result.diagnostics.tool_twist[2] == 0.0
    assert np.linalg.norm(tip() - start) < 1e-9
    # Held: it moves at the approach speed.
    for _ in range(100):
        state, result, _ = tick(tracker, world, state, operator.sample(world.t))
    assert result.diagnostics.tool_twist[2] == params.contact.approach_speed
    moved = np.linalg.norm(tip() - start)
    assert moved == pytest.approx(100 * params.dt * params.contact.approach_speed, rel=0.05)
    # Let go: it pauses once the input is stale, then gives up when the operator is lost.
    last = world.t - params.dt
    events, paused_at = [], tip()
    while world.t < last + params.operator_lost_after + 0.1:
        state, result, stamp = tick(tracker, world, state)
        events += result.events
        if stamp > last + params.operator_timeout:
            assert result.diagnostics.tool_twist[2] == 0.0
        if stamp <= last + params.operator_lost_after:
            assert result.mode is Mode.APPROACH
    assert result.mode is Mode.IDLE
    assert events == ["approach given up: operator lost (no input for over 1 s); idle"]
    drift = np.linalg.norm(tip() - paused_at)
    assert drift <= params.contact.approach_speed * (params.operator_timeout + params.dt)


@pytest.mark.parametrize("mode", [Mode.TELEOP, Mode.AUTO])
def test_the_operator_lost_in_contact_retracts_the_tool_off_the_surface(robot, mode):
    params = ControllerParams()
    tracker = SurfaceTracker(params, robot)
    world = SpringPlane(robot, NORMAL)
    operator = Operator()
    state = into_contact(tracker, world, operator)
    if mode is Mode.AUTO:
        raster = Raster(RasterParams(width=0.1, step_over=0.02, passes=3, speed=0.05))
        state = tracker.set_trajectory(state, raster)
        state, _, _ = tick(tracker, world, state, operator.sample(world.t), [Request.AUTO])
        for _ in range(250):
            state, result, _ = tick(tracker, world, state, operator.sample(world.t))
        assert result.mode is Mode.AUTO
    last = world.t - params.dt
    events, modes, forces = [], [], []
    while world.t < last + params.operator_lost_after + 3.0:
        state, result, stamp = tick(tracker, world, state)
        events += result.events
        modes.append((stamp, result.mode))
        forces.append((stamp, world.press_force()))
    pressing = [f for stamp, f in forces if stamp <= last + params.operator_lost_after]
    assert min(pressing) > 20.0  # held the contact while the operator might come back
    retract_at = next(stamp for stamp, m in modes if m is Mode.RETRACT)
    assert retract_at == pytest.approx(last + params.operator_lost_after, abs=2 * params.dt)
    assert f"operator lost (no input for over 1 s) in mode {mode}; retract" in events
    assert all(f == 0.0 for stamp, f in forces if stamp > retract_at + 0.3)  # off the surface
    assert modes[-1][1] is Mode.IDLE and "retracted; idle" in events


def test_a_released_deadman_stops_at_the_stop_deceleration_and_keeps_the_contact(robot):
    """enable = False streamed: the operator is there (no loss, no retract) but lets go."""
    params = with_overrides(
        ControllerParams(), {"tool_acceleration": 0.01, "base.acceleration_limit": [0.01] * 3}
    )
    tracker = SurfaceTracker(params, robot)
    world = SpringPlane(robot, NORMAL)
    operator = Operator()
    state = into_contact(tracker, world, operator)
    base, tool = np.array((0.0, 0.3, 0.4)), np.array((0.0, 0.15))
    state = state._replace(base_cmd=base, tool_xy=tool)
    log = []
    for _ in range(int(1.5 / params.dt)):  # released, still streaming (the velocities ignored)
        state, result, stamp = tick(
            tracker, world, state, operator.sample(world.t, tool, base, False)
        )
        log.append((stamp, result))
    t0 = log[0][0]
    zero_by = t0 + 0.3 / params.stop.deceleration + params.dt  # v_y stops last: 0.3 s
    for stamp, r in log:
        assert r.mode is Mode.TELEOP and not r.events
        if stamp >= zero_by:
            assert not r.command.base_velocity.any() and not r.diagnostics.tool_twist[:2].any()
    assert world.press_force() == pytest.approx(params.force_setpoint, abs=1.0)


def test_a_trajectory_pauses_with_the_stopping_tool_and_resumes_where_it_stopped(robot):
    params = ControllerParams()
    tracker = SurfaceTracker(params, robot)
    world = SpringPlane(robot, NORMAL)
    operator = Operator()
    state = into_contact(tracker, world, operator)
    raster = Raster(RasterParams(width=0.1, step_over=0.02, passes=3, speed=0.1))
    state = tracker.set_trajectory(state, raster)
    state, _, _ = tick(tracker, world, state, operator.sample(world.t), [Request.AUTO])
    for _ in range(300):
        state, result, _ = tick(tracker, world, state, operator.sample(world.t))
    last, paused = world.t - params.dt, []
    while world.t < last + 0.5:
        state, result, stamp = tick(tracker, world, state)
        if stamp > last + params.operator_timeout:
            speed = np.linalg.norm(raster.sample(state.traj_time).velocity)
            # The trajectory's time never runs ahead of what the stopping tool covers.
            assert state.traj_rate * speed <= np.linalg.norm(state.tool_xy) + 1e-12
            paused.append(state.traj_time)
    assert state.traj_rate == 0.0 and result.mode is Mode.AUTO
    assert paused[-1] == paused[-50]  # paused
    for _ in range(200):  # back: it goes on from there
        state, result, _ = tick(tracker, world, state, operator.sample(world.t))
    assert state.traj_time > paused[-1] + 0.1 and result.mode is Mode.AUTO
