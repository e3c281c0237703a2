"""Console plots and status-flag hysteresis, without a browser: synthetic flag sequences and
synthetic ControllerState-like objects."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from console.flags import FlagHysteresis
from console.plot import MAX_POINTS, WINDOW, ConsolePlots, History

DT = 0.01  # synthetic sample period [s] (100 Hz)


def _run(flags_at, t_end: float, filt: FlagHysteresis) -> dict[float, list[str]]:
    """Feeds ``flags_at(t)`` every DT up to ``t_end``; returns the shown flags per time."""
    out = {}
    for k in range(round(t_end / DT) + 1):
        t = round(k * DT, 6)
        out[t] = filt.update(flags_at(t), t)
    return out


# --- hysteresis ---------------------------------------------------------------------------------


def test_hysteresis_on_hold_off():
    # set from 0 to 1.0, a 0.3 s gap, set again 1.3-2.0, then clear.
    def flags_at(t):
        return ["base_scaled"] if t < 1.0 or 1.3 <= t < 2.0 else []

    shown = _run(flags_at, 3.0, FlagHysteresis(on_after=0.1, off_after=0.5))
    on = [t for t, s in shown.items() if "base_scaled" in s]
    assert min(on) == pytest.approx(0.1)  # on after 0.1 s set
    assert shown[0.09] == []
    assert all(shown[t] == ["base_scaled"] for t in shown if 0.1 <= t < 2.5)  # held through gap
    assert shown[2.49] == ["base_scaled"]  # clear for 0.49 s: still shown
    assert max(on) == pytest.approx(2.49)  # off once clear for 0.5 s (at 2.5)
    assert all(shown[t] == [] for t in shown if t >= 2.5)


def test_hysteresis_short_blips_never_show():
    # 0.05 s set every 0.2 s: never set for 0.1 s in a row.
    def flags_at(t):
        return ["near_singularity"] if (t % 0.2) < 0.05 - 1e-9 else []

    shown = _run(flags_at, 2.0, FlagHysteresis())
    assert all(s == [] for s in shown.values())


def test_hysteresis_flags_are_independent_and_ordered():
    filt = FlagHysteresis(on_after=0.1, off_after=0.5)

    def flags_at(t):
        flags = []
        if t < 0.6:
            flags.append("stale_input")
        if t >= 0.2:
            flags.append("contact_lost")
        return flags

    shown = _run(flags_at, 1.5, filt)
    assert shown[0.15] == ["stale_input"]
    assert shown[0.35] == ["stale_input", "contact_lost"]
    assert shown[1.05] == ["stale_input", "contact_lost"]  # stale_input clear 0.45 s
    assert shown[1.1] == ["contact_lost"]  # clear 0.5 s: off
    assert filt.shown == ["contact_lost"]
    filt.reset()
    assert filt.shown == []


def test_hysteresis_rejects_negative_times():
    with pytest.raises(ValueError):
        FlagHysteresis(on_after=-0.1)


# --- plot buffers -------------------------------------------------------------------------------


class _Handle:
    """Counts the ``data`` assignments after the initial one (each is a message to browsers)."""

    def __init__(self, data):
        self.sends = -1
        self.data = data

    def __setattr__(self, name, value):
        if name == "data":
            object.__setattr__(self, "sends", self.sends + 1)
        object.__setattr__(self, name, value)


class _FakeServer:
    """Just enough of a ViserServer: ``gui.add_uplot`` returns a handle recording ``data``."""

    def __init__(self):
        self.handles: list[_Handle] = []
        self.kwargs: list[dict] = []
        self.gui = SimpleNamespace(add_uplot=self._add_uplot)

    def _add_uplot(self, data, series, **kwargs):
        assert len(data) == len(series)
        handle = _Handle(data)
        self.handles.append(handle)
        self.kwargs.append({"series": series, **kwargs})
        return handle


def _twist(x, y):
    return SimpleNamespace(linear=SimpleNamespace(x=x, y=y, z=0.0))


def _state(tick: int, t: float):
    sec = math.floor(t)
    return SimpleNamespace(
        tick=tick,
        header=SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=round((t - sec) * 1e9))),
        press_force=10.0 + t,
        force_setpoint=10.0,
        operator_base_command=_twist(0.1 * math.sin(t), 0.05),
        base_command=_twist(0.08 * math.sin(t), 0.04),
        tilt_estimate=math.radians(t),  # tilt [deg] == t
        flags=[],
    )


def test_history_window_and_downsampling():
    h = History(2)
    assert h.data() is None
    for k in range(6001):  # 60 s at 100 Hz
        t = k * DT
        h.add(t, (t, -t))
    t_rel, a, b = h.data()
    assert len(t_rel) <= MAX_POINTS and len(a) == len(b) == len(t_rel)
    assert len(t_rel) >= MAX_POINTS // 2  # not over-decimated
    assert t_rel[-1] == 0.0 and a[-1] == pytest.approx(60.0)  # newest sample kept
    assert -WINDOW <= t_rel[0] < -WINDOW + 0.1  # last 10 s, all of it
    assert np.all(np.diff(t_rel) > 0)
    np.testing.assert_allclose(a, 60.0 + t_rel)
    np.testing.assert_allclose(b, -a)


@pytest.mark.parametrize("n", [2, 249, 250, 251, 499, 500, 1001])
def test_history_max_points_for_any_length(n):
    h = History(1, window=1e9)
    for k in range(n):
        h.add(float(k), (float(k),))
    t, v = h.data()
    assert len(t) <= MAX_POINTS and v[-1] == n - 1
    if n <= MAX_POINTS:
        assert len(t) == n


def test_history_restart_clears():
    h = History(1)
    for k in range(100):
        h.add(100.0 + k * DT, (1.0,))
    h.add(0.5, (2.0,))  # controller restarted: its monotonic clock went back
    assert len(h) == 1


def test_console_plots_from_states():
    server = _FakeServer()
    plots = ConsolePlots(server)
    assert len(server.handles) == 3
    titles = [kw["title"] for kw in server.kwargs]
    assert titles == ["Pressing force", "Base velocity", "Tilt estimate"]
    plots.redraw()  # no samples yet: nothing sent
    assert all(h.sends == 0 for h in server.handles)

    for k in range(3001):  # 30 s at 100 Hz
        state = _state(k, 5.0 + k * DT)
        plots.add(state)
        plots.add(state)  # the same tick again (loop faster than the state): ignored
    plots.redraw()
    assert all(h.sends == 1 for h in server.handles)
    force, base, tilt = (h.data for h in server.handles)
    assert [len(d) for d in (force, base, tilt)] == [3, 5, 2]  # t + 2, t + 4, t + 1 series
    for data in (force, base, tilt):
        t = data[0]
        assert len(t) <= MAX_POINTS and all(len(s) == len(t) for s in data)
        assert t[-1] == 0.0 and t[0] >= -WINDOW - 1e-9 and t[0] < -WINDOW + 0.1
    t_abs = 35.0 + force[0]
    np.testing.assert_allclose(force[1], 10.0 + t_abs, atol=1e-6)
    np.testing.assert_allclose(force[2], 10.0)
    np.testing.assert_allclose(base[1], 0.1 * np.sin(t_abs), atol=1e-6)
    np.testing.assert_allclose(base[2], 0.05)
    np.testing.assert_allclose(base[3], 0.08 * np.sin(t_abs), atol=1e-6)
    np.testing.assert_allclose(base[4], 0.04)
    np.testing.assert_allclose(tilt[1], t_abs, atol=1e-6)  # degrees
    assert len(plots.force.history) == round(WINDOW / DT) + 1
