"""The robot description a replay serves: the answer a console asks a controller for when it
joins (``omnisurf/<robot>/description``: the MJCF, the scenario TOML, the parameters), taken
from the recording so the console draws the robot and the surfaces of the recorded session.

A recording holds the MJCF (metadata ``robot_mjcf``, ``transport.recording.metadata.record_mjcf``),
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
from pathlib import Path
from typing import Any

from transport.recording.metadata import MJCF_METADATA, PARAMETERS_METADATA, SCENARIO_METADATA
from transport.replay.routes import check_not_command
from transport.wire import codec, controller_messages, keys, qos
from transport.wire import msgtypes as t
from transport.wire.params_toml import params_to_toml
from transport.wire.surface_schema import shared_scenario_toml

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


def recorded_description(
    info: Mapping[str, Any], *, fallback_mjcf: Path, read_params: Callable[[dict[str, Any]], Any]
) -> RecordedDescription:
    """The description held by a recording, from its ``recording_info`` (metadata).

    Args:
        info: the recording's ``recording_info``.
        fallback_mjcf: the MJCF served when the recording holds none (the packaged
            ``controller.description.MJCF_PATH``).
        read_params: builds the parameters dataclass from a dict of fields, raising on a field
            unknown to this version or a value out of range (``controller.params.from_dict``).
    """
    metadata: Mapping[str, Mapping[str, str]] = info.get("metadata", {})
    notes: list[str] = []
    mjcf = metadata.get(MJCF_METADATA, {}).get("text", "")
    if not mjcf:
        mjcf = fallback_mjcf.read_text()
        notes.append(
            f"the recording holds no robot description (metadata {MJCF_METADATA!r}): serving the "
            f"packaged {fallback_mjcf.name}"
        )
    scenario_toml = metadata.get(SCENARIO_METADATA, {}).get("text", "")
    params_toml = ""
    if PARAMETERS_METADATA in metadata:
        try:
            fields = params_fields(metadata[PARAMETERS_METADATA])
            params_toml = params_to_toml(read_params(fields))
        except Exception as exc:  # a file from another version: serve none rather than wrong
            notes.append(f"the recorded parameters do not read back ({exc}): serving none")
    else:
        notes.append(
            f"the recording holds no parameters (metadata {PARAMETERS_METADATA!r}): serving none"
        )
    return RecordedDescription(mjcf, scenario_toml, params_toml, tuple(notes))


def params_fields(fields: Mapping[str, str]) -> dict[str, Any]:
    """The field values of a ``parameters`` metadata record (one string per field, JSON for
    non-scalars: ``transport.recording.metadata.parameters_metadata``)."""

    def value(text: str) -> Any:
        try:
            return json.loads(text)
        except ValueError:  # a string field, recorded as is
            return text

    return {name: value(text) for name, text in fields.items()}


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
        self.key = keys.description(robot, keys.REPLAY_ROOT)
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
        msg = controller_messages.description_msg(
            stamp=self.clock(),
            robot=self.robot,
            mjcf=d.mjcf,
            scenario_toml=shared_scenario_toml(d.scenario_toml) if d.scenario_toml else "",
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
