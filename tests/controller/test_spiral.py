"""Tests of the Archimedean spiral: geometry, constant arc speed, progress, end, coverage,
validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.errors import ControllerError, ParameterError
from controller.spiral import Spiral, SpiralParams
from controller.trajectory import Trajectory
from tests.controller.trajectory_checks import covered_fraction, sample_all

RATE = 500.0  # control rate [Hz]
DT = 1.0 / RATE  # control period [s]
TOOL_RADIUS = 0.025  # radius of the disc swept along the path for coverage [m]


def arc_length(theta: np.ndarray | float, b: float) -> np.ndarray:
    """Arc length of r = b * theta from the centre [m] (closed form, written out independently)."""
    theta = np.asarray(theta, dtype=float)
    return b / 2 * (theta * np.sqrt(1 + theta**2) + np.log(theta + np.sqrt(1 + theta**2)))


def make(pitch=0.02, outer_radius=0.3, speed=0.1, direction="ccw") -> Spiral:
    return Spiral(SpiralParams(pitch, outer_radius, speed, direction))


def test_implements_the_trajectory_protocol():
    assert isinstance(make(), Trajectory)


def test_length_is_the_closed_form_arc_length_and_matches_numerical_integration():
    sp = make(pitch=0.02, outer_radius=0.3, speed=0.1)
    b = 0.02 / (2 * math.pi)
    theta = np.linspace(0.0, 0.3 / b, 2_000_001)
    integrand = b * np.sqrt(1 + theta**2)  # ds/dtheta [m/rad]
    numeric = np.sum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(theta))
    assert sp.length == pytest.approx(numeric, rel=1e-9)
    assert sp.length == pytest.approx(14.146300984, rel=1e-9)  # ~ pi R^2 / pitch = 14.137
    assert sp.duration == pytest.approx(sp.length / 0.1, rel=1e-15)


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_starts_at_the_centre_heading_along_plus_x(direction):
    s = make(direction=direction, speed=0.07).sample(0.0)
    np.testing.assert_array_equal(s.position, [0.0, 0.0])
    np.testing.assert_allclose(s.velocity, [0.07, 0.0], atol=1e-17)
    assert s.progress == 0.0
    assert not s.done


@pytest.mark.parametrize(("direction", "sign"), [("ccw", 1.0), ("cw", -1.0)])
def test_samples_lie_on_r_equals_b_theta_turning_the_right_way(direction, sign):
    sp = make(pitch=0.03, outer_radius=0.2, speed=0.2, direction=direction)
    b = 0.03 / (2 * math.pi)
    t, pos, _, _, done = sample_all(sp)
    r = np.linalg.norm(pos[1:][~done[1:]], axis=1)
    theta = r / b  # (N,) [rad]
    np.testing.assert_allclose(
        pos[1:][~done[1:]], np.stack((r * np.cos(theta), sign * r * np.sin(theta)), 1), atol=1e-12
    )
    # Turns are a pitch apart: after one revolution the radius has grown by the pitch.
    theta_mid = theta[len(theta) // 2]
    s_next_turn = float(arc_length(theta_mid + 2 * math.pi, b))
    r_next = np.linalg.norm(sp.sample(s_next_turn / 0.2).position)
    assert r_next - r[len(theta) // 2] == pytest.approx(0.03, rel=1e-9)


def test_velocity_magnitude_is_exactly_the_speed_at_every_500hz_sample():
    sp = make(pitch=0.02, outer_radius=0.3, speed=0.1)
    _, _, vel, _, done = sample_all(sp)
    speeds = np.linalg.norm(vel[~done], axis=1)
    assert len(speeds) > 70_000
    np.testing.assert_allclose(speeds, 0.1, rtol=1e-14)


def test_arc_length_travelled_is_speed_times_time_to_machine_precision():
    sp = make(pitch=0.02, outer_radius=0.3, speed=0.1)
    b = 0.02 / (2 * math.pi)
    t, pos, _, _, done = sample_all(sp)
    run = ~done
    s = arc_length(np.linalg.norm(pos[run], axis=1) / b, b)
    np.testing.assert_allclose(s, 0.1 * t[run], rtol=1e-12, atol=1e-15)


def test_displacement_between_500hz_samples_is_within_one_percent_of_speed_times_dt():
    sp = make(pitch=0.02, outer_radius=0.3, speed=0.1)
    t, pos, _, _, done = sample_all(sp, extra=0.0)
    step = np.linalg.norm(np.diff(pos, axis=0), axis=1)  # (N-1,) [m]
    full = t[1:] <= sp.duration  # the last interval may end early, at the end point
    # A chord is shorter than its arc; at the centre (curvature 2/b = 628 1/m) by 7e-4.
    assert np.all(step[full] >= 0.99 * 0.1 * DT)
    assert np.all(step <= 0.1 * DT * (1 + 1e-12))
    far = t[1:] > 5.0  # r > 0.03 m: curvature < 33 1/m, chord short by < 2e-6
    np.testing.assert_allclose(step[far & full] / DT, 0.1, rtol=2e-6)


def test_velocity_is_the_exact_tangent_of_the_position():
    sp = make(pitch=0.02, outer_radius=0.3, speed=0.1, direction="cw")
    h = 1e-5  # [s]; central-difference error (kappa v h)^2 / 6 < 7e-8 at the centre
    for t in np.linspace(h, sp.duration - h, 997):
        central = (sp.sample(t + h).position - sp.sample(t - h).position) / (2 * h)
        np.testing.assert_allclose(sp.sample(t).velocity, central, atol=1e-7 * 0.1)


def test_integrated_velocity_reproduces_positions_to_well_under_a_millimetre():
    sp = make(pitch=0.02, outer_radius=0.3, speed=0.1)
    _, pos, vel, _, _ = sample_all(sp, extra=0.0)
    trapezoid = 0.5 * (vel[1:] + vel[:-1]) * DT
    integrated = np.concatenate((np.zeros((1, 2)), np.cumsum(trapezoid, axis=0)))
    error = np.linalg.norm(integrated - pos, axis=1)
    assert error[:-1].max() < 1e-4  # last step: velocity drops to zero at the end point
    assert error.max() < 1e-3


def test_progress_runs_monotonically_from_zero_to_one_then_done_with_zero_velocity():
    sp = make(pitch=0.05, outer_radius=0.25, speed=0.3)
    t, _, vel, prog, done = sample_all(sp, extra=0.5)
    assert prog[0] == 0.0
    assert np.all(np.diff(prog) >= 0.0)
    running = t < sp.duration
    np.testing.assert_allclose(prog[running], t[running] * 0.3 / sp.length, rtol=1e-12)
    assert np.all(prog[running] < 1.0)
    assert not done[running].any()
    assert done[~running].all()
    assert np.all(prog[~running] == 1.0)
    assert np.all(vel[~running] == 0.0)


@pytest.mark.parametrize("direction", ["ccw", "cw"])
@pytest.mark.parametrize(("pitch", "outer_radius"), [(0.02, 0.3), (0.5, 0.01), (1e-3, 2.0)])
def test_ends_cleanly_at_the_exact_final_point_on_the_outer_radius(pitch, outer_radius, direction):
    sp = make(pitch=pitch, outer_radius=outer_radius, speed=0.1, direction=direction)
    theta_end = outer_radius * 2 * math.pi / pitch
    sign = 1.0 if direction == "ccw" else -1.0
    expected = outer_radius * np.array([math.cos(theta_end), sign * math.sin(theta_end)])
    end = sp.sample(sp.duration)
    np.testing.assert_allclose(end.position, expected, atol=1e-12 * outer_radius)
    assert np.linalg.norm(end.position) == pytest.approx(outer_radius, rel=1e-14)
    for t in (sp.duration, sp.duration + 1.0, 1e12, math.inf):
        s = sp.sample(t)
        np.testing.assert_array_equal(s.position, end.position)
        np.testing.assert_array_equal(s.velocity, [0.0, 0.0])
        assert s.progress == 1.0
        assert s.done
    just_before = sp.sample(math.nextafter(sp.duration, 0.0))
    assert not just_before.done
    assert np.linalg.norm(just_before.position - end.position) < 1e-9
    np.testing.assert_array_equal(sp.path(50)[-1], end.position)
    np.testing.assert_array_equal(sp.path(50)[0], [0.0, 0.0])


def test_cw_is_the_mirror_image_of_ccw_in_the_x_axis():
    ccw, cw = make(direction="ccw"), make(direction="cw")
    for t in np.linspace(0.0, ccw.duration, 101):
        a, b = ccw.sample(t), cw.sample(t)
        np.testing.assert_array_equal(b.position, a.position * [1.0, -1.0])
        np.testing.assert_array_equal(b.velocity, a.velocity * [1.0, -1.0])


def test_patch_is_a_counter_clockwise_polygon_inscribed_in_the_outer_disc():
    sp = make(outer_radius=0.3)
    poly = sp.patch_polygon()
    assert poly.shape == (256, 2)
    np.testing.assert_allclose(np.linalg.norm(poly, axis=1), 0.3, rtol=1e-15)
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert area == pytest.approx(math.pi * 0.3**2, rel=1e-3)  # positive: counter-clockwise
    poly[0] = 99.0
    assert sp.patch_polygon()[0, 0] != 99.0  # a copy


def test_path_points_are_evenly_spaced_in_arc_length():
    sp = make(pitch=0.02, outer_radius=0.3, speed=0.1)
    b = 0.02 / (2 * math.pi)
    n = 2001
    pts = sp.path(n)
    assert pts.shape == (n, 2)
    s = arc_length(np.linalg.norm(pts, axis=1) / b, b)
    np.testing.assert_allclose(s, np.linspace(0.0, sp.length, n), rtol=1e-12, atol=1e-15)
    h = sp.length / (n - 1)
    for k in (0, 1, 777, 1999, 2000):
        np.testing.assert_allclose(pts[k], sp.sample(k * h / 0.1).position, atol=1e-12)


def test_path_refuses_fewer_than_two_points():
    for n in (1, 0, 3.0):
        with pytest.raises(ValueError, match="path point count"):
            make().path(n)  # type: ignore[arg-type]


@pytest.mark.parametrize(("pitch", "outer_radius"), [(0.04, 0.3), (0.05, 0.4), (0.02, 0.15)])
def test_a_25mm_tool_swept_along_the_path_covers_the_disc(pitch, outer_radius):
    sp = make(pitch=pitch, outer_radius=outer_radius)
    line = sp.path(math.ceil(sp.length / 0.002) + 1)
    fraction = covered_fraction(sp.patch_polygon(), line, TOOL_RADIUS, cell=0.004)
    assert fraction >= 0.95


def test_arc_length_inversion_is_exact_even_for_very_many_turns():
    sp = make(pitch=1e-4, outer_radius=2.0)  # 20000 turns, 126 km of path
    b = 1e-4 / (2 * math.pi)
    s = np.concatenate((np.geomspace(1e-12, sp.length, 3000), np.linspace(0, sp.length, 3001)))
    theta = np.array([sp.theta_at(float(x)) for x in s])
    np.testing.assert_allclose(arc_length(theta, b), s, rtol=1e-13, atol=1e-20)


def test_sampling_before_the_start_is_refused():
    with pytest.raises(ValueError, match="t = -1e-06 s"):
        make().sample(-1e-6)
    with pytest.raises(ValueError):
        make().sample(math.nan)


def test_speed_out_of_range_is_refused_with_a_message_naming_field_value_and_range():
    with pytest.raises(ParameterError) as info:
        SpiralParams(pitch=0.02, outer_radius=0.3, speed=-0.1)
    assert str(info.value) == "spiral.speed = -0.1 m/s is not allowed: must be in (0, 0.5]"
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, ControllerError)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("pitch", 0.0, "spiral.pitch = 0.0 m is not allowed: must be in (0, 0.5]"),
        ("pitch", 0.75, "spiral.pitch = 0.75 m is not allowed: must be in (0, 0.5]"),
        ("pitch", math.nan, "spiral.pitch = nan m is not allowed: must be in (0, 0.5]"),
        ("outer_radius", -1.0, "spiral.outer_radius = -1.0 m is not allowed: must be in (0, 2]"),
        ("outer_radius", 2.5, "spiral.outer_radius = 2.5 m is not allowed: must be in (0, 2]"),
        (
            "outer_radius",
            None,
            "spiral.outer_radius = None is not allowed: must be a real number in (0, 2] m",
        ),
        ("speed", 0.0, "spiral.speed = 0.0 m/s is not allowed: must be in (0, 0.5]"),
        ("speed", math.inf, "spiral.speed = inf m/s is not allowed: must be in (0, 0.5]"),
        (
            "direction",
            "clockwise",
            "spiral.direction = 'clockwise' is not allowed: must be one of 'ccw', 'cw'",
        ),
    ],
)
def test_bad_parameters_are_refused_with_a_message_naming_the_field(field, value, message):
    kwargs = {"pitch": 0.02, "outer_radius": 0.3, "speed": 0.1, "direction": "ccw"}
    kwargs[field] = value
    with pytest.raises(ParameterError) as info:
        SpiralParams(**kwargs)
    assert str(info.value) == message


def test_range_limits_themselves_are_accepted_and_stored_as_plain_floats():
    p = SpiralParams(pitch=0.5, outer_radius=2, speed=np.float64(0.5), direction="cw")
    assert (p.pitch, p.outer_radius, p.speed) == (0.5, 2.0, 0.5)
    assert type(p.outer_radius) is float and type(p.speed) is float


# --- properties over the valid parameter space -------------------------------------------------

params_anywhere = st.builds(
    SpiralParams,
    pitch=st.floats(1e-4, 0.5),
    outer_radius=st.floats(1e-3, 2.0),
    speed=st.floats(1e-4, 0.5),
    direction=st.sampled_from(["ccw", "cw"]),
)


@settings(max_examples=150, deadline=None)
@given(params=params_anywhere, start=st.floats(0.0, 1.0), count=st.integers(2, 2000))
def test_property_500hz_window_anywhere_has_constant_speed_monotone_progress_no_jumps(
    params, start, count
):
    sp = Spiral(params)
    b = params.pitch / (2 * math.pi)
    t = start * sp.duration + np.arange(count) * DT  # (count,) [s]; may run past the end
    samples = [sp.sample(float(tk)) for tk in t]
    pos = np.array([s.position for s in samples])
    vel = np.array([s.velocity for s in samples])
    prog = np.array([s.progress for s in samples])
    done = np.array([s.done for s in samples])
    running = t < sp.duration
    np.testing.assert_allclose(np.linalg.norm(vel[running], axis=1), params.speed, rtol=1e-14)
    assert np.all(vel[~running] == 0.0)
    s = arc_length(np.linalg.norm(pos[running], axis=1) / b, b)
    np.testing.assert_allclose(s, params.speed * t[running], rtol=1e-12, atol=1e-15)
    assert np.all(np.diff(prog) >= 0.0)
    assert np.all((prog >= 0.0) & (prog <= 1.0))
    assert np.array_equal(done, ~running)
    jumps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert np.all(jumps <= params.speed * np.diff(t) + 1e-9)


small_params = st.builds(
    SpiralParams,
    pitch=st.floats(0.01, 0.2),
    outer_radius=st.floats(0.005, 0.1),
    speed=st.floats(0.1, 0.5),
    direction=st.sampled_from(["ccw", "cw"]),
)


@settings(max_examples=30, deadline=None)
@given(params=small_params)
def test_property_whole_run_at_500hz_starts_at_centre_and_ends_on_the_outer_radius(params):
    sp = Spiral(params)
    t, pos, vel, prog, done = sample_all(sp)
    np.testing.assert_array_equal(pos[0], [0.0, 0.0])
    assert prog[0] == 0.0
    assert done[-1] and prog[-1] == 1.0
    assert np.linalg.norm(pos[-1]) == pytest.approx(params.outer_radius, rel=1e-13)
    np.testing.assert_array_equal(pos[-1], sp.path(2)[-1])
    np.testing.assert_allclose(np.linalg.norm(vel[~done], axis=1), params.speed, rtol=1e-14)
    assert np.all(np.diff(prog) >= 0.0)
    jumps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert np.all(jumps <= params.speed * DT + 1e-9)
    assert jumps.sum() <= sp.length + 1e-9  # chords never exceed the arc
