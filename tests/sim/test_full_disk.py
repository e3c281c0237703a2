"""``omnisurf run`` and ``omnisurf suite`` where their outputs do not fit: a clear error and
exit code 1, no traceback, and no file half written or left over.

The limit is the process's own (``RLIMIT_FSIZE``: CPython ignores SIGXFSZ, so a write past it
fails with EFBIG), a real failed write without mounting a small file system."""

from __future__ import annotations

import resource
import subprocess
from pathlib import Path

from tests.limited import REPO, omnisurf_limited


def _omnisurf(limit: int, *args: str) -> subprocess.CompletedProcess[str]:
    """``omnisurf ARGS`` whose files may reach ``limit`` bytes each."""
    return omnisurf_limited(resource.RLIMIT_FSIZE, limit, *args, timeout=900.0)


def _leftovers(out: Path) -> list[str]:
    """Files of ``out`` (recursively) that are empty or half written."""
    return [
        str(p.relative_to(out))
        for p in out.rglob("*")
        if p.is_file()
        and (p.name.endswith((".part", ".partial")) or p.stat().st_size == 0)
        and p.name != "tune.lock"  # the suite's lock: empty by design
    ]


def _short_scenario(tmp_path: Path) -> Path:
    source = (REPO / "scenarios" / "flat_panel.toml").read_text()
    path = tmp_path / "flat_panel.toml"
    path.write_text(source.replace("duration = 44.0", "duration = 6.0"))
    assert "duration = 6.0" in path.read_text()
    return path


def test_a_run_whose_outputs_do_not_fit_says_so_and_leaves_no_half_file(tmp_path: Path) -> None:
    out = tmp_path / "run"
    # 64 kB: the metrics fit, the log, the plots and the recording do not.
    done = _omnisurf(64 << 10, "run", str(_short_scenario(tmp_path)), "--out", str(out))
    assert done.returncode == 1, done.stderr
    assert f"error: cannot write into {out}" in done.stderr
    assert "Traceback" not in done.stderr
    assert _leftovers(out) == []
    assert not (out / "session.mcap").exists()  # the recording that could not be finished


def test_a_run_that_cannot_write_a_plot_keeps_its_finished_recording(tmp_path: Path) -> None:
    out = tmp_path / "run"
    (out / "tilt.png").mkdir(parents=True)  # a folder where a plot goes: not a space problem
    done = _omnisurf(1 << 30, "run", str(_short_scenario(tmp_path)), "--out", str(out))
    assert done.returncode == 1, done.stderr
    assert f"error: cannot write into {out}" in done.stderr and "Traceback" not in done.stderr
    assert (out / "session.mcap").stat().st_size > 0  # closed whole, kept
    assert _leftovers(out) == []
    # Plotted again from that recording, where the plots do not fit: the same kind of error.
    plotted = tmp_path / "plotted"
    again = _omnisurf(64 << 10, "plot", str(out / "session.mcap"), "--out", str(plotted))
    assert again.returncode == 1, again.stderr
    assert f"error: cannot write into {plotted}" in again.stderr
    assert "Traceback" not in again.stderr
    assert _leftovers(plotted) == []


def test_a_suite_whose_outputs_do_not_fit_says_so_and_leaves_no_half_file(tmp_path: Path) -> None:
    folder = tmp_path / "scenarios"
    folder.mkdir()
    _short_scenario(folder)
    out = tmp_path / "suite"
    # 8 kB: a run's metrics and the tables fit, the plots do not.
    done = _omnisurf(8 << 10, "suite", str(folder), "--jobs", "1", "--out", str(out))
    assert done.returncode == 1, done.stderr
    assert f"error: cannot write into {out}" in done.stderr
    assert "Traceback" not in done.stderr
    assert _leftovers(out) == []
