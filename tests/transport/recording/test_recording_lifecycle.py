"""A recording is closed (footer written) however its run ends: the controller service failing
to start, a headless run interrupted by an exception or SIGTERM."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("mcap")

from typer.testing import CliRunner  # noqa: E402

from omnisurf_cli.main import app  # noqa: E402
from tests.transport.service.service_rig import wait_for  # noqa: E402
from transport.recording.reader import has_footer  # noqa: E402
from transport.wire.session import free_tcp_endpoint  # noqa: E402

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture
def keep_signal_handlers() -> Iterator[None]:
    """The commands install SIGINT/SIGTERM handlers: give pytest its own back."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, handler in saved.items():
        signal.signal(s, handler)


def test_controller_closes_its_recording_when_the_service_cannot_be_built(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, keep_signal_handlers: None
) -> None:
    import transport.service.controller_service

    def refuse(*_a: object, **_k: object) -> None:
        raise RuntimeError("service refused to start")

    monkeypatch.setattr(transport.service.controller_service, "ControllerService", refuse)
    argv = ["controller", "--target", "sim", "--robot", "closebot"]
    argv += ["--listen", free_tcp_endpoint(), "--record-dir", str(tmp_path)]
    out = CliRunner().invoke(app, argv)
    assert isinstance(out.exception, RuntimeError), out.output
    (path,) = tmp_path.glob("*.mcap")
    assert has_footer(path)


def _simulated_seconds(progress: bytes) -> float:
    """The simulated seconds the last progress line of ``omnisurf run`` shows (0: none yet)."""
    done = re.findall(rb"(\d+\.\d+)/\d+\.\d+ s simulated", progress)
    return float(done[-1]) if done else 0.0


def test_headless_run_stopped_by_sigterm_leaves_a_finished_recording(tmp_path: Path) -> None:
    from transport.recording.reader import recording_info

    exe = Path(sys.executable).with_name("omnisurf")
    argv = [str(exe), "run", str(REPO / "scenarios" / "flat_panel.toml"), "--out", str(tmp_path)]
    # rich redraws its progress bar into the pipe as on a terminal: the run's simulated seconds
    env = {**os.environ, "TTY_COMPATIBLE": "1", "TTY_INTERACTIVE": "1"}
    with (tmp_path / "stderr.txt").open("w") as stderr:
        proc = subprocess.Popen(
            [*argv, "--set", "scenario.duration=120"],
            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=stderr,
        )  # fmt: skip
    assert proc.stdout is not None
    fd = proc.stdout.fileno()
    out: list[bytes] = []  # what the run printed so far, in chunks

    def read() -> None:
        out.extend(iter(lambda: os.read(fd, 1 << 16), b""))

    reader = threading.Thread(target=read, daemon=True)
    reader.start()

    def ran() -> float:
        return _simulated_seconds(b"".join(out))

    part = tmp_path / "session.mcap.part"
    try:
        # Within the loop: 1 s simulated is 500 ticks, and the 120 s take far longer.
        assert wait_for(lambda: proc.poll() is not None or ran() >= 1.0, 120.0), "no progress"
        assert proc.poll() is None, f"the run ended before its SIGTERM: {proc.returncode}"
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    reader.join(timeout=10)
    err = (tmp_path / "stderr.txt").read_text()
    assert ran() < 120.0, "the run finished before its SIGTERM"
    assert proc.returncode != 0 and "stopped: the ticks run so far are in" in err, err
    assert has_footer(part)
    info = recording_info(part)
    counts = {c["topic"]: c["count"] for c in info["channels"]}
    print(f"SIGTERM at {ran():.1f} s simulated: {counts.get('/omnisurf/state')} states recorded")
    assert info["complete"] and counts["/omnisurf/state"] > 100


def test_headless_outputs_failing_still_finish_the_recording(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sim.headless
    from analysis.to_recording import headless_recorder
    from sim.headless import run_scenario, write_outputs
    from sim.scenario import load_scenario

    sc = load_scenario(REPO / "scenarios" / "flat_panel.toml", ["scenario.duration=0.2"])
    rec = headless_recorder(tmp_path / "spool.mcap", sc)
    result = run_scenario(sc, recorder=rec)

    def broken(*_a: object, **_k: object) -> None:
        raise RuntimeError("no figures today")

    monkeypatch.setattr(sim.headless, "write_plots", broken)
    with pytest.raises(RuntimeError, match="no figures"):
        write_outputs(result, tmp_path / "out", recorder=rec)
    assert has_footer(tmp_path / "out" / "session.mcap")
