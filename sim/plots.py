"""Plots of a headless run: force, base velocity, tool trace, tilt and tangential speed.

The figures mirror Fig. 4 of Suárez Zapico et al. (ICRA 2024): the pressing force against its
setpoint (top), the base velocity as commanded by the operator, as shaped and as achieved
(middle), and the tool's path on the surface coloured by force (bottom). Two more show the tool
tilt and its tangential speed.

Drawing uses matplotlib's Agg canvas directly (``Figure`` + ``FigureCanvasAgg``), so no pyplot
state is touched and nothing needs a display. Long runs are decimated before drawing: every line
keeps each bucket's minimum and maximum, so force peaks stay visible at any run length.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from controller.modes import Mode
from sim.run_log import MODES, RunLog

DPI = 150
MAX_POINTS = 4000  # per drawn series
FORCE_BAND = 1.5  # ± guide lines on the force error [N]

_RC: dict[Any, Any] = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "path.simplify": True,
    "agg.path.chunksize": 10000,
}

# Background shading per mode; idle is left blank.
MODE_COLOURS: dict[Mode, str] = {
    Mode.TELEOP: "#cfe2f7",
    Mode.AUTO: "#d5f0c6",
    Mode.APPROACH: "#dcdcdc",
    Mode.RETRACT: "#bfbfbf",
    Mode.HOLD: "#fbe7b5",
    Mode.STOPPED: "#f5c4c4",
}


def write_plots(log: RunLog, out: Path, title: str = "") -> list[Path]:
    """Writes the run's figures as PNG files into ``out``.

    Args:
        log: the recorded run (only its first ``log.rows`` rows are used).
        out: directory to write into; created if missing.
        title: run name shown above every figure (e.g. the scenario name).

    Returns:
        The written files, in order: ``force.png``, ``base_velocity.png``, ``trace.png``,
        ``tilt.png``, ``tangential_speed.png``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = _Data(log)
    writers = (
        ("force.png", _force_figure),
        ("base_velocity.png", _base_velocity_figure),
        ("trace.png", _trace_figure),
        ("tilt.png", _tilt_figure),
        ("tangential_speed.png", _tangential_speed_figure),
    )
    paths = []
    with mpl.rc_context(_RC):
        for name, make in writers:
            fig = make(data)
            if title:
                fig.suptitle(title, fontsize=11, fontweight="bold")
            fig.tight_layout()
            path = out / name
            FigureCanvasAgg(fig).print_png(path)
            paths.append(path)
    return paths


class _Data:
    """The columns the figures share, read once from the log."""

    def __init__(self, log: RunLog) -> None:
        self.log = log
        self.t = np.asarray(log["t"], dtype=float)
        self.mode = np.asarray(log["mode"]).astype(np.int64)
        self.contact = np.asarray(log["in_contact_true"]) > 0.5
        self.setpoint = np.asarray(log["setpoint"], dtype=float)
        self.press = np.asarray(log["press_true"], dtype=float)

    @property
    def empty(self) -> bool:
        return self.t.size == 0

    def in_contact(self, values: np.ndarray) -> np.ndarray:
        """``values`` where the pad truly touches the surface, NaN elsewhere (lines break)."""
        return np.where(self.contact, values, np.nan)


# --- figures -----------------------------------------------------------------------------------


def _force_figure(d: _Data) -> Figure:
    fig = Figure(figsize=(10, 5.5), dpi=DPI)
    ax, err = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": (3, 1)})
    modes = _shade_modes(ax, d)
    _shade_modes(err, d)
    log = d.log
    _line(ax, d.t, log["press_measured"], lw=0.6, alpha=0.45, color="tab:orange", label="measured")
    _line(ax, d.t, d.press, lw=1.2, color="tab:blue", label="true")
    _line(ax, d.t, d.setpoint, lw=1.2, ls="--", color="black", label="setpoint", decimate=False)
    ax.set_title("Pressing force")
    ax.set_ylabel("force [N]")
    _legend(ax, modes)

    _line(
        err,
        d.t,
        d.in_contact(d.press - d.setpoint),
        lw=0.8,
        color="tab:blue",
        label="true − setpoint",
    )
    err.axhline(0.0, color="black", lw=0.6)
    for sign in (1, -1):
        err.axhline(
            sign * FORCE_BAND,
            color="tab:red",
            lw=0.8,
            ls=":",
            label=f"±{FORCE_BAND:g} N" if sign > 0 else None,
        )
    err.set_ylabel("error [N]")
    err.set_xlabel("time [s]")
    err.set_title("Force error (in contact)", fontsize=9)
    err.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    _no_data_note(ax, d)
    if not d.empty:
        _no_data_note(err, d, contact_only=True)
    return fig


