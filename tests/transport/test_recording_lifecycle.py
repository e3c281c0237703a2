"""A recording is closed (footer written) however its run ends: the controller service failing
to start, a headless run interrupted by an exception or SIGTERM."""

from __future__ import annotations

import signal
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("mcap")

from typer.testing import CliRunner  # noqa: E402

from omnisurf_cli.main import app  # noqa: E402
from transport.recording_reader import has_footer  # noqa: E402
from transport.session import free_tcp_endpoint  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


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
    import transport.service

    def refuse(*_a: object, **_k: object) -> None:
        raise RuntimeError("service refused to start")

    monkeypatch.setattr(transport.service, "ControllerService", refuse)
    argv = ["controller", "--target", "sim", "--robot", "closebot"]
    argv += ["--listen", free_tcp_endpoint(), "--record-dir", str(tmp_path)]
    out = CliRunner().invoke(app, argv)
    assert isinstance(out.exception, RuntimeError), out.output
    (path,) = tmp_path.glob("*.mcap")
    assert has_footer(path)
