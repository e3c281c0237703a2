"""Suites: a folder of scenarios (its space.toml is not one), a list file with seeds per line,
held-out runs that must be unseen; every scenario loaded, and refused naming the file, before
any run."""

from __future__ import annotations

from pathlib import Path

import pytest

from tuning.errors import TuningError
from tuning.suite import load_holdout, load_suite, refuse_overlap


def test_a_folder_is_its_scenarios_with_their_own_seeds(small_suite: tuple[Path, Path]) -> None:
    suite, _ = small_suite
    runs = load_suite(suite).runs
    assert [r.name for r in runs] == ["flat_teleop-s3", "pipe_teleop-s1"]  # no space.toml
    assert all(r.path.is_absolute() for r in runs)


def test_a_list_file_gives_each_scenario_its_seeds(
    tmp_path: Path, small_suite: tuple[Path, Path]
) -> None:
    suite, _ = small_suite
    listing = tmp_path / "suite.txt"
    listing.write_text(
        f"# two seeds of the panel, the pipe's own\n{suite}/flat_teleop.toml 7 8\n"
        f"{suite}/pipe_teleop.toml   # its file's seed\n"
    )
    runs = load_suite(listing).runs
    assert [(r.name, r.seed) for r in runs] == [
        ("flat_teleop-s7", 7),
        ("flat_teleop-s8", 8),
        ("pipe_teleop-s1", 1),
    ]


def test_bad_entries_are_refused_naming_them(
    tmp_path: Path, small_suite: tuple[Path, Path]
) -> None:
    suite, held = small_suite
    listing = tmp_path / "bad.txt"
    listing.write_text(f"{suite}/flat_teleop.toml -1\n")
    with pytest.raises(TuningError, match=r"bad.txt:1: seed '-1'"):
        load_suite(listing)
    listing.write_text(f"{suite}/flat_teleop.toml 3\n{suite}/flat_teleop.toml 3\n")
    with pytest.raises(TuningError, match="listed twice"):
        load_suite(listing)
    broken = tmp_path / "broken.toml"
    broken.write_text(
        '[scenario]\nduration = -1\n[[world.surfaces]]\nkind = "plane"\npos = [1, 0, 1]\n'
    )
    with pytest.raises(TuningError, match="scenario.duration"):
        load_suite(broken)
    with pytest.raises(TuningError, match="also in the suite"):
        refuse_overlap(load_suite(suite), load_holdout(f"{held},{suite}/pipe_teleop.toml"))