def _base_velocity_figure(d: _Data) -> Figure:
    fig = Figure(figsize=(10, 5.5), dpi=DPI)
    axes = fig.subplots(2, 1, sharex=True)
    log = d.log
    operator, command, true = log["base_operator"], log["base_command"], log["base_true"]
    for k, (ax, axis) in enumerate(zip(axes, ("x_b", "y_b"), strict=True)):
        modes = _shade_modes(ax, d)
        _line(ax, d.t, true[:, k], lw=0.8, alpha=0.7, color="tab:blue", label="true", zorder=2)
        _line(
            ax,
            d.t,
            command[:, k],
            lw=1.3,
            color="tab:orange",
            label="shaped command (sent)",
            zorder=3,
        )
        _line(
            ax,
            d.t,
            operator[:, k],
            lw=1.1,
            ls="--",
            color="black",
            label="operator command",
            zorder=4,
        )
        ax.set_ylabel(f"{axis} [m/s]")
        ax.set_title(f"Base velocity along {axis}")
        if k == 0:
            _legend(ax, modes, order=("operator command", "shaped command (sent)", "true"))
    axes[-1].set_xlabel("time [s]")
    _no_data_note(axes[0], d)
    return fig


def _tilt_figure(d: _Data) -> Figure:
    fig = Figure(figsize=(10, 3.8), dpi=DPI)
    ax = fig.subplots()
    modes = _shade_modes(ax, d)
    log = d.log
    estimate = d.in_contact(np.degrees(log["tilt_estimate"]))
    true = d.in_contact(np.degrees(log["tilt_true"]))
    _line(ax, d.t, estimate, lw=0.7, alpha=0.6, color="tab:orange", label="estimated", zorder=2)
    _line(ax, d.t, true, lw=1.3, color="tab:blue", label="true", zorder=3)
    ax.set_title("Tool tilt from the surface normal (in contact)")
    ax.set_ylabel("tilt [deg]")
    ax.set_xlabel("time [s]")
    _legend(ax, modes, order=("true", "estimated"))
    _no_data_note(ax, d, contact_only=True)
    return fig


def _tangential_speed_figure(d: _Data) -> Figure:
    fig = Figure(figsize=(10, 3.8), dpi=DPI)
    ax = fig.subplots()
    modes = _shade_modes(ax, d)
    log = d.log
    commanded = d.in_contact(np.linalg.norm(log["tool_velocity_cmd"], axis=1) * 1e3)
    true = d.in_contact(log["tangential_speed_true"] * 1e3)
    _line(ax, d.t, true, lw=0.8, alpha=0.8, color="tab:blue", label="true", zorder=2)
    _line(ax, d.t, commanded, lw=1.2, ls="--", color="black", label="commanded", zorder=3)
    ax.set_title("Tangential speed of the pad on the surface (in contact)")
    ax.set_ylabel("speed [mm/s]")
    ax.set_xlabel("time [s]")
    _legend(ax, modes, order=("commanded", "true"))
    _no_data_note(ax, d, contact_only=True)
    return fig


def _trace_figure(d: _Data) -> Figure:
    """In-contact contact points on their principal plane (and auto segments), by force."""
    log = d.log
    rows = np.flatnonzero(d.contact)
    if rows.size < 2:
        fig = Figure(figsize=(7, 4), dpi=DPI)
        ax = fig.subplots()
        ax.set_axis_off()
        ax.set_title("Tool trace on the surface")
        ax.text(
            0.5,
            0.5,
            "no contact with the surface in this run",
            ha="center",
            va="center",
            transform=ax.transAxes,
            fontsize=12,
            color="tab:red",
        )
        return fig

    has_segments = bool(log.segments)
    fig = Figure(figsize=(12 if has_segments else 7.5, 5.5), dpi=DPI)
    axes = fig.subplots(1, 2 if has_segments else 1, squeeze=False)[0]
    force = d.press[rows]
    norm = _force_norm(force, d.setpoint[rows])

    # Left: the in-contact contact points, in the plane of their two principal axes.
    ax = axes[0]
    points = np.asarray(log["contact_point"], dtype=float)[rows]
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)  # >= 2 rows: >= 2 points
    vt = vt[:2].copy()
    for axis in vt:  # sign: largest component positive, so the labels are stable
        if axis[np.abs(axis).argmax()] < 0:
            axis *= -1.0
    uv = (points - centre) @ vt.T
    keep = _peak_index(force - norm.vcenter, MAX_POINTS)
    ax.plot(uv[keep, 0], uv[keep, 1], color="0.75", lw=0.5, zorder=1)
    sc = ax.scatter(
        uv[keep, 0],
        uv[keep, 1],
        c=force[keep],
        cmap="RdBu_r",
        norm=norm,
        s=4,
        linewidths=0,
        zorder=2,
    )
    _mark_segments(ax, d, rows, uv)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"along surface, e1 = {_vec(vt[0])} [m]")
    ax.set_ylabel(f"along surface, e2 = {_vec(vt[1])} [m]")
    ax.set_title(f"Contact points (world), principal axes; centre {_vec(centre)} m")
    if ax.get_legend_handles_labels()[0]:  # segment markers, when the run had automatic mode
        ax.legend(loc="upper right")
    fig.colorbar(sc, ax=ax, label="force [N]", shrink=0.9)

    # Right: each automatic segment in the trajectory's own coordinates.
    if has_segments:
        _trajectory_panel(axes[1], d, norm)
    return fig


