"""The Tuning panel stays disabled while a replay is shown, even when the controller's parameters
arrive during the replay, and comes back once the replay is gone (a real viser server, the real
replay panel, a link without a session)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
import viser

from console.link import ControllerLink
from console.replay_panel import ReplayPanel
from console.tuning import TuningPanel
from controller.params import ControllerParams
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


def test_parameters_arriving_during_a_replay_leave_the_panel_disabled(
    server: viser.ViserServer,
) -> None:
    link = ControllerLink(ROBOT, [])
    tuning = TuningPanel(server, link)
    replay = ReplayPanel(server, link, [tuning])
    replay._observe(_status(100.0))
    replay.update()
    assert replay.active
    tuning.set_params(PARAMS)  # the description came while the replay is shown
    assert tuning.params is not None
    assert [h.disabled for h in _inputs(tuning)] == [True] * len(_inputs(tuning))
    replay.update(now=1e9)  # the replay's status went stale: the replay is gone
    assert not replay.active
    assert [h.disabled for h in _inputs(tuning)] == [False] * len(_inputs(tuning))


def test_a_replay_after_the_parameters_disables_the_panel_until_it_is_gone(
    server: viser.ViserServer,
) -> None:
    link = ControllerLink(ROBOT, [])
    tuning = TuningPanel(server, link)
    replay = ReplayPanel(server, link, [tuning])
    tuning.set_params(PARAMS)
    assert not any(h.disabled for h in _inputs(tuning))
    replay._observe(_status(100.0))
    replay.update()
    tuning.set_params(PARAMS)  # read again (after an accepted change) while the replay is shown
    assert all(h.disabled for h in _inputs(tuning))
    replay.update(now=1e9)
    assert not any(h.disabled for h in _inputs(tuning))


def test_commands_off_before_the_panel_noticed_keeps_the_inputs_disabled(
    server: viser.ViserServer,
) -> None:
    link = ControllerLink(ROBOT, [])
    tuning = TuningPanel(server, link)
    link.commands_off = "replay: commands are off"  # a status arrived on the Zenoh thread
    tuning.set_params(PARAMS)
    assert all(h.disabled for h in _inputs(tuning))
