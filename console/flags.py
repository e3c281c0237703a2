"""Hysteresis for the status line's flags, so that a limit that toggles every few control ticks
does not make the text flicker.

A flag is *shown* once it has been continuously set for ``on_after`` seconds and stays shown
until it has been continuously clear for ``off_after`` seconds. A flag set for less than
``on_after`` never shows; a gap shorter than ``off_after`` does not hide a shown flag.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

_EPS = 1e-9  # [s] tolerance on the thresholds (sample times are sums of floats)


@dataclass
class _Track:
    shown: bool = False
    set_since: float | None = None  # start of the current run of "set" samples
    clear_since: float | None = None  # start of the current run of "clear" samples


class FlagHysteresis:
    """Debounces a set of named flags sampled over time.

    Args:
        on_after: a flag must be set this long before it is shown [s].
        off_after: a shown flag must be clear this long before it is hidden [s].
    """

    def __init__(self, on_after: float = 0.1, off_after: float = 0.5) -> None:
        if on_after < 0.0 or off_after < 0.0:
            raise ValueError("on_after and off_after must be >= 0")
        self.on_after = on_after
        self.off_after = off_after
        self._tracks: dict[str, _Track] = {}  # insertion order = order of first appearance

    def update(self, flags: Iterable[str], now: float) -> list[str]:
        """Records the flags set at time ``now`` [s] and returns the shown flags.

        ``now`` must not decrease between calls (a decrease resets the filter).
        """
        active = dict.fromkeys(flags)  # ordered, deduplicated
        for name in active:
            self._tracks.setdefault(name, _Track())
        for name, track in list(self._tracks.items()):
            if name in active:
                track.clear_since = None
                if track.set_since is None or now < track.set_since:
                    track.set_since = now
                if not track.shown and now - track.set_since >= self.on_after - _EPS:
                    track.shown = True
            else:
                track.set_since = None
                if track.clear_since is None or now < track.clear_since:
                    track.clear_since = now
                if track.shown and now - track.clear_since >= self.off_after - _EPS:
                    track.shown = False
                if not track.shown:
                    del self._tracks[name]
        return self.shown

    @property
    def shown(self) -> list[str]:
        """The flags currently shown, in order of first appearance."""
        return [name for name, track in self._tracks.items() if track.shown]

    def reset(self) -> None:
        """Forgets every flag."""
        self._tracks.clear()
