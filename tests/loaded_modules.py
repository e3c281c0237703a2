"""What a fresh interpreter loads: for tests that a process stays free of some packages."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def loaded_by(imports: str, roots: Sequence[str]) -> list[str]:
    """The modules under ``roots`` that ``import <imports>`` loads in a new interpreter."""
    code = (
        f"import sys, {imports}\n"
        f"print(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in {tuple(roots)!r})))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.split()
