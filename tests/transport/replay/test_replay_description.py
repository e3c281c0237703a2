"""A replay answers the console's ``description`` query from the recording, over real Zenoh on
loopback: the recorded MJCF (the console draws its bodies), the scenario (its surfaces) and the
parameters at start; a recording without the MJCF gets the packaged one and ``omnisurf replay``
says so."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("mcap")

from console import mjcf, surfaces  # noqa: E402
from console.link import ControllerLink  # noqa: E402
from controller.description import MJCF_PATH  # noqa: E402
from controller.params import ControllerParams, from_dict  # noqa: E402
from tests.transport.recording.recorded_run import record_headless_run
from transport.recording.metadata import parameters_metadata  # noqa: E402
from transport.recording.reader import iter_messages, recording_info  # noqa: E402
from transport.recording.writer import SessionRecorder  # noqa: E402
from transport.replay.description import (  # noqa: E402
    DescriptionServer,
    params_fields,
    recorded_description,
)
from transport.replay.player import Replayer  # noqa: E402
from transport.service.recording import ServiceRecording  # noqa: E402
from transport.wire import keys, topics
from transport.wire.session import free_tcp_endpoint, open_session  # noqa: E402
from transport.wire.surface_schema import shared_scenario_toml  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
ROBOT = "replaydesc"


@pytest.fixture(scope="module")
def headless(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any]:
    """A 1 s headless run's recording, and its scenario."""
    return record_headless_run(tmp_path_factory.mktemp("desc"), 1.0)


@pytest.fixture(scope="module")
def without_mjcf(headless: tuple[Path, Any], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same session as a recording made before the MJCF was recorded: its states, the
    parameters and the scenario, no ``robot_mjcf``."""
    path, sc = headless
    meta = recording_info(path)["metadata"]
    out = tmp_path_factory.mktemp("old") / "old.mcap"
    rec = SessionRecorder(out, meta["session"])
    rec.add_metadata("parameters", meta["parameters"])
    rec.add_metadata("scenario_toml", meta["scenario_toml"])
    for topic, type_name, log_time, data in iter_messages(path, [topics.STATE]):
        rec.record(topic, type_name, data, log_time)
    rec.close()
    return out


def test_replay_answers_the_description_query_with_the_recorded_robot_and_world(
    headless: tuple[Path, Any],
) -> None:
    path, sc = headless
    endpoint = free_tcp_endpoint()
    session = open_session(listen=[endpoint])
    replayer = Replayer(path, session, robot=ROBOT, paused=True, hold=True)
    recorded = recorded_description(replayer.info, fallback_mjcf=MJCF_PATH, read_params=from_dict)
    assert recorded.notes == ()
    server = DescriptionServer(session, ROBOT, recorded)
    thread = threading.Thread(target=replayer.run, daemon=True)
    thread.start()
    link = ControllerLink(ROBOT, [endpoint], console_id="desc1", root=keys.REPLAY_ROOT)
    try:
        link.open()
        description = None
        deadline = time.monotonic() + 10.0
        while description is None and time.monotonic() < deadline:  # until the peers joined
            description = link.fetch_description(timeout=0.5)
        assert description is not None, "no description answered"
        assert description.robot == ROBOT
        assert description.mjcf == MJCF_PATH.read_text()
        assert len(mjcf.parse_bodies(description.mjcf)) >= 10  # base, arm links, tool
        assert description.scenario_toml == shared_scenario_toml(sc.source)
        shapes, notes = surfaces.parse_scenario(description.scenario_toml)
        assert len(shapes) >= 1 and notes == []
        import tomllib

        params = from_dict(tomllib.loads(description.params_toml))
        assert params == sc.controller
        assert server.answered >= 1
    finally:
        link.close()
        replayer.stop()
        thread.join(timeout=5.0)
        server.close()
        session.close()


def test_a_recording_without_the_mjcf_gets_the_packaged_description_and_says_so(
    without_mjcf: Path, headless: tuple[Path, Any]
) -> None:
    info = recording_info(without_mjcf)
    assert "robot_mjcf" not in info["metadata"]
    recorded = recorded_description(info, fallback_mjcf=MJCF_PATH, read_params=from_dict)
    assert recorded.mjcf == MJCF_PATH.read_text()
    assert len(recorded.notes) == 1 and "packaged rbkairos_ur5e.xml" in recorded.notes[0]
    assert recorded.scenario_toml == headless[1].source
    assert recorded.params_toml  # the parameters are still there

    # A file with nothing but the session: the packaged robot, no world, no parameters.
    bare = recorded_description(
        {"metadata": {"session": {"robot": "x"}}}, fallback_mjcf=MJCF_PATH, read_params=from_dict
    )
    assert bare.mjcf == MJCF_PATH.read_text() and bare.scenario_toml == ""
    assert bare.params_toml == "" and len(bare.notes) == 2


def test_omnisurf_replay_serves_the_description_and_names_the_fallback(
    without_mjcf: Path, headless: tuple[Path, Any]
) -> None:
    endpoint = free_tcp_endpoint()
    proc = subprocess.Popen(
        [sys.executable, "-m", "omnisurf_cli.main", "replay", str(without_mjcf)]
        + ["--listen", endpoint, "--robot", ROBOT, "--paused", "--hold", "--wait", "0"],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    link = ControllerLink(ROBOT, [endpoint], console_id="desc2", root=keys.REPLAY_ROOT)
    try:
        link.open()
        description = None
        deadline = time.monotonic() + 30.0  # the process imports and opens its session first
        while description is None and time.monotonic() < deadline:
            description = link.fetch_description(timeout=0.5)
        assert description is not None, "omnisurf replay answered no description"
        assert description.mjcf == MJCF_PATH.read_text()
        assert description.scenario_toml == shared_scenario_toml(headless[1].source)
    finally:
        link.close()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=15.0)
    assert proc.returncode == 0, err
    assert "the recording holds no robot description" in err, err


def test_service_recording_records_the_mjcf_and_parameters_read_back(tmp_path: Path) -> None:
    params = ControllerParams()
    rec = ServiceRecording(
        tmp_path / "svc.mcap", robot=ROBOT, target="ros", params=params, mjcf="<mujoco/>"
    )
    rec.close()
    info = recording_info(rec.path)
    assert info["metadata"]["robot_mjcf"] == {"text": "<mujoco/>"}
    assert "robot.xml" in info["attachments"]
    assert from_dict(params_fields(parameters_metadata(params))) == params
    d = recorded_description(info, fallback_mjcf=MJCF_PATH, read_params=from_dict)
    assert d.mjcf == "<mujoco/>" and d.scenario_toml == "" and d.notes == ()
