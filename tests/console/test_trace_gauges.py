"""The trace in surface coordinates and the dexterity gauges, without a browser."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from console.dexterity_view import (
    gauge_color,
    manipulability_gauge,
    margin_gauge,
    suggestion_arrow,
)
from console.trace_view import TraceHistory


def test_trace_is_split_by_force_band_sorted_along_u_and_downsampled():
    h = TraceHistory(samples=1000, max_points=100)
    for i in range(500):
        force = (10.0, 25.0, 40.0)[i % 3]
        h.add(0, u=0.5 - i * 0.001, v=0.01 * i, force=force)
    u, below, within, above = h.data(setpoint=25.0)
    assert len(u) <= 100 and np.all(np.diff(u) >= 0)
    # Each point is in exactly one series.
    present = np.stack([~np.isnan(s) for s in (below, within, above)])
    assert np.all(present.sum(axis=0) == 1)
    assert np.isclose(np.nanmax(np.concatenate([below, within, above])), 0.01 * 499)


def test_a_new_surface_starts_a_new_trace():
    h = TraceHistory()
    h.add(0, 0.0, 0.0, 25.0)
    h.add(0, 0.1, 0.0, 25.0)
    h.add(1, 0.2, 0.0, 25.0)
    assert len(h) == 1 and h.surface == 1 and h.data(25.0) is None


def test_manipulability_gauge_is_log_from_the_warning_to_full():
    assert manipulability_gauge(0.002, warn=0.004) == 0.0
    assert manipulability_gauge(0.1, warn=0.004) == pytest.approx(100.0)
    assert manipulability_gauge(0.02, warn=0.004) == pytest.approx(50.0, abs=0.1)  # √(0.004·0.1)
    assert math.isnan(manipulability_gauge(math.nan))
    assert margin_gauge(0.15, 0.3) == pytest.approx(50.0)
    assert (gauge_color(10.0), gauge_color(40.0), gauge_color(80.0)) == ("red", "yellow", "green")


def test_suggestion_arrow_starts_at_the_base_and_turns_with_its_yaw():
    state = SimpleNamespace(
        dexterity_magnitude=0.5,
        dexterity_direction=SimpleNamespace(x=1.0, y=0.0, z=0.0),
        joint_positions=[1.0, 2.0, math.pi / 2] + [0.0] * 6,
    )
    arrow = suggestion_arrow(state)
    assert arrow is not None
    start, end = arrow[0]
    assert np.allclose(start[:2], [1.0, 2.0])
    assert np.allclose(end - start, [0.0, 0.3, 0.0])  # base_link +x is odom +y; 0.6 m × 0.5
    state.dexterity_magnitude = 0.0
    assert suggestion_arrow(state) is None


@pytest.mark.parametrize("warn", [0.05, 0.1, 0.15, 0.5, 0.99])
def test_manipulability_gauge_stays_within_0_and_100_for_every_allowed_warning(warn):
    """``manipulability_warn`` may be anything in (0, 1): at or above MANIPULABILITY_FULL the log
    scale has no span, and the gauge must neither divide by zero nor go negative."""
    for m in (0.0, 0.5 * warn, warn, 0.09, 0.1, 0.11, 1.01 * warn, 0.5, 1.0):
        value = manipulability_gauge(m, warn=warn)
        assert 0.0 <= value <= 100.0, (m, warn, value)
    assert manipulability_gauge(0.5 * warn, warn=warn) == 0.0
    assert manipulability_gauge(1.01 * warn, warn=warn) > 0.0  # above the warning: not empty
