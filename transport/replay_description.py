"""The robot description a replay serves: the answer a console asks a controller for when it
joins (``omnisurf/<robot>/description``: the MJCF, the scenario TOML, the parameters), taken
from the recording so the console draws the robot and the surfaces of the recorded session.

A recording holds the MJCF (metadata ``robot_mjcf``, ``transport.tick_recorder.record_mjcf``),
the scenario TOML (metadata ``scenario_toml``; none on the real robot) and the controller
parameters at the session's start (metadata ``parameters``). A recording made before the MJCF
was recorded gets the packaged description (``controller/description/rbkairos_ur5e.xml``);
``RecordedDescription.notes`` says so, and says what else is missing.
"""

from __future__ import annotations

import contextlib
import json
import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from transport import codec, keys, qos
from transport import msgtypes as t
from transport.params_toml import params_to_toml
from transport.replay import check_not_command
from transport.tick_recorder import MJCF_METADATA

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class RecordedDescription:
    """What a replay answers on ``description``.

    Attributes:
        mjcf: the robot description, MJCF text.
        scenario_toml: the scenario's TOML text ("" when none was recorded: a real robot).
        params_toml: the controller parameters at the session's start, TOML text ("" when the
            recording holds none that read back).
        notes: what the recording lacked and what is served instead (empty: all recorded).
    """

    mjcf: str
    scenario_toml: str
    params_toml: str
    notes: tuple[str, ...] = ()


def recorded_description(info: Mapping[str, Any]) -> RecordedDescription:
    """The description held by a recording, from its ``recording_info`` (metadata)."""
    metadata: Mapping[str, Mapping[str, str]] = info.get("metadata", {})
    notes: list[str] = []
    mjcf = metadata.get(MJCF_METADATA, {}).get("text", "")
    if not mjcf:
        from controller.description import MJCF_PATH

        mjcf = MJCF_PATH.read_text()
        notes.append(
            f"the recording holds no robot description (metadata {MJCF_METADATA!r}): serving the "
            f"packaged {MJCF_PATH.name}"
        )
    scenario_toml = metadata.get("scenario_toml", {}).get("text", "")
    params_toml = ""
    if "parameters" in metadata:
        try:
            params_toml = params_to_toml(params_from_metadata(metadata["parameters"]))
        except Exception as exc:  # a file from another version: serve none rather than wrong
            notes.append(f"the recorded parameters do not read back ({exc}): serving none")
    else:
        notes.append("the recording holds no parameters (metadata 'parameters'): serving none")
    return RecordedDescription(mjcf, scenario_toml, params_toml, tuple(notes))


def params_from_metadata(fields: Mapping[str, str]) -> Any:
    """The ``ControllerParams`` of a ``parameters`` metadata record (one string per field,
    JSON for non-scalars: ``transport.tick_recorder.parameters_metadata``).

    Raises:
        ParameterError: a field unknown to this version, or a value out of its range.
    """
    from controller.params import from_dict

    def value(text: str) -> Any:
        try:
            return json.loads(text)
        except ValueError:  # a string field, recorded as is
            return text

    return from_dict({name: value(text) for name, text in fields.items()})


class DescriptionServer:
    """The replayer's ``description`` queryable: answers every query with ``description``.

    Args:
        session: the replayer's Zenoh session.
        robot: the robot name of the keys.
        description: what to answer.
        clock: the stamp of each reply [s].

    Raises:
        ReplayError: the key would be a command key (never, by ``keys``; checked anyway).
    """

    def __init__(
        self,
        session: Any,
        robot: str,
        description: RecordedDescription,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.key = keys.description(robot)
        check_not_command(self.key, robot)
        self.robot = robot
        self.description = description
        self.clock = clock
        self.answered = 0  # queries answered so far
        self._queryable = session.declare_queryable(self.key, self._on_query, complete=True)

    def close(self) -> None:
        """Undeclares the queryable."""
        with contextlib.suppress(Exception):  # the session closed already
            self._queryable.undeclare()

    def _on_query(self, query: Any) -> None:
        d = self.description
        msg = codec.description_msg(
            stamp=self.clock(),
            robot=self.robot,
            mjcf=d.mjcf,
            scenario_toml=d.scenario_toml,
            params_toml=d.params_toml,
        )
        try:
            query.reply(
                self.key,
                codec.encode(msg),
                encoding=codec.encoding_of(t.ROBOT_DESCRIPTION),
                **qos.DESCRIPTION.reply_options(),
            )
            self.answered += 1
        except Exception as exc:  # never into Zenoh's thread: the querier left
            log.debug("replay description: reply failed: %s", exc)
