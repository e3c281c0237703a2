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

from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from analysis.files import write_whole
from analysis.plot_style import (
    DPI,
    FORCE_BAND,
    RC,
    RunData,
    legend,
    line,
    no_data_note,
    shade_modes,
)
from analysis.run_log import RunLog
from analysis.trace_figure import trace_figure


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
    data = RunData(log)
    writers = (
        ("force.png", _force_figure),
        ("base_velocity.png", _base_velocity_figure),
        ("trace.png", trace_figure),
        ("tilt.png", _tilt_figure),
        ("tangential_speed.png", _tangential_speed_figure),
    )
    paths = []
    with mpl.rc_context(RC):
        for name, make in writers:
            fig = make(data)
            if title:
                fig.suptitle(title, fontsize=11, fontweight="bold")
            fig.tight_layout()
            path = write_whole(out / name, FigureCanvasAgg(fig).print_png)
            paths.append(path)
    return paths


def _force_figure(d: RunData) -> Figure:
    fig = Figure(figsize=(10, 5.5), dpi=DPI)
    ax, err = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": (3, 1)})
    modes = shade_modes(ax, d)
    shade_modes(err, d)
    log = d.log
    if d.truth:
        measured = log["press_measured"]
        line(ax, d.t, measured, lw=0.6, alpha=0.45, color="tab:orange", label="measured")
        line(ax, d.t, d.press, lw=1.2, color="tab:blue", label="true")
    else:  # a robot's recording: d.press is the measured force
        line(ax, d.t, d.press, lw=1.0, color="tab:orange", label="measured")
    line(ax, d.t, d.setpoint, lw=1.2, ls="--", color="black", label="setpoint", decimate=False)
    ax.set_title("Pressing force")
    ax.set_ylabel("force [N]")
    legend(ax, modes)

    line(
        err,
        d.t,
        d.in_contact(d.press - d.setpoint),
        lw=0.8,
        color="tab:blue",
        label=f"{'true' if d.truth else 'measured'} − setpoint",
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
    no_data_note(ax, d)
    if not d.empty:
        no_data_note(err, d, contact_only=True)
    return fig


def _base_velocity_figure(d: RunData) -> Figure:
    fig = Figure(figsize=(10, 5.5), dpi=DPI)
    axes = fig.subplots(2, 1, sharex=True)
    log = d.log
    operator, command = log["base_operator"], log["base_command"]
    achieved, label = (log["base_true"], "true") if d.truth else (log["base_odometry"], "odometry")
    for k, (ax, axis) in enumerate(zip(axes, ("x_b", "y_b"), strict=True)):
        modes = shade_modes(ax, d)
        line(ax, d.t, achieved[:, k], lw=0.8, alpha=0.7, color="tab:blue", label=label, zorder=2)
        line(
            ax,
            d.t,
            command[:, k],
            lw=1.3,
            color="tab:orange",
            label="shaped command (sent)",
            zorder=3,
        )
        line(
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
            legend(ax, modes, order=("operator command", "shaped command (sent)", label))
    axes[-1].set_xlabel("time [s]")
    no_data_note(axes[0], d)
    return fig


def _tilt_figure(d: RunData) -> Figure:
    fig = Figure(figsize=(10, 3.8), dpi=DPI)
    ax = fig.subplots()
    modes = shade_modes(ax, d)
    log = d.log
    estimate = d.in_contact(np.degrees(log["tilt_estimate"]))
    line(ax, d.t, estimate, lw=0.7, alpha=0.6, color="tab:orange", label="estimated", zorder=2)
    if d.truth:
        true = d.in_contact(np.degrees(log["tilt_true"]))
        line(ax, d.t, true, lw=1.3, color="tab:blue", label="true", zorder=3)
    ax.set_title("Tool tilt from the surface normal (in contact)")
    ax.set_ylabel("tilt [deg]")
    ax.set_xlabel("time [s]")
    legend(ax, modes, order=("true", "estimated"))
    no_data_note(ax, d, contact_only=True)
    return fig


def _tangential_speed_figure(d: RunData) -> Figure:
    fig = Figure(figsize=(10, 3.8), dpi=DPI)
    ax = fig.subplots()
    modes = shade_modes(ax, d)
    log = d.log
    commanded = d.in_contact(np.linalg.norm(log["tool_velocity_cmd"], axis=1) * 1e3)
    if d.truth:
        true = d.in_contact(log["tangential_speed_true"] * 1e3)
        line(ax, d.t, true, lw=0.8, alpha=0.8, color="tab:blue", label="true", zorder=2)
    else:
        ax.text(0.5, 0.92, "the true speed needs the simulator's truth (not recorded)",
                ha="center", transform=ax.transAxes, color="tab:red")  # fmt: skip
    line(ax, d.t, commanded, lw=1.2, ls="--", color="black", label="commanded", zorder=3)
    ax.set_title("Tangential speed of the pad on the surface (in contact)")
    ax.set_ylabel("speed [mm/s]")
    ax.set_xlabel("time [s]")
    legend(ax, modes, order=("commanded", "true"))
    no_data_note(ax, d, contact_only=True)
    return fig
