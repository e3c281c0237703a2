"""``omnisurf suite``: a folder of two short flat-panel scenarios run on two worker processes,
a row per run in suite.csv, suite.md and the printed table, a plot per headline metric; exit 0
when every run meets its targets, 1 naming the target a run misses, 2 on bad input. A run that
kills its worker and a Ctrl-C are shown on an executor in this process."""

from __future__ import annotations

import csv
import json
import tomllib
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import matplotlib.image
import pytest
import tomli_w

from tests.tuning.conftest import REPO, run_omnisurf
from tuning.errors import TuningError
from tuning.executor import Job
from tuning.runs import RunOutcome
from tuning.scenario_suite import SuitePlan, run_suite
from tuning.suite import RunSpec
from tuning.suite_targets import HEADLINE, TARGET_KEYS, parse_targets

SHORT = "scenario.duration=6"  # [s] tare to 2.1 s, contact near 3 s: about 2.3 s of figures
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def panel(folder: Path, name: str, seed: int) -> Path:
    """``scenarios/flat_panel.toml`` as ``folder/name.toml`` with disturbance seed ``seed``."""
    table = tomllib.loads((REPO / "scenarios" / "flat_panel.toml").read_text())
    table["disturbances"]["seed"] = seed
    folder.mkdir(exist_ok=True)
    path = folder / f"{name}.toml"
    path.write_text(tomli_w.dumps(table))
    return path


def read_rows(out: Path) -> list[dict[str, str]]:
    with (out / "suite.csv").open() as f:
        return list(csv.DictReader(f))


def test_two_scenarios_on_two_jobs_pass_and_write_the_table_markdown_and_plots(
    tmp_path: Path,
) -> None:
    folder = tmp_path / "scenarios"
    panel(folder, "flat_a", 3)
    panel(folder, "flat_b", 4)
    out = tmp_path / "out"
    done = run_omnisurf(
        "suite", folder, "--out", out, "--jobs", "2", "--set", SHORT, "--world", "inline"
    )
    assert done.returncode == 0, done.stderr[-3000:]
    rows = read_rows(out)
    assert [(r["run"], r["scenario"], r["seed"]) for r in rows] == [
        ("flat_a-s3", "flat_a", "3"),
        ("flat_b-s4", "flat_b", "4"),
    ]
    for row in rows:
        assert row["result"] == "PASS" and row["failed"] == "" and row["error"] == ""
        assert 0.0 < float(row["force_rmse_n"]) <= 1.3
        assert 0.0 < float(row["tilt_max_deg"]) <= 8.0
        assert row["contact_losses"] == "0" and row["faults"] == "0"
        metrics = json.loads((out / "runs" / row["run"] / "metrics.json").read_text())
        assert set(TARGET_KEYS) <= set(metrics)  # every target is a figure of a run
        assert metrics["sim_seconds"] == pytest.approx(6.0)
        assert tomllib.loads((out / "runs" / row["run"] / "scenario.toml").read_text())["scenario"][
            "duration"
        ] == pytest.approx(6.0)
    markdown = (out / "suite.md").read_text().splitlines()
    assert markdown[0].startswith("| scenario | seed | force_rmse_n |")
    assert [line.split(" | ")[0] for line in markdown[2:4]] == ["| flat_a", "| flat_b"]
    assert all("| PASS |" in line for line in markdown[2:4])
    assert markdown[-1] == "2 runs: 2 PASS, 0 FAIL"
    printed = [line for line in done.stdout.splitlines() if line.strip()]
    assert len(printed) == 4 and printed[-1] == "2 runs: 2 PASS, 0 FAIL"  # head, 2 rows, sum
    progress = [line for line in done.stderr.splitlines() if line.startswith("[")]
    assert sorted(line[:5] for line in progress) == ["[1/2]", "[2/2]"]
    assert all(line.split()[-1] == "PASS" for line in progress)
    for metric in HEADLINE:
        path = out / f"suite_{metric}.png"
        assert path.read_bytes()[:8] == PNG_MAGIC
        height, width, _ = matplotlib.image.imread(path).shape
        assert height > 200 and width > 300


def test_a_target_no_run_meets_exits_1_and_each_row_names_it(tmp_path: Path) -> None:
    """Two seeds of one scenario, one after the other in this process: two rows, both FAIL on
    that target alone."""
    folder = tmp_path / "scenarios"
    panel(folder, "flat_a", 3)
    out = tmp_path / "out"
    done = run_omnisurf(
        "suite",
        folder,
        "--out",
        out,
        "--seeds",
        "2",
        "--jobs",
        "1",
        "--set",
        SHORT,
        "--world",
        "inline",
        "--target",
        "force_rmse_n<=0.0001",
    )
    assert done.returncode == 1, done.stderr[-3000:]
    rows = read_rows(out)
    assert [r["seed"] for r in rows] == ["3", "4"]
    assert all(r["result"] == "FAIL" and r["failed"] == "force_rmse_n>0.0001" for r in rows)
    table = done.stdout.splitlines()
    assert all("FAIL" in line and line.endswith("force_rmse_n>0.0001") for line in table[1:3])
    assert table[3] == "2 runs: 0 PASS, 2 FAIL (flat_a-s3, flat_a-s4)"
    assert "force_rmse_n<=0.0001" in (out / "suite.md").read_text()
    assert (out / "suite_force_rmse_n.png").read_bytes()[:8] == PNG_MAGIC


