"""A console joined to a replay keeps its Tuning panel disabled for good, even when the
recorded parameters arrive (a real viser server, the real replay panel, a link without a
session); a live robot's console with commands off (its link says why) keeps the panel's inputs
disabled too."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
import viser

from console.link import ControllerLink
from console.replay_panel import ReplayPanel
from console.tuning import TuningPanel
from controller.params import ControllerParams
from transport.wire import keys
from transport.wire import msgtypes as t
from transport.wire.geometry import header
from transport.wire.msgtypes import msg_class
from transport.wire.params_toml import params_to_toml
from transport.wire.session import free_tcp_endpoint

ROBOT = "tuninglock"
PARAMS = params_to_toml(ControllerParams())


def _status(stamp: float) -> Any:
    return msg_class(t.REPLAY_STATUS)(
        header=header(stamp),
        file_name="a.mcap",
        position=1.0,
        duration=3.0,
        speed=1.0,
        paused=False,
        ended=False,
    )


@pytest.fixture(scope="module")
def server() -> Iterator[viser.ViserServer]:
    s = viser.ViserServer(host="127.0.0.1", port=int(free_tcp_endpoint().rsplit(":", 1)[1]))
    yield s
    s.stop()


def _inputs(panel: TuningPanel) -> list[Any]:
    return [*panel.inputs, panel.weights, panel.apply_button]


def test_a_replay_console_keeps_the_panel_disabled_whatever_arrives(
    server: viser.ViserServer,
) -> None:
    link = ControllerLink(ROBOT, [], root=keys.REPLAY_ROOT)
    tuning = TuningPanel(server, link)
    replay = ReplayPanel(server, link, [tuning])
    assert link.commands_off  # from the start, before any status
    tuning.set_params(PARAMS)  # the recorded parameters, before the replay's first status
    assert all(h.disabled for h in _inputs(tuning))
    replay._observe(_status(100.0))
    replay.update()
    assert replay.active
    tuning.set_params(PARAMS)  # read again while the replay plays
    assert all(h.disabled for h in _inputs(tuning))
    replay.update(now=1e9)  # the replay's status went stale: still a replay console
    assert not replay.active and link.commands_off
    assert all(h.disabled for h in _inputs(tuning))


def test_commands_off_keeps_the_inputs_disabled(server: viser.ViserServer) -> None:
    link = ControllerLink(ROBOT, [])
    tuning = TuningPanel(server, link)
    link.commands_off = "replay: commands are off"
    tuning.set_params(PARAMS)
    assert all(h.disabled for h in _inputs(tuning))
