"""What a recording says about its session beside the messages: the ``session`` metadata, the
controller parameters, the robot description (MJCF) and the scenario, under the names a replay
and ``omnisurf recording info`` read them by.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
from importlib.metadata import PackageNotFoundError, version
from typing import Any

import numpy as np

from transport.recording.writer import SessionRecorder

PARAMETERS_METADATA = "parameters"  # one string per controller parameter (JSON for non-scalars)
SCENARIO_METADATA = "scenario_toml"  # {"text": the scenario TOML}; attachment scenario.toml
SCENARIO_ATTACHMENT = "scenario.toml"


def session_metadata(
    *, robot: str, scenario: str = "", seed: int | None = None, **extra: str
) -> dict[str, str]:
    """The ``session`` metadata: robot, start time (UTC, ISO 8601), omnisurf version, scenario."""
    try:
        omnisurf_version = version("omnisurf")
    except PackageNotFoundError:  # not installed (source tree)
        omnisurf_version = "unknown"
    data = {
        "robot": robot,
        "start_time": datetime.datetime.now(datetime.UTC).isoformat(),
        "omnisurf_version": omnisurf_version,
        "scenario": scenario,
        "seed": "" if seed is None else str(seed),
    }
    data.update(extra)
    return data


MJCF_METADATA = "robot_mjcf"  # metadata {"text": the robot description's MJCF}
MJCF_ATTACHMENT = "robot.xml"


def record_mjcf(rec: SessionRecorder, mjcf: str) -> None:
    """Records the robot description a session ran with (metadata ``robot_mjcf`` and attachment
    ``robot.xml``), so a replay can draw the robot without the source tree it ran from."""
    rec.attach(MJCF_ATTACHMENT, mjcf.encode(), "application/xml")
    rec.add_metadata(MJCF_METADATA, {"text": mjcf})


def parameters_metadata(params: Any) -> dict[str, str]:
    """A dataclass of parameters as metadata: one string per field (JSON for non-scalars)."""
    out: dict[str, str] = {}
    for name, value in dataclasses.asdict(params).items():
        out[name] = value if isinstance(value, str) else json.dumps(value, default=_jsonable)
    return out


def _jsonable(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray) else str(value)
