"""``omnisurf sweep``: two keys, two values each, two seeds: eight runs, eight rows in
sweep.csv (and printed), one plot per swept key; a value the controller refuses exits 2."""

from __future__ import annotations

import csv
from pathlib import Path

from tests.tuning.conftest import INLINE, run_omnisurf


def test_a_two_by_two_grid_with_two_seeds_writes_eight_rows_and_the_plots(
    tmp_path: Path, small_suite: tuple[Path, Path]
) -> None:
    suite, _ = small_suite
    out = tmp_path / "sweep"
    done = run_omnisurf(
        "sweep",
        *INLINE,
        suite / "flat_teleop.toml",
        "--grid",
        "admittance.damping=70,110",
        "--grid",
        "force_cutoff_hz=20.0,40.0",
        "--seeds",
        "2",
        "--workers",
        "2",
        "--out",
        out,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    with (out / "sweep.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8
    points = {(r["admittance.damping"], r["force_cutoff_hz"], r["seed"]) for r in rows}
    assert len(points) == 8 and {r["seed"] for r in rows} == {"3", "4"}
    assert all(float(r["force_rmse_n"]) > 0 and r["error"] == "" for r in rows)
    assert len([line for line in done.stdout.splitlines() if line.strip()]) == 9  # head + 8
    for key in ("admittance.damping", "force_cutoff_hz"):
        assert (out / f"sweep_{key}.png").stat().st_size > 1000


def test_a_grid_value_the_controller_refuses_exits_2_naming_it(
    tmp_path: Path, small_suite: tuple[Path, Path]
) -> None:
    suite, _ = small_suite
    done = run_omnisurf(
        "sweep",
        *INLINE,
        suite / "flat_teleop.toml",
        "--grid",
        "admittance.damping=70,0.5",
        "--out",
        tmp_path / "bad",
    )
    assert done.returncode == 2
    assert "admittance.damping = 0.5" in done.stderr and "[1, 10000]" in done.stderr
    assert not (tmp_path / "bad").exists()
