"""``omnisurf`` commands run in a child process under a resource limit of its own (``RLIMIT_*``),
for tests of what a command does when memory or file space runs out."""

from __future__ import annotations

import resource
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def omnisurf_limited(
    limit: int, value: int, *args: str, timeout: float = 300.0
) -> subprocess.CompletedProcess[str]:
    """``python -m omnisurf_cli.main ARGS`` from the repository, with ``resource.setrlimit(limit,
    (value, value))`` set in the child before it starts; its output captured as text."""

    def limited() -> None:
        resource.setrlimit(limit, (value, value))

    return subprocess.run(
        [sys.executable, "-m", "omnisurf_cli.main", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=limited,
    )
