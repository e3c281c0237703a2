"""Suites: the scenario runs a trial is scored on, each a scenario file with a seed.

A suite is given as

- a folder: every ``*.toml`` directly in it (not in its sub-folders), in name order, except
  ``space.toml`` (the study's search space may live beside its scenarios); each run with the
  seed its file gives (``disturbances.seed``);
- a list file (any other file, e.g. ``suite.txt``): one scenario a line, ``PATH [SEED ...]``,
  paths relative to the list file, ``#`` starting a comment; a line without seeds runs the
  file's own seed, a line with seeds runs once per seed;
- a scenario file (``.toml``): that scenario, its own seed.

Every scenario is loaded (``sim.scenario.load_scenario``) with its seed when the suite is read,
so a bad file or seed is refused before any run, naming the file.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from controller.params import ControllerParams
from sim.errors import SimError
from sim.scenario import load_scenario
from tuning.errors import TuningError

SPACE_FILE = "space.toml"


@dataclass(frozen=True, slots=True)
class RunSpec:
    """One scenario run: a file and its disturbance seed.

    Attributes:
        name: unique within a study, ``<file stem>-s<seed>``: the run's folder and label.
        path: the scenario file (absolute).
        seed: the disturbance seed it runs with.
        scenario: the scenario's own name (``[scenario] name``), for reports.
    """

    name: str
    path: Path
    seed: int
    scenario: str


@dataclass(frozen=True, slots=True)
class Suite:
    """Runs, in order; ``params`` holds each scenario's own ``[controller]`` (by file)."""

    runs: tuple[RunSpec, ...]
    params: dict[Path, ControllerParams]

    def names(self) -> list[str]:
        return [r.name for r in self.runs]

    def record(self) -> list[list[str | int]]:
        """What the study stores of the suite, to refuse resuming it on another one."""
        return [[r.name, str(r.path), r.seed] for r in self.runs]


def load_suite(path: str | Path, what: str = "suite") -> Suite:
    """Reads a suite (module docstring).

    Args:
        path: a folder, a list file or a scenario file.
        what: how the messages name it (``suite``, ``--holdout``).

    Raises:
        TuningError: a missing or bad file, a bad seed, an empty suite or two runs of one name.
    """
    path = Path(path)
    if path.is_dir():
        files = sorted(p for p in path.glob("*.toml") if p.name != SPACE_FILE)
        if not files:
            raise TuningError(f"{what} {path}: no scenario (*.toml) in the folder")
        entries: list[tuple[Path, int | None]] = [(p, None) for p in files]
    elif path.suffix == ".toml":
        entries = [(path, None)]
    elif path.is_file():
        entries = _list_file(path, what)
    else:
        raise TuningError(f"{what} {path}: no such file or folder")
    return _load(entries, what)


def join_suites(parts: Iterable[Suite], what: str) -> Suite:
    """One suite of several, in order; refuses two runs of one name."""
    runs: list[RunSpec] = []
    params: dict[Path, ControllerParams] = {}
    for part in parts:
        runs.extend(part.runs)
        params.update(part.params)
    _refuse_duplicates(runs, what)
    return Suite(tuple(runs), params)


def load_holdout(text: str) -> Suite:
    """``--holdout a.toml,b.toml``: a comma list of scenario files, folders or list files."""
    items = [item.strip() for item in text.split(",") if item.strip()]
    if not items:
        raise TuningError("--holdout: expected scenario files, comma separated")
    return join_suites((load_suite(item, "--holdout") for item in items), "--holdout")


def refuse_overlap(suite: Suite, holdout: Suite) -> None:
    """A held-out scenario the tuner sees is not held out: refuse a file in both."""
    seen = {r.path for r in suite.runs} & {r.path for r in holdout.runs}
    if seen:
        names = ", ".join(sorted(str(p) for p in seen))
        raise TuningError(f"--holdout: {names} is also in the suite; a held-out run must be unseen")
    clash = set(suite.names()) & set(holdout.names())
    if clash:
        raise TuningError(f"--holdout: run name(s) {sorted(clash)} also in the suite: rename")


def _list_file(path: Path, what: str) -> list[tuple[Path, int | None]]:
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise TuningError(f"{what} {path}: cannot read the list file: {exc}") from None
    entries: list[tuple[Path, int | None]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        words = line.split("#", 1)[0].split()
        if not words:
            continue
        scenario = (path.parent / words[0]).resolve()
        seeds: list[int | None] = []
        for word in words[1:]:
            try:
                seed = int(word)
            except ValueError:
                seed = -1
            if seed < 0:
                raise TuningError(
                    f"{what} {path}:{number}: seed {word!r}: expected an integer >= 0"
                    " (a line is PATH [SEED ...])"
                )
            seeds.append(seed)
        entries.extend((scenario, s) for s in seeds or [None])
    if not entries:
        raise TuningError(f"{what} {path}: no scenario listed (a line is PATH [SEED ...])")
    return entries


def _load(entries: list[tuple[Path, int | None]], what: str) -> Suite:
    runs: list[RunSpec] = []
    params: dict[Path, ControllerParams] = {}
    for file, seed in entries:
        file = file.resolve()
        if not file.is_file():
            raise TuningError(f"{what}: scenario {file}: no such file")
        try:
            scenario = load_scenario(file, None, seed)
        except (SimError, ValueError) as exc:
            raise TuningError(f"{what}: {exc}") from None
        resolved = scenario.disturbances.seed
        runs.append(RunSpec(f"{file.stem}-s{resolved}", file, resolved, scenario.name))
        params[file] = scenario.controller
    _refuse_duplicates(runs, what)
    return Suite(tuple(runs), params)


def _refuse_duplicates(runs: list[RunSpec], what: str) -> None:
    names = [r.name for r in runs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise TuningError(f"{what}: run(s) {twice} listed twice (same file stem and seed)")
