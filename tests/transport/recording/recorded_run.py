"""A short headless run of a shipped scenario, recorded: the session the replay and recording
tests read."""

from __future__ import annotations

from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[3]


def record_headless_run(
    folder: Path, duration: float, scenario: str = "flat_panel", **recorder: Any
) -> tuple[Path, Any]:
    """Runs ``scenarios/<scenario>.toml`` for ``duration`` simulated seconds into ``folder/out``
    with its recording (``recorder``: ``headless_recorder`` options); returns the recording's
    path and the scenario."""
    from analysis.to_recording import headless_recorder
    from sim.headless import run_scenario, write_outputs
    from sim.scenario import load_scenario

    sc = load_scenario(REPO / "scenarios" / f"{scenario}.toml", [f"scenario.duration={duration}"])
    rec = headless_recorder(folder / "spool.mcap", sc, **recorder)
    write_outputs(run_scenario(sc, recorder=rec), folder / "out", recorder=rec)
    return folder / "out" / "session.mcap", sc