def test_a_target_on_no_metric_exits_2_naming_it_and_what_is_allowed(tmp_path: Path) -> None:
    panel(tmp_path / "scenarios", "flat_a", 3)
    done = run_omnisurf(
        "suite", tmp_path / "scenarios", "--out", tmp_path / "out", "--target", "force_rms<=1"
    )
    assert done.returncode == 2
    assert "--target force_rms: not a metric; allowed force_rmse_n," in done.stderr
    assert not (tmp_path / "out").exists()


def test_a_missing_folder_exits_2_naming_it(tmp_path: Path) -> None:
    done = run_omnisurf("suite", tmp_path / "nowhere", "--out", tmp_path / "out")
    assert done.returncode == 2
    assert f"{tmp_path / 'nowhere'}: no such file or folder" in done.stderr
    assert not (tmp_path / "out").exists()


def test_a_target_replaces_its_keys_default_and_inf_drops_it() -> None:
    targets = parse_targets(["force_rmse_n<=2.5", "tilt_max_deg<=inf", "coverage_pct>=80"])
    assert targets["force_rmse_n"].limit == 2.5
    assert "tilt_max_deg" not in targets
    assert targets["tilt_rms_deg"].text() == "tilt_rms_deg<=2"  # a default left as it is
    assert targets["coverage_pct"].missed(79.0) and not targets["coverage_pct"].missed(80.0)
    assert targets["coverage_pct"].missed(None)  # no figure: not met
    for bad, said in [
        ("force_rmse_n<1", "expected KEY<=VALUE or KEY>=VALUE"),
        ("force_rmse_n<=many", "'many' is not a number"),
    ]:
        with pytest.raises(TuningError, match=said):
            parse_targets([bad])
    with pytest.raises(TuningError, match="force_rmse_n: given twice"):
        parse_targets(["force_rmse_n<=1", "force_rmse_n<=2"])


GOOD = {
    "force_rmse_n": 0.8,
    "force_peak_abs_error_n": 3.0,
    "tilt_rms_deg": 1.0,
    "tilt_max_deg": 2.0,
    "contact_losses": 0,
    "faults": [],
    "real_time_factor": 2.0,
}


class InMemoryExecutor:
    """Runs in this process with the figures of ``GOOD``: a run named ``dies`` kills its
    worker (``map`` and ``run`` raise, as ``LocalExecutor``'s do), and after ``stop_after``
    runs Ctrl-C comes."""

    def __init__(self, stop_after: int | None = None) -> None:
        self.stop_after = stop_after
        self.ran: list[str] = []

    def run(self, spec: RunSpec, params: dict[str, Any]) -> RunOutcome:
        if spec.name.startswith("dies"):
            raise RuntimeError("a run's worker process died")
        if self.stop_after is not None and len(self.ran) == self.stop_after:
            raise KeyboardInterrupt
        self.ran.append(spec.name)
        return RunOutcome(spec.name, dict(GOOD), "", {"wall_s": 0.5})

    def map(self, jobs: Sequence[Job]) -> Iterator[tuple[int, RunOutcome]]:
        for i, (spec, params) in enumerate(jobs):
            yield i, self.run(spec, params)

    def close(self) -> None:
        pass


def plan_of(tmp_path: Path, names: list[str]) -> SuitePlan:
    jobs: list[Job] = [(RunSpec(f"{n}-s1", tmp_path / f"{n}.toml", 1, n), {}) for n in names]
    return SuitePlan(tuple(jobs), {})


def test_a_run_that_kills_its_worker_is_a_failed_row_and_the_others_run(tmp_path: Path) -> None:
    executor = InMemoryExecutor()
    plan = plan_of(tmp_path, ["a", "dies", "b", "c"])
    result = run_suite(tmp_path, plan, parse_targets([]), executor, 2)
    assert not result.stopped and executor.ran == ["a-s1", "b-s1", "c-s1"]
    assert [(r["run"], r["result"]) for r in result.rows] == [
        ("a-s1", "PASS"),
        ("dies-s1", "FAIL"),
        ("b-s1", "PASS"),
        ("c-s1", "PASS"),
    ]
    dead = read_rows(tmp_path)[1]
    assert (
        dead["failed"] == "error" and "RuntimeError: a run's worker process died" in dead["error"]
    )
    assert json.loads((tmp_path / "runs" / "dies-s1" / "run.json").read_text())["error"]


def test_ctrl_c_keeps_the_finished_runs_written_whole(tmp_path: Path) -> None:
    plan = plan_of(tmp_path, ["a", "b", "c"])
    result = run_suite(tmp_path, plan, parse_targets([]), InMemoryExecutor(stop_after=1), 1)
    assert result.stopped and [r["run"] for r in result.rows] == ["a-s1"]
    assert [r["run"] for r in read_rows(tmp_path)] == ["a-s1"]
    assert (tmp_path / "suite.md").read_text().splitlines()[-1].startswith("1 of 3 runs: 1 PASS")
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["a-s1"]
    assert not list(tmp_path.rglob("*.partial"))
