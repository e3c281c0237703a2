"""The per-tick record of a headless run: what the controller saw and did, and the truth.

Columns are preallocated numpy arrays (one row per control period), saved as ``log.npz``; the
events (mode changes, faults, refusals) and the automatic segments ride along.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from analysis.files import write_text_whole, write_whole
from controller.description import tool_inertial
from controller.flags import Flag
from controller.modes import Fault, Mode
from controller.raster import RasterParams
from controller.robot_io import Feedback
from controller.tracker import StepResult


class SurfaceQuery(Protocol):
    """A surface as the truth columns need it (``sim.surfaces.Surface`` is one)."""

    def normal_at(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The closest surface points (n, 3) [m] and outward unit normals (n, 3) to ``points``."""
        ...


MODES = tuple(Mode)
FLAGS = tuple(flag.value for flag in Flag)  # bit i of the flags column: Flag's i-th member
FAULTS = tuple(Fault)
_MODE_INDEX = {m: i for i, m in enumerate(MODES)}
_ZERO2 = (0.0, 0.0)
_FAULT_INDEX = {f.value: i for i, f in enumerate(FAULTS)}
_FLAG_BIT = {name: 1 << i for i, name in enumerate(FLAGS)}

# Columns that are parts of others (views into them): name -> (column, first, end).
PART_COLUMNS: dict[str, tuple[str, int, int]] = {
    "tool_velocity_cmd": ("tool_twist", 0, 2),  # commanded tangential velocity x, y [m/s]
    "tool_rate_cmd": ("tool_twist", 3, 5),  # commanded alignment rates φ̇x, φ̇y [rad/s]
    "torque_contact": ("wrench_contact", 3, 5),  # contact torques τx, τy [N·m]
}
# column name -> trailing shape. Every column is a view into one float block, in this order:
# first what ``record`` writes from the controller's side (in the order it writes them), then
# the raw truth (``RAW_TRUTH``, one slice), then the truth ``finalize`` derives from it.
COLUMNS: dict[str, tuple[int, ...]] = {
    "t": (),
    "mode": (),
    "flags": (),
    "setpoint": (),
    "press_measured": (),
    "tilt_estimate": (),
    "trajectory_progress": (),
    "base_operator": (3,),
    "base_command": (3,),
    "base_odometry": (3,),
    "lambda": (),
    "sigma_min": (),
    "manipulability": (),
    "base_normal_scale": (),
    # the rest of what the controller read and sent (the recorded session is written from these)
    "fault": (),
    "q_arm": (6,),
    "qd_arm": (6,),
    "base_pose_odometry": (3,),
    "wrench_sensor": (6,),
    "wrench_contact": (6,),
    "tool_twist": (6,),
    "qd_arm_command": (6,),
    "tool_operator": (2,),
    "reach_margin": (),
    "joint_limit_margin": (),
    "dexterity_direction": (2,),
    "dexterity_magnitude": (),
    # raw truth captured per tick (RAW_TRUTH order), turned into the columns below by ``finalize``
    "contact_point": (3,),
    "R_tool": (9,),
    "tip_velocity": (3,),
    "pad_force_world": (3,),
    "pad_surface": (),
    "base_pose_true": (3,),
    "base_true": (3,),
    # derived truth
    "press_true": (),
    "in_contact_true": (),
    "surface_normal": (3,),
    "tilt_true": (),
    "tangential_speed_true": (),
    "tangential_velocity_true": (2,),
}
# The simulator's raw truth of one tick (``sim.robot.raw_truth_into``): what a recording
# carries as SimTruth.
RAW_TRUTH = (
    "contact_point",
    "R_tool",
    "tip_velocity",
    "pad_force_world",
    "pad_surface",
    "base_pose_true",
    "base_true",
)
RAW_TRUTH_SIZE = 25  # floats of one tick's raw truth, flat (``raw_truth_vector``)
# Columns ``finalize`` derives from the raw truth.
DERIVED_TRUTH = (
    "press_true",
    "in_contact_true",
    "surface_normal",
    "tilt_true",
    "tangential_speed_true",
    "tangential_velocity_true",
)


def _layout() -> tuple[dict[str, tuple[int, int, tuple[int, ...]]], int, int]:
    at, out = 0, {}
    for name, shape in COLUMNS.items():
        width = int(np.prod(shape)) if shape else 1
        out[name] = (at, at + width, shape)
        at += width
    return out, out["contact_point"][0], at


_LAYOUT, _TRUTH_AT, _WIDTH = _layout()
_CONTROLLER_WIDTH = _TRUTH_AT  # the columns record writes from the controller's side


def flag_bits(flags: Iterable[str]) -> int:
    """The ``flags`` column's value for a set of flag names (names not in ``FLAGS`` ignored)."""
    bits = 0
    for flag in flags:
        bits |= _FLAG_BIT.get(flag, 0)
    return bits


