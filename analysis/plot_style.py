"""Drawing helpers shared by the run plots: decimation that keeps peaks, mode shading,
legends, and the per-run data the figures read."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.colors import TwoSlopeNorm
from matplotlib.patches import Patch

from analysis.run_log import MODES, RunLog
from controller.modes import Mode

DPI = 150
MAX_POINTS = 4000  # per drawn series
FORCE_BAND = 1.5  # ± guide lines on the force error [N]

RC: dict[Any, Any] = {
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


class RunData:
    """The columns the figures share, read once from the log."""

    def __init__(self, log: RunLog) -> None:
        self.log = log
        self.t = np.asarray(log["t"], dtype=float)
        self.mode = np.asarray(log["mode"]).astype(np.int64)
        self.setpoint = np.asarray(log["setpoint"], dtype=float)
        # Without the simulator's truth (a robot's recording) the figures draw what was
        # measured: the measured force, and contact as the controller saw it.
        self.truth = log.has_truth
        if self.truth:
            self.contact = np.asarray(log["in_contact_true"]) > 0.5
            self.press = np.asarray(log["press_true"], dtype=float)
        else:
            self.contact = log.measured_contact()
            self.press = np.asarray(log["press_measured"], dtype=float)

    @property
    def empty(self) -> bool:
        return self.t.size == 0

    def in_contact(self, values: np.ndarray) -> np.ndarray:
        """``values`` where the pad truly touches the surface, NaN elsewhere (lines break)."""
        return np.where(self.contact, values, np.nan)


# --- figures -----------------------------------------------------------------------------------


def line(ax: Axes, t: np.ndarray, y: np.ndarray, decimate: bool = True, **style: Any) -> None:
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
    idx = None if decimate else change_index(y)
    if idx is None or idx.size > MAX_POINTS:
        idx = minmax_index(y, MAX_POINTS)
    ax.plot(t[idx], y[idx], **style)


def minmax_index(y: np.ndarray, max_points: int) -> np.ndarray:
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


def change_index(y: np.ndarray) -> np.ndarray:
    """Indices where a piecewise-constant series changes (plus both ends), for step signals."""
    n = y.size
    if n <= 2:
        return np.arange(n)
    change = np.flatnonzero(np.diff(y) != 0)
    return np.unique(np.concatenate([[0], change, change + 1, [n - 1]]))


def peak_index(deviation: np.ndarray, max_points: int) -> np.ndarray:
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


def mode_spans(d: RunData) -> Iterator[tuple[Mode, float, float]]:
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


def shade_modes(ax: Axes, d: RunData) -> list[Mode]:
    """Shades the background of ``ax`` by mode; returns the shaded modes present, in order."""
    rects: dict[Mode, list[list[tuple[float, float]]]] = {}
    for mode, t0, t1 in mode_spans(d):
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


def legend(ax: Axes, modes: Sequence[Mode], order: Sequence[str] = ()) -> None:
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


def force_norm(force: np.ndarray, setpoint: np.ndarray) -> TwoSlopeNorm:
    """A diverging norm centred on the median setpoint, spanning at least ±``FORCE_BAND``."""
    centre = float(np.median(setpoint)) if setpoint.size else 0.0
    lo = float(np.nanmin(force)) if force.size else centre
    hi = float(np.nanmax(force)) if force.size else centre
    return TwoSlopeNorm(
        vcenter=centre, vmin=min(lo, centre - FORCE_BAND), vmax=max(hi, centre + FORCE_BAND)
    )


def vec(v: np.ndarray) -> str:
    """``(+0.12, -0.50, +0.86)``."""
    return "(" + ", ".join(f"{x:+.2f}" for x in v) + ")"


def no_data_note(ax: Axes, d: RunData, contact_only: bool = False) -> None:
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
