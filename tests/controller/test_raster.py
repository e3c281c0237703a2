"""Tests of the raster trajectory: layout, constant speed, progress, end, coverage, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.errors import ControllerError, ParameterError
from controller.raster import Raster, RasterParams
from controller.trajectory import Trajectory, TrajectorySample
from tests.controller.trajectory_checks import covered_fraction, sample_all

RATE = 500.0  # control rate [Hz]
DT = 1.0 / RATE  # control period [s]
TOOL_RADIUS = 0.025  # radius of the disc swept along the path for coverage [m]


def corner_arc_lengths(p: RasterParams) -> np.ndarray:
    """Arc lengths of the direction changes [m]; (2 * passes - 2,)."""
    k = np.arange(p.passes - 1)
    period = p.width + p.step_over
    return np.sort(np.concatenate((k * period + p.width, (k + 1) * period)))


def test_implements_the_trajectory_protocol():
    assert isinstance(Raster(RasterParams(0.5, 0.05, 3, 0.1)), Trajectory)


def test_length_and_duration_follow_from_the_parameters():
    r = Raster(RasterParams(width=0.5, step_over=0.05, passes=3, speed=0.1))
    assert r.length == pytest.approx(3 * 0.5 + 2 * 0.05, rel=1e-15)  # 1.6 m
    assert r.duration == pytest.approx(16.0, rel=1e-15)


@pytest.mark.parametrize(
    ("direction", "first", "step"),
    [
        ("+x", (1, 0), (0, 1)),
        ("-x", (-1, 0), (0, 1)),
        ("+y", (0, 1), (1, 0)),
        ("-y", (0, -1), (1, 0)),
    ],
)
def test_passes_alternate_along_the_start_direction_and_step_over_to_the_positive_side(
    direction, first, step
):
    r = Raster(
        RasterParams(width=0.5, step_over=0.05, passes=3, speed=0.1, start_direction=direction)
    )
    e, p = np.array(first, float), np.array(step, float)
    cases = [
        (0.0, 0.0 * e, e),  # start at the origin
        (2.5, 0.25 * e, e),  # middle of pass 1
        (5.0, 0.5 * e, p),  # first corner: velocity of the step-over being entered
        (5.25, 0.5 * e + 0.025 * p, p),  # middle of the first step-over
        (6.0, 0.45 * e + 0.05 * p, -e),  # pass 2 runs back
        (10.75, 0.025 * p + 0.05 * p + 0.0 * e, p),  # second step-over, at along = 0
        (13.0, 0.2 * e + 0.1 * p, e),  # pass 3 runs forward again
    ]
    for t, pos, direction_of_travel in cases:
        s = r.sample(t)
        np.testing.assert_allclose(s.position, pos, atol=1e-12, err_msg=f"t = {t}")
        np.testing.assert_allclose(s.velocity, 0.1 * direction_of_travel, atol=1e-15)
    end = r.sample(r.duration)
    np.testing.assert_array_equal(end.position, 0.5 * e + 0.1 * p)


def test_velocity_magnitude_is_exactly_the_speed_at_every_500hz_sample():
    p = RasterParams(width=0.37, step_over=0.043, passes=7, speed=0.13)
    t, _, vel, _, done = sample_all(Raster(p))
    speeds = np.linalg.norm(vel[~done], axis=1)
    assert len(speeds) > 10_000
    np.testing.assert_allclose(speeds, 0.13, rtol=1e-15)


def test_displacement_between_500hz_samples_is_speed_times_dt_away_from_corners():
    p = RasterParams(width=0.37, step_over=0.043, passes=7, speed=0.13)
    r = Raster(p)
    t, pos, _, _, _ = sample_all(r, extra=0.0)
    step = np.linalg.norm(np.diff(pos, axis=0), axis=1)  # (N-1,) [m]
    corners = corner_arc_lengths(p) / p.speed  # [s]
    straddles = np.zeros(len(step), dtype=bool)
    straddles[np.searchsorted(t, corners, side="left") - 1] = True  # interval holding a corner
    # t[-1] may be up to dt before the end; the last interval is a full one.
    assert np.count_nonzero(straddles) <= len(corners)
    np.testing.assert_allclose(step[~straddles] / DT, 0.13, rtol=1e-9)
    assert np.all(step[straddles] <= 0.13 * DT + 1e-12)  # a corner cut is shorter
    assert np.all(step[straddles] >= 0.13 * DT / math.sqrt(2) - 1e-12)


def test_velocity_times_dt_is_the_displacement_over_every_interval_without_a_corner():
    # Pass time 5 s and step-over time 0.5 s are whole numbers of control periods, so most
    # corners fall on a sample (up to rounding); intervals touching a corner are left out.
    p = RasterParams(width=0.5, step_over=0.05, passes=10, speed=0.1)
    t, pos, vel, _, _ = sample_all(Raster(p), extra=0.0)
    corners = corner_arc_lengths(p) / p.speed  # [s]
    near = np.zeros(len(t) - 1, dtype=bool)
    for tc in corners:
        near |= (t[:-1] <= tc + 1e-9) & (t[1:] >= tc - 1e-9)
    assert np.count_nonzero(near) <= 2 * len(corners)
    increments = np.diff(pos, axis=0)  # (N-1, 2) [m]
    np.testing.assert_allclose(increments[~near], vel[:-1][~near] * DT, rtol=0, atol=1e-15)


def test_integrated_velocity_stays_within_the_corner_cut_bound_elsewhere():
    p = RasterParams(width=0.37, step_over=0.043, passes=7, speed=0.13, start_direction="-y")
    r = Raster(p)
    _, pos, vel, _, _ = sample_all(r, extra=0.0)
    trapezoid = 0.5 * (vel[1:] + vel[:-1]) * DT
    integrated = np.concatenate((np.zeros((1, 2)), np.cumsum(trapezoid, axis=0)))
    error = np.max(np.linalg.norm(integrated - pos, axis=1))
    # Each corner cut by the trapezoid rule is off by at most |v_a - v_b| * dt / 2.
    bound = len(corner_arc_lengths(p)) * math.sqrt(2) * p.speed * DT / 2
    assert error <= bound + 1e-9
    assert error < 2e-3  # 12 corners at 0.13 m/s: at most 2.2 mm, in practice much less


def test_progress_runs_monotonically_from_zero_to_one_then_done_with_zero_velocity():
    r = Raster(RasterParams(width=0.3, step_over=0.04, passes=4, speed=0.2))
    t, _, vel, prog, done = sample_all(r, extra=0.5)
    assert prog[0] == 0.0
    assert np.all(np.diff(prog) >= 0.0)
    running = t < r.duration
    np.testing.assert_allclose(prog[running], t[running] * 0.2 / r.length, rtol=1e-12)
    assert np.all(prog[running] < 1.0)
    assert not done[running].any()
    assert done[~running].all()
    assert np.all(prog[~running] == 1.0)
    assert np.all(vel[~running] == 0.0)


@pytest.mark.parametrize("direction", ["+x", "-x", "+y", "-y"])
@pytest.mark.parametrize("passes", [1, 2, 5])
def test_ends_cleanly_at_the_exact_final_point(direction, passes):
    p = RasterParams(
        width=0.4, step_over=0.03, passes=passes, speed=0.07, start_direction=direction
    )
    r = Raster(p)
    sign = {"+x": (1, 0), "-x": (-1, 0), "+y": (0, 1), "-y": (0, -1)}[direction]
    step = (0, 1) if direction in ("+x", "-x") else (1, 0)
    along = 0.4 if passes % 2 == 1 else 0.0
    expected = along * np.array(sign, float) + (passes - 1) * 0.03 * np.array(step, float)
    for t in (r.duration, r.duration + 1.0, 1e9, math.inf):
        s = r.sample(t)
        assert isinstance(s, TrajectorySample)
        np.testing.assert_array_equal(s.position, expected)
        np.testing.assert_array_equal(s.velocity, [0.0, 0.0])
        assert s.progress == 1.0
        assert s.done
    just_before = r.sample(math.nextafter(r.duration, 0.0))
    assert not just_before.done
    assert np.linalg.norm(just_before.position - expected) < 1e-12
    np.testing.assert_array_equal(r.path(17)[-1], expected)
    np.testing.assert_array_equal(r.path(17)[0], [0.0, 0.0])


def test_path_points_are_evenly_spaced_in_arc_length():
    p = RasterParams(width=0.5, step_over=0.05, passes=4, speed=0.1)
    r = Raster(p)
    n = 1001
    pts = r.path(n)
    assert pts.shape == (n, 2)
    h = r.length / (n - 1)
    for k in (0, 137, 500, 999, 1000):
        np.testing.assert_allclose(pts[k], r.sample(k * h / p.speed).position, atol=1e-12)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert np.all(steps <= h + 1e-12)
    assert np.count_nonzero(steps < h - 1e-9) <= len(corner_arc_lengths(p))  # corner cuts only


def test_path_refuses_fewer_than_two_points():
    r = Raster(RasterParams(0.5, 0.05, 3, 0.1))
    for n in (1, 0, -3, 2.0):
        with pytest.raises(ValueError, match="path point count"):
            r.path(n)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("direction", "corners"),
    [
        ("+x", [[0, 0], [0.5, 0], [0.5, 0.2], [0, 0.2]]),
        ("-x", [[-0.5, 0], [0, 0], [0, 0.2], [-0.5, 0.2]]),
        ("+y", [[0, 0], [0.2, 0], [0.2, 0.5], [0, 0.5]]),
        ("-y", [[0, -0.5], [0.2, -0.5], [0.2, 0], [0, 0]]),
    ],
)
def test_patch_is_the_counter_clockwise_rectangle_swept_by_the_passes(direction, corners):
    r = Raster(RasterParams(0.5, 0.05, 5, 0.1, start_direction=direction))
    poly = r.patch_polygon()
    np.testing.assert_allclose(poly, corners, atol=1e-15)
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert area == pytest.approx(0.5 * 0.2, rel=1e-12)  # positive: counter-clockwise
    poly[0] = 99.0
    assert r.patch_polygon()[0, 0] != 99.0  # a copy


@pytest.mark.parametrize(
    "params",
    [
        RasterParams(width=0.4, step_over=0.05, passes=9, speed=0.1),
        RasterParams(width=0.3, step_over=0.05, passes=6, speed=0.2, start_direction="-y"),
        RasterParams(width=0.25, step_over=0.031, passes=8, speed=0.05, start_direction="-x"),
    ],
)
def test_a_25mm_tool_swept_along_the_path_covers_the_patch(params):
    r = Raster(params)
    line = r.path(math.ceil(r.length / 0.002) + 1)
    fraction = covered_fraction(r.patch_polygon(), line, TOOL_RADIUS, cell=0.004)
    assert fraction >= 0.95
    assert fraction > 0.999  # step-over <= 2 x tool radius leaves no gaps


def test_a_too_wide_step_over_leaves_the_patch_uncovered():
    r = Raster(RasterParams(width=0.4, step_over=0.1, passes=5, speed=0.1))
    line = r.path(math.ceil(r.length / 0.002) + 1)
    fraction = covered_fraction(r.patch_polygon(), line, TOOL_RADIUS, cell=0.004)
    # 50 mm strips out of every 100 mm plus the step-over ends of the gaps: 53 % of the area
    # (51 % on the 4 mm grid, which loses the cells centred just outside each strip).
    assert 0.49 <= fraction <= 0.56


def test_sampling_before_the_start_is_refused():
    r = Raster(RasterParams(0.5, 0.05, 3, 0.1))
    with pytest.raises(ValueError, match="t = -0.001 s"):
        r.sample(-0.001)
    with pytest.raises(ValueError):
        r.sample(math.nan)


def test_speed_out_of_range_is_refused_with_a_message_naming_field_value_and_range():
    with pytest.raises(ParameterError) as info:
        RasterParams(width=0.5, step_over=0.05, passes=3, speed=-0.1)
    assert str(info.value) == "raster.speed = -0.1 m/s is not allowed: must be in (0, 0.5]"
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, ControllerError)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("width", 0.0, "raster.width = 0.0 m is not allowed: must be in (0, 5]"),
        ("width", 5.5, "raster.width = 5.5 m is not allowed: must be in (0, 5]"),
        ("width", math.nan, "raster.width = nan m is not allowed: must be in (0, 5]"),
        ("width", math.inf, "raster.width = inf m is not allowed: must be in (0, 5]"),
        (
            "width",
            "wide",
            "raster.width = 'wide' is not allowed: must be a real number in (0, 5] m",
        ),
        ("step_over", -0.01, "raster.step_over = -0.01 m is not allowed: must be in (0, 1]"),
        ("step_over", 1.2, "raster.step_over = 1.2 m is not allowed: must be in (0, 1]"),
        ("passes", 0, "raster.passes = 0 is not allowed: must be an integer in [1, 1000]"),
        ("passes", 1001, "raster.passes = 1001 is not allowed: must be an integer in [1, 1000]"),
        ("passes", 2.5, "raster.passes = 2.5 is not allowed: must be an integer in [1, 1000]"),
        ("passes", True, "raster.passes = True is not allowed: must be an integer in [1, 1000]"),
        ("speed", 0.0, "raster.speed = 0.0 m/s is not allowed: must be in (0, 0.5]"),
        ("speed", 0.6, "raster.speed = 0.6 m/s is not allowed: must be in (0, 0.5]"),
        (
            "start_direction",
            "+z",
            "raster.start_direction = '+z' is not allowed: must be one of '+x', '-x', '+y', '-y'",
        ),
    ],
)
def test_bad_parameters_are_refused_with_a_message_naming_the_field(field, value, message):
    kwargs = {"width": 0.5, "step_over": 0.05, "passes": 3, "speed": 0.1, "start_direction": "+x"}
    kwargs[field] = value
    with pytest.raises(ParameterError) as info:
        RasterParams(**kwargs)
    assert str(info.value) == message


def test_range_limits_themselves_are_accepted_and_stored_as_plain_numbers():
    p = RasterParams(width=5, step_over=np.float64(1.0), passes=np.int64(1000), speed=0.5)
    assert (p.width, p.step_over, p.passes, p.speed) == (5.0, 1.0, 1000, 0.5)
    assert type(p.width) is float and type(p.step_over) is float and type(p.passes) is int
    r = Raster(p)
    assert r.length == pytest.approx(1000 * 5 + 999 * 1.0, rel=1e-15)


# --- properties over the valid parameter space -------------------------------------------------

params_anywhere = st.builds(
    RasterParams,
    width=st.floats(1e-3, 5.0),
    step_over=st.floats(1e-3, 1.0),
    passes=st.integers(1, 1000),
    speed=st.floats(1e-4, 0.5),
    start_direction=st.sampled_from(["+x", "-x", "+y", "-y"]),
)


@settings(max_examples=150, deadline=None)
@given(params=params_anywhere, start=st.floats(0.0, 1.0), count=st.integers(2, 2000))
def test_property_500hz_window_anywhere_has_constant_speed_monotone_progress_no_jumps(
    params, start, count
):
    r = Raster(params)
    t0 = start * r.duration
    t = t0 + np.arange(count) * DT  # (count,) [s]; may run past the end
    samples = [r.sample(float(tk)) for tk in t]
    pos = np.array([s.position for s in samples])
    vel = np.array([s.velocity for s in samples])
    prog = np.array([s.progress for s in samples])
    done = np.array([s.done for s in samples])
    running = t < r.duration
    np.testing.assert_allclose(np.linalg.norm(vel[running], axis=1), params.speed, rtol=1e-15)
    assert np.all(vel[~running] == 0.0)
    assert np.all(np.diff(prog) >= 0.0)
    assert np.all((prog >= 0.0) & (prog <= 1.0))
    assert np.array_equal(done, ~running)
    jumps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert np.all(jumps <= params.speed * np.diff(t) + 1e-9)


small_params = st.builds(
    RasterParams,
    width=st.floats(0.01, 0.5),
    step_over=st.floats(0.005, 0.1),
    passes=st.integers(1, 6),
    speed=st.floats(0.15, 0.5),
    start_direction=st.sampled_from(["+x", "-x", "+y", "-y"]),
)


@settings(max_examples=40, deadline=None)
@given(params=small_params)
def test_property_whole_run_at_500hz_starts_at_origin_and_ends_at_final_point(params):
    r = Raster(params)
    t, pos, vel, prog, done = sample_all(r)
    np.testing.assert_array_equal(pos[0], [0.0, 0.0])
    assert prog[0] == 0.0
    assert done[-1] and prog[-1] == 1.0
    np.testing.assert_array_equal(pos[-1], r.path(2)[-1])
    running = ~done
    np.testing.assert_allclose(np.linalg.norm(vel[running], axis=1), params.speed, rtol=1e-15)
    assert np.all(np.diff(prog) >= 0.0)
    jumps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert np.all(jumps <= params.speed * DT + 1e-9)
    # The covered distance adds up to the path length (corner cuts are shorter by < 1 dt each).
    n_corners = 2 * params.passes - 2
    assert jumps.sum() <= r.length + 1e-9
    assert jumps.sum() >= r.length - n_corners * params.speed * DT - 1e-9
