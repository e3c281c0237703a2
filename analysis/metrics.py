"""Metrics of a headless run, measured from the simulator's truth over the in-contact phase.

The in-contact phase is every tick the controller is in contact mode (teleop or auto), less the
first ``SETTLE`` seconds after each contact is established (the approach impact, reported on its
own as ``approach_peak_force_n``). Forces are the true contact force along the true surface
normal; tilt is the angle between the tool axis and the true normal, from ``TILT_SETTLE`` after
each contact (a first contact far off the normal takes about a second to turn onto it).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from analysis.run_log import MODES, RunLog, trace_positions
from controller.modes import Mode
from controller.raster import Raster, RasterParams
from controller.spiral import Spiral, SpiralParams

SETTLE = 0.5  # [s] after contact is established, excluded from the force figures
TILT_SETTLE = 1.0  # [s] after contact is established, excluded from the tilt figures


def in_contact_phase(log: RunLog, settle: float = SETTLE) -> np.ndarray:
    """Mask of the ticks that count (see the module docstring), ``settle`` [s] after each
    contact on."""
    mode = log["mode"].astype(int)
    t = log["t"]
    contact_codes = [MODES.index(Mode.TELEOP), MODES.index(Mode.AUTO)]
    in_mode = np.isin(mode, contact_codes)
    mask = in_mode.copy()
    starts = np.flatnonzero(in_mode & ~np.concatenate(([False], in_mode[:-1])))
    for s in starts:
        mask &= ~((t >= t[s]) & (t < t[s] + settle))
    return mask


def compute_metrics(
    log: RunLog,
    coverage_radius: float,
    wall_seconds: float,
    tick_percentiles_us: dict[str, float],
) -> dict[str, float | int | list[str] | None]:
    """The run's figures (see the module docstring); None where a figure does not apply.

    A log without the simulator's truth (``log.has_truth`` False: a recording of a real robot)
    gets ``measured_metrics`` instead.
    """
    if not log.has_truth:
        return measured_metrics(log, wall_seconds, tick_percentiles_us)
    t = log["t"]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.002
    phase = in_contact_phase(log)
    force = log["press_true"]
    error = force[phase] - log["setpoint"][phase]
    abs_error = np.abs(error)
    touching = log["in_contact_true"][phase] > 0.5
    losses = int(np.count_nonzero(touching[:-1] & ~touching[1:])) if len(touching) > 1 else 0
    tilt_phase = in_contact_phase(log, TILT_SETTLE) & (log["in_contact_true"] > 0.5)
    tilt = np.degrees(log["tilt_true"][tilt_phase])
    sim_seconds = float(t[-1] + dt) if len(t) else 0.0
    approach = _approach_peak(log)
    metrics: dict[str, float | int | list[str]] = {
        "force_rmse_n": _rms(error),
        "force_mean_abs_error_n": float(abs_error.mean()) if len(error) else math.nan,
        "force_p99_abs_error_n": float(np.percentile(abs_error, 99)) if len(error) else math.nan,
        "force_peak_abs_error_n": float(abs_error.max()) if len(error) else math.nan,
        "force_mean_n": float(force[phase].mean()) if len(error) else math.nan,
        "contact_losses": losses,
        "time_in_contact_s": float(np.count_nonzero(touching) * dt),
        "phase_seconds": float(np.count_nonzero(phase) * dt),
        "tilt_rms_deg": _rms(tilt),
        "tilt_max_deg": float(tilt.max()) if len(tilt) else math.nan,
        "tangential_speed_rmse_pct": _speed_rmse_pct(log, phase),
        "coverage_pct": coverage_pct(log, coverage_radius),
        "base_cmd_tracking_rmse": _rms(log["base_operator"][:, :2] - log["base_true"][:, :2]),
        "approach_peak_force_n": approach,
        "sim_seconds": sim_seconds,
        "wall_seconds": float(wall_seconds),
        "real_time_factor": sim_seconds / wall_seconds if wall_seconds > 0 else math.inf,
        "tick_p50_us": float(tick_percentiles_us.get("tick_p50_us", math.nan)),
        "tick_p99_us": float(tick_percentiles_us.get("tick_p99_us", math.nan)),
        "faults": [text for _, text in log.events if text.startswith(("fault", "E-STOP"))],
    }
    return _json_ready(metrics)


# Figures of ``compute_metrics`` that only the simulator's truth gives.
NEEDS_SIM_TRUTH = (
    "force_rmse_n",
    "force_mean_abs_error_n",
    "force_p99_abs_error_n",
    "force_peak_abs_error_n",
    "force_mean_n",
    "contact_losses",
    "time_in_contact_s",
    "tilt_rms_deg",
    "tilt_max_deg",
    "tangential_speed_rmse_pct",
    "coverage_pct",
    "base_cmd_tracking_rmse",
    "approach_peak_force_n",
)


def measured_metrics(
    log: RunLog, wall_seconds: float, tick_percentiles_us: dict[str, float]
) -> dict[str, float | int | list[str] | None]:
    """The figures a log of measured data alone gives (a real robot's recording).

    The keys of ``compute_metrics`` stay, those in ``NEEDS_SIM_TRUTH`` null and listed under
    ``needs_sim_truth``; the measured counterparts are added: the force figures on the measured
    (low-passed) force, the tilt on the controller's estimate, the base tracking on odometry.
    """
    t = log["t"]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.002
    phase = in_contact_phase(log)
    force = log["press_measured"][phase]
    abs_error = np.abs(force - log["setpoint"][phase])
    tilt = np.degrees(log["tilt_estimate"][phase])
    some = len(force) > 0
    sim_seconds = float(t[-1] + dt) if len(t) else 0.0
    metrics: dict[str, float | int | list[str] | None] = dict.fromkeys(NEEDS_SIM_TRUTH)
    metrics.update(
        {
            "phase_seconds": float(np.count_nonzero(phase) * dt),
            "sim_seconds": sim_seconds,
            "wall_seconds": float(wall_seconds),
            "real_time_factor": sim_seconds / wall_seconds if wall_seconds > 0 else math.nan,
            "tick_p50_us": float(tick_percentiles_us.get("tick_p50_us", math.nan)),
            "tick_p99_us": float(tick_percentiles_us.get("tick_p99_us", math.nan)),
            "faults": [text for _, text in log.events if text.startswith(("fault", "E-STOP"))],
            "measured_force_rmse_n": _rms(abs_error),
            "measured_force_mean_abs_error_n": float(abs_error.mean()) if some else math.nan,
            "measured_force_p99_abs_error_n": float(np.percentile(abs_error, 99))
            if some
            else math.nan,
            "measured_force_peak_abs_error_n": float(abs_error.max()) if some else math.nan,
            "measured_force_mean_n": float(force.mean()) if some else math.nan,
            "estimated_tilt_rms_deg": _rms(tilt),
            "estimated_tilt_max_deg": float(np.abs(tilt).max()) if some else math.nan,
            "base_cmd_tracking_odometry_rmse": _rms(
                log["base_operator"][:, :2] - log["base_odometry"][:, :2]
            ),
            "needs_sim_truth": list(NEEDS_SIM_TRUTH),
        }
    )
    return _json_ready(metrics)


def _json_ready(
    metrics: dict[str, Any],
) -> dict[str, float | int | list[str] | None]:
    """Floats rounded to 6 decimals; not applicable (NaN: no automatic segment, no timing) is
    null in JSON, never NaN."""
    return {
        k: (None if not math.isfinite(v) else round(v, 6)) if isinstance(v, float) else v
        for k, v in metrics.items()
    }


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else math.nan


def _approach_peak(log: RunLog) -> float:
    """Largest true force in the settle windows (the impacts)."""
    mode = log["mode"].astype(int)
    contact_codes = [MODES.index(Mode.TELEOP), MODES.index(Mode.AUTO)]
    settle = np.isin(mode, contact_codes) & ~in_contact_phase(log)
    return float(log["press_true"][settle].max()) if settle.any() else 0.0


def _speed_rmse_pct(log: RunLog, phase: np.ndarray) -> float:
    """RMSE of the true tangential speed against the commanded one, in % of the commanded,
    over the ticks of the phase where the command is at least 5 mm/s (automatic mode if any)."""
    cmd = np.linalg.norm(log["tool_velocity_cmd"], axis=1)
    true = log["tangential_speed_true"]
    auto = log["mode"].astype(int) == MODES.index(Mode.AUTO)
    sel = phase & (cmd >= 0.005)
    if np.any(sel & auto):
        sel &= auto
    if not sel.any():
        return math.nan
    return float(100.0 * np.sqrt(np.mean(((true[sel] - cmd[sel]) / cmd[sel]) ** 2)))


def coverage_pct(log: RunLog, radius: float, cell: float = 0.002) -> float:
    """Share of the automatic trajectories' patches swept by the brush disc, in %.

    The trace is the true tangential motion integrated in the trajectory's own coordinates; a
    patch cell counts as covered when a trace point came within ``radius`` of it while the pad
    touched the surface. NaN when the run had no automatic segment.
    """

    covered_total, cells_total = 0, 0
    for seg in log.segments:
        spec: dict[str, Any] = dict(seg.trajectory)
        kind = spec.pop("kind", None)
        if kind == "raster":
            patch = Raster(RasterParams(**spec)).patch_polygon()
        elif kind == "spiral":
            patch = Spiral(SpiralParams(**spec)).patch_polygon()
        else:
            continue
        t = log["t"]
        sel = (t >= seg.start) & (t <= seg.end)
        path = trace_positions(log, seg.start, seg.end)
        touching = log["in_contact_true"][sel] > 0.5
        path = path[touching]
        lo, hi = patch.min(axis=0), patch.max(axis=0)
        xs = np.arange(lo[0] + cell / 2, hi[0], cell)
        ys = np.arange(lo[1] + cell / 2, hi[1], cell)
        if len(xs) == 0:
            xs = np.array([(lo[0] + hi[0]) / 2])
        if len(ys) == 0:
            ys = np.array([(lo[1] + hi[1]) / 2])
        gx, gy = np.meshgrid(xs, ys)
        grid = np.column_stack((gx.ravel(), gy.ravel()))
        grid = grid[_inside(grid, patch)]
        covered = np.zeros(len(grid), dtype=bool)
        for k in range(0, len(path), 5):  # 10 ms steps of the trace are plenty at 2 mm cells
            p = path[k]
            near = np.abs(grid[:, 0] - p[0]) <= radius
            if near.any():
                idx = np.flatnonzero(near)
                d2 = (grid[idx, 0] - p[0]) ** 2 + (grid[idx, 1] - p[1]) ** 2
                covered[idx[d2 <= radius * radius]] = True
        covered_total += int(covered.sum())
        cells_total += len(grid)
    return 100.0 * covered_total / cells_total if cells_total else math.nan


def _inside(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd rule point-in-polygon, vectorised over points."""
    x, y = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), dtype=bool)
    n = len(polygon)
    for i in range(n):
        x1, y1 = polygon[i]
        x2, y2 = polygon[(i + 1) % n]
        crosses = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (x < x_at)
    return inside