def _trajectory_panel(ax: Axes, d: _Data, norm: TwoSlopeNorm) -> None:
    """Each automatic segment's path in the trajectory's own 2-D coordinates, coloured by force."""
    from sim.headless import trace_positions

    t = d.t
    for i, seg in enumerate(d.log.segments):
        sel = (t >= seg.start) & (t <= seg.end)
        if not sel.any():
            continue
        xy = trace_positions(d.log, seg.start, seg.end) * 1e3
        force = d.press[sel]
        keep = _peak_index(force - norm.vcenter, MAX_POINTS)
        ax.plot(xy[keep, 0], xy[keep, 1], color="0.75", lw=0.5, zorder=1)
        ax.scatter(
            xy[keep, 0],
            xy[keep, 1],
            c=force[keep],
            cmap="RdBu_r",
            norm=norm,
            s=4,
            linewidths=0,
            zorder=2,
        )
        kind = seg.trajectory.get("kind", "auto")
        ax.plot(
            *xy[0],
            marker="^",
            ms=8,
            color="tab:green",
            mec="black",
            ls="none",
            zorder=3,
            label="auto start" if i == 0 else None,
        )
        ax.plot(
            *xy[-1],
            marker="s",
            ms=7,
            color="tab:red",
            mec="black",
            ls="none",
            zorder=3,
            label="auto end" if i == 0 else None,
        )
        ax.annotate(
            f"{kind} #{i + 1}", xy[0], textcoords="offset points", xytext=(6, 6), fontsize=7
        )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("trajectory x [mm]")
    ax.set_ylabel("trajectory y [mm]")
    ax.set_title("Automatic segments in trajectory coordinates")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right")


def _mark_segments(ax: Axes, d: _Data, rows: np.ndarray, uv: np.ndarray) -> None:
    """Marks where each automatic segment starts and ends (nearest in-contact row)."""
    t_rows = d.t[rows]
    for i, seg in enumerate(d.log.segments):
        for when, marker, colour, label, ms in (
            (seg.start, "^", "tab:green", "auto start", 8),
            (seg.end, "s", "tab:red", "auto end", 7),
        ):
            j = int(np.clip(np.searchsorted(t_rows, when), 0, len(rows) - 1))
            if j > 0 and abs(t_rows[j - 1] - when) < abs(t_rows[j] - when):
                j -= 1
            ax.plot(
                uv[j, 0],
                uv[j, 1],
                marker=marker,
                ms=ms,
                color=colour,
                mec="black",
                ls="none",
                zorder=3,
                label=label if i == 0 else None,
            )


# --- helpers -----------------------------------------------------------------------------------


def _line(ax: Axes, t: np.ndarray, y: np.ndarray, decimate: bool = True, **style: Any) -> None:
    """Plots ``y(t)``, thinned to at most ``MAX_POINTS`` points.

    Args:
        ax: axes to draw into.
        t: times [s].
        y: values, same length; NaN breaks the line.
        decimate: True keeps each bucket's min and max; False keeps only the points where a
            piecewise-constant series (a setpoint) changes, falling back to min/max if too many.
        **style: passed to ``Axes.plot``.
    """
    y = np.asarray(y, dtype=float)
    idx = None if decimate else _change_index(y)
    if idx is None or idx.size > MAX_POINTS:
        idx = _minmax_index(y, MAX_POINTS)
    ax.plot(t[idx], y[idx], **style)


