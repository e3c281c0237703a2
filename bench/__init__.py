"""omnisurf benchmarks: they print their figures and never pass or fail on timing."""

from __future__ import annotations

import sys


def seconds_and_repeats(seconds: float = 12.0, repeats: int = 3) -> tuple[float, int]:
    """``--seconds S`` and ``--repeats N`` from the command line, else the defaults."""
    args = sys.argv[1:]
    if "--seconds" in args:
        seconds = float(args[args.index("--seconds") + 1])
    if "--repeats" in args:
        repeats = int(args[args.index("--repeats") + 1])
    return seconds, repeats
