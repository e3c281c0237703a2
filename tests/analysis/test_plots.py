"""The run plots: five valid, non-blank PNGs for a synthetic run, with and without contact."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from analysis.plot_style import minmax_index, peak_index
from analysis.plots import write_plots
from analysis.run_log import MODES, AutoSegment, RunLog
from controller.modes import Mode

NAMES = ("force.png", "base_velocity.png", "trace.png", "tilt.png", "tangential_speed.png")
DT = 0.002  # 500 Hz

# (fraction of the run where the mode starts, mode)
SCHEDULE = (
    (0.00, Mode.IDLE),
    (0.05, Mode.APPROACH),
    (0.15, Mode.TELEOP),
    (0.45, Mode.AUTO),
    (0.85, Mode.TELEOP),
    (0.90, Mode.RETRACT),
    (0.97, Mode.IDLE),
)


def synthetic_log(n: int = 5000, contact: bool = True, seed: int = 0) -> RunLog:
    """A plausible run: approach, teleoperation, a raster in automatic mode, retract.

    Args:
        n: rows (500 Hz).
        contact: False gives a run that approaches and retracts without ever touching.
        seed: noise seed.

    Returns:
        A filled ``RunLog`` with ``rows == n`` and one automatic segment (if ``contact``).
    """
    rng = np.random.default_rng(seed)
    log = RunLog(n=n)
    c = log.columns
    t = np.arange(n) * DT
    frac = np.arange(n) / n
    mode = np.zeros(n)
    for start, m in SCHEDULE:
        if not contact and m in (Mode.TELEOP, Mode.AUTO):
            m = Mode.APPROACH
        mode[frac >= start] = MODES.index(m)
    in_contact = np.isin(mode, [MODES.index(Mode.TELEOP), MODES.index(Mode.AUTO)])
    auto = mode == MODES.index(Mode.AUTO)

    setpoint = np.where(frac < 0.65, 10.0, 15.0)
    press = setpoint + 0.4 * rng.standard_normal(n) + 0.8 * np.sin(2 * np.pi * 1.3 * t)
    press[(frac > 0.55) & (frac < 0.552)] += 6.0  # a spike that must stay visible
    press = np.where(in_contact, press, 0.0)
    measured = press + 0.6 * rng.standard_normal(n)

    # Tool velocity in the surface: a slow wiggle in teleop, a raster (along x, stepping y) in auto.
    v = np.zeros((n, 2))
    teleop = in_contact & ~auto
    v[teleop, 0] = 0.02 * np.sin(2 * np.pi * 0.2 * t[teleop])
    v[teleop, 1] = 0.01 * np.cos(2 * np.pi * 0.3 * t[teleop])
    phase = np.floor(t / 1.0)
    v[auto, 0] = np.where(phase[auto] % 2 == 0, 0.03, -0.03)
    v[auto, 1] = np.where((t[auto] % 1.0) > 0.9, 0.02, 0.0)
    v_true = v + 0.001 * rng.standard_normal((n, 2))
    v_true[~in_contact] = 0.0
    xy = np.cumsum(v_true * DT, axis=0)

    # A plane tilted 20° about the world x axis: contact points lie on it.
    tilt = np.radians(20.0)
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.array([0.0, np.cos(tilt), np.sin(tilt)])
    origin = np.array([0.8, 0.0, 0.5])
    c["contact_point"][:] = origin + xy[:, :1] * e1 + xy[:, 1:] * e2
    c["contact_point"][~in_contact, 2] += 0.05 * (1 - np.abs(np.sin(np.pi * frac[~in_contact])))
    c["surface_normal"][:] = np.cross(e1, e2)

    c["t"][:] = t
    c["mode"][:] = mode
    c["setpoint"][:] = setpoint
    c["press_true"][:] = press
    c["press_measured"][:] = measured
    c["in_contact_true"][:] = in_contact
    c["tilt_true"][:] = np.radians(2.0 + 1.5 * np.sin(2 * np.pi * 0.1 * t))
    c["tilt_estimate"][:] = np.abs(c["tilt_true"] + np.radians(0.5) * rng.standard_normal(n))
    c["tangential_velocity_true"][:] = v_true
    c["tangential_speed_true"][:] = np.linalg.norm(v_true, axis=1)
    c["tool_velocity_cmd"][:] = np.where(in_contact[:, None], v, 0.0)
    op = np.zeros((n, 3))
    op[:, 0] = np.where((frac > 0.2) & (frac < 0.4), 0.15, 0.0)
    op[:, 1] = np.where((frac > 0.3) & (frac < 0.35), -0.1, 0.0)
    c["base_operator"][:] = op
    shaped = op.copy()
    for k in range(2):  # first-order shaping, then a lagging true velocity
        for i in range(1, n):
            shaped[i, k] = shaped[i - 1, k] + 0.01 * (op[i, k] - shaped[i - 1, k])
    c["base_command"][:] = shaped
    c["base_true"][:] = shaped + 0.003 * rng.standard_normal((n, 3))
    log.rows = n
    if contact:
        times = t[auto]
        log.segments.append(
            AutoSegment(float(times[0]), float(times[-1]), {"kind": "raster", "width": 0.1})
        )
    log.events.append((float(t[n // 10]), "approach"))
    return log


def assert_valid_pngs(paths: list[Path], out: Path) -> None:
    assert [p.name for p in paths] == list(NAMES)
    for name in NAMES:
        path = out / name
        assert path.is_file(), name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        image = imread(path)
        assert image.ndim == 3 and image.shape[0] > 300 and image.shape[1] > 500, name
        flat = image[..., :3].reshape(-1, 3)
        assert np.ptp(flat, axis=0).max() > 0.5, f"{name} is (nearly) a single colour"


def test_writes_five_pngs(tmp_path: Path) -> None:
    log = synthetic_log(5000)
    paths = write_plots(log, tmp_path / "run", title="synthetic raster")
    assert_valid_pngs(paths, tmp_path / "run")


def test_no_contact_still_writes_all(tmp_path: Path) -> None:
    log = synthetic_log(5000, contact=False)
    assert not log["in_contact_true"].any()
    paths = write_plots(log, tmp_path)
    assert_valid_pngs(paths, tmp_path)


def test_empty_log_still_writes_all(tmp_path: Path) -> None:
    paths = write_plots(RunLog(n=10), tmp_path)
    assert_valid_pngs(paths, tmp_path)


def test_minmax_decimation_keeps_peaks_and_gaps() -> None:
    y = np.zeros(60_000)
    y[12_345] = 9.0
    y[40_000] = -7.0
    y[20_000:30_000] = np.nan
    idx = minmax_index(y, 4000)
    assert idx.size <= 4000
    assert np.all(np.diff(idx) >= 0)
    kept = y[idx]
    assert np.nanmax(kept) == 9.0 and np.nanmin(kept) == -7.0
    assert np.isnan(kept).any()  # a gap longer than a bucket still breaks the line


@pytest.mark.parametrize("n", [0, 1, 10, 4000, 4001, 60_000])
def test_decimation_sizes(n: int) -> None:
    y = np.arange(n, dtype=float)
    for idx in (minmax_index(y, 4000), peak_index(y, 4000)):
        assert idx.size <= 4000
        assert n == 0 or (idx.min() >= 0 and idx.max() <= n - 1)