def raw_truth_vector(truth: Mapping[str, Any]) -> np.ndarray:
    """The raw truth's named entries (``unpack_raw_truth``'s output) flat, in ``RAW_TRUTH``
    order, (25,)."""
    return np.concatenate([np.ravel(np.asarray(truth[name], dtype=float)) for name in RAW_TRUTH])


def unpack_raw_truth(v: np.ndarray) -> dict[str, Any]:
    """``raw_truth_vector``'s output back into named entries (``pad_surface`` an int)."""
    out: dict[str, Any] = {}
    at = 0
    for name in RAW_TRUTH:
        a, b, _ = _LAYOUT[name]
        n = b - a
        out[name] = int(v[at]) if name == "pad_surface" else np.asarray(v[at : at + n])
        at += n
    return out


@dataclass
class AutoSegment:
    """One stretch of automatic mode: when, and which trajectory (for coverage)."""

    start: float
    end: float
    trajectory: dict[str, object]


def auto_segments(
    log: RunLog, submitted: Sequence[tuple[float, Any]], end: float
) -> list[AutoSegment]:
    """The stretches of automatic mode in a log, each with the trajectory in force when it
    ended (the last one submitted at or before that time).

    Args:
        log: the run's rows (``t``, ``mode``).
        submitted: (stamp [s], ``RasterParams`` or ``SpiralParams``) of each trajectory
            submitted, in time order.
        end: when the run ended [s] (the end of a segment still open at the last row).
    """
    t = log["t"]
    auto = log["mode"].astype(int) == MODES.index(Mode.AUTO)
    prev = np.concatenate(([False], auto[:-1]))
    starts = np.flatnonzero(auto & ~prev)
    stops = np.flatnonzero(~auto & prev)
    out = []
    for s in starts:
        later = stops[stops > s]
        stop = float(t[later[0]]) if later.size else float(end)
        specs = [spec for stamp, spec in submitted if stamp <= stop]
        out.append(AutoSegment(float(t[s]), stop, trajectory_info(specs[-1] if specs else None)))
    return out


def trajectory_info(spec: Any) -> dict[str, object]:
    """A segment's ``trajectory``: ``kind`` (raster, spiral) and the parameters; {} for None."""
    if spec is None:
        return {}
    info: dict[str, object] = {"kind": "raster" if isinstance(spec, RasterParams) else "spiral"}
    info.update(dataclasses.asdict(spec))
    return info


