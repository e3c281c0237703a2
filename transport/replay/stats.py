"""What a replay did: messages published and skipped per topic, and how late each went out."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class ReplayStats:
    """What a replay did.

    Attributes:
        published: messages published, per recorded topic.
        skipped: messages never published (no route: commands, other topics), per topic (whole
            recording).
        duration_s: wall time from the first scheduled message to the last publication [s].
        late_s: per published message, how late it was published [s] (>= 0, schedule error).
    """

    published: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)
    duration_s: float = 0.0
    late_s: list[float] = field(default_factory=list)


def format_stats(stats: ReplayStats) -> str:
    """The summary ``omnisurf replay`` prints on stderr."""
    late = sorted(stats.late_s)
    p = (lambda q: late[min(len(late) - 1, int(q * len(late)))] * 1e3) if late else (lambda q: 0)
    lines = [
        f"replayed {sum(stats.published.values())} messages in {stats.duration_s:.3f} s "
        f"(schedule lateness median {p(0.5):.3f} ms, p99 {p(0.99):.3f} ms)"
    ]
    lines += [f"  published {topic}: {n}" for topic, n in sorted(stats.published.items())]
    lines += [f"  not replayed {topic}: {n}" for topic, n in sorted(stats.skipped.items())]
    return "\n".join(lines)
