"""The trace plot sends its data only when the trace changed, and the coverage view counts the
state in hand again after a reset (a real viser server, no browser)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import viser

from console import surface_coords
from console.coverage_view import CoverageView
from console.surfaces import parse_scenario
from console.trace_view import TracePlot
from transport.wire.session import free_tcp_endpoint

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def server() -> Iterator[viser.ViserServer]:
    s = viser.ViserServer(host="127.0.0.1", port=int(free_tcp_endpoint().rsplit(":", 1)[1]))
    yield s
    s.stop()


@pytest.fixture(scope="module")
def pipe() -> Any:
    shapes, _ = parse_scenario((ROOT / "scenarios" / "pipe_brushing.toml").read_text())
    return shapes[0]


def _state(pipe: Any, tick: int, axial: float, force: float = 25.0) -> Any:
    """A ControllerState in contact at ``axial`` on the pipe, stamped 10 s + 1 ms per tick."""
    p = surface_coords.point(pipe, np.array([axial]), np.array([0.0]))[0]
    return SimpleNamespace(
        tick=tick,
        header=SimpleNamespace(stamp=SimpleNamespace(sec=10, nanosec=tick * 1_000_000)),
        contact_pose=SimpleNamespace(position=SimpleNamespace(x=p[0], y=p[1], z=p[2])),
        tool_twist=SimpleNamespace(linear=SimpleNamespace(x=0.05, y=0.0, z=0.0)),
        press_force=force,
        force_setpoint=25.0,
        mode="teleop",
    )


def test_an_unchanged_trace_is_not_sent_again(server: viser.ViserServer, pipe: Any) -> None:
    plot = TracePlot(server)
    plot.set_surfaces([pipe])
    plot.add(_state(pipe, 1, 0.0))
    plot.add(_state(pipe, 2, 0.01))
    plot.redraw()
    assert plot.redraws == 1
    for _ in range(5):
        plot.add(_state(pipe, 2, 0.01))  # the same state again: nothing new
        plot.redraw()
    assert plot.redraws == 1
    plot.add(_state(pipe, 3, 0.02))
    plot.redraw()
    plot.redraw()
    assert plot.redraws == 2
    plot.clear()  # a seek: the next trace is drawn even if it is the same samples again
    plot.add(_state(pipe, 2, 0.01))
    plot.add(_state(pipe, 3, 0.02))
    plot.redraw()
    assert plot.redraws == 3


def test_the_state_in_hand_counts_again_after_a_coverage_reset(
    server: viser.ViserServer, pipe: Any
) -> None:
    view = CoverageView(server)
    view.set_surfaces([pipe])
    first, second = _state(pipe, 100, 0.0), _state(pipe, 200, 0.05)  # 0.1 s apart
    view.observe(first)
    view.reset()  # forget_samples after a seek: the state in hand is drawn again
    view.observe(first)
    view.observe(second)
    total = view.map.uniformity().total_work
    assert total == pytest.approx(25.0 * 0.05 * 0.1)  # F·v·dt from the first to the second
