"""The tracker's diagnostic flags: every one it emits is a ``Flag``, and the run log's bit order
(fixed by recordings) is unchanged."""

from __future__ import annotations

import ast
import importlib
import pkgutil
from pathlib import Path

import numpy as np
import pytest

import controller
from analysis.run_log import FLAGS, flag_bits
from controller.configuration import RobotModel
from controller.flags import Flag
from controller.modes import Request
from controller.params import ControllerParams, with_overrides
from controller.robot_io import OperatorInput
from controller.tracker import SurfaceTracker, TrackerState
from sim.ideal_plane import SpringPlane

# The run log's flag bits as recordings have them: bit i is the i-th name. Never reorder.
RECORDED_ORDER = (
    "damping_active",
    "near_singularity",
    "base_saturated",
    "base_scaled",
    "base_accel_limited",
    "joint_near_limit",
    "arm_speed_limited",
    "workspace_edge",
    "force_limit",
    "stale_input",
    "contact_lost",
    "dexterity_assist",
    "tool_reach_limited",
    "edge_hold",
)


def test_the_run_logs_flag_order_is_the_recorded_one():
    assert tuple(Flag) == RECORDED_ORDER
    assert FLAGS == RECORDED_ORDER and all(type(name) is str for name in FLAGS)
    for i, flag in enumerate(Flag):
        assert flag_bits((flag,)) == flag_bits((flag.value,)) == 1 << i


def test_a_flag_is_its_name_as_a_string():
    for flag in Flag:
        assert isinstance(flag, str) and flag == flag.value and str(flag) == flag.value
        assert hash(flag) == hash(flag.value) and f"{flag}" == flag.value
    assert Flag.STALE_INPUT in frozenset({"stale_input"})
    assert "stale_input" in frozenset({Flag.STALE_INPUT})


def _flag_calls() -> list[tuple[str, ast.Call]]:
    """Every ``flags.append(...)`` / ``flags.extend(...)`` in the controller's modules."""
    calls = []
    for info in pkgutil.iter_modules(controller.__path__):
        name = f"controller.{info.name}"
        path = Path(controller.__path__[0]) / f"{info.name}.py"
        if not path.is_file():
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and node.func.attr in ("append", "extend")
                and isinstance(node.func.value, ast.Name)
                and node.func.value.id == "flags"
            ):
                calls.append((name, node))
    return calls


def _is_flag_member(node: ast.expr) -> bool:
    return (
        isinstance(node, ast.Attribute)
        and isinstance(node.value, ast.Name)
        and node.value.id == "Flag"
        and node.attr in Flag.__members__
    )


def test_every_flag_the_controller_raises_is_a_flag_member_in_its_source():
    calls = _flag_calls()
    modules = {name for name, _ in calls}
    assert {"controller.tracker", "controller.joint_rates"} <= modules
    raised: set[Flag] = set()
    for name, call in calls:
        (arg,) = call.args
        where = f"{name}:{call.lineno}"
        if call.func.attr == "append":  # type: ignore[attr-defined]
            assert _is_flag_member(arg), f"{where}: flags.append of a non-Flag"
            raised.add(Flag[arg.attr])  # type: ignore[attr-defined]
        elif isinstance(arg, ast.Name):  # a module constant: a tuple of members
            value = getattr(importlib.import_module(name), arg.id)
            assert all(type(f) is Flag for f in value), f"{where}: {arg.id} holds a non-Flag"
            raised.update(value)
        else:
            assert isinstance(arg, ast.Tuple | ast.List), where
            assert all(_is_flag_member(e) for e in arg.elts), f"{where}: a non-Flag"
            raised.update(Flag[e.attr] for e in arg.elts)  # type: ignore[attr-defined]
    assert raised == set(Flag)  # and every member is raised somewhere


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel()


def test_the_flags_of_a_run_are_flag_members(robot):
    # The reach scaling off, so that the base takes the arm to its edge.
    params = with_overrides(ControllerParams(), {"base": {"keep_reach": False}})
    tracker = SurfaceTracker(params, robot)
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    state, seen = TrackerState(), set()
    requests: tuple[Request, ...] = (Request.APPROACH,)
    for i in range(4500):  # approach, then the base driven along the plane to the arm's edge
        base = np.array([0.0, 0.25, 0.0])
        op = OperatorInput(np.zeros(2), base, world.t, i + 1) if i < 4000 else None  # then stale
        state, result = tracker.step(state, world.read(), op, requests)
        requests = ()
        world.write(result.command)
        assert all(type(f) is Flag for f in result.diagnostics.flags)
        seen |= result.diagnostics.flags
    assert {Flag.STALE_INPUT, Flag.NEAR_SINGULARITY, Flag.BASE_ACCEL_LIMITED} <= seen, seen
