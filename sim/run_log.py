"""The per-tick record of a headless run: what the controller saw and did, and the truth.

Columns are preallocated numpy arrays (one row per control period), saved as ``log.npz``; the
events (mode changes, faults, refusals) and the automatic segments ride along.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controller.modes import Mode
from controller.robot import Feedback
from controller.tracker import StepResult
from sim.robot import Truth

MODES = tuple(Mode)
FLAGS = (
    "damping_active",
    "near_singularity",
    "base_saturated",
    "base_scaled",
    "base_accel_limited",
    "joint_near_limit",
    "arm_speed_limited",
    "workspace_edge",
    "force_limit",
    "stale_input",
    "contact_lost",
)
_FLAG_BIT = {name: 1 << i for i, name in enumerate(FLAGS)}

# column name -> trailing shape
COLUMNS: dict[str, tuple[int, ...]] = {
    "t": (),
    "mode": (),
    "flags": (),
    "setpoint": (),
    "press_true": (),
    "press_measured": (),
    "in_contact_true": (),
    "tilt_true": (),
    "tilt_estimate": (),
    "tangential_speed_true": (),
    "tangential_velocity_true": (2,),
    "tool_velocity_cmd": (2,),
    "tool_rate_cmd": (2,),
    "torque_contact": (2,),
    "trajectory_progress": (),
    "contact_point": (3,),
    "surface_normal": (3,),
    "base_operator": (3,),
    "base_command": (3,),
    "base_true": (3,),
    "base_odometry": (3,),
    "base_pose_true": (3,),
    "lambda": (),
    "sigma_min": (),
    "manipulability": (),
    "base_normal_scale": (),
}


@dataclass
class AutoSegment:
    """One stretch of automatic mode: when, and which trajectory (for coverage)."""

    start: float
    end: float
    trajectory: dict[str, object]


@dataclass
class RunLog:
    n: int
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    events: list[tuple[float, str]] = field(default_factory=list)
    segments: list[AutoSegment] = field(default_factory=list)
    rows: int = 0

    def __post_init__(self) -> None:
        if not self.columns:
            self.columns = {k: np.zeros((self.n, *shape)) for k, shape in COLUMNS.items()}

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name][: self.rows]

    def record(
        self,
        feedback: Feedback,
        result: StepResult,
        truth: Truth,
        base_operator: np.ndarray,
        setpoint: float,
    ) -> None:
        i = self.rows
        if i >= self.n:
            return
        c = self.columns
        d = result.diagnostics
        c["t"][i] = feedback.stamp
        c["mode"][i] = MODES.index(result.mode)
        bits = 0
        for flag in d.flags:
            bits |= _FLAG_BIT.get(flag, 0)
        c["flags"][i] = bits
        c["setpoint"][i] = setpoint
        c["press_true"][i] = truth.press_force
        c["press_measured"][i] = d.press_force
        c["in_contact_true"][i] = truth.in_contact
        c["tilt_true"][i] = truth.tilt
        c["tilt_estimate"][i] = d.tilt_estimate
        c["tangential_speed_true"][i] = truth.tangential_speed
        c["tangential_velocity_true"][i] = truth.tangential_velocity_tool
        c["tool_velocity_cmd"][i] = d.tool_twist[:2]
        c["tool_rate_cmd"][i] = d.tool_twist[3:5]
        c["torque_contact"][i] = d.wrench_contact[3:5]
        c["trajectory_progress"][i] = d.trajectory_progress
        c["contact_point"][i] = truth.contact_point
        c["surface_normal"][i] = truth.surface_normal
        c["base_operator"][i] = base_operator
        c["base_command"][i] = result.command.base_velocity
        c["base_true"][i] = truth.base_velocity
        c["base_odometry"][i] = feedback.base_velocity
        c["base_pose_true"][i] = truth.base_pose
        c["lambda"][i] = d.lambda_
        c["sigma_min"][i] = d.sigma_min
        c["manipulability"][i] = d.manipulability
        c["base_normal_scale"][i] = d.base_normal_scale
        self.rows = i + 1
        t = feedback.stamp
        for e in result.events:
            self.events.append((t, e))

    def mode_names(self) -> list[str]:
        return [MODES[int(m)].value for m in self["mode"]]

    def flag(self, name: str) -> np.ndarray:
        return (self["flags"].astype(np.int64) & _FLAG_BIT[name]) != 0

    def save(self, directory: Path) -> Path:
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / "log.npz"
        np.savez_compressed(path, **{k: self[k] for k in self.columns})
        (directory / "events.json").write_text(
            json.dumps(
                {
                    "modes": [m.value for m in MODES],
                    "flags": list(FLAGS),
                    "events": [{"t": t, "text": e} for t, e in self.events],
                    "segments": [s.__dict__ for s in self.segments],
                },
                indent=1,
            )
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
