"""A suite run's targets: the bounds each figure of ``analysis.metrics.compute_metrics`` must
meet for the run to pass (``omnisurf suite``, ``--target KEY<=VALUE``), and the figures the
suite's tables and plots show.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from analysis.metrics import NEEDS_SIM_TRUTH
from tuning.errors import TuningError

# The figures of every table and plot, in this order; a targeted key not here is added after.
HEADLINE = (
    "force_rmse_n",
    "force_peak_abs_error_n",
    "tilt_rms_deg",
    "tilt_max_deg",
    "contact_losses",
    "faults",
    "real_time_factor",
)
# The figures of ``compute_metrics`` a target may bound (``faults``: how many).
TARGET_KEYS = (
    *NEEDS_SIM_TRUTH,
    "phase_seconds",
    "sim_seconds",
    "wall_seconds",
    "real_time_factor",
    "tick_p50_us",
    "tick_p99_us",
    "faults",
)
OPERATORS = ("<=", ">=")


@dataclass(frozen=True, slots=True)
class Target:
    """A bound a run's figure must meet: ``key <= limit`` or ``key >= limit``."""

    key: str
    op: str
    limit: float

    def text(self) -> str:
        return f"{self.key}{self.op}{self.limit:g}"

    def missed(self, value: float | None) -> bool:
        """Whether ``value`` misses the bound (a figure the run does not have misses it)."""
        if value is None:
            return True
        return value > self.limit if self.op == "<=" else value < self.limit

    def failure(self, value: float | None) -> str:
        """How a missed bound shows in a row: ``force_rmse_n>1.3``, ``force_rmse_n n/a``."""
        if value is None:
            return f"{self.key} n/a"
        return f"{self.key}{'>' if self.op == '<=' else '<'}{self.limit:g}"


DEFAULT_TARGETS = (
    Target("contact_losses", "<=", 0.0),
    Target("force_rmse_n", "<=", 1.3),
    Target("force_peak_abs_error_n", "<=", 6.0),
    Target("tilt_rms_deg", "<=", 2.0),
    Target("tilt_max_deg", "<=", 8.0),
    Target("faults", "<=", 0.0),
)


def parse_targets(items: list[str]) -> dict[str, Target]:
    """The defaults with each ``KEY<=VALUE`` / ``KEY>=VALUE`` of ``items`` in place of its key's.

    ``KEY<=inf`` (or ``KEY>=-inf``) drops the key's target.

    Raises:
        TuningError: a malformed item, a key that is no metric, a value that is no number, a
            key given twice.
    """
    targets = {t.key: t for t in DEFAULT_TARGETS}
    given: set[str] = set()
    for item in items:
        op = next((o for o in OPERATORS if o in item), None)
        key, _, raw = item.partition(op) if op else (item, "", "")
        key = key.strip()
        if op is None or not key or not raw.strip():
            raise TuningError(
                f"--target {item!r}: expected KEY<=VALUE or KEY>=VALUE (a metric and its bound)"
            )
        if key not in TARGET_KEYS:
            raise TuningError(f"--target {key}: not a metric; allowed {', '.join(TARGET_KEYS)}")
        if key in given:
            raise TuningError(f"--target {key}: given twice; a metric has one target")
        try:
            limit = float(raw)
        except ValueError:
            limit = math.nan
        if math.isnan(limit):
            raise TuningError(f"--target {key}: {raw.strip()!r} is not a number")
        given.add(key)
        if math.isinf(limit) and (limit > 0) == (op == "<="):  # no bound: no target
            targets.pop(key, None)
        else:
            targets[key] = Target(key, op, limit)
    return targets


def metric_columns(targets: dict[str, Target]) -> list[str]:
    """The headline metrics, then any other targeted key."""
    return [*HEADLINE, *(k for k in targets if k not in HEADLINE)]


def figure(metrics: dict[str, Any], key: str) -> float | int | None:
    """A run's figure of ``key``: a number, ``faults`` counted, None where it has none."""
    value = metrics.get(key)
    if key == "faults" and isinstance(value, list):
        return len(value)
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return value if math.isfinite(value) else None