@dataclass
class RunLog:
    n: int
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    events: list[tuple[float, str]] = field(default_factory=list)
    segments: list[AutoSegment] = field(default_factory=list)
    rows: int = 0
    has_truth: bool = True  # False: rebuilt from a recording without SimTruth (truth is NaN)

    def __post_init__(self) -> None:
        self._block: np.ndarray | None = None
        if not self.columns:
            self._block = np.zeros((self.n, _WIDTH))
            self.columns = {
                name: self._block[:, a] if not shape else self._block[:, a:b]
                for name, (a, b, shape) in _LAYOUT.items()
            }
            for name, (whole, a, b) in PART_COLUMNS.items():
                self.columns[name] = self.columns[whole][:, a:b]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name][: self.rows]

    def record(
        self,
        feedback: Feedback,
        result: StepResult,
        base_operator: np.ndarray,
        setpoint: float,
        truth: np.ndarray | Mapping[str, Any],
        tool_operator: np.ndarray | None = None,
    ) -> None:
        """One tick: the controller's side, and the world's raw state after the tick's step
        (``raw_truth`` or its ``raw_truth_vector``; the truth is derived from it after the run
        by ``finalize``); ``tool_operator`` the operator's tool velocity (x, y) [m/s].

        One row of the block at once, in ``COLUMNS`` order (one numpy write a tick instead of one
        per column, whose per-call overhead adds up at 500 Hz)."""
        i = self.rows
        if i >= self.n:
            return
        d = result.diagnostics
        twist = d.tool_twist.tolist()
        wrench = d.wrench_contact.tolist()
        row = [
            feedback.stamp,
            _MODE_INDEX[result.mode],
            flag_bits(d.flags),
            setpoint,
            d.press_force,
            d.tilt_estimate,
            d.trajectory_progress,
            *base_operator.tolist(),
            *result.command.base_velocity.tolist(),
            *feedback.base_velocity.tolist(),
            d.lambda_,
            d.sigma_min,
            d.manipulability,
            d.base_normal_scale,
            _FAULT_INDEX[result.fault],
            *feedback.q_arm.tolist(),
            *feedback.qd_arm.tolist(),
            *feedback.base_pose.tolist(),
            *feedback.wrench_sensor.tolist(),
            *wrench,
            *twist,
            *result.command.qd_arm.tolist(),
            *(_ZERO2 if tool_operator is None else tool_operator.tolist()),
            d.reach_margin,
            d.joint_limit_margin,
            *d.dexterity_direction.tolist(),
            d.dexterity_magnitude,
        ]
        block = self._block
        if block is None:
            raise ValueError("RunLog.record: a log built from columns cannot record")
        block[i, :_CONTROLLER_WIDTH] = row
        if not isinstance(truth, np.ndarray):
            truth = raw_truth_vector(truth)
        block[i, _TRUTH_AT : _TRUTH_AT + RAW_TRUTH_SIZE] = truth
        self.rows = i + 1
        if result.events:
            t = feedback.stamp
            for e in result.events:
                self.events.append((t, e))

    def finalize(self, surfaces: Sequence[SurfaceQuery]) -> None:
        """Derives the truth columns (press_true, in_contact_true, surface_normal, tilt_true,
        tangential speed and velocity) from the raw ones, vectorised over the whole run.

        The surface is read at the point closest to the dome pad's centre (the tip less a pad
        radius along the tool axis): where a sphere touches, also on a sharp edge, where the
        point closest to the tip may lie on the far side (a step's riser while the pad still
        stands on its tread)."""
        n = self.rows
        if n == 0:
            return
        c = self.columns
        tip = c["contact_point"][:n]
        R = c["R_tool"][:n].reshape(n, 3, 3)
        z_tool = R[:, :, 2]
        index = c["pad_surface"][:n].astype(int)
        in_contact = index >= 0
        normals = -z_tool.copy()
        if surfaces:
            centre = tip - tool_inertial().pad_radius * z_tool
            queries = [s.normal_at(centre) for s in surfaces]
            points = np.stack([q[0] for q in queries])  # (S, n, 3)
            normal_k = np.stack([q[1] for q in queries])  # (S, n, 3)
            dist = np.linalg.norm(points - centre[None], axis=2)  # (S, n)
            nearest = np.argmin(dist, axis=0)
            use = np.where(in_contact, index, nearest)
            normals = normal_k[use, np.arange(n)]
        press = np.einsum("ij,ij->i", c["pad_force_world"][:n], normals)
        c["press_true"][:n] = np.where(in_contact, np.maximum(press, 0.0), 0.0)
        c["in_contact_true"][:n] = in_contact
        c["surface_normal"][:n] = normals
        cos_tilt = np.clip(-np.einsum("ij,ij->i", normals, z_tool), -1.0, 1.0)
        c["tilt_true"][:n] = np.arccos(cos_tilt)
        v = c["tip_velocity"][:n]
        v_tan = v - normals * np.einsum("ij,ij->i", normals, v)[:, None]
        c["tangential_speed_true"][:n] = np.linalg.norm(v_tan, axis=1)
        c["tangential_velocity_true"][:n] = np.einsum("ij,ijk->ik", v_tan, R)[:, :2]

    def measured_contact(self) -> np.ndarray:
        """Rows in contact as the controller saw it: teleop or auto, no ``contact_lost`` flag."""
        codes = [MODES.index(Mode.TELEOP), MODES.index(Mode.AUTO)]
        return np.isin(self["mode"].astype(int), codes) & ~self.flag("contact_lost")

    def mode_names(self) -> list[str]:
        return [MODES[int(m)].value for m in self["mode"]]

    def flag(self, name: str) -> np.ndarray:
        return (self["flags"].astype(np.int64) & _FLAG_BIT[name]) != 0

    def save(self, directory: Path) -> Path:
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / "log.npz"
        arrays: dict[str, Any] = {k: self[k] for k in self.columns}
        write_whole(path, lambda f: np.savez_compressed(f, **arrays))
        write_text_whole(
            directory / "events.json",
            json.dumps(
                {
                    "modes": [m.value for m in MODES],
                    "flags": list(FLAGS),
                    "events": [{"t": t, "text": e} for t, e in self.events],
                    "segments": [s.__dict__ for s in self.segments],
                },
                indent=1,
            ),
        )
        return path

    @staticmethod
    def load(directory: Path) -> RunLog:
        data = np.load(directory / "log.npz")
        meta = json.loads((directory / "events.json").read_text())
        cols = {k: data[k] for k in data.files}
        log = RunLog(n=len(cols["t"]), columns=cols, rows=len(cols["t"]))
        log.events = [(e["t"], e["text"]) for e in meta["events"]]
        log.segments = [AutoSegment(**s) for s in meta["segments"]]
        return log


def trace_positions(log: RunLog, start: float, end: float) -> np.ndarray:
    """The pad tip's path in the trajectory's own coordinates between two times, (K, 2).

    Integrates the true tangential velocity in tool-frame x, y: the coordinates in which the
    trajectory commands the tool, so that the path compares with the trajectory's patch.
    """
    t = log["t"]
    sel = (t >= start) & (t <= end)
    v = log["tangential_velocity_true"][sel]
    dt = np.diff(t[sel], prepend=t[sel][0])
    return np.cumsum(v * dt[:, None], axis=0)
