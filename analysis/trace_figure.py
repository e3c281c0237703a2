"""The trace figure: the tool's path on the surface coloured by force (Fig. 4 bottom)."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from analysis.plot_style import (
    DPI,
    MAX_POINTS,
    RunData,
    force_norm,
    peak_index,
    vec,
)
from analysis.run_log import trace_positions


def trace_figure(d: RunData) -> Figure:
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

    # The trajectory panel integrates the true tangential velocity: only with the truth.
    has_segments = bool(log.segments) and d.truth
    fig = Figure(figsize=(12 if has_segments else 7.5, 5.5), dpi=DPI)
    axes = fig.subplots(1, 2 if has_segments else 1, squeeze=False)[0]
    force = d.press[rows]
    norm = force_norm(force, d.setpoint[rows])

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
    keep = peak_index(force - norm.vcenter, MAX_POINTS)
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
    mark_segments(ax, d, rows, uv)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"along surface, e1 = {vec(vt[0])} [m]")
    ax.set_ylabel(f"along surface, e2 = {vec(vt[1])} [m]")
    ax.set_title(f"Contact points (world), principal axes; centre {vec(centre)} m")
    if ax.get_legend_handles_labels()[0]:  # segment markers, when the run had automatic mode
        ax.legend(loc="upper right")
    fig.colorbar(sc, ax=ax, label="force [N]", shrink=0.9)

    # Right: each automatic segment in the trajectory's own coordinates.
    if has_segments:
        trajectory_panel(axes[1], d, norm)
    return fig


def trajectory_panel(ax: Axes, d: RunData, norm: TwoSlopeNorm) -> None:
    """Each automatic segment's path in the trajectory's own 2-D coordinates, coloured by force."""

    t = d.t
    for i, seg in enumerate(d.log.segments):
        sel = (t >= seg.start) & (t <= seg.end)
        if not sel.any():
            continue
        xy = trace_positions(d.log, seg.start, seg.end) * 1e3
        force = d.press[sel]
        keep = peak_index(force - norm.vcenter, MAX_POINTS)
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
        segment_marker(ax, xy[0], start=True, labelled=i == 0)
        segment_marker(ax, xy[-1], start=False, labelled=i == 0)
        ax.annotate(
            f"{kind} #{i + 1}", xy[0], textcoords="offset points", xytext=(6, 6), fontsize=7
        )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("trajectory x [mm]")
    ax.set_ylabel("trajectory y [mm]")
    ax.set_title("Automatic segments in trajectory coordinates")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right")


def mark_segments(ax: Axes, d: RunData, rows: np.ndarray, uv: np.ndarray) -> None:
    """Marks where each automatic segment starts and ends (nearest in-contact row)."""
    t_rows = d.t[rows]
    for i, seg in enumerate(d.log.segments):
        for when, start in ((seg.start, True), (seg.end, False)):
            j = int(np.clip(np.searchsorted(t_rows, when), 0, len(rows) - 1))
            if j > 0 and abs(t_rows[j - 1] - when) < abs(t_rows[j] - when):
                j -= 1
            segment_marker(ax, uv[j], start=start, labelled=i == 0)


def segment_marker(ax: Axes, xy: np.ndarray, start: bool, labelled: bool) -> None:
    """The marker of an automatic segment's start (green triangle) or end (red square)."""
    marker, ms, colour, label = (
        ("^", 8, "tab:green", "auto start") if start else ("s", 7, "tab:red", "auto end")
    )
    ax.plot(
        xy[0],
        xy[1],
        marker=marker,
        ms=ms,
        color=colour,
        mec="black",
        ls="none",
        zorder=3,
        label=label if labelled else None,
    )


# --- helpers -----------------------------------------------------------------------------------