def _minmax_index(y: np.ndarray, max_points: int) -> np.ndarray:
    """Indices keeping each bucket's min and max, in time order; all-NaN buckets stay NaN."""
    n = y.size
    if n <= max_points:
        return np.arange(n)
    k = -(-n // (max_points // 2))  # rows per bucket
    buckets = -(-n // k)
    flat = np.full(buckets * k, np.nan)
    flat[:n] = y
    grid = flat.reshape(buckets, k)
    nan = np.isnan(grid)
    lo = np.where(nan, np.inf, grid).argmin(axis=1)
    hi = np.where(nan, -np.inf, grid).argmax(axis=1)
    base = np.arange(buckets) * k
    pair = np.stack([np.minimum(lo, hi), np.maximum(lo, hi)], axis=1) + base[:, None]
    return np.minimum(pair.ravel(), n - 1)


def _change_index(y: np.ndarray) -> np.ndarray:
    """Indices where a piecewise-constant series changes (plus both ends), for step signals."""
    n = y.size
    if n <= 2:
        return np.arange(n)
    change = np.flatnonzero(np.diff(y) != 0)
    return np.unique(np.concatenate([[0], change, change + 1, [n - 1]]))


def _peak_index(deviation: np.ndarray, max_points: int) -> np.ndarray:
    """One index per bucket, the one deviating most: keeps force extremes when thinning."""
    n = deviation.size
    if n <= max_points:
        return np.arange(n)
    k = -(-n // max_points)
    buckets = -(-n // k)
    padded = np.zeros(buckets * k)
    padded[:n] = np.abs(np.nan_to_num(deviation))
    idx = padded.reshape(buckets, k).argmax(axis=1) + np.arange(buckets) * k
    return np.minimum(idx, n - 1)


def _mode_spans(d: _Data) -> Iterator[tuple[Mode, float, float]]:
    """(mode, start, end) for each run of equal mode; a span ends where the next begins."""
    n = d.t.size
    if n == 0:
        return
    change = np.flatnonzero(np.diff(d.mode)) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [n]])
    dt = float(np.median(np.diff(d.t))) if n > 1 else 0.0
    for a, b in zip(starts, ends, strict=True):
        code = int(d.mode[a])
        if not 0 <= code < len(MODES):
            continue
        t1 = d.t[b] if b < n else d.t[-1] + dt
        yield MODES[code], float(d.t[a]), float(t1)


def _shade_modes(ax: Axes, d: _Data) -> list[Mode]:
    """Shades the background of ``ax`` by mode; returns the shaded modes present, in order."""
    rects: dict[Mode, list[list[tuple[float, float]]]] = {}
    for mode, t0, t1 in _mode_spans(d):
        if mode in MODE_COLOURS:
            rects.setdefault(mode, []).append([(t0, 0.0), (t0, 1.0), (t1, 1.0), (t1, 0.0)])
    present = [m for m in MODES if m in rects]
    for mode in present:
        ax.add_collection(
            PolyCollection(
                rects[mode],
                facecolors=MODE_COLOURS[mode],
                edgecolors="none",
                transform=ax.get_xaxis_transform(),
                zorder=0,
            ),
            autolim=False,
        )
    if d.t.size:
        ax.set_xlim(float(d.t[0]), float(d.t[-1]) if d.t.size > 1 else float(d.t[0]) + 1.0)
    return present


def _legend(ax: Axes, modes: Sequence[Mode], order: Sequence[str] = ()) -> None:
    """One legend right of the axes: the lines, then a patch per shaded mode.

    Args:
        ax: axes whose labelled lines to list.
        modes: shaded modes to add a patch for.
        order: labels to list first, in this order (the rest follow as drawn).
    """
    handles, labels = ax.get_legend_handles_labels()
    rank = {label: i for i, label in enumerate(order)}
    pairs = sorted(zip(handles, labels, strict=True), key=lambda p: rank.get(p[1], len(rank)))
    handles, labels = [h for h, _ in pairs], [lab for _, lab in pairs]
    for mode in modes:
        handles.append(Patch(facecolor=MODE_COLOURS[mode], edgecolor="0.6", lw=0.5))
        labels.append(f"mode: {mode.value}")
    if handles:
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)


def _force_norm(force: np.ndarray, setpoint: np.ndarray) -> TwoSlopeNorm:
    """A diverging norm centred on the median setpoint, spanning at least ±``FORCE_BAND``."""
    centre = float(np.median(setpoint)) if setpoint.size else 0.0
    lo = float(np.nanmin(force)) if force.size else centre
    hi = float(np.nanmax(force)) if force.size else centre
    return TwoSlopeNorm(
        vcenter=centre, vmin=min(lo, centre - FORCE_BAND), vmax=max(hi, centre + FORCE_BAND)
    )


def _vec(v: np.ndarray) -> str:
    """``(+0.12, -0.50, +0.86)``."""
    return "(" + ", ".join(f"{x:+.2f}" for x in v) + ")"


def _no_data_note(ax: Axes, d: _Data, contact_only: bool = False) -> None:
    """Says so on ``ax`` when there is nothing to draw (no rows, or no contact rows)."""
    if d.empty:
        text = "no recorded rows"
    elif contact_only and not d.contact.any():
        text = "no contact with the surface in this run"
    else:
        return
    ax.text(
        0.5,
        0.5,
        text,
        ha="center",
        va="center",
        transform=ax.transAxes,
        fontsize=12,
        color="tab:red",
    )
