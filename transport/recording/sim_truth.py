"""The ``SimTruth`` message: the simulator's raw ground truth of one tick, to and from the
run log's columns (``analysis.run_log.RAW_TRUTH``).

Every value travels as float64 (the surface index as int32), so a run log rebuilt from a
recording holds the very numbers the run held.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from transport.wire import msgtypes as t
from transport.wire.geometry import header, vector3, vector3_array
from transport.wire.msgtypes import msg_class

TRUTH_FRAME = "world"


def sim_truth_msg(time: float, tick: int, truth: Mapping[str, Any]) -> Any:
    """A ``SimTruth`` from one tick's raw truth.

    Args:
        time: the simulated time of the tick [s] (its feedback stamp).
        tick: the tick's number.
        truth: one tick's raw truth (``analysis.run_log.unpack_raw_truth``): ``contact_point``
            (3,) [m], ``R_tool`` (9,) row-major, ``tip_velocity`` (3,) [m/s],
            ``pad_force_world`` (3,) [N], ``pad_surface`` (index, -1: none),
            ``base_pose_true`` (x, y [m], yaw [rad]), ``base_true`` (v_x, v_y [m/s], ω [rad/s])
            in base_link.
    """
    point = truth["contact_point"]
    return msg_class(t.SIM_TRUTH)(
        header=header(time, TRUTH_FRAME),
        time=float(time),
        tick=int(tick),
        contact_point=msg_class(t.POINT)(x=float(point[0]), y=float(point[1]), z=float(point[2])),
        tool_rotation=np.asarray(truth["R_tool"], dtype=np.float64).reshape(9),
        tip_velocity=vector3(truth["tip_velocity"]),
        pad_force=vector3(truth["pad_force_world"]),
        surface=int(truth["pad_surface"]),
        base_pose=np.asarray(truth["base_pose_true"], dtype=np.float64).reshape(3),
        base_velocity=np.asarray(truth["base_true"], dtype=np.float64).reshape(3),
    )


def read_sim_truth(msg: Any) -> dict[str, Any]:
    """The raw-truth columns of a ``SimTruth`` (the keys of ``sim_truth_msg``'s ``truth``)."""
    return {
        "contact_point": vector3_array(msg.contact_point),
        "R_tool": np.asarray(msg.tool_rotation, dtype=float),
        "tip_velocity": vector3_array(msg.tip_velocity),
        "pad_force_world": vector3_array(msg.pad_force),
        "pad_surface": int(msg.surface),
        "base_pose_true": np.asarray(msg.base_pose, dtype=float),
        "base_true": np.asarray(msg.base_velocity, dtype=float),
    }
