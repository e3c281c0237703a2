"""The alignment's hold over an edge: a misalignment that jumps faster than any curve within
``curvature_max`` can turn the normal holds the tool's orientation, a curve does not."""

from __future__ import annotations

import math

import pytest

from controller.alignment import AlignmentParams
from controller.curvature import IDENTITY, CurvatureState
from controller.edge_hold import MIN_JUMP_RATE, NO_HOLD, EdgeHold, edge_hold_update
from controller.errors import ParameterError
from controller.params import ControllerParams, with_overrides
from controller.tool_twist import edge_curvature

EDGE_RATE = 1.5 * 20.0  # the defaults: edge_factor × curvature_max [rad/m]
DT = 0.002


def _run(profile, speed=0.04, hold=NO_HOLD, sliding=True):
    """Feeds a misalignment profile [rad] sampled every DT; the holds seen, tick by tick."""
    holds, before = [], profile[0]
    for m in profile:
        hold = edge_hold_update(hold, m, (m - before) / DT, speed, sliding, EDGE_RATE, 0.05, DT)
        holds.append(hold)
        before = m
    return holds


def _ramp(start, end, seconds):
    n = int(round(seconds / DT))
    return [start + (end - start) * i / n for i in range(n + 1)]


def test_a_curve_within_the_curvature_bound_never_holds():
    # A pipe of radius 5 cm at 4 cm/s, not followed at all: 0.8 rad/s, under 1.5 × 0.8.
    assert all(h.left == 0.0 for h in _run(_ramp(0.0, 0.4, 0.5)))


def test_a_step_up_holds_until_the_pad_is_over_the_edge():
    # The pad hits a 10 mm step: the misalignment jumps to 37° in 0.2 s, then falls as it
    # climbs, over 0.8 s.
    jump = _ramp(0.0, math.radians(37.0), 0.2)
    climb = _ramp(math.radians(37.0), 0.0, 0.8)
    holds = _run(jump + climb)
    start = next(i for i, h in enumerate(holds) if h.left > 0.0)
    assert start < len(jump)  # caught during the jump
    end = next(i for i, h in enumerate(holds[start:], start) if h.left == 0.0)
    # Released once the misalignment is back under half its peak, not before.
    peak = max(jump + climb)
    assert (jump + climb)[end] < 0.5 * peak <= (jump + climb)[end - 1]
    assert holds[end - 1].peak == pytest.approx(peak)


def test_a_hold_ends_after_its_distance_or_when_the_tool_stops():
    held = EdgeHold(left=0.001, peak=0.5)
    # 4 cm/s for 0.03 s is 1.2 mm: past the 1 mm left, though the misalignment stays up.
    holds = _run([0.5] * 15, hold=held)
    assert holds[-1] == NO_HOLD and holds[0].left > 0.0
    assert _run([0.5, 0.5], hold=EdgeHold(0.05, 0.5), sliding=False)[0] == NO_HOLD


def test_a_slow_jump_or_a_tool_at_rest_never_holds():
    # Growing at 0.4 rad/s, under MIN_JUMP_RATE: nothing at any speed, however slow.
    assert MIN_JUMP_RATE > 0.4
    assert all(h.left == 0.0 for h in _run(_ramp(0.0, 0.2, 0.5), speed=0.002))
    # A first contact 30° off the normal: the jump comes before the tool slides.
    assert all(h.left == 0.0 for h in _run(_ramp(0.0, 0.52, 0.1), sliding=False))


def test_edge_parameters_are_validated_with_their_range():
    assert AlignmentParams().edge_factor == 1.5
    with pytest.raises(ParameterError, match=r"alignment.edge_factor = -1.0 must be in \[0, 100\]"):
        with_overrides(ControllerParams(), {"alignment.edge_factor": -1.0})
    with pytest.raises(ParameterError, match="alignment.edge_hold_distance = 0.0 m"):
        with_overrides(ControllerParams(), {"alignment.edge_hold_distance": 0.0})
    with pytest.raises(
        ParameterError,
        match=r"alignment.edge_curvature = 25.0 rad/m must be in \[0, curvature_max = 20.0\]",
    ):
        with_overrides(ControllerParams(), {"alignment.edge_curvature": 25.0})


def test_an_edge_is_told_from_the_tightest_curvature_felt_within_its_bounds():
    al = AlignmentParams()  # edge_curvature 15, curvature_max 20
    assert edge_curvature(CurvatureState(), IDENTITY, al) == 15.0  # felt flat: the floor
    assert edge_curvature(CurvatureState(a21=-18.0), IDENTITY, al) == 18.0  # a tighter curve
    assert edge_curvature(CurvatureState(a12=35.0), IDENTITY, al) == 20.0  # never past the bound
    flat = AlignmentParams(edge_curvature=20.0)
    assert edge_curvature(CurvatureState(a11=3.0), IDENTITY, flat) == 20.0
    # The tool's curvature A = M B: a centre curvature of 8 through a coupling of 2 is 16.
    assert edge_curvature(CurvatureState(a21=-8.0), (1.0, 0.0, 0.0, 2.0), al) == 16.0
